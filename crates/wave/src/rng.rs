//! Portable seeded uniform numbers: ChaCha8 keyed by the profile seed, one stream per use, so
//! that the same seed and profile give bit-identical components on every platform and version
//! of this crate (the conversion to f64 is ours, not a library's, and never changes).

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

/// Stream of the wave's (and, with shared phases, every DOF's) phases.
pub(crate) const STREAM_WAVE: u64 = 0;
/// Streams 1..=6: the independent phase set of DOF index i is stream 1 + i.
pub(crate) const STREAM_DOF_BASE: u64 = 1;
/// Stream of the bin jitter offsets.
pub(crate) const STREAM_JITTER: u64 = 7;

/// Uniform f64 on [0, 1) with 53 random bits.
pub(crate) struct Uniform(ChaCha8Rng);

impl Uniform {
    pub(crate) fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Uniform(rng)
    }

    pub(crate) fn next_f64(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}
