//! What the planners read from the ledger: the common-landmark graph of the latest finalized
//! observations, the stakes, alpha and the ledger order. A robot plans from the chain, not from
//! what the others see right now, so a liar's claims reach the planner exactly as the ledger
//! holds them, and so does the stake those claims have cost it.

use navchain_core::{Alpha, LandmarkId, Recognitions, RobotId};
use navchain_ledger::state::State;
use navchain_plan::{LandmarkGraph, LedgerOrder, PlanError, PlanInputs, Reliability, RscParams};

/// Above this many robots alpha is not gathered pair by pair (n^2 look-ups) and counts as 0.
pub const ALPHA_ROBOTS_MAX: usize = 2_000;
/// The stake a robot with none counts with in `pos` (core needs every stake > 0): tiny, so its
/// hops are all but avoided.
pub const STAKE_FLOOR: f64 = 1e-6;

/// The ledger's planning inputs, converted to core and plan types.
#[derive(Clone, Debug)]
pub struct LedgerView {
    pub recognitions: Recognitions,
    /// Stake units per robot (>= STAKE_FLOOR).
    pub stakes: Vec<f64>,
    pub alpha: Alpha,
    /// Robots by the height (then tick, then id) of their latest finalized observation;
    /// robots without one come last.
    pub order: Vec<RobotId>,
}

impl LedgerView {
    /// Reads the state after the last finalized block.
    pub fn from_state(state: &State) -> Result<LedgerView, PlanError> {
        let n = state.robot_count() as usize;
        let m = state.landmark_count() as usize;
        let mut rows = Vec::with_capacity(n);
        let mut observed = Vec::new();
        for r in 0..n as u32 {
            let row = match state.observation(r) {
                Some(o) => {
                    observed.push((o.height, o.tick, r));
                    o.recognitions
                        .iter()
                        .map(|x| (LandmarkId(x.landmark), x.quality.to_f64()))
                        .collect()
                }
                None => Vec::new(),
            };
            rows.push(row);
        }
        let recognitions = Recognitions::new(n, m, rows)?;
        let stakes = (0..n as u32)
            .map(|r| state.stake_of(r).to_f64().max(STAKE_FLOOR))
            .collect();
        let alpha = if n <= ALPHA_ROBOTS_MAX {
            let rows = (0..n as u32)
                .map(|i| {
                    (0..n as u32)
                        .filter(|&j| j != i)
                        .map(|j| (RobotId(j), state.alpha(i, j)))
                        .filter(|(_, a)| *a > 0.0)
                        .collect()
                })
                .collect();
            Alpha::sparse(rows, n)?
        } else {
            Alpha::Sparse(vec![Vec::new(); n])
        };
        observed.sort_unstable();
        let order = observed.into_iter().map(|(_, _, r)| RobotId(r)).collect();
        Ok(LedgerView {
            recognitions,
            stakes,
            alpha,
            order,
        })
    }

    /// The graph and the planner inputs (pos costs from stake and alpha, the ledger order).
    pub fn planning(&self, rsc: RscParams) -> Result<(LandmarkGraph, PlanInputs), PlanError> {
        let graph = LandmarkGraph::from_recognitions(&self.recognitions)?;
        let reliability = Reliability::new(&graph, &self.stakes, &self.alpha)?;
        let order = LedgerOrder::from_order(&self.order, graph.robots())?;
        Ok((
            graph,
            PlanInputs {
                reliability,
                order,
                rsc,
            },
        ))
    }
}
