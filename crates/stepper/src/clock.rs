//! Time, injected: the one clock trait of the project. The daemon's tick loop, the controller
//! drivers and the virtual controller all ask a [`Clock`], so tests and `--fast` runs step it
//! ([`ManualClock`]) while real runs use [`SystemClock`].

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// A monotonic time source, measured from a fixed origin (the run's start for the daemon).
pub trait Clock: Send + Sync {
    /// Time since the origin.
    fn now(&self) -> Duration;

    /// Blocks until `deadline` (a time since the origin); returns at once if it has passed.
    /// A simulated clock jumps to the deadline instead of waiting.
    fn sleep_until(&self, deadline: Duration);

    /// True when time is simulated: nothing waits on the wall clock, so waits for peers (the
    /// controllers' replies, the logger) may take as long as they need in wall time.
    fn is_simulated(&self) -> bool {
        false
    }

    /// How long one blocking read may wait, in wall time, for a peer's answer that is due by
    /// `deadline` on this clock. The real clock waits until the deadline. A simulated clock does
    /// not move while a reader blocks, and its peers (virtual controllers, the logger) run on
    /// their own threads in wall time, so it gives a wall-time patience instead
    /// ([`ManualClock::with_peer_patience`]); a reader whose wait ends empty takes the peer as
    /// silent until the deadline and moves the clock there ([`Clock::sleep_until`]).
    fn peer_wait(&self, deadline: Duration) -> Duration {
        deadline.saturating_sub(self.now())
    }
}

/// The machine's monotonic clock, `CLOCK_MONOTONIC`, measured from the moment it was started.
///
/// [`now`](Clock::now) and [`sleep_until`](Clock::sleep_until) read the same clock against the
/// same origin: a deadline `d` is the absolute instant `origin + d` on `CLOCK_MONOTONIC`, and the
/// sleep is one `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` to it (repeated to the same
/// instant if a signal interrupts it), so time spent before the call never shifts the wake-up
/// and no relative remainder is recomputed. The first sleep on each thread sets that thread's
/// timer slack to 1 ns (`prctl(PR_SET_TIMERSLACK, 1)`; the default of 50 us lets the kernel
/// wake a normal thread up to 50 us late to batch timers). Linux only.
#[derive(Debug, Clone, Copy)]
pub struct SystemClock {
    /// `CLOCK_MONOTONIC` at the start, since the clock's own (boot-time) epoch.
    origin: Duration,
}

/// `CLOCK_MONOTONIC` since its epoch. It cannot fail on Linux (the clock id is valid and the
/// buffer is nix's own; std's `Instant::now` treats a failure as impossible too): a failure
/// would read as the epoch, so `now()` would saturate at zero rather than panic.
fn monotonic() -> Duration {
    use nix::time::{ClockId, clock_gettime};
    clock_gettime(ClockId::CLOCK_MONOTONIC).map_or(Duration::ZERO, Duration::from)
}

