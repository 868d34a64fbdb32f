//! Navigation tasks during a run, as a [`LoopHook`].
//!
//! Each loop, after recognition, `tasks_per_loop` honest robots that have no route under way
//! each pick a goal: a landmark they do not see but some other robot really does (a place that
//! exists and that the team could show them). The navigator plans on the ledger's latest
//! finalized state ([`LedgerView`]), executes the route against this loop's ground truth
//! ([`execute`]), and submits the outcome as a `NavOutcome` transaction signed with its key, so
//! the stakes move by the ledger's rules: helpers of a route that worked gain, and a helper
//! whose claimed landmark was absent loses. With `drive` the navigator then follows the homed
//! legs as its route, so the motion shows in the trajectories.
//!
//! Each claim on the route is judged against the truth *when it was made*: the ledger holds a
//! robot's latest finalized `Observe`, made at the start of an earlier loop, and robots have
//! moved since (random waypoints cross the world in a loop or two). Landmarks do not move, so a
//! landmark an honest robot really saw is still where its view says; a liar's fake is not
//! there. Judging against where the helpers stand *now* instead made honest helpers "absent"
//! on most routes (and the ledger then penalized them for having moved): four in five tasks
//! failed in an honest world. The navigator's goal is a landmark it neither sees now nor
//! claims on the ledger, and that some other robot's finalized observation really saw.

use std::time::Instant;

use navchain_ledger::tx::{
    CHAIN_LEN_MAX, ContradictedClaim, FALSE_CLAIMS_MAX, NavOutcome, NavResult,
};
use navchain_plan::{Chain, PlannerKind, RscParams};
use rand::Rng;

use crate::error::SimError;
use crate::hooks::{LoopContext, LoopHook};
use crate::nav::exec::{ExecConfig, ExecResult, execute, truly_sees};
use crate::rng::{Purpose, stream};
use crate::scenario::Behaviour;
use navchain_core::Recognition;

/// Most navigation tasks started in one loop (the scenario's bound).
pub use crate::scenario::TASKS_PER_LOOP_MAX;
/// Goal draws per task before the task is skipped (no suitable goal for this navigator).
const GOAL_DRAWS_MAX: u32 = 64;

/// How the hook navigates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavConfig {
    pub planner: PlannerKind,
    pub robust: bool,
    pub tasks_per_loop: u32,
    pub exec: ExecConfig,
    pub rsc: RscParams,
    /// Make the navigator follow its homed legs.
    pub drive: bool,
}

impl NavConfig {
    /// The navigation of a scenario's `[navigation]` table (validated: the planner parses).
    pub fn from_scenario(config: &crate::scenario::NavigationConfig) -> NavConfig {
        NavConfig {
            planner: config.planner.parse().unwrap_or(PlannerKind::Pos),
            robust: config.robust,
            tasks_per_loop: config.tasks_per_loop,
            exec: ExecConfig {
                block_probability: config.block_probability,
                ..ExecConfig::default()
            },
            ..NavConfig::default()
        }
    }
}

impl Default for NavConfig {
    fn default() -> Self {
        NavConfig {
            planner: PlannerKind::Pos,
            robust: true,
            tasks_per_loop: 2,
            exec: ExecConfig::default(),
            rsc: RscParams::default(),
            drive: true,
        }
    }
}

/// One navigation task and how it went.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskRecord {
    pub loop_index: u32,
    pub tick: u64,
    pub navigator: u32,
    pub goal: u32,
    /// The planner found a route on the ledger's graph.
    pub found: bool,
    pub reached: bool,
    pub hops: usize,
    pub distance: f64,
    /// Failed hop and contradicted claimant, when it failed.
    pub failed_hop: Option<usize>,
    pub contradicted: Option<u32>,
    /// Helpers on the route that are liars.
    pub liars_on_route: usize,
    /// False claims met on the way (a robust route may pass some and still arrive).
    pub absent: u32,
}

/// The navigation hook. See the module docs.
#[derive(Debug)]
pub struct NavHook {
    pub config: NavConfig,
    pub tasks: Vec<TaskRecord>,
    /// Wall-clock planning time per task, microseconds (not deterministic: not in the report).
    pub plan_us: Vec<f64>,
    /// Each loop's ground truth (what every robot really recognized), by loop index, to judge
    /// the ledger's claims as of when they were made.
    truth_by_loop: Vec<Vec<Vec<Recognition>>>,
}

