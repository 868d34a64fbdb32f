//! The liars experiment: what Proof of Stake buys a navigating team.
//!
//! A sweep over the fraction of lying robots (0, 10, 20, 30, 40 %), the planners (bfs, rsc,
//! pos) with robust on and off, and seeds. Each (fraction, planner, robust, seed) is one full
//! simulator run: the team runs the ledger on the simulated network, liars claim landmarks they
//! do not see, and the navigation hook ([`NavHook`]) plans on the ledger's state, executes
//! against the truth and puts every outcome on the ledger, so the stakes move by the ledger's
//! rules under that planner's outcomes.
//!
//! The team ([`experiment_scenario`]): the `paper` scenario's three robot types doubled to 20
//! robots, 40 landmarks, 30 loops, no scripted events; the liars are drawn per seed. Stake rules
//! (ledger config): a contradicted claim costs `PENALTY` stake units, a helper of a route that
//! worked gains `REWARD`; starting stakes are the paper's 60 to 100. The ledger keeps the
//! paper's cadence (a block `block_ticks` = 8 ticks after the last) but blocks may hold
//! `BLOCK_TXS`, so it keeps up with the team, and `COMMITTEE` robots vote.
//!
//! Measured per cell: success rate (reached / tasks), route length in hops and distance (of
//! routes found), planning time per query, and the liars' stake over blocks (their total as a
//! share of their total at genesis). Written: `liars.csv` (one row per cell), `liars_stake.csv`
//! (liars' stake share per block, mean over seeds), and the plots `liars_success` (success
//! against liar fraction, one line per planner) and `liars_stake` (liars' stake against blocks
//! at 30 % liars, one line per planner), each SVG and PNG.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use navchain_plan::{PlannerKind, RscParams};
use rand::seq::SliceRandom;
use rayon::prelude::*;

use crate::error::SimError;
use crate::hooks::LoopHook;
use crate::nav::exec::ExecConfig;
use crate::nav::hook::{NavConfig, NavHook};
use crate::plot::LineChart;
use crate::rng::{Purpose, stream};
use crate::scenario::{self, Behaviour, ByzantineConfig, Scenario, ScenarioSource};

/// Liar fractions swept, in percent.
pub const LIAR_PERCENTS: [u32; 5] = [0, 10, 20, 30, 40];
/// Robots in the experiment's team.
pub const ROBOTS: u32 = 20;
/// Stake units a contradicted claim costs (starting stakes are 60 to 100).
pub const PENALTY: f64 = 12.0;
/// Stake units a helper of a successful route gains.
pub const REWARD: f64 = 0.5;
/// Landmarks a liar claims per loop without seeing them.
pub const FAKE_LANDMARKS: u32 = 6;
/// Navigation tasks per loop.
pub const TASKS_PER_LOOP: u32 = 4;
/// Chance that homing to a landmark that is there fails (an obstacle).
pub const BLOCK_PROBABILITY: f64 = 0.1;
/// The block by which the liars' stake is judged (the target: below 10 % of its start).
pub const STAKE_TARGET_BLOCK: usize = 50;
/// Most seeds a sweep may ask for.
pub const SEEDS_MAX: u32 = 10_000;
/// B, the most transactions in a block: large enough that the cadence (T ticks), not the block
/// size, makes the blocks. With the paper's B = 10 this 20-robot team submits ~300
/// transactions per loop (its Assists) and blocks carry ~50: the backlog grows without bound
/// and most transactions (NavOutcomes among them) never become final within the run.
pub const BLOCK_TXS: u32 = 500;
/// K, the voting committee (top K robots by stake); the other robots are light followers of the
/// finalized chain. A third of the team: every committee member checks every transaction and
/// vote itself, so a committee of all 20 made a run ten times slower for no effect on the
/// navigation, and a stake-ranked committee is what Proof of Stake means here.
pub const COMMITTEE: u32 = 7;
/// A pair assists (two co-signed `Assist`s, from which alpha comes) when it shares at least
/// this many claimed landmarks, as in the `large` scenario. With the paper's 1, nearly every
/// pair of this dense team assists every loop: Assists were 93% of the transactions and their
/// signatures most of a run's time.
pub const ASSIST_COMMON_MIN: u32 = 3;
/// Loops per run: enough for about 50 blocks at the paper's cadence (`STAKE_TARGET_BLOCK`).
pub const LOOPS: u32 = 30;
/// Tasks from this loop on (the last third of a run) are also counted apart: success once the
/// ledger has had time to find the liars out.
pub const LATE_FROM_LOOP: u32 = 20;

