//! Equations (1)-(3) of the paper: stake weight, consensus score and navigability.
//!
//! - Eq. (1) `W(r_i) = s_i / sum_j s_j` ([`stake_weight`]).
//! - Eq. (2) `C(r_i, r_j) = W(r_i) * sum_k w_k I(l_k, r_i, r_j)` with `w_k = d_k q_ik q_jk`
//!   (DESIGN.md section 1), so `sum_k w_k I = (Q D Q^T)_ij`.
//! - Eq. (3) `N(r_i) = sum_{j != i} alpha_ij C(r_i, r_j)`.
//!
//! Three implementations share [`ScoreInput`] and [`Scores`]:
//! - [`reference`]: the literal triple loops, O(m n^2); tests compare the others against it.
//! - [`fast`]: a sparse path (inverted index landmark -> robots) and a dense path (`Q D Q^T`
//!   with symmetry), chosen by density, computing only the outputs asked for.
//! - [`incremental`]: keeps N up to date while robots change what they recognize, in time
//!   proportional to the changed rows.
//! - [`exact`]: `Q D Q^T` in exact integers (qualities and d in 1/10000 units), a sparse and a
//!   dense kernel; [`fast`] takes the pair matrices from it when the input allows.
//!
//! Determinism: every function here returns bit-identical results whatever the number of
//! threads. Work is split only across independent rows (robots) or columns (landmarks); a float
//! sum is always taken by one thread in a fixed order, and no `mul_add` is used (FMA would
//! change rounding between machines); the exact kernels' integer sums are the same in any
//! order. The ledger relies on this for leader election.

pub mod exact;
pub mod fast;
pub mod incremental;
pub mod reference;

use crate::error::{CoreError, Result};
use crate::ids::RobotId;
use crate::recognition::Recognitions;

/// `alpha_ij`, how much robot i has relied on robot j (eq. 3), each value in [0, 1].
/// The diagonal is never used.
#[derive(Clone, Debug, PartialEq)]
pub enum Alpha {
    /// 1 for every pair of distinct robots: then `N(r_i) = sum_{j != i} C(r_i, r_j)`.
    OffDiagonalOnes,
    /// A full n x n matrix, `alpha[i][j]`.
    Dense(Vec<Vec<f64>>),
    /// Row i lists `(j, alpha_ij)` for the non-zero entries, sorted by j, each j once.
    /// Missing entries are 0. This is the shape the ledger's cooperation counts take.
    Sparse(Vec<Vec<(RobotId, f64)>>),
}

impl Alpha {
    /// A sparse alpha from unsorted rows: sorts each row, then validates against n robots.
    pub fn sparse(mut rows: Vec<Vec<(RobotId, f64)>>, robots: usize) -> Result<Alpha> {
        for row in &mut rows {
            row.sort_by_key(|(j, _)| *j);
        }
        let alpha = Alpha::Sparse(rows);
        alpha.validate(robots)?;
        Ok(alpha)
    }

    /// Checks the shape against n robots and every off-diagonal value against [0, 1].
    pub fn validate(&self, robots: usize) -> Result<()> {
        let check = |robot: usize, other: usize, value: f64| {
            if robot == other || (value.is_finite() && (0.0..=1.0).contains(&value)) {
                Ok(())
            } else {
                Err(CoreError::InvalidAlpha {
                    robot,
                    other,
                    value,
                })
            }
        };
        match self {
            Alpha::OffDiagonalOnes => Ok(()),
            Alpha::Dense(rows) => {
                length("alpha", rows.len(), robots)?;
                for (i, row) in rows.iter().enumerate() {
                    length(&format!("alpha[{i}]"), row.len(), robots)?;
                    for (j, &v) in row.iter().enumerate() {
                        check(i, j, v)?;
                    }
                }
                Ok(())
            }
            Alpha::Sparse(rows) => {
                length("alpha", rows.len(), robots)?;
                for (i, row) in rows.iter().enumerate() {
                    let mut previous: Option<RobotId> = None;
                    for &(j, v) in row {
                        if j.index() >= robots {
                            return Err(CoreError::RobotOutOfRange {
                                robot: j.index(),
                                robots,
                            });
                        }
                        if previous.is_some_and(|p| p >= j) {
                            return Err(CoreError::UnsortedAlpha {
                                robot: i,
                                other: j.index(),
                            });
                        }
                        previous = Some(j);
                        check(i, j.index(), v)?;
                    }
                }
                Ok(())
            }
        }
    }

    /// `alpha_ij`; 0 on the diagonal and for a missing sparse entry.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i == j {
            return 0.0;
        }
        match self {
            Alpha::OffDiagonalOnes => 1.0,
            Alpha::Dense(rows) => rows.get(i).and_then(|r| r.get(j)).copied().unwrap_or(0.0),
            Alpha::Sparse(rows) => rows.get(i).map_or(0.0, |row| {
                row.binary_search_by_key(&j, |(r, _)| r.index())
                    .ok()
                    .and_then(|p| row.get(p))
                    .map_or(0.0, |(_, v)| *v)
            }),
        }
    }
}

