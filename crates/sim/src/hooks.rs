//! Where other modules hook into a run: the navigation module (crates/sim/src/nav) issues
//! navigation tasks, moves robots along routes and submits `NavOutcome` transactions from here.
//!
//! A hook sees, once per loop (after recognition, before the loop's `Observe`s are submitted)
//! and once per tick (after the robots stepped), the world, the team (mutable: set
//! `Robot::route` to drive a robot), the loop's recognitions (truth and claims), and the
//! ledger (mutable: read the finalized `State`, submit a `NavOutcome` that the simulator signs
//! with the navigator's key). Anything a hook reports goes into report.json under
//! `hooks.<name>`, so it must be deterministic.

use navchain_ledger::state::State;
use navchain_ledger::tx::NavOutcome;

use crate::error::SimError;
use crate::recognition::LoopView;
use crate::scenario::Scenario;
use crate::team::Team;
use crate::team_ledger::TeamLedger;
use crate::world::SimWorld;

/// What a hook may look at and change.
pub struct LoopContext<'a> {
    pub scenario: &'a Scenario,
    /// The run's seed; draw with `crate::rng::stream(seed, Purpose::Navigation, ..)`.
    pub seed: u64,
    pub loop_index: u32,
    /// The current tick (the loop's first tick in `on_loop`).
    pub tick: u64,
    pub world: &'a SimWorld,
    pub team: &'a mut Team,
    /// This loop's recognitions.
    pub view: &'a LoopView,
    pub ledger: &'a mut dyn TeamLedger,
}

impl LoopContext<'_> {
    /// The state after the last finalized block.
    pub fn state(&self) -> &State {
        self.ledger.state()
    }

    /// Submit a navigation outcome of `outcome.robot` (signed by it, or by its node).
    pub fn submit_nav_outcome(&mut self, outcome: NavOutcome) -> Result<(), SimError> {
        self.ledger.submit_nav_outcome(outcome)
    }
}

/// A module that takes part in a run.
pub trait LoopHook {
    /// Key of this hook's section in report.json (`hooks.<name>`).
    fn name(&self) -> &str;

    /// Once per loop, after recognition and before the loop's transactions.
    fn on_loop(&mut self, ctx: &mut LoopContext<'_>) -> Result<(), SimError>;

    /// Once per tick, after the robots moved.
    fn on_tick(&mut self, _ctx: &mut LoopContext<'_>) -> Result<(), SimError> {
        Ok(())
    }

    /// What goes into report.json at the end (deterministic), if anything.
    fn report(&self) -> Option<serde_json::Value> {
        None
    }
}
