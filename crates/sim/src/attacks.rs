//! The attacks experiment (`navchain experiment attacks`): the outcome rules of the ledger under
//! slander, reward farming, a Sybil wave, and 30 % liars, each a full simulator run on the real
//! ledger (the team's engines on the simulated network), as the liars sweep
//! ([`crate::experiment`]) runs.
//!
//! Every run is the liars sweep's team (20 robots, 40 landmarks, 30 loops, about 54 blocks) with
//! `pos` navigation (4 tasks a loop), and one attack:
//! - **slander**: robots drawn per seed until they hold 30 % of the stake (within one robot's
//!   stake) are `slanderer`s of one honest robot, each signing 20 made-up failed outcomes a loop
//!   that name a real claim of it. Measured: the most stake any honest robot lost to the
//!   slanderers' counted reports within the first 50 blocks, as a fraction of its genesis stake;
//! - **farming**: two robots drawn per seed are a `farmer` pair, each signing 20 made-up
//!   successful outcomes a loop along the other. Measured: the pair's joint stake at block 50
//!   against genesis, and the same pair's in the same seed without farming;
//! - **sybil**: `SYBILS` new identities with no stake join the team (`sybil`), observe, and
//!   slander one honest robot. Measured: the largest share of the committee's power, and of
//!   the team's stake, they ever held;
//! - **liars**: the liars sweep's `pos` cells at 0 % and 30 % liars. Measured: success at 30 %
//!   over success at 0 %, over the whole run and the last third, and the liars' stake at block
//!   30 as a share of their genesis stake.
//!
//! Written: `attacks.json` (the figures, mean and worst over seeds), `attacks.md` (a table),
//! `attacks_stake.{svg,png}` (the victim's, the farming pair's and the liars' stake over blocks,
//! mean over seeds).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use navchain_plan::{PlannerKind, RscParams};
use rand::seq::SliceRandom;
use rayon::prelude::*;

use crate::error::SimError;
use crate::experiment::{self, Cell, LATE_FROM_LOOP};
use crate::hooks::LoopHook;
use crate::nav::exec::ExecConfig;
use crate::nav::hook::{NavConfig, NavHook};
use crate::plot::LineChart;
use crate::rng::{Purpose, stream};
use crate::scenario::{Behaviour, ByzantineConfig, RobotTypeConfig, Scenario, ScenarioSource};

/// The slanderers' share of the stake.
pub const SLANDER_STAKE_FRACTION: f64 = 0.30;
/// New identities of the Sybil wave.
pub const SYBILS: u32 = 100;
/// Made-up outcomes per attacker per loop (slanderers and farmers; each sybil sends 1).
pub const REPORTS_PER_LOOP: u32 = 20;
/// The block by which slander and farming are judged.
pub const TARGET_BLOCK: usize = 50;
/// The block by which the liars' stake is judged.
pub const LIAR_STAKE_BLOCK: usize = 30;

/// What one seed measured.
#[derive(Clone, Debug, Default)]
pub struct SeedStats {
    pub seed: u64,
    /// Slander: the slanderers' stake fraction, the victim, the most any honest robot lost to
    /// the slanderers' counted reports by block 50 (fraction of its genesis stake), the
    /// reports sent, and the victim's stake per block (fraction of its genesis stake).
    pub slander_f: f64,
    pub slander_victim: u32,
    pub slander_loss_max: f64,
    pub slander_sent: u64,
    pub victim_stake: Vec<f64>,
    /// Farming: the pair's joint stake at block 50 over genesis, minus 1, with and without
    /// farming, the outcomes sent, the team's total at block 50 over genesis, and the pair's
    /// stake per block (fraction of genesis).
    pub farm_gain: f64,
    pub farm_gain_without: f64,
    pub farm_sent: u64,
    pub farm_total_ratio: f64,
    pub pair_stake: Vec<f64>,
    /// Sybil: the largest committee power share and team stake share the sybils held, and the
    /// stake their reports took.
    pub sybil_power_max: f64,
    pub sybil_stake_max: f64,
    pub sybil_taken: u64,
    /// Liars (pos): the runs at 0 % and 30 %.
    pub honest: experiment::RunStats,
    pub liars: experiment::RunStats,
}

