//! `navchain sim --live [ADDR]`: the run at a watchable pace, streamed to Foxglove.
//!
//! [`LiveView`] is a [`LoopHook`] that builds the run's [`Scene`] tick by tick and publishes it
//! on a [`Server`] (the Foxglove WebSocket protocol), then sleeps what is left of the tick's
//! wall time. [`Tap`] wraps the run's ledger to copy every finalized block the run reads, so
//! the view can log and draw what the blocks carry. The view reports nothing: report.json is
//! the same with and without `--live`.

use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

use navchain_core::{Point, Recognition};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::state::State;
use navchain_ledger::tx::NavOutcome;
use navchain_ledger::verify::Verified;
use navchain_plan::{Chain, PlannerKind, RscParams};

use crate::error::SimError;
use crate::foxglove::{FinalBlock, Scene, known, outline_of, scene_of, shared_of, unix_ns};
use crate::hooks::{LoopContext, LoopHook};
use crate::run::shared_pairs;
use crate::team_ledger::{FinalStat, LedgerRecord, TeamLedger};
use navchain_foxglove::Server;

/// Blocks the tap copied and the view has not drawn yet.
pub type Tapped = Rc<RefCell<Vec<Verified<CertifiedBlock>>>>;

/// A ledger that hands a copy of every finalized block it gives out to the live view.
pub struct Tap {
    inner: Box<dyn TeamLedger>,
    tapped: Tapped,
}

impl Tap {
    pub fn new(inner: Box<dyn TeamLedger>, tapped: Tapped) -> Tap {
        Tap { inner, tapped }
    }
}

impl TeamLedger for Tap {
    fn state(&self) -> &State {
        self.inner.state()
    }
    fn submit_observes(&mut self, tick: u64, observes: Vec<(u32, Vec<Recognition>, Point)>) -> u32 {
        self.inner.submit_observes(tick, observes)
    }
    fn submit_assists(&mut self, tick: u64, assists: Vec<(u32, u32, Vec<u32>)>) -> u32 {
        self.inner.submit_assists(tick, assists)
    }
    fn submit_nav_outcome(&mut self, outcome: NavOutcome) -> Result<(), SimError> {
        self.inner.submit_nav_outcome(outcome)
    }
    fn plan(
        &mut self,
        navigator: u32,
        goal: u32,
        kind: PlannerKind,
        robust: bool,
        rsc: RscParams,
    ) -> Result<Option<Chain>, SimError> {
        self.inner.plan(navigator, goal, kind, robust, rsc)
    }
    fn run_until(&mut self, tick: u64) -> Result<(), SimError> {
        self.inner.run_until(tick)
    }
    fn new_blocks(&mut self) -> Vec<Verified<CertifiedBlock>> {
        let blocks = self.inner.new_blocks();
        self.tapped.borrow_mut().extend(blocks.iter().cloned());
        blocks
    }
    fn final_stats(&self) -> Vec<FinalStat> {
        self.inner.final_stats()
    }
    fn pending(&self) -> usize {
        self.inner.pending()
    }
    fn observation_loop(
        &self,
        robot: u32,
        observed_tick: u64,
        ticks_per_loop: u64,
    ) -> Option<usize> {
        self.inner
            .observation_loop(robot, observed_tick, ticks_per_loop)
    }
    fn tick_offset(&self) -> u64 {
        self.inner.tick_offset()
    }
    fn signing_time(&self) -> Duration {
        self.inner.signing_time()
    }
    fn finish(&mut self) -> Result<LedgerRecord, SimError> {
        self.inner.finish()
    }
}

/// The live view of one run.
pub struct LiveView {
    server: Server,
    tapped: Tapped,
    tick: Duration,
    scene: Option<Scene>,
    /// The state after the last drawn block (replayed from the tapped blocks).
    replica: Option<State>,
    /// When the current tick's wall time started.
    started: Instant,
    base_ns: u64,
}

impl LiveView {
    /// A view that publishes on `server`, one run tick every `tick` of wall time.
    pub fn new(server: Server, tapped: Tapped, tick: Duration) -> LiveView {
        LiveView {
            server,
            tapped,
            tick,
            scene: None,
            replica: None,
            started: Instant::now(),
            base_ns: unix_ns(),
        }
    }

    pub fn server(&self) -> &Server {
        &self.server
    }

    fn publish(&self, messages: impl IntoIterator<Item = crate::foxglove::Message>) {
        for m in messages {
            self.server.publish(m);
        }
    }
}

impl LoopHook for LiveView {
    fn name(&self) -> &str {
        "foxglove_live"
    }

    fn on_loop(&mut self, ctx: &mut LoopContext<'_>) -> Result<(), SimError> {
        if self.scene.is_none() {
            let tick_ns = u64::try_from(self.tick.as_nanos()).unwrap_or(u64::MAX);
            self.base_ns = unix_ns();
            self.started = Instant::now();
            let mut scene = scene_of(ctx.world, ctx.team, self.base_ns, tick_ns);
            self.publish([scene.world(&outline_of(ctx.world), ctx.tick)]);
            let poses = scene.poses(ctx.tick, &known(&ctx.team.positions()));
            self.publish(poses);
            self.scene = Some(scene);
            self.replica = Some(ctx.state().clone());
        }
        let pairs = shared_pairs(&ctx.view.claimed, 1);
        if let Some(scene) = &self.scene {
            let links = scene.links(ctx.tick, &known(&ctx.team.positions()), &shared_of(&pairs));
            self.publish([links]);
        }
        Ok(())
    }

    fn on_tick(&mut self, ctx: &mut LoopContext<'_>) -> Result<(), SimError> {
        let Some(mut scene) = self.scene.take() else {
            return Ok(());
        };
        // The robots stepped: their pose is that of the next tick.
        let tick = ctx.tick + 1;
        let poses = scene.poses(tick, &known(&ctx.team.positions()));
        self.publish(poses);
        let blocks: Vec<_> = self.tapped.borrow_mut().drain(..).collect();
        for certified in blocks {
            let Some(state) = self.replica.as_mut() else {
                break;
            };
            state
                .apply_block(&certified.block())
                .map_err(|error| SimError::Ledger {
                    context: format!("live view replaying block {}", certified.block.height()),
                    reason: error.to_string(),
                })?;
            let stakes: Vec<f64> = (0..state.robot_count())
                .map(|r| state.stake_of(navchain_core::RobotId(r)).to_f64())
                .collect();
            let mean = crate::foxglove::mean_navigability(&state.navigability());
            let messages = scene.block(
                tick,
                &FinalBlock {
                    block: &certified.block,
                    stakes: &stakes,
                    navigability_mean: mean,
                },
            );
            self.publish(messages);
        }
        self.scene = Some(scene);
        // Pace: tick k ends at started + k * tick of wall time.
        let due = self
            .tick
            .saturating_mul(u32::try_from(tick).unwrap_or(u32::MAX));
        if let Some(wait) = due.checked_sub(self.started.elapsed()) {
            std::thread::sleep(wait);
        }
        Ok(())
    }
}
