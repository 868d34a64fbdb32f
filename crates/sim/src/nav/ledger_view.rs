//! What the planners read from the ledger: the common-landmark graph of the latest finalized
//! observations, the stakes, alpha and the ledger order. A robot plans from the chain, not from
//! what the others see right now, so a liar's claims reach the planner exactly as the ledger
//! holds them, and so does the stake those claims have cost it.

use navchain_core::{Alpha, Recognitions, RobotId};
use navchain_ledger::state::State;
use navchain_plan::{LandmarkGraph, LedgerOrder, PlanError, PlanInputs, Reliability, RscParams};

/// The ledger's planning inputs, converted to core and plan types.
#[derive(Clone, Debug)]
pub struct LedgerView {
    pub recognitions: Recognitions,
    /// Stake units per robot (at least the ledger's `scoring::STAKE_FLOOR`).
    pub stakes: Vec<f64>,
    pub alpha: Alpha,
    /// Robots by the height (then tick, then id) of their latest finalized observation;
    /// robots without one come last.
    pub order: Vec<RobotId>,
}

impl LedgerView {
    /// Reads the state after the last finalized block, through the ledger's one conversion to
    /// the scoring inputs (`State::scoring_inputs_all`), which the leader draw reads too.
    pub fn from_state(state: &State) -> Result<LedgerView, PlanError> {
        let inputs = state.scoring_inputs_all();
        Ok(LedgerView {
            stakes: inputs.stakes_units(),
            recognitions: inputs.recognitions,
            alpha: inputs.alpha,
            order: state.observation_order(),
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