impl NavHook {
    pub fn new(config: NavConfig) -> NavHook {
        NavHook {
            config,
            tasks: Vec::new(),
            plan_us: Vec::new(),
            truth_by_loop: Vec::new(),
        }
    }

    /// Share of tasks that reached their goal (0 when there were none).
    pub fn success_rate(&self) -> f64 {
        let reached = self.tasks.iter().filter(|t| t.reached).count();
        if self.tasks.is_empty() {
            0.0
        } else {
            reached as f64 / self.tasks.len() as f64
        }
    }

    /// What each robot really recognized when it made the observation the ledger holds for it
    /// (empty for a robot with none on the ledger).
    fn claim_time_truth(&self, ctx: &LoopContext<'_>) -> Vec<Vec<Recognition>> {
        let ticks_per_loop = u64::from(ctx.scenario.ticks_per_loop.max(1));
        let state = ctx.state();
        (0..ctx.team.len() as u32)
            .map(|robot| {
                state
                    .observation(navchain_core::RobotId(robot))
                    .and_then(|o| ctx.ledger.observation_loop(robot, o.tick, ticks_per_loop))
                    .and_then(|index| self.truth_by_loop.get(index))
                    .and_then(|truth| truth.get(robot as usize))
                    .cloned()
                    .unwrap_or_default()
            })
            .collect()
    }

    fn pick_task(
        ctx: &LoopContext<'_>,
        claim_truth: &[Vec<Recognition>],
        task: u32,
    ) -> Option<(u32, u32)> {
        let n = ctx.team.len() as u32;
        let m = ctx.world.landmarks.len() as u32;
        if n < 2 || m == 0 {
            return None;
        }
        let mut rng = stream(
            ctx.seed,
            Purpose::Navigation,
            u64::from(ctx.loop_index),
            u64::from(task),
        );
        let truth = &ctx.view.truth;
        for _ in 0..GOAL_DRAWS_MAX {
            let navigator = rng.gen_range(0..n);
            let idle = ctx
                .team
                .robots
                .get(navigator as usize)
                .is_some_and(|r| r.route.is_empty());
            if !idle
                || ctx.team.is(navigator, Behaviour::Liar)
                || !ctx.team.runs_honest_node(navigator)
            {
                continue;
            }
            let goal = rng.gen_range(0..m);
            let someone_saw = (0..n).any(|r| r != navigator && truly_sees(claim_truth, r, goal));
            let navigator_knows =
                truly_sees(truth, navigator, goal) || truly_sees(claim_truth, navigator, goal);
            if !navigator_knows && someone_saw {
                return Some((navigator, goal));
            }
        }
        None
    }

    /// The outcome of an execution: the route, how it ended, and every false claim met (the
    /// one that ended a failed route as its `contradicted`, the others as `recovered`).
    pub fn outcome(
        navigator: u32,
        goal: u32,
        chain: &Chain,
        exec: &crate::nav::exec::Execution,
        tick: u64,
    ) -> NavOutcome {
        let used = &exec.used;
        let result = exec.result;
        let ended = match result {
            ExecResult::Failed { contradicted, .. } => contradicted,
            ExecResult::Reached => None,
        };
        let recovered = exec
            .false_claims
            .iter()
            .filter(|c| Some(**c) != ended)
            .take(FALSE_CLAIMS_MAX as usize)
            .map(|c| ContradictedClaim {
                claimant: navchain_core::RobotId(c.claimant),
                landmark: navchain_core::LandmarkId(c.landmark),
            })
            .collect();
        let helpers: Vec<u32> = chain.robots.iter().skip(1).map(|r| r.0).collect();
        // The landmark actually homed to at each completed hop; the planned one beyond.
        let landmarks: Vec<u32> = (0..helpers.len())
            .map(|h| {
                used.get(h)
                    .copied()
                    .unwrap_or_else(|| chain.landmarks.get(h).map_or(goal, |l| l.0))
            })
            .collect();
        let result = match result {
            ExecResult::Reached => NavResult::Reached,
            ExecResult::Failed { hop, contradicted } => NavResult::Failed {
                hop: hop as u32,
                contradicted: contradicted.map(|c| ContradictedClaim {
                    claimant: navchain_core::RobotId(c.claimant),
                    landmark: navchain_core::LandmarkId(c.landmark),
                }),
            },
        };
        NavOutcome {
            robot: navchain_core::RobotId(navigator),
            goal: navchain_core::LandmarkId(goal),
            chain: helpers.into_iter().map(navchain_core::RobotId).collect(),
            landmarks: landmarks
                .into_iter()
                .map(navchain_core::LandmarkId)
                .collect(),
            result,
            tick,
            recovered,
        }
    }
}