thread_local! {
    /// Whether this thread's timer slack has been set to 1 ns.
    static SLACK_SET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Sets the calling thread's timer slack to 1 ns, once per thread. A refusal (none is known for
/// a valid value) leaves the default slack: the sleeps stay correct, only up to 50 us later.
fn tighten_timer_slack() {
    if !SLACK_SET.get() {
        let _ = nix::sys::prctl::set_timerslack(1);
        SLACK_SET.set(true);
    }
}

impl SystemClock {
    /// A clock whose zero is now.
    pub fn start() -> Self {
        Self {
            origin: monotonic(),
        }
    }
}

impl Default for SystemClock {
    fn default() -> Self {
        Self::start()
    }
}

impl Clock for SystemClock {
    fn now(&self) -> Duration {
        monotonic().saturating_sub(self.origin)
    }

    fn sleep_until(&self, deadline: Duration) {
        use nix::errno::Errno;
        use nix::sys::time::TimeSpec;
        use nix::time::{ClockId, ClockNanosleepFlags, clock_nanosleep};
        tighten_timer_slack();
        let Some(at) = self.origin.checked_add(deadline) else {
            return self.sleep_relative(deadline);
        };
        let at = TimeSpec::from_duration(at);
        loop {
            match clock_nanosleep(
                ClockId::CLOCK_MONOTONIC,
                ClockNanosleepFlags::TIMER_ABSTIME,
                &at,
            ) {
                Ok(_) => return,
                // A signal handler ran: sleep on to the same absolute instant.
                Err(Errno::EINTR) => {}
                // EINVAL: an instant beyond what a timespec holds (a deadline of centuries).
                Err(_) => return self.sleep_relative(deadline),
            }
        }
    }
}

impl SystemClock {
    /// The fallback for deadlines that `clock_nanosleep` cannot take: relative sleeps until
    /// `deadline` has passed.
    fn sleep_relative(&self, deadline: Duration) {
        loop {
            let now = self.now();
            if now >= deadline {
                return;
            }
            std::thread::sleep(deadline - now);
        }
    }
}

/// A clock that only moves when told to (or slept on); clones share the time.
#[derive(Debug, Clone)]
pub struct ManualClock {
    ns: Arc<AtomicU64>,
    /// [`Clock::peer_wait`]: how long a read waits in wall time before its peer counts as silent.
    peer_patience: Duration,
}

/// [`ManualClock`]'s default wall-time patience for a peer's answer: far beyond what a loaded
/// machine stretches a virtual controller's answer to (tens of ms seen), so on simulated time
/// only an answer that never comes (a lost reply, a stalled controller) times out.
pub const SIMULATED_PEER_PATIENCE: Duration = Duration::from_millis(500);

impl Default for ManualClock {
    fn default() -> Self {
        Self {
            ns: Arc::default(),
            peer_patience: SIMULATED_PEER_PATIENCE,
        }
    }
}

impl ManualClock {
    /// A clock at time zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// The same clock (clones share the time) with another wall-time patience for peers
    /// ([`Clock::peer_wait`]); tests of silent peers use a short one.
    pub fn with_peer_patience(mut self, patience: Duration) -> Self {
        self.peer_patience = patience;
        self
    }

    /// Moves the time forward by `d`.
    pub fn advance(&self, d: Duration) {
        self.ns.fetch_add(
            u64::try_from(d.as_nanos()).unwrap_or(u64::MAX),
            Ordering::SeqCst,
        );
    }
}

impl Clock for ManualClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.ns.load(Ordering::SeqCst))
    }

    fn sleep_until(&self, deadline: Duration) {
        let target = u64::try_from(deadline.as_nanos()).unwrap_or(u64::MAX);
        self.ns.fetch_max(target, Ordering::SeqCst);
    }

    fn is_simulated(&self) -> bool {
        true
    }

    fn peer_wait(&self, _deadline: Duration) -> Duration {
        self.peer_patience
    }
}

impl<C: Clock + ?Sized> Clock for Arc<C> {
    fn now(&self) -> Duration {
        (**self).now()
    }
    fn sleep_until(&self, deadline: Duration) {
        (**self).sleep_until(deadline)
    }
    fn is_simulated(&self) -> bool {
        (**self).is_simulated()
    }

    fn peer_wait(&self, deadline: Duration) -> Duration {
        (**self).peer_wait(deadline)
    }
}

/// A shared clock, as drivers and the virtual controller hold it.
pub type SharedClock = Arc<dyn Clock>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_clock_jumps_and_never_goes_back() {
        let c = ManualClock::new();
        c.sleep_until(Duration::from_millis(20));
        assert_eq!(c.now(), Duration::from_millis(20));
        c.sleep_until(Duration::from_millis(10));
        assert_eq!(c.now(), Duration::from_millis(20));
        let d = c.clone();
        d.advance(Duration::from_millis(5));
        assert_eq!(c.now(), Duration::from_millis(25));
    }

    #[test]
    fn system_clock_sleeps_at_least_to_the_deadline() {
        let c = SystemClock::start();
        let d = c.now() + Duration::from_millis(2);
        c.sleep_until(d);
        assert!(c.now() >= d);
        // A deadline that has passed returns at once (nothing to assert but that it returns).
        c.sleep_until(Duration::ZERO);
        assert!(c.now() >= d);
    }

    #[test]
    fn system_clock_reads_clock_monotonic_from_its_origin() {
        use nix::time::{ClockId, clock_gettime};
        let before = Duration::from(clock_gettime(ClockId::CLOCK_MONOTONIC).expect("clock"));
        let c = SystemClock::start();
        let t = c.now();
        let after = Duration::from(clock_gettime(ClockId::CLOCK_MONOTONIC).expect("clock"));
        // origin lies between `before` and the first now(); now() is within the two readings.
        assert!(c.origin >= before && c.origin <= after);
        assert!(t <= after - before);
    }

    #[test]
    fn the_first_sleep_sets_this_threads_timer_slack_to_one_nanosecond() {
        std::thread::spawn(|| {
            let default = nix::sys::prctl::get_timerslack().expect("PR_GET_TIMERSLACK");
            let c = SystemClock::start();
            c.sleep_until(c.now() + Duration::from_micros(10));
            assert_eq!(
                nix::sys::prctl::get_timerslack().expect("PR_GET_TIMERSLACK"),
                1
            );
            assert!(default >= 1);
        })
        .join()
        .expect("thread");
    }
}
