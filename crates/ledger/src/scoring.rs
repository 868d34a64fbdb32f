//! The one conversion from the ledger state to the paper's scoring inputs (DESIGN.md section 1),
//! and what is computed from it on the ledger: navigability `N(r_i)` (eq. 3) and the
//! Proof-of-Navigation leader weights. The planners read the same inputs (a host builds them
//! with [`State::scoring_inputs`]), so a leader draw and a route see the same numbers.
//!
//! - recognitions: each robot's latest finalized `Observe` (fixed-point qualities);
//! - distinctiveness: the genesis `d_k`;
//! - alpha: `min(count, 10) / 10` from the confirmed Assists in the window, sparse (only the
//!   pairs that cooperated: their number is bounded by the window's blocks and their size);
//! - stakes: each robot's stake, at least [`STAKE_FLOOR`]: navchain-core needs every stake > 0,
//!   and a robot without stake then weighs one micro-unit (the others' W change by less than one
//!   part in the total stake in micro-units).

use std::collections::BTreeSet;

use navchain_core::scoring::fast;
use navchain_core::{Alpha, Outputs, QUALITY_ONE, Recognitions, RobotId, ScoreInput, Stake};

use crate::config::ALPHA_LEVELS;
use crate::state::State;

/// The least stake a robot counts with in the scoring equations.
pub const STAKE_FLOOR: Stake = Stake(1);

/// Leader weights are fixed-point with this many units for a weight of 1.
pub const LEADER_WEIGHT_SCALE: u64 = 1 << 40;

/// The scoring inputs of a set of robots, read from one state. Robot `robots[l]` is row `l`.
#[derive(Clone, Debug)]
pub struct ScoringInputs {
    pub robots: Vec<RobotId>,
    /// Each robot's stake, at least [`STAKE_FLOOR`].
    pub stakes: Vec<Stake>,
    /// `d_k` per landmark.
    pub distinctiveness: Vec<f64>,
    pub recognitions: Recognitions,
    /// Sparse alpha over the rows (pairs with a robot outside the set are left out).
    pub alpha: Alpha,
}

impl ScoringInputs {
    /// Stakes as floats in micro-units, the form the ledger scores with (exact integers).
    pub fn stakes_micro(&self) -> Vec<f64> {
        self.stakes.iter().map(|s| s.0 as f64).collect()
    }

    /// Stakes as floats in whole stake units, the form the planners read.
    pub fn stakes_units(&self) -> Vec<f64> {
        self.stakes.iter().map(|s| s.to_f64()).collect()
    }

    /// `N` for each row by navchain-core's `fast::score` (bit-identical on every machine).
    /// Inputs built from a validated state always pass core's checks; if one ever did not,
    /// every node would fall back alike to N = 0 (stake alone), never to a split decision.
    pub fn navigability(&self) -> Vec<f64> {
        let stakes = self.stakes_micro();
        let Ok(input) = ScoreInput::new(
            &stakes,
            &self.distinctiveness,
            &self.recognitions,
            &self.alpha,
        ) else {
            return vec![0.0; self.robots.len()];
        };
        fast::score(&input, Outputs::NAVIGABILITY)
            .navigability
            .into_iter()
            .map(|v| if v.is_finite() && v > 0.0 { v } else { 0.0 })
            .collect()
    }
}

impl State {
    /// The scoring inputs of `robots` (ascending ids; unknown ids are skipped).
    pub fn scoring_inputs(&self, robots: &[RobotId]) -> ScoringInputs {
        let robots: Vec<RobotId> = robots
            .iter()
            .copied()
            .filter(|r| self.account(*r).is_some())
            .collect();
        let local = |id: RobotId| robots.binary_search(&id).ok();
        let stakes = robots
            .iter()
            .map(|r| self.stake_of(*r).max(STAKE_FLOOR))
            .collect();
        let distinctiveness = self.distinctiveness().iter().map(|d| d.to_f64()).collect();
        let rows = robots
            .iter()
            .map(|r| {
                self.observation(*r)
                    .map(|o| o.recognitions.clone())
                    .unwrap_or_default()
            })
            .collect();
        let mut alpha_rows: Vec<Vec<(RobotId, f64)>> = vec![Vec::new(); robots.len()];
        for ((i, j), count) in self.alpha_counts() {
            if let (Some(li), Some(lj)) = (local(i), local(j))
                && li != lj
                && let Some(row) = alpha_rows.get_mut(li)
            {
                let level = f64::from(count.min(ALPHA_LEVELS)) / f64::from(ALPHA_LEVELS);
                row.push((RobotId(lj as u32), level));
            }
        }
        let landmarks = self.distinctiveness().len();
        // Rows from a validated state are valid; an error would leave the matrix empty alike
        // on every node.
        let recognitions = Recognitions::new(robots.len(), landmarks, rows)
            .unwrap_or_else(|_| Recognitions::empty(robots.len(), landmarks));
        let alpha = Alpha::sparse(alpha_rows, robots.len())
            .unwrap_or_else(|_| Alpha::Sparse(vec![Vec::new(); robots.len()]));
        ScoringInputs {
            robots,
            stakes,
            distinctiveness,
            recognitions,
            alpha,
        }
    }