fn length(field: &str, len: usize, expected: usize) -> Result<()> {
    if len == expected {
        Ok(())
    } else {
        Err(CoreError::LengthMismatch {
            field: field.to_string(),
            len,
            expected,
        })
    }
}

/// Eq. (1): `W(r_i) = s_i / sum_j s_j`. Every stake must be finite and > 0.
///
/// The total is summed in robot order, so the result is the same on every machine.
pub fn stake_weight(stakes: &[f64]) -> Result<Vec<f64>> {
    for (robot, &stake) in stakes.iter().enumerate() {
        if !(stake.is_finite() && stake > 0.0) {
            return Err(CoreError::InvalidStake { robot, stake });
        }
    }
    let total: f64 = stakes.iter().sum();
    if !(stakes.is_empty() || total.is_finite() && total > 0.0) {
        return Err(CoreError::InvalidStakeTotal { total });
    }
    Ok(stakes.iter().map(|s| s / total).collect())
}

/// Everything the equations read, validated once: stakes (n), landmark distinctiveness `d_k`
/// (m), the recognitions `Q` (n x m) and alpha (n x n).
#[derive(Clone, Debug)]
pub struct ScoreInput<'a> {
    stakes: &'a [f64],
    stake_weight: Vec<f64>,
    distinctiveness: &'a [f64],
    recognitions: &'a Recognitions,
    alpha: &'a Alpha,
}

impl<'a> ScoreInput<'a> {
    /// Validates lengths (stakes n, distinctiveness m, alpha n x n), stakes (finite, > 0),
    /// distinctiveness (in (0, 1]) and alpha (in [0, 1]).
    pub fn new(
        stakes: &'a [f64],
        distinctiveness: &'a [f64],
        recognitions: &'a Recognitions,
        alpha: &'a Alpha,
    ) -> Result<Self> {
        length("stakes", stakes.len(), recognitions.robots())?;
        length(
            "distinctiveness",
            distinctiveness.len(),
            recognitions.landmarks(),
        )?;
        for (landmark, &value) in distinctiveness.iter().enumerate() {
            if !(value.is_finite() && value > 0.0 && value <= 1.0) {
                return Err(CoreError::InvalidDistinctiveness { landmark, value });
            }
        }
        alpha.validate(recognitions.robots())?;
        let stake_weight = stake_weight(stakes)?;
        Ok(ScoreInput {
            stakes,
            stake_weight,
            distinctiveness,
            recognitions,
            alpha,
        })
    }

    pub fn stakes(&self) -> &'a [f64] {
        self.stakes
    }
    /// Eq. (1), computed once by [`ScoreInput::new`].
    pub fn stake_weight(&self) -> &[f64] {
        &self.stake_weight
    }
    pub fn distinctiveness(&self) -> &'a [f64] {
        self.distinctiveness
    }
    pub fn recognitions(&self) -> &'a Recognitions {
        self.recognitions
    }
    pub fn alpha(&self) -> &'a Alpha {
        self.alpha
    }
    /// Number of robots n.
    pub fn robots(&self) -> usize {
        self.recognitions.robots()
    }
    /// Number of landmarks m.
    pub fn landmarks(&self) -> usize {
        self.recognitions.landmarks()
    }
}

/// Which outputs to compute. Navigability and stake weight are always computed; the two
/// n x n pair matrices cost O(n^2) memory and only come when asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Outputs {
    /// `common_landmarks[i][j]`: landmarks both robots recognize.
    pub common_landmarks: bool,
    /// `consensus[i][j]`: eq. (2).
    pub consensus: bool,
}

impl Outputs {
    /// Navigability (and stake weight) only.
    pub const NAVIGABILITY: Outputs = Outputs {
        common_landmarks: false,
        consensus: false,
    };
    /// Everything, as `navchain score` prints it.
    pub const ALL: Outputs = Outputs {
        common_landmarks: true,
        consensus: true,
    };
}

/// The results. Pair matrices are row-major `n x n` with zero diagonals.
#[derive(Clone, Debug, PartialEq)]
pub struct Scores {
    /// Eq. (1).
    pub stake_weight: Vec<f64>,
    /// Count of landmarks both robots recognize, when asked for.
    pub common_landmarks: Option<Vec<Vec<u32>>>,
    /// Eq. (2), `C(r_i, r_j)`, when asked for.
    pub consensus: Option<Vec<Vec<f64>>>,
    /// Eq. (3), `N(r_i)`.
    pub navigability: Vec<f64>,
}