/// One cell of the sweep: a liar fraction, a planner and robust on or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Cell {
    pub liar_percent: u32,
    pub planner: PlannerKind,
    pub robust: bool,
}

impl Cell {
    pub fn label(&self) -> String {
        format!(
            "{}{}",
            self.planner.name(),
            if self.robust { "-robust" } else { "" }
        )
    }
}

/// What one run measured.
#[derive(Clone, Debug, Default)]
pub struct RunStats {
    pub tasks: usize,
    pub reached: usize,
    pub found: usize,
    pub hops_sum: usize,
    pub distance_sum: f64,
    pub plan_us: Vec<f64>,
    /// Liars' total stake after each block, as a share of their genesis total (empty without
    /// liars).
    pub liar_stake: Vec<f64>,
    /// The largest accused share any liar reached (ppm of the stake; conviction is past 1/3).
    pub liar_accused_ppm_max: u64,
    /// Finalized blocks.
    pub blocks: usize,
    /// Routes that reached their goal past a false claim: the ledger's `Reached` outcome
    /// cannot name the claimant, so its lie goes unpunished.
    pub escaped: usize,
    /// Failed routes whose contradicted claimant was honest (should be 0: honest claims are
    /// judged as of when they were made).
    pub honest_blamed: usize,
    /// Tasks and reached goals from loop `LATE_FROM_LOOP` on.
    pub late_tasks: usize,
    pub late_reached: usize,
}

/// A cell's figures over all seeds.
#[derive(Clone, Debug)]
pub struct CellResult {
    pub cell: Cell,
    pub seeds: u32,
    pub tasks: usize,
    pub success_rate: f64,
    pub hops_mean: f64,
    pub distance_mean: f64,
    pub plan_us_median: f64,
    /// Mean over seeds of the liars' stake share at block `STAKE_TARGET_BLOCK` (or the last
    /// block when a run had fewer).
    pub liar_stake_at_target: Option<f64>,
    /// Mean over seeds of the liars' stake share after each block.
    pub liar_stake_series: Vec<f64>,
    /// Mean blocks per run.
    pub blocks_mean: f64,
    /// Share of tasks that reached past a false claim (unpunished lies), and failed tasks
    /// that blamed an honest robot (see [`RunStats`]).
    pub escaped_rate: f64,
    pub honest_blamed: usize,
    /// Success rate of the tasks from loop `LATE_FROM_LOOP` on.
    pub late_success_rate: f64,
}

/// The experiment's team: see the module docs.
pub fn experiment_scenario(
    liar_percent: u32,
    seed: u64,
) -> Result<(Scenario, ScenarioSource), SimError> {
    let (mut scenario, _) = scenario::load("paper")?;
    scenario.name = format!("liars-{liar_percent}");
    scenario.description =
        format!("navigation with {liar_percent}% liars (navchain experiment liars)");
    scenario.loops = LOOPS;
    scenario.world.landmarks = 40;
    for t in &mut scenario.robot_types {
        t.count *= 2;
    }
    scenario.events.clear();
    // The sweep brings its own navigation hook (one planner per cell).
    scenario.navigation = crate::scenario::NavigationConfig::default();
    scenario.ledger.block_txs = BLOCK_TXS;
    scenario.ledger.committee = COMMITTEE;
    scenario.ledger.assist_common_min = ASSIST_COMMON_MIN;
    scenario.ledger.penalty_contradicted = PENALTY;
    scenario.ledger.reward_helper = REWARD;
    scenario.output.plots = false;
    scenario.output.mcap = false;
    let n = scenario.robot_count();
    let liars = (u64::from(n) * u64::from(liar_percent)).div_ceil(100) as usize;
    let mut ids: Vec<u32> = (0..n).collect();
    ids.shuffle(&mut stream(
        seed,
        Purpose::Liar,
        0xE0,
        u64::from(liar_percent),
    ));
    scenario.byzantine = ids
        .into_iter()
        .take(liars)
        .map(|robot| ByzantineConfig {
            fake_landmarks: FAKE_LANDMARKS,
            ..ByzantineConfig::new(robot, Behaviour::Liar)
        })
        .collect();
    let source = ScenarioSource {
        label: format!("experiment:liars-{liar_percent}"),
        base_dir: None,
    };
    Ok((scenario, source))
}

/// Runs one (cell, seed).
pub fn run_one(cell: Cell, seed: u64) -> Result<RunStats, SimError> {
    run_loops(cell, seed, LOOPS)
}

