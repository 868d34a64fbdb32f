//! What the scoring tests draw their worlds from: the inputs of one world, and a sparse alpha.

use navchain_core::{Alpha, Recognitions, RobotId};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The inputs of one scoring world.
pub struct World {
    pub stakes: Vec<f64>,
    pub d: Vec<f64>,
    pub q: Recognitions,
    pub alpha: Alpha,
}

/// A sparse alpha on `n` robots: about `partners` per row (self and repeats dropped), each
/// weight a whole number of tenths from `least_tenths` to 10.
pub fn sparse_alpha(rng: &mut ChaCha8Rng, n: usize, partners: usize, least_tenths: u32) -> Alpha {
    let rows = (0..n)
        .map(|i| {
            let mut js: Vec<u32> = (0..partners)
                .map(|_| rng.gen_range(0..n as u32))
                .filter(|&j| j as usize != i)
                .collect();
            js.sort_unstable();
            js.dedup();
            js.into_iter()
                .map(|j| {
                    let tenths = rng.gen_range(least_tenths..=10);
                    (RobotId(j), f64::from(tenths) / 10.0)
                })
                .collect()
        })
        .collect();
    Alpha::sparse(rows, n).unwrap()
}