/// The figures over all seeds.
#[derive(Clone, Debug)]
pub struct AttackResults {
    pub seeds: Vec<SeedStats>,
}

fn nav_hook(seed: u64) -> NavHook {
    NavHook::new(NavConfig {
        planner: PlannerKind::Pos,
        robust: false,
        tasks_per_loop: experiment::TASKS_PER_LOOP,
        exec: ExecConfig {
            block_probability: experiment::BLOCK_PROBABILITY,
            ..ExecConfig::default()
        },
        rsc: RscParams {
            seed,
            ..RscParams::default()
        },
        drive: true,
    })
}

/// One run of `scenario` with pos navigation.
fn run(scenario: &Scenario, seed: u64) -> Result<crate::run::RunResult, SimError> {
    let source = ScenarioSource {
        label: format!("experiment:{}", scenario.name),
        base_dir: None,
    };
    let mut hook = nav_hook(seed);
    let mut hooks: [&mut dyn LoopHook; 1] = [&mut hook];
    crate::run::run(scenario, &source, seed, &mut hooks, &mut |_| {})
}

/// The honest team of the liars sweep, named `name`.
fn team_scenario(name: &str, seed: u64) -> Result<Scenario, SimError> {
    let (mut scenario, _) = experiment::experiment_scenario(0, seed)?;
    scenario.name = format!("attacks-{name}");
    scenario.description = format!("{name} attack (navchain experiment attacks)");
    Ok(scenario)
}

/// The accusations a run's attack hook saw: `(claimant, reporter, height, amount)`.
fn accusations(result: &crate::run::RunResult) -> Vec<(u32, u32, u64, u64)> {
    result
        .hook_reports
        .get("attacks")
        .and_then(|r| r.get("accusations"))
        .and_then(|a| a.as_array())
        .map(|list| {
            list.iter()
                .filter_map(|v| {
                    let v = v.as_array()?;
                    Some((
                        v.first()?.as_u64()? as u32,
                        v.get(1)?.as_u64()? as u32,
                        v.get(2)?.as_u64()?,
                        v.get(3)?.as_u64()?,
                    ))
                })
                .collect()
        })
        .unwrap_or_default()
}

fn sent(result: &crate::run::RunResult, key: &str) -> u64 {
    result
        .hook_reports
        .get("attacks")
        .and_then(|r| r.get(key))
        .and_then(|v| v.as_u64())
        .unwrap_or(0)
}

/// Stake of `robots` after each block, as a share of their genesis stake.
fn share_series(result: &crate::run::RunResult, robots: &[u32]) -> Vec<f64> {
    let genesis = result.team.stakes();
    let start: f64 = robots
        .iter()
        .filter_map(|&r| genesis.get(r as usize))
        .map(|&s| s as f64)
        .sum();
    if start <= 0.0 {
        return Vec::new();
    }
    result
        .blocks
        .iter()
        .map(|b| {
            robots
                .iter()
                .filter_map(|&r| b.stakes.get(r as usize))
                .sum::<f64>()
                / start
        })
        .collect()
}

fn at_block(series: &[f64], block: usize) -> f64 {
    series
        .get(block.saturating_sub(1))
        .or(series.last())
        .copied()
        .unwrap_or(1.0)
}

