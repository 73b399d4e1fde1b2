//! The counters of a GRBL link, for the log and the run summary.

/// Counters of a GRBL link, for the log and the run summary.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GrblCounters {
    /// Jog segments sent.
    pub segments_sent: u64,
    /// Segments left out because the receive buffer had no room.
    pub segments_skipped: u64,
    /// Segment periods with no motion (nothing sent).
    pub segments_idle: u64,
    /// Status reports parsed.
    pub reports_parsed: u64,
    /// Status reports that did not parse.
    pub reports_unparsed: u64,
    /// `ok` answers.
    pub oks: u64,
    /// `error:N` answers, but for the `error:8` of dry restarts (`segments_refused`).
    pub errors: u64,
    /// Most bytes awaiting `ok`.
    pub max_in_flight_bytes: usize,
    /// Sum of squared following errors per axis, microsteps^2.
    pub following_sq_sum_usteps2: [f64; 2],
    /// Reports counted in `following_sq_sum_usteps2`.
    pub following_n: u64,
    /// Largest lag estimate, s.
    pub max_lag_s: f64,
    /// Sum of lag estimates, s (for the mean over `lag_n`).
    pub lag_sum_s: f64,
    /// Reports with a lag estimate.
    pub lag_n: u64,
    /// Times GRBL took its queued jog as a cycle after its planner ran dry (`error:8`, see
    /// [`GrblDriver`](super::GrblDriver)'s dry restart) and the stream was held until it was
    /// idle again.
    pub dry_restarts: u64,
    /// Jog segments GRBL refused with `error:8` during dry restarts.
    pub segments_refused: u64,
    /// Segment periods held back (nothing sent) during dry restarts.
    pub segments_held: u64,
}

impl GrblCounters {
    /// RMS following error per axis, microsteps.
    pub fn following_rms_usteps(&self) -> Option<[f64; 2]> {
        (self.following_n > 0).then(|| {
            self.following_sq_sum_usteps2
                .map(|s| (s / self.following_n as f64).sqrt())
        })
    }

    /// Mean lag, s.
    pub fn mean_lag_s(&self) -> Option<f64> {
        (self.lag_n > 0).then(|| self.lag_sum_s / self.lag_n as f64)
    }
}