impl LoopHook for NavHook {
    fn name(&self) -> &str {
        "nav"
    }

    fn on_loop(&mut self, ctx: &mut LoopContext<'_>) -> Result<(), SimError> {
        let tasks = self.config.tasks_per_loop.min(TASKS_PER_LOOP_MAX);
        if tasks == 0 {
            return Ok(());
        }
        let slot = ctx.loop_index as usize;
        if self.truth_by_loop.len() <= slot {
            self.truth_by_loop.resize(slot + 1, Vec::new());
        }
        if let Some(entry) = self.truth_by_loop.get_mut(slot) {
            entry.clone_from(&ctx.view.truth);
        }
        let claim_truth = self.claim_time_truth(ctx);
        for task in 0..tasks {
            let Some((navigator, goal)) = Self::pick_task(ctx, &claim_truth, task) else {
                continue;
            };
            let clock = Instant::now();
            let chain = ctx.ledger.plan(
                navigator,
                goal,
                self.config.planner,
                self.config.robust,
                self.config.rsc,
            )?;
            self.plan_us.push(clock.elapsed().as_secs_f64() * 1e6);
            let mut record = TaskRecord {
                loop_index: ctx.loop_index,
                tick: ctx.tick,
                navigator,
                goal,
                found: chain.is_some(),
                reached: false,
                hops: 0,
                distance: 0.0,
                failed_hop: None,
                contradicted: None,
                liars_on_route: 0,
                absent: 0,
            };
            // A route longer than a NavOutcome may carry is treated as not found.
            let Some(chain) = chain.filter(|c| c.hops() <= CHAIN_LEN_MAX as usize) else {
                record.found = false;
                self.tasks.push(record);
                continue;
            };
            let start = ctx
                .team
                .robots
                .get(navigator as usize)
                .map(|r| r.position)
                .unwrap_or_default();
            let mut rng = stream(
                ctx.seed,
                Purpose::Navigation,
                u64::from(ctx.loop_index),
                u64::from(task) | 1 << 20,
            );
            let exec = execute(
                &chain,
                &claim_truth,
                &ctx.world.landmarks,
                start,
                self.config.exec,
                &mut rng,
            );
            record.reached = exec.reached();
            record.hops = chain.hops();
            record.distance = exec.distance;
            record.absent = exec.absent;
            record.liars_on_route = chain
                .robots
                .iter()
                .skip(1)
                .filter(|r| ctx.team.is(r.0, Behaviour::Liar))
                .count();
            if let ExecResult::Failed { hop, contradicted } = exec.result {
                record.failed_hop = Some(hop);
                record.contradicted = contradicted.map(|c| c.claimant);
            }
            if chain.hops() > 0 {
                ctx.submit_nav_outcome(Self::outcome(navigator, goal, &chain, &exec, ctx.tick))?;
            }
            if self.config.drive
                && let Some(robot) = ctx.team.robots.get_mut(navigator as usize)
            {
                robot.route = exec.path.clone();
            }
            self.tasks.push(record);
        }
        Ok(())
    }

    fn report(&self) -> Option<serde_json::Value> {
        let reached = self.tasks.iter().filter(|t| t.reached).count();
        let found = self.tasks.iter().filter(|t| t.found).count();
        Some(serde_json::json!({
            "planner": self.config.planner.name(),
            "robust": self.config.robust,
            "tasks": self.tasks.len(),
            "found": found,
            "reached": reached,
            "success_rate": self.success_rate(),
        }))
    }
}
