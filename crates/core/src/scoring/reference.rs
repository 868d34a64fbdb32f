//! The literal loops of eqs. (2) and (3): O(m n^2), kept only as the yardstick that tests and
//! benchmarks compare the fast paths against. Nothing here is clever on purpose.

use super::{ScoreInput, Scores};
use crate::recognition::Recognition;

/// Robot i's row of `Q` as a dense vector of m qualities (0 = not recognized).
fn dense_row(input: &ScoreInput<'_>, i: usize) -> Vec<f64> {
    let mut q = vec![0.0; input.landmarks()];
    for (l, quality) in input.recognitions().row(i).iter().map(Recognition::pair) {
        if let Some(slot) = q.get_mut(l.index()) {
            *slot = quality;
        }
    }
    q
}

/// `sum_k w_k I(l_k, r_i, r_j)` with `w_k = d_k q_ik q_jk`, and the count of common
/// landmarks, by looping over every landmark k.
fn pair_sum(input: &ScoreInput<'_>, qi: &[f64], qj: &[f64]) -> (f64, u32) {
    let mut sum = 0.0;
    let mut count = 0;
    for ((&a, &b), &d) in qi.iter().zip(qj).zip(input.distinctiveness()) {
        let both = a > 0.0 && b > 0.0; // I(l_k, r_i, r_j)
        if both {
            sum += d * a * b;
            count += 1;
        }
    }
    (sum, count)
}

/// Eq. (2) for one pair: `C(r_i, r_j) = W(r_i) * sum_k w_k I(l_k, r_i, r_j)`.
pub fn consensus_score_pair(input: &ScoreInput<'_>, i: usize, j: usize) -> f64 {
    let w = input.stake_weight().get(i).copied().unwrap_or(0.0);
    w * pair_sum(input, &dense_row(input, i), &dense_row(input, j)).0
}

/// Eq. (2) for every pair, zero on the diagonal.
pub fn consensus_score(input: &ScoreInput<'_>) -> Vec<Vec<f64>> {
    let n = input.robots();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        0.0
                    } else {
                        consensus_score_pair(input, i, j)
                    }
                })
                .collect()
        })
        .collect()
}

/// Eq. (3) for one robot: `N(r_i) = sum_{j != i} alpha_ij C(r_i, r_j)`, O(n m).
pub fn navigability_of(input: &ScoreInput<'_>, i: usize) -> f64 {
    let qi = dense_row(input, i);
    let w = input.stake_weight().get(i).copied().unwrap_or(0.0);
    let mut n_i = 0.0;
    for j in 0..input.robots() {
        if j != i {
            let c_ij = w * pair_sum(input, &qi, &dense_row(input, j)).0;
            n_i += input.alpha().get(i, j) * c_ij;
        }
    }
    n_i
}

/// Eq. (3) for every robot.
pub fn navigability(input: &ScoreInput<'_>) -> Vec<f64> {
    (0..input.robots())
        .map(|i| navigability_of(input, i))
        .collect()
}

/// Everything `navchain score` prints, by the literal loops.
pub fn score(input: &ScoreInput<'_>) -> Scores {
    let n = input.robots();
    let rows: Vec<Vec<f64>> = (0..n).map(|i| dense_row(input, i)).collect();
    let mut common = vec![vec![0u32; n]; n];
    let mut consensus = vec![vec![0.0; n]; n];
    for (i, qi) in rows.iter().enumerate() {
        let w = input.stake_weight().get(i).copied().unwrap_or(0.0);
        for (j, qj) in rows.iter().enumerate() {
            if i != j {
                let (sum, count) = pair_sum(input, qi, qj);
                common[i][j] = count;
                consensus[i][j] = w * sum;
            }
        }
    }
    let navigability = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| j != i)
                .map(|j| input.alpha().get(i, j) * consensus[i][j])
                .sum()
        })
        .collect();
    Scores {
        stake_weight: input.stake_weight().to_vec(),
        common_landmarks: Some(common),
        consensus: Some(consensus),
        navigability,
    }
}