/// Runs one (cell, seed) for `loops` loops (tests run short ones).
pub fn run_loops(cell: Cell, seed: u64, loops: u32) -> Result<RunStats, SimError> {
    let (mut scenario, source) = experiment_scenario(cell.liar_percent, seed)?;
    scenario.loops = loops;
    let liars: Vec<usize> = scenario
        .byzantine
        .iter()
        .map(|b| b.robot as usize)
        .collect();
    let config = NavConfig {
        planner: cell.planner,
        robust: cell.robust,
        tasks_per_loop: TASKS_PER_LOOP,
        exec: ExecConfig {
            block_probability: BLOCK_PROBABILITY,
            ..ExecConfig::default()
        },
        rsc: RscParams {
            seed,
            ..RscParams::default()
        },
        drive: true,
    };
    let mut hook = NavHook::new(config);
    let result = {
        let mut hooks: [&mut dyn LoopHook; 1] = [&mut hook];
        crate::run::run(&scenario, &source, seed, &mut hooks, &mut |_| {})?
    };
    let genesis: Vec<f64> = result.team.stakes().iter().map(|&s| s as f64).collect();
    let liar_start: f64 = liars.iter().filter_map(|&r| genesis.get(r)).sum();
    let liar_stake = if liars.is_empty() || liar_start <= 0.0 {
        Vec::new()
    } else {
        result
            .blocks
            .iter()
            .map(|b| liars.iter().filter_map(|&r| b.stakes.get(r)).sum::<f64>() / liar_start)
            .collect()
    };
    // The most any liar's distinct accusers came to hold in one window (conviction needs more
    // than 1/3): the chain replayed from genesis, the share read after each block.
    let mut replica = result.ledger.genesis.clone();
    let mut liar_accused_ppm_max = 0u64;
    for certified in &result.ledger.chain {
        if replica.apply_block(&certified.block()).is_err() {
            break;
        }
        for &liar in &liars {
            liar_accused_ppm_max = liar_accused_ppm_max
                .max(replica.accused_share_ppm(navchain_core::RobotId(liar as u32)));
        }
    }
    let found: Vec<_> = hook.tasks.iter().filter(|t| t.found).collect();
    Ok(RunStats {
        liar_accused_ppm_max,
        tasks: hook.tasks.len(),
        reached: hook.tasks.iter().filter(|t| t.reached).count(),
        found: found.len(),
        hops_sum: found.iter().map(|t| t.hops).sum(),
        distance_sum: found.iter().map(|t| t.distance).sum(),
        plan_us: hook.plan_us.clone(),
        liar_stake,
        blocks: result.blocks.len(),
        escaped: hook
            .tasks
            .iter()
            .filter(|t| t.reached && t.absent > 0)
            .count(),
        honest_blamed: hook
            .tasks
            .iter()
            .filter(|t| {
                t.contradicted
                    .is_some_and(|c| !liars.contains(&(c as usize)))
            })
            .count(),
        late_tasks: hook
            .tasks
            .iter()
            .filter(|t| t.loop_index >= LATE_FROM_LOOP)
            .count(),
        late_reached: hook
            .tasks
            .iter()
            .filter(|t| t.loop_index >= LATE_FROM_LOOP && t.reached)
            .count(),
    })
}

/// Every cell of the sweep, in report order.
pub fn cells() -> Vec<Cell> {
    let mut out = Vec::new();
    for liar_percent in LIAR_PERCENTS {
        for planner in PlannerKind::ALL {
            for robust in [false, true] {
                out.push(Cell {
                    liar_percent,
                    planner,
                    robust,
                });
            }
        }
    }
    out
}