    /// The scoring inputs of the whole team.
    pub fn scoring_inputs_all(&self) -> ScoringInputs {
        let all: Vec<RobotId> = (0..self.robot_count()).map(RobotId).collect();
        self.scoring_inputs(&all)
    }

    /// `N(r_i)` (eq. 3) for every robot. A robot without stake has `W = 0` (eq. 1), so `N = 0`.
    pub fn navigability(&self) -> Vec<f64> {
        let mut out = self.scoring_inputs_all().navigability();
        for (value, account) in out.iter_mut().zip(self.accounts()) {
            if account.stake.0 == 0 {
                *value = 0.0;
            }
        }
        out
    }

    /// Robots by the height, then tick, then id of their latest finalized observation; robots
    /// without one are left out (the ledger order the `rsc` planner walks).
    pub fn observation_order(&self) -> Vec<RobotId> {
        let mut observed: Vec<(u64, u64, RobotId)> = (0..self.robot_count())
            .map(RobotId)
            .filter_map(|r| self.observation(r).map(|o| (o.height, o.tick, r)))
            .collect();
        observed.sort_unstable();
        observed.into_iter().map(|(_, _, r)| r).collect()
    }

    /// Proof-of-Navigation leader weights over the committee, in committee (id) order:
    /// `weight_i = (1-beta) W(r_i) + beta N(r_i) / sum N` (W alone when every N is 0), with W the
    /// stake share within the committee. Quantized so every node draws the same leader: the W
    /// part is exact integer arithmetic, `N_i / sum N` is rounded down to units of
    /// 1/[`LEADER_WEIGHT_SCALE`] once, and every member keeps a weight of at least 1.
    ///
    /// Only the committee and the robots its members relied on (their alpha partners) are
    /// scored: that gives every member's N exactly up to one common factor, which the ratio
    /// `N_i / sum N` cancels, at a cost independent of the team size.
    pub fn leader_weights(&self) -> Vec<(RobotId, u64)> {
        let committee = self.committee();
        let members = &committee.members;
        let mut scored: BTreeSet<RobotId> = members.iter().map(|m| m.id).collect();
        for m in members {
            scored.extend(self.alpha_partners(m.id).map(|(helper, _)| helper));
        }
        let scored: Vec<RobotId> = scored.into_iter().collect();
        let values = self.scoring_inputs(&scored).navigability();
        let n_of = |id: RobotId| {
            scored
                .binary_search(&id)
                .ok()
                .and_then(|l| values.get(l))
                .copied()
                .unwrap_or(0.0)
        };
        let n_sum: f64 = members.iter().map(|m| n_of(m.id)).sum();
        let beta = u128::from(self.config().beta_bps.min(QUALITY_ONE));
        let one = u128::from(QUALITY_ONE);
        let scale = u128::from(LEADER_WEIGHT_SCALE);
        let total = u128::from(committee.total_power.max(1));
        let use_n = n_sum.is_finite() && n_sum > 0.0;
        members
            .iter()
            .map(|m| {
                let w_fixed = u128::from(m.power) * scale / total;
                let weight = if use_n {
                    let share = (n_of(m.id) / n_sum).clamp(0.0, 1.0);
                    let n_fixed = (share * LEADER_WEIGHT_SCALE as f64) as u128;
                    ((one - beta) * w_fixed + beta * n_fixed) / one
                } else {
                    w_fixed
                };
                (m.id, u64::try_from(weight).unwrap_or(u64::MAX).max(1))
            })
            .collect()
    }
}