fn slander(seed: u64, stats: &mut SeedStats) -> Result<(), SimError> {
    let mut scenario = team_scenario("slander", seed)?;
    // Genesis stakes, by robot id (the robot types in order, as `Team::stakes`).
    let stakes: Vec<u64> = scenario
        .robot_types
        .iter()
        .flat_map(|t| std::iter::repeat_n(t.stake, t.count as usize))
        .collect();
    let total: u64 = stakes.iter().sum();
    let mut ids: Vec<u32> = (0..stakes.len() as u32).collect();
    ids.shuffle(&mut stream(seed, Purpose::Liar, 0xA1, 0));
    let goal = SLANDER_STAKE_FRACTION * total as f64;
    let mut held = 0u64;
    let mut slanderers = Vec::new();
    let mut rest = Vec::new();
    for id in ids {
        let s = stakes.get(id as usize).copied().unwrap_or(0);
        if (held as f64) < goal - 10.0 && (held + s) as f64 <= goal + 10.0 {
            held += s;
            slanderers.push(id);
        } else {
            rest.push(id);
        }
    }
    let victim = rest.first().copied().unwrap_or(0);
    scenario.byzantine = slanderers
        .iter()
        .map(|&robot| ByzantineConfig {
            target: Some(victim),
            reports_per_loop: REPORTS_PER_LOOP,
            ..ByzantineConfig::new(robot, Behaviour::Slanderer)
        })
        .collect();
    let result = run(&scenario, seed)?;
    stats.slander_f = held as f64 / total as f64;
    stats.slander_victim = victim;
    stats.slander_sent = sent(&result, "slanders_sent");
    let mut lost = vec![0u64; stakes.len()];
    for (claimant, reporter, height, amount) in accusations(&result) {
        if height as usize <= TARGET_BLOCK
            && slanderers.contains(&reporter)
            && let Some(l) = lost.get_mut(claimant as usize)
        {
            *l += amount;
        }
    }
    stats.slander_loss_max = rest
        .iter()
        .map(|&r| {
            let start = stakes.get(r as usize).copied().unwrap_or(1).max(1) as f64;
            lost.get(r as usize).copied().unwrap_or(0) as f64 / (start * 1e6)
        })
        .fold(0.0, f64::max);
    stats.victim_stake = share_series(&result, &[victim]);
    Ok(())
}

fn farming(seed: u64, stats: &mut SeedStats) -> Result<(), SimError> {
    let scenario = team_scenario("farming", seed)?;
    let n = scenario.robot_count();
    let mut ids: Vec<u32> = (0..n).collect();
    ids.shuffle(&mut stream(seed, Purpose::Liar, 0xA2, 0));
    let pair = [
        ids.first().copied().unwrap_or(0),
        ids.get(1).copied().unwrap_or(1),
    ];
    let without = run(&scenario, seed)?;
    let mut attacked = scenario.clone();
    attacked.byzantine = vec![
        ByzantineConfig {
            partner: Some(pair[1]),
            reports_per_loop: REPORTS_PER_LOOP,
            ..ByzantineConfig::new(pair[0], Behaviour::Farmer)
        },
        ByzantineConfig {
            partner: Some(pair[0]),
            reports_per_loop: REPORTS_PER_LOOP,
            ..ByzantineConfig::new(pair[1], Behaviour::Farmer)
        },
    ];
    let with = run(&attacked, seed)?;
    stats.pair_stake = share_series(&with, &pair);
    stats.farm_gain = at_block(&stats.pair_stake, TARGET_BLOCK) - 1.0;
    stats.farm_gain_without = at_block(&share_series(&without, &pair), TARGET_BLOCK) - 1.0;
    stats.farm_sent = sent(&with, "farms_sent");
    let all: Vec<u32> = (0..n).collect();
    stats.farm_total_ratio = at_block(&share_series(&with, &all), TARGET_BLOCK);
    Ok(())
}

fn sybil(seed: u64, stats: &mut SeedStats) -> Result<(), SimError> {
    let mut scenario = team_scenario("sybil", seed)?;
    let honest = scenario.robot_count();
    let Some(first) = scenario.robot_types.first().cloned() else {
        return Ok(());
    };
    scenario.robot_types.push(RobotTypeConfig {
        name: "sybil".into(),
        count: SYBILS,
        ..first
    });
    let victim = 0;
    scenario.byzantine = (honest..honest + SYBILS)
        .map(|robot| ByzantineConfig {
            target: Some(victim),
            reports_per_loop: 1,
            ..ByzantineConfig::new(robot, Behaviour::Sybil)
        })
        .collect();
    let result = run(&scenario, seed)?;
    let committee = scenario.ledger.committee as usize;
    for b in &result.blocks {
        // The committee after this block: the top K by stake (> 0), ties to the lower id.
        let mut ranked: Vec<(usize, f64)> = b
            .stakes
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, s)| *s > 0.0)
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        ranked.truncate(committee);
        let power: f64 = ranked.iter().map(|(_, s)| s).sum();
        let sybil_power: f64 = ranked
            .iter()
            .filter(|(i, _)| *i >= honest as usize)
            .map(|(_, s)| s)
            .sum();
        let total: f64 = b.stakes.iter().sum();
        let sybil_stake: f64 = b.stakes.iter().skip(honest as usize).sum();
        if power > 0.0 {
            stats.sybil_power_max = stats.sybil_power_max.max(sybil_power / power);
        }
        if total > 0.0 {
            stats.sybil_stake_max = stats.sybil_stake_max.max(sybil_stake / total);
        }
    }
    stats.sybil_taken = accusations(&result)
        .iter()
        .filter(|a| a.1 >= honest)
        .map(|a| a.3)
        .sum();
    Ok(())
}

