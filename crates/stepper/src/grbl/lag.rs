//! The lag estimate and its PI controller: the lag held at the lead by scaling the feeds.

use super::GrblConfig;

/// The smoothed lag and the controller that holds it at [`GrblConfig::lead_s`].
#[derive(Debug, Clone, Copy)]
pub(super) struct LagControl {
    /// The smoothed lag estimate, s.
    pub(super) lag_s: Option<f64>,
    /// Report time of the last update, s.
    pub(super) lag_updated_s: Option<f64>,
    /// Integral of the lag error, s^2.
    pub(super) lag_integral_s2: f64,
    /// The feed scale applied now (1 = as planned).
    pub(super) feed_scale: f64,
}

impl LagControl {
    /// No estimate yet, feeds as planned.
    pub(super) fn new() -> Self {
        Self {
            lag_s: None,
            lag_updated_s: None,
            lag_integral_s2: 0.0,
            feed_scale: 1.0,
        }
    }

    /// Takes a report's own lag `raw` (s) at report time `t` (s): smooths the estimate and
    /// sets the feed scale; returns the new estimate, s.
    pub(super) fn update(&mut self, raw: f64, t: f64, c: &GrblConfig) -> f64 {
        let lag = match self.lag_s {
            Some(l) => l + 0.2 * (raw - l),
            None => raw,
        };
        self.lag_s = Some(lag);
        // PI control of the lag at lead_s; the integral is clamped so that it alone
        // never asks for more than the largest correction (anti-windup).
        let e = lag - c.lead_s;
        let dt = self.lag_updated_s.map_or(0.0, |p| (t - p).clamp(0.0, 0.2));
        self.lag_updated_s = Some(t);
        if c.lag_integral_gain_per_s2 > 0.0 {
            let lim = c.max_feed_correction / c.lag_integral_gain_per_s2;
            self.lag_integral_s2 = (self.lag_integral_s2 + e * dt).clamp(-lim, lim);
        }
        let corr = (c.lag_gain_per_s * e + c.lag_integral_gain_per_s2 * self.lag_integral_s2)
            .clamp(-c.max_feed_correction, c.max_feed_correction);
        self.feed_scale = 1.0 + corr;
        lag
    }
}