/// Runs the sweep over `seeds` seeds (1..=seeds), in parallel, and aggregates per cell.
pub fn sweep(
    seeds: u32,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<CellResult>, SimError> {
    let seeds = seeds.clamp(1, SEEDS_MAX);
    let jobs: Vec<(Cell, u64)> = cells()
        .into_iter()
        .flat_map(|c| (1..=u64::from(seeds)).map(move |s| (c, s)))
        .collect();
    let total = jobs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let runs: Vec<(Cell, RunStats)> = jobs
        .into_par_iter()
        .map(|(cell, seed)| {
            let stats = run_one(cell, seed)?;
            progress(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                total,
            );
            Ok((cell, stats))
        })
        .collect::<Result<_, SimError>>()?;
    let mut by_cell: BTreeMap<Cell, Vec<RunStats>> = BTreeMap::new();
    for (cell, stats) in runs {
        by_cell.entry(cell).or_default().push(stats);
    }
    Ok(cells()
        .into_iter()
        .filter_map(|c| by_cell.get(&c).map(|runs| aggregate(c, runs)))
        .collect())
}

fn aggregate(cell: Cell, runs: &[RunStats]) -> CellResult {
    let tasks: usize = runs.iter().map(|r| r.tasks).sum();
    let reached: usize = runs.iter().map(|r| r.reached).sum();
    let found: usize = runs.iter().map(|r| r.found).sum();
    let ratio = |a: f64, b: usize| if b == 0 { 0.0 } else { a / b as f64 };
    let mut plan_us: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.plan_us.iter().copied())
        .collect();
    plan_us.sort_by(f64::total_cmp);
    let with_liars: Vec<&RunStats> = runs.iter().filter(|r| !r.liar_stake.is_empty()).collect();
    let at_target = |r: &RunStats| {
        r.liar_stake
            .get(STAKE_TARGET_BLOCK - 1)
            .or(r.liar_stake.last())
            .copied()
            .unwrap_or(1.0)
    };
    let liar_stake_at_target = (!with_liars.is_empty())
        .then(|| with_liars.iter().map(|r| at_target(r)).sum::<f64>() / with_liars.len() as f64);
    let longest = with_liars
        .iter()
        .map(|r| r.liar_stake.len())
        .max()
        .unwrap_or(0);
    // A run that ended earlier keeps its last value for the later blocks.
    let liar_stake_series = (0..longest)
        .map(|b| {
            with_liars
                .iter()
                .map(|r| {
                    r.liar_stake
                        .get(b)
                        .or(r.liar_stake.last())
                        .copied()
                        .unwrap_or(1.0)
                })
                .sum::<f64>()
                / with_liars.len() as f64
        })
        .collect();
    CellResult {
        cell,
        seeds: runs.len() as u32,
        tasks,
        success_rate: ratio(reached as f64, tasks),
        hops_mean: ratio(runs.iter().map(|r| r.hops_sum).sum::<usize>() as f64, found),
        distance_mean: ratio(runs.iter().map(|r| r.distance_sum).sum::<f64>(), found),
        plan_us_median: plan_us.get(plan_us.len() / 2).copied().unwrap_or(0.0),
        liar_stake_at_target,
        liar_stake_series,
        blocks_mean: ratio(
            runs.iter().map(|r| r.blocks).sum::<usize>() as f64,
            runs.len(),
        ),
        escaped_rate: ratio(runs.iter().map(|r| r.escaped).sum::<usize>() as f64, tasks),
        honest_blamed: runs.iter().map(|r| r.honest_blamed).sum(),
        late_success_rate: ratio(
            runs.iter().map(|r| r.late_reached).sum::<usize>() as f64,
            runs.iter().map(|r| r.late_tasks).sum(),
        ),
    }
}

/// `liars.csv`: one row per cell.
pub fn results_csv(results: &[CellResult]) -> String {
    let mut out = String::from(
        "liar_percent,planner,robust,seeds,tasks,success_rate,hops_mean,distance_mean,plan_us_median,liar_stake_at_block_50,blocks_mean,escaped_rate,honest_blamed,late_success_rate\n",
    );
    for r in results {
        let stake = r
            .liar_stake_at_target
            .map_or_else(String::new, |v| format!("{v:.4}"));
        let _ = writeln!(
            out,
            "{},{},{},{},{},{:.4},{:.3},{:.2},{:.2},{},{:.1},{:.4},{},{:.4}",
            r.cell.liar_percent,
            r.cell.planner.name(),
            r.cell.robust,
            r.seeds,
            r.tasks,
            r.success_rate,
            r.hops_mean,
            r.distance_mean,
            r.plan_us_median,
            stake,
            r.blocks_mean,
            r.escaped_rate,
            r.honest_blamed,
            r.late_success_rate
        );
    }
    out
}

/// `liars_stake.csv`: the liars' stake share per block, mean over seeds, for every cell with
/// liars.
pub fn stake_csv(results: &[CellResult]) -> String {
    let mut out = String::from("liar_percent,planner,robust,block,liar_stake_share\n");
    for r in results {
        for (b, v) in r.liar_stake_series.iter().enumerate() {
            let _ = writeln!(
                out,
                "{},{},{},{},{v:.4}",
                r.cell.liar_percent,
                r.cell.planner.name(),
                r.cell.robust,
                b + 1
            );
        }
    }
    out
}

