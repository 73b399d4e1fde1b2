//! Run statistics kept by the tick loop without allocating: a fixed-bin histogram for timing and
//! running RMS/peak accumulators for tracking errors.

/// Histogram of non-negative durations with fixed 1 us bins up to a ceiling, plus the exact
/// maximum. Percentiles are exact to the bin width.
#[derive(Debug, Clone)]
pub struct Histogram {
    bins: Box<[u32]>,
    bin_ns: u64,
    overflow: u64,
    count: u64,
    max_ns: u64,
}

impl Histogram {
    /// `bins` bins of `bin_ns` each; larger values count as overflow (and in the maximum).
    pub fn new(bins: usize, bin_ns: u64) -> Histogram {
        Histogram {
            bins: vec![0; bins].into_boxed_slice(),
            bin_ns: bin_ns.max(1),
            overflow: 0,
            count: 0,
            max_ns: 0,
        }
    }

    /// Adds one value, ns (negative values count as 0).
    pub fn add(&mut self, ns: i64) {
        let v = ns.max(0) as u64;
        self.count += 1;
        self.max_ns = self.max_ns.max(v);
        match self.bins.get_mut((v / self.bin_ns) as usize) {
            Some(b) => *b += 1,
            None => self.overflow += 1,
        }
    }

    /// Number of values.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Largest value, ns.
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// The q-quantile (0..=1), ns: the upper edge of the bin holding it (the maximum if it
    /// falls in the overflow).
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &b) in self.bins.iter().enumerate() {
            seen += u64::from(b);
            if seen >= rank {
                return ((i as u64 + 1) * self.bin_ns).min(self.max_ns);
            }
        }
        self.max_ns
    }
}

/// Running RMS and peak of a signed error.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ErrorStats {
    sum_sq: f64,
    n: u64,
    peak: f64,
}

impl ErrorStats {
    /// Adds one error value.
    pub fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.n += 1;
        self.peak = self.peak.max(e.abs());
    }

    /// Root mean square (0 with no samples).
    pub fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq / self.n as f64).sqrt()
        }
    }

    /// Largest |error|.
    pub fn peak(&self) -> f64 {
        self.peak
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_set() {
        let mut h = Histogram::new(100, 1000);
        for us in 0..100 {
            h.add(us * 1000 + 500);
        }
        assert_eq!(h.quantile_ns(0.5), 50_000);
        assert_eq!(h.quantile_ns(0.99), 99_000);
        assert_eq!(h.max_ns(), 99_500);
        h.add(1_000_000_000);
        assert_eq!(h.quantile_ns(1.0), 1_000_000_000);
    }

    #[test]
    fn rms_and_peak() {
        let mut e = ErrorStats::default();
        for v in [3.0, -4.0] {
            e.add(v);
        }
        assert!((e.rms() - (12.5f64).sqrt()).abs() < 1e-12);
        assert_eq!(e.peak(), 4.0);
    }
}