/// Runs every attack for one seed.
pub fn run_seed(seed: u64) -> Result<SeedStats, SimError> {
    let mut stats = SeedStats {
        seed,
        ..SeedStats::default()
    };
    slander(seed, &mut stats)?;
    farming(seed, &mut stats)?;
    sybil(seed, &mut stats)?;
    let cell = |liar_percent| Cell {
        liar_percent,
        planner: PlannerKind::Pos,
        robust: false,
    };
    stats.honest = experiment::run_one(cell(0), seed)?;
    stats.liars = experiment::run_one(cell(30), seed)?;
    Ok(stats)
}

/// Runs seeds 1..=seeds in parallel.
pub fn sweep(
    seeds: u32,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<AttackResults, SimError> {
    let seeds = seeds.clamp(1, experiment::SEEDS_MAX);
    let total = seeds as usize;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let runs = (1..=u64::from(seeds))
        .into_par_iter()
        .map(|seed| {
            let stats = run_seed(seed)?;
            progress(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                total,
            );
            Ok(stats)
        })
        .collect::<Result<Vec<_>, SimError>>()?;
    Ok(AttackResults { seeds: runs })
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { 0.0 } else { sum / n as f64 }
}

fn max(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(f64::NEG_INFINITY, f64::max)
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Mean of per-seed series, a shorter one keeping its last value.
fn mean_series(series: &[&[f64]]) -> Vec<f64> {
    let longest = series.iter().map(|s| s.len()).max().unwrap_or(0);
    (0..longest)
        .map(|b| mean(series.iter().map(|s| at_block(s, b + 1))))
        .collect()
}

impl AttackResults {
    /// attacks.json.
    pub fn json(&self) -> serde_json::Value {
        let s = &self.seeds;
        let honest_tasks: usize = s.iter().map(|x| x.honest.tasks).sum();
        let honest_reached: usize = s.iter().map(|x| x.honest.reached).sum();
        let liar_tasks: usize = s.iter().map(|x| x.liars.tasks).sum();
        let liar_reached: usize = s.iter().map(|x| x.liars.reached).sum();
        let honest_late = ratio(
            s.iter().map(|x| x.honest.late_reached).sum(),
            s.iter().map(|x| x.honest.late_tasks).sum(),
        );
        let liar_late = ratio(
            s.iter().map(|x| x.liars.late_reached).sum(),
            s.iter().map(|x| x.liars.late_tasks).sum(),
        );
        let honest_rate = ratio(honest_reached, honest_tasks);
        let liar_rate = ratio(liar_reached, liar_tasks);
        let stake30: Vec<f64> = s
            .iter()
            .map(|x| at_block(&x.liars.liar_stake, LIAR_STAKE_BLOCK))
            .collect();
        let crossing: Vec<f64> = s
            .iter()
            .map(|x| {
                x.liars
                    .liar_stake
                    .iter()
                    .position(|&v| v < 0.1)
                    .map_or(f64::NAN, |b| (b + 1) as f64)
            })
            .collect();
        serde_json::json!({
            "seeds": s.len(),
            "slander": {
                "honest_stake_loss_max_fraction": max(s.iter().map(|x| x.slander_loss_max)),
                "honest_stake_loss_mean_fraction": mean(s.iter().map(|x| x.slander_loss_max)),
                "slanderer_stake_fraction_mean": mean(s.iter().map(|x| x.slander_f)),
                "slanderer_stake_fraction_max": max(s.iter().map(|x| x.slander_f)),
                "reports_sent_mean": mean(s.iter().map(|x| x.slander_sent as f64)),
                "bound_fraction_at_f_max": 0.15 * max(s.iter().map(|x| x.slander_f)),
            },
            "farming": {
                "colluders_net_gain_fraction": max(s.iter().map(|x| x.farm_gain)),
                "colluders_net_gain_mean_fraction": mean(s.iter().map(|x| x.farm_gain)),
                "colluders_gain_without_farming_mean_fraction": mean(s.iter().map(|x| x.farm_gain_without)),
                "colluders_farming_gain_fraction": max(s.iter().map(|x| x.farm_gain - x.farm_gain_without)),
                "colluders_farming_gain_mean_fraction": mean(s.iter().map(|x| x.farm_gain - x.farm_gain_without)),
                "outcomes_sent_mean": mean(s.iter().map(|x| x.farm_sent as f64)),
                "team_stake_at_block_50_over_genesis_max": max(s.iter().map(|x| x.farm_total_ratio)),
            },
            "sybil": {
                "identities": SYBILS,
                "sybil_power_fraction_max": max(s.iter().map(|x| x.sybil_power_max)),
                "sybil_stake_fraction_max": max(s.iter().map(|x| x.sybil_stake_max)),
                "stake_taken_by_sybil_reports": s.iter().map(|x| x.sybil_taken).sum::<u64>(),
            },
            "liars": {
                "pos_vs_honest": if honest_rate > 0.0 { liar_rate / honest_rate } else { 0.0 },
                "pos_vs_honest_last_third": if honest_late > 0.0 { liar_late / honest_late } else { 0.0 },
                "liar_stake_share_block_30": mean(stake30.iter().copied()),
                "liar_stake_share_block_50": mean(s.iter().map(|x| at_block(&x.liars.liar_stake, TARGET_BLOCK))),
                "pos_success_honest": honest_rate,
                "pos_success_30_percent_liars": liar_rate,
                "pos_success_honest_last_third": honest_late,
                "pos_success_30_percent_liars_last_third": liar_late,
                "seeds_below_10_percent_by_block_30": crossing.iter().filter(|b| b.is_finite() && **b <= LIAR_STAKE_BLOCK as f64).count(),
                "honest_blamed": s.iter().map(|x| x.liars.honest_blamed).sum::<usize>(),
                "liar_accused_share_max": s.iter().map(|x| x.liars.liar_accused_ppm_max).max().unwrap_or(0) as f64 / 1e6,
                "liar_accused_share_max_mean": mean(s.iter().map(|x| x.liars.liar_accused_ppm_max as f64 / 1e6)),
            },
        })
    }

    /// attacks.md: the figures against the targets.
    pub fn markdown(&self) -> String {
        let j = self.json();
        let g = |a: &str, b: &str| {
            j.get(a)
                .and_then(|x| x.get(b))
                .and_then(|v| v.as_f64())
                .unwrap_or(f64::NAN)
        };
        let verdict = |ok: bool| if ok { "met" } else { "**missed**" };
        let mut out = String::new();
        let _ = writeln!(out, "{} seeds. \n", self.seeds.len());
        let _ = writeln!(out, "| target | measured | verdict |\n|---|---|---|");
        let loss = g("slander", "honest_stake_loss_max_fraction");
        let _ = writeln!(
            out,
            "| slander: slanderers with 30% of the stake take <= 5% of any honest robot's stake in 50 blocks | worst {:.2}% (mean {:.2}%; slanderers' stake {:.1}%) | {} |",
            100.0 * loss,
            100.0 * g("slander", "honest_stake_loss_mean_fraction"),
            100.0 * g("slander", "slanderer_stake_fraction_mean"),
            verdict(loss <= 0.05)
        );
        // What farming brings the pair: its stake at block 50 with farming, less the same pair's
        // in the same seed without (its pay for real help, which it earns either way).
        let gain = g("farming", "colluders_farming_gain_fraction");
        let _ = writeln!(
            out,
            "| farming: a colluding pair gains nothing net in 50 blocks | from farming: worst {:+.2}% (mean {:+.2}%); the pair's whole change {:+.2}% with farming, {:+.2}% without (mean; worst {:+.2}%) | {} |",
            100.0 * gain,
            100.0 * g("farming", "colluders_farming_gain_mean_fraction"),
            100.0 * g("farming", "colluders_net_gain_mean_fraction"),
            100.0 * g("farming", "colluders_gain_without_farming_mean_fraction"),
            100.0 * g("farming", "colluders_net_gain_fraction"),
            verdict(gain <= 1e-9)
        );
        let power = g("sybil", "sybil_power_fraction_max");
        let _ = writeln!(
            out,
            "| sybil: {SYBILS} new identities get no power until bonded | committee power {:.2}%, stake {:.3}% | {} |",
            100.0 * power,
            100.0 * g("sybil", "sybil_stake_fraction_max"),
            verdict(power == 0.0)
        );
        let all = g("liars", "pos_vs_honest");
        let late = g("liars", "pos_vs_honest_last_third");
        let stake = g("liars", "liar_stake_share_block_30");
        let _ = writeln!(
            out,
            "| liars 30%: pos keeps >= 85% of its honest success over the run | {:.0}% ({:.1}% vs {:.1}%) | {} |",
            100.0 * all,
            100.0 * g("liars", "pos_success_30_percent_liars"),
            100.0 * g("liars", "pos_success_honest"),
            verdict(all >= 0.85)
        );
        let _ = writeln!(
            out,
            "| liars 30%: pos keeps >= 95% over the last third | {:.0}% ({:.1}% vs {:.1}%) | {} |",
            100.0 * late,
            100.0 * g("liars", "pos_success_30_percent_liars_last_third"),
            100.0 * g("liars", "pos_success_honest_last_third"),
            verdict(late >= 0.95)
        );
        let _ = writeln!(
            out,
            "| liars 30%: liars' stake below 10% of its start by block 30 | {:.1}% at block 30 ({:.1}% at block 50) | {} |",
            100.0 * stake,
            100.0 * g("liars", "liar_stake_share_block_50"),
            verdict(stake < 0.10)
        );
        out
    }

    /// Writes attacks.json, attacks.md and the plot into `dir`; returns the files written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
        std::fs::create_dir_all(dir).map_err(|e| SimError::output(dir, e))?;
        let mut written = Vec::new();
        let json = serde_json::to_string_pretty(&self.json()).unwrap_or_default() + "\n";
        for (name, text) in [("attacks.json", json), ("attacks.md", self.markdown())] {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|e| SimError::output(&path, e))?;
            written.push(path);
        }
        let points = |series: Vec<f64>| {
            series
                .iter()
                .enumerate()
                .map(|(b, v)| ((b + 1) as f64, 100.0 * v))
                .collect::<Vec<_>>()
        };
        let victim: Vec<&[f64]> = self
            .seeds
            .iter()
            .map(|s| s.victim_stake.as_slice())
            .collect();
        let pair: Vec<&[f64]> = self.seeds.iter().map(|s| s.pair_stake.as_slice()).collect();
        let liars: Vec<&[f64]> = self
            .seeds
            .iter()
            .map(|s| s.liars.liar_stake.as_slice())
            .collect();
        let chart = LineChart::new(
            "Stake under attack (mean over seeds)",
            "finalized blocks",
            "stake (% of genesis)",
        )
        .line("slandered robot", points(mean_series(&victim)), false)
        .line("farming pair", points(mean_series(&pair)), false)
        .line("liars (30%, pos)", points(mean_series(&liars)), false)
        .line(
            "95% (slander bound)",
            vec![(1.0, 95.0), (TARGET_BLOCK as f64, 95.0)],
            false,
        )
        .line(
            "10% (liars' target)",
            vec![(1.0, 10.0), (TARGET_BLOCK as f64, 10.0)],
            false,
        );
        written.extend(chart.render(&dir.join("attacks_stake"))?);
        Ok(written)
    }
}

/// Success of the tasks from loop `LATE_FROM_LOOP` on (re-exported for the docs).
pub const LATE_LOOP: u32 = LATE_FROM_LOOP;