/// A markdown table of the results, with pos's success relative to its honest world.
pub fn results_markdown(results: &[CellResult]) -> String {
    let honest: BTreeMap<(PlannerKind, bool), f64> = results
        .iter()
        .filter(|r| r.cell.liar_percent == 0)
        .map(|r| ((r.cell.planner, r.cell.robust), r.success_rate))
        .collect();
    let mut out = String::from(
        "| liars | planner | success | vs. honest | hops | distance | plan us | liars' stake at block 50 | reached past a lie | success, loops 20-29 |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let base = honest
            .get(&(r.cell.planner, r.cell.robust))
            .copied()
            .unwrap_or(0.0);
        let rel = if base > 0.0 {
            format!("{:.0}%", 100.0 * r.success_rate / base)
        } else {
            "-".into()
        };
        let stake = r
            .liar_stake_at_target
            .map_or_else(|| "-".to_string(), |v| format!("{:.1}%", 100.0 * v));
        let _ = writeln!(
            out,
            "| {}% | {} | {:.1}% | {} | {:.2} | {:.1} | {:.1} | {} | {:.1}% | {:.1}% |",
            r.cell.liar_percent,
            r.cell.label(),
            100.0 * r.success_rate,
            rel,
            r.hops_mean,
            r.distance_mean,
            r.plan_us_median,
            stake,
            100.0 * r.escaped_rate,
            100.0 * r.late_success_rate
        );
    }
    out
}

/// Writes the CSVs, the markdown table and the plots into `dir`; returns the files written.
pub fn write_outputs(results: &[CellResult], dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    std::fs::create_dir_all(dir).map_err(|e| SimError::output(dir, e))?;
    let mut written = Vec::new();
    for (name, text) in [
        ("liars.csv", results_csv(results)),
        ("liars_stake.csv", stake_csv(results)),
        ("liars.md", results_markdown(results)),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| SimError::output(&path, e))?;
        written.push(path);
    }
    let mut success = LineChart::new(
        "Navigation success against liars",
        "liars (% of robots)",
        "success rate (%)",
    );
    let mut stake = LineChart::new(
        "Liars' stake with 30% liars",
        "finalized blocks",
        "liars' stake (% of their start)",
    );
    for planner in PlannerKind::ALL {
        for robust in [false, true] {
            let mine: Vec<&CellResult> = results
                .iter()
                .filter(|r| r.cell.planner == planner && r.cell.robust == robust)
                .collect();
            let Some(first) = mine.first() else { continue };
            let label = first.cell.label();
            let points = mine
                .iter()
                .map(|r| (f64::from(r.cell.liar_percent), 100.0 * r.success_rate))
                .collect();
            success = success.line(&label, points, true);
            if let Some(r) = mine.iter().find(|r| r.cell.liar_percent == 30) {
                let points = r
                    .liar_stake_series
                    .iter()
                    .enumerate()
                    .map(|(b, v)| ((b + 1) as f64, 100.0 * v))
                    .collect();
                stake = stake.line(&label, points, false);
            }
        }
    }
    let last_block = results
        .iter()
        .map(|r| r.liar_stake_series.len())
        .max()
        .unwrap_or(0)
        .max(STAKE_TARGET_BLOCK) as f64;
    stake = stake.line(
        "target: 10% by block 50",
        vec![(1.0, 10.0), (last_block, 10.0)],
        false,
    );
    written.extend(success.render(&dir.join("liars_success"))?);
    written.extend(stake.render(&dir.join("liars_stake"))?);
    Ok(written)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    // A short run (10 of the 30 loops) with 30% liars under pos: tasks happen, outcomes reach
    // the ledger, the liars lose stake by the ledger's rules, and no failed route blames an
    // honest robot (claims are judged as of when they were made, not where robots stand now).
    #[test]
    fn liars_lose_stake_under_pos() {
        let cell = Cell {
            liar_percent: 30,
            planner: PlannerKind::Pos,
            robust: false,
        };
        let stats = run_loops(cell, 3, 10).unwrap();
        assert!(stats.tasks > 0);
        assert!(stats.reached > 0 && stats.reached <= stats.tasks);
        assert!(stats.blocks > 0);
        assert_eq!(stats.honest_blamed, 0);
        let last = *stats.liar_stake.last().unwrap();
        assert!(last < 1.0, "liars kept {last} of their stake");
    }

    // The experiment's scenario has the asked-for share of liars, drawn reproducibly.
    #[test]
    fn scenario_has_the_liars() {
        let (a, _) = experiment_scenario(30, 7).unwrap();
        let (b, _) = experiment_scenario(30, 7).unwrap();
        assert_eq!(a.robot_count(), ROBOTS);
        assert_eq!(a.byzantine.len(), 6);
        let ids = |s: &Scenario| s.byzantine.iter().map(|x| x.robot).collect::<Vec<_>>();
        assert_eq!(ids(&a), ids(&b));
        assert!(experiment_scenario(0, 7).unwrap().0.byzantine.is_empty());
    }
}
