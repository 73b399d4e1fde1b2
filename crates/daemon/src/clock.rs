//! Time, injected: the tick loop asks a [`Clock`], so tests and `--fast` runs step it.

use std::time::{Duration, Instant};

/// A monotonic clock measured from the start of the run.
pub trait Clock {
    /// Time since the run started.
    fn now(&self) -> Duration;
    /// Blocks until `deadline` (a time since the start); returns at once if it has passed.
    fn sleep_until(&mut self, deadline: Duration);

    /// True when time is simulated: nothing waits on the wall clock, so waits for peers (the
    /// controllers' replies, the logger) may be as long as they need.
    fn is_simulated(&self) -> bool {
        false
    }
}

/// The machine's monotonic clock; sleeps with `thread::sleep`, so the wake-up jitter the tick
/// loop measures is the scheduler's.
#[derive(Debug, Clone, Copy)]
pub struct RealClock {
    start: Instant,
}

impl RealClock {
    /// A clock whose zero is now.
    pub fn start() -> RealClock {
        RealClock {
            start: Instant::now(),
        }
    }
}

impl Clock for RealClock {
    fn now(&self) -> Duration {
        self.start.elapsed()
    }

    fn sleep_until(&mut self, deadline: Duration) {
        loop {
            let now = self.now();
            if now >= deadline {
                return;
            }
            std::thread::sleep(deadline - now);
        }
    }
}

/// Simulated time for `--fast` runs and tests: sleeping jumps to the deadline, so ticks run back
/// to back and every wake-up is exactly on time.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimClock {
    now: Duration,
}

impl Clock for SimClock {
    fn now(&self) -> Duration {
        self.now
    }

    fn is_simulated(&self) -> bool {
        true
    }

    fn sleep_until(&mut self, deadline: Duration) {
        self.now = self.now.max(deadline);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_jumps_and_never_goes_back() {
        let mut c = SimClock::default();
        c.sleep_until(Duration::from_millis(20));
        assert_eq!(c.now(), Duration::from_millis(20));
        c.sleep_until(Duration::from_millis(10));
        assert_eq!(c.now(), Duration::from_millis(20));
    }

    #[test]
    fn real_clock_sleeps_at_least_to_the_deadline() {
        let mut c = RealClock::start();
        let d = c.now() + Duration::from_millis(2);
        c.sleep_until(d);
        assert!(c.now() >= d);
    }
}
