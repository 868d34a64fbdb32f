//! All randomness of a run comes from one seed.
//!
//! Each purpose (world, motion, recognition, keys, network, navigation) draws from its own
//! ChaCha8 stream of that seed, and per-robot work draws from a stream keyed by (purpose, loop,
//! robot). So a run is reproducible whatever the thread count, and adding draws to one purpose
//! (say, a new motion model) never shifts the numbers another purpose sees.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What a stream is for; the value is part of the stream id.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    World = 1,
    Start = 2,
    Motion = 3,
    Recognition = 4,
    Keys = 5,
    Network = 6,
    /// Reserved for the navigation module (crates/sim/src/nav).
    Navigation = 7,
    Liar = 8,
}

/// Bits for each of the two keys of a stream id (loop and robot); both stay far below.
const KEY_BITS: u32 = 28;
const KEY_MASK: u64 = (1 << KEY_BITS) - 1;

/// The stream for `purpose`, sub-keyed by `a` and `b` (for example loop and robot).
pub fn stream(seed: u64, purpose: Purpose, a: u64, b: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(
        ((purpose as u64) << (2 * KEY_BITS)) | ((a & KEY_MASK) << KEY_BITS) | (b & KEY_MASK),
    );
    rng
}

/// A uniform draw in [lo, hi] (lo when the range is empty).
pub fn uniform(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo { rng.gen_range(lo..=hi) } else { lo }
}

/// A standard normal draw (Box-Muller), so no extra crate is needed for Gaussian noise.
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    // u1 in (0, 1] keeps the logarithm finite.
    let u1: f64 = 1.0 - rng.r#gen::<f64>();
    let u2: f64 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    // Streams are reproducible for one key and differ between keys.
    #[test]
    fn streams_are_keyed() {
        let a: u64 = stream(7, Purpose::Motion, 1, 2).r#gen();
        let b: u64 = stream(7, Purpose::Motion, 1, 2).r#gen();
        let c: u64 = stream(7, Purpose::Motion, 2, 1).r#gen();
        let d: u64 = stream(7, Purpose::Recognition, 1, 2).r#gen();
        let e: u64 = stream(8, Purpose::Motion, 1, 2).r#gen();
        assert_eq!(a, b);
        assert!(a != c && a != d && a != e);
    }

    // Box-Muller gives mean about 0 and variance about 1.
    #[test]
    fn normal_moments() {
        let mut rng = stream(1, Purpose::World, 0, 0);
        let draws: Vec<f64> = (0..20_000).map(|_| standard_normal(&mut rng)).collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / draws.len() as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }
}
