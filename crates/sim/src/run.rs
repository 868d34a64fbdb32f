//! One run of a scenario, loop by loop and tick by tick (docs/SIMULATION.md, "A loop").
//!
//! Loop L covers ticks `L * ticks_per_loop ..` `(L + 1) * ticks_per_loop - 1`. At its first
//! tick every robot draws a waypoint, recognizes landmarks where it stands, hooks run, and each
//! robot that is not silent or offline submits its `Observe`. At the second tick every pair that
//! shares at least `assist_common_min` claimed landmarks submits two `Assist`s, one each way. Every tick the
//! ledger's network runs up to that tick (blocks follow the ledger's cadence: B transactions or T
//! ticks), new final blocks are measured, and the robots step toward their waypoints. After the
//! last loop the ledger runs on (robots still) until every submitted transaction that can still
//! apply is final, or for at most [`drain_ticks`] ticks.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::state::State;
use navchain_ledger::tx::TxKind;

use crate::error::SimError;
use crate::events::Events;
use crate::hooks::{LoopContext, LoopHook};
use crate::ledger_host::LedgerHost;
use crate::nav::{NavConfig, NavHook};
use navchain_core::Recognition;

use crate::recognition;
use crate::scenario::{Behaviour, Scenario, ScenarioSource};
use crate::team::Team;
use crate::team_ledger::{FinalStat, LedgerRecord, TeamLedger};
use crate::world::SimWorld;

/// Hard bound on the ticks run after the last loop to let transactions finalize.
pub const DRAIN_TICKS_MAX: u64 = 10_000;

/// Ticks run after the last loop at most: enough for several rounds with timeouts.
pub fn drain_ticks(scenario: &Scenario) -> u64 {
    let ledger = &scenario.ledger;
    let round = u64::from(ledger.block_ticks)
        + u64::from(ledger.timeout_propose_ticks)
        + 2 * u64::from(ledger.timeout_vote_ticks);
    (8 * round).min(DRAIN_TICKS_MAX)
}

/// A pair of robots (a < b) and the landmarks both claim.
#[derive(Clone, Debug, PartialEq)]
pub struct SharedPair {
    pub a: u32,
    pub b: u32,
    pub landmarks: Vec<u32>,
}

/// What one loop looked like.
#[derive(Clone, Debug)]
pub struct LoopRecord {
    pub loop_index: u32,
    pub tick: u64,
    /// Where the robots stood when they observed.
    pub positions: Vec<navchain_core::Point>,
    /// Claimed recognitions (what went into the `Observe`s).
    pub claimed: Vec<Vec<Recognition>>,
    /// Pairs that share at least one claimed landmark.
    pub pairs: Vec<SharedPair>,
    /// Fewest and most common landmarks over all pairs of robots.
    pub common_min: u32,
    pub common_max: u32,
    pub observes: u32,
    pub assists: u32,
}

/// What one finalized block looked like.
#[derive(Clone, Debug)]
pub struct BlockRecord {
    pub height: u64,
    pub hash: String,
    pub proposer: u32,
    pub round: u32,
    /// The block's logical timestamp (the tick its leader built it).
    pub tick: u64,
    /// The tick the simulator saw it final.
    pub final_tick: u64,
    pub txs: u32,
    pub observe: u32,
    pub assist: u32,
    pub nav_outcome: u32,
    pub evidence: u32,
    /// Mean of the navigability matrix `N_ij = alpha_ij C(r_i, r_j)` over the n(n-1) pairs
    /// i != j, from the state after this block: `sum_i N(r_i) / (n (n - 1))` (eq. 3).
    pub navigability_mean: f64,
    /// Every robot's stake after this block, in stake units.
    pub stakes: Vec<f64>,
}

/// Wall-clock time per phase (not part of report.json: it is not deterministic).
#[derive(Clone, Debug, Default)]
pub struct Timings {
    pub setup: Duration,
    pub recognition: Duration,
    pub scoring: Duration,
    pub ledger: Duration,
    /// Signing the robots' `Observe`s and `Assist`s (the robots' own work, not the ledger's).
    pub signing: Duration,
    pub hooks: Duration,
}

/// How far a run is, for a progress bar.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub tick: u64,
    pub ticks: u64,
    pub loop_index: u32,
    pub blocks: u64,
}

/// Everything a run produced.
pub struct RunResult {
    pub scenario: Scenario,
    pub source: ScenarioSource,
    pub seed: u64,
    pub world: SimWorld,
    pub team: Team,
    pub loops: Vec<LoopRecord>,
    pub blocks: Vec<BlockRecord>,
    pub ledger: LedgerRecord,
    pub end_tick: u64,
    pub timings: Timings,
    pub hook_reports: BTreeMap<String, serde_json::Value>,
    /// (height, mean navigability) of the same scenario and seed run without its scripted
    /// events, when a caller ran that too (`navchain sim` does for scenarios with events): the
    /// navigability plot draws it beside this run, so an event's valley shows against what
    /// the team would have had. Empty otherwise.
    pub baseline_navigability: Vec<(u64, f64)>,
    /// chain.jsonl as it was written while the run went (`navchain sim`, see
    /// [`crate::chain_stream`]): [`crate::output::write_all`] finishes it in place of writing
    /// the chain again. `None` otherwise.
    pub chain_stream: Option<crate::chain_stream::ChainStream>,
}

/// Run a scenario with hooks, reporting progress, on the team's engines in this process.
pub fn run(
    scenario: &Scenario,
    source: &ScenarioSource,
    seed: u64,
    hooks: &mut [&mut dyn LoopHook],
    progress: &mut dyn FnMut(Progress),
) -> Result<RunResult, SimError> {
    run_with(
        scenario,
        source,
        seed,
        &mut |team, world| Ok(Box::new(LedgerHost::new(scenario, team, world, seed)?)),
        hooks,
        progress,
    )
}

/// [`run`] with chain.jsonl written while it goes: the in-process ledger hands `stream` each
/// block as it becomes final, and the result carries the stream for
/// [`crate::output::write_all`] to finish (see [`crate::chain_stream`]).
pub fn run_streaming_chain(
    scenario: &Scenario,
    source: &ScenarioSource,
    seed: u64,
    stream: &crate::chain_stream::ChainStream,
    hooks: &mut [&mut dyn LoopHook],
    progress: &mut dyn FnMut(Progress),
) -> Result<RunResult, SimError> {
    let mut result = run_with(
        scenario,
        source,
        seed,
        &mut |team, world| {
            let mut host = LedgerHost::new(scenario, team, world, seed)?;
            host.stream_chain(stream.clone());
            Ok(Box::new(host))
        },
        hooks,
        progress,
    )?;
    result.chain_stream = Some(stream.clone());
    Ok(result)
}

/// Makes the ledger a run drives, from the team and the world.
pub type LedgerMaker<'a> =
    dyn FnMut(&Team, &SimWorld) -> Result<Box<dyn TeamLedger>, SimError> + 'a;

/// Run a scenario with hooks on the ledger `make_ledger` builds (in process, or a team of
/// real nodes), reporting progress. The scenario's `[navigation]` tasks run as one more hook.
pub fn run_with(
    scenario: &Scenario,
    source: &ScenarioSource,
    seed: u64,
    make_ledger: &mut LedgerMaker<'_>,
    hooks: &mut [&mut dyn LoopHook],
    progress: &mut dyn FnMut(Progress),
) -> Result<RunResult, SimError> {
    let mut navigation = (scenario.navigation.tasks_per_loop > 0)
        .then(|| NavHook::new(NavConfig::from_scenario(&scenario.navigation)));
    let mut attacks = crate::attack::AttackHook::from_scenario(scenario);
    let mut hooks: Vec<&mut dyn LoopHook> = hooks.iter_mut().map(|h| &mut **h).collect();
    if let Some(nav) = navigation.as_mut() {
        hooks.push(nav);
    }
    if let Some(attacks) = attacks.as_mut() {
        hooks.push(attacks);
    }
    let started = Instant::now();
    let world = SimWorld::build(scenario, source, seed)?;
    let mut team = Team::new(scenario, &world);
    let events = Events::new(scenario);
    let mut ledger = make_ledger(&team, &world)?;
    let ledger = ledger.as_mut();
    let mut timings = Timings {
        setup: started.elapsed(),
        ..Timings::default()
    };
    let mut meter = BlockMeter::new(ledger);
    let mut loops = Vec::with_capacity(scenario.loops as usize);
    let ticks_per_loop = u64::from(scenario.ticks_per_loop);
    let ticks = scenario.ticks();
    for loop_index in 0..scenario.loops {
        let tick0 = u64::from(loop_index) * ticks_per_loop;
        team.pick_waypoints(seed, loop_index);

        let clock = Instant::now();
        let cap = |rows: &mut [Vec<recognition::Drawn>]| events.cap_qualities(loop_index, rows);
        let view = recognition::observe(scenario, &world, &team, cap, seed, loop_index);
        let positions = team.positions();
        timings.recognition += clock.elapsed();

        let clock = Instant::now();
        let pairs = shared_pairs(&view.claimed, 1);
        let (common_min, common_max) = common_range(team.len(), &pairs);
        timings.scoring += clock.elapsed();

        let clock = Instant::now();
        for hook in hooks.iter_mut() {
            let mut ctx = LoopContext {
                scenario,
                seed,
                loop_index,
                tick: tick0,
                world: &world,
                team: &mut team,
                view: &view,
                ledger: &mut *ledger,
            };
            hook.on_loop(&mut ctx)?;
        }
        timings.hooks += clock.elapsed();

        let active: Vec<bool> = team
            .robots
            .iter()
            .map(|r| r.behaviour != Some(Behaviour::Silent) && !events.offline(loop_index, r.id))
            .collect();
        let clock = Instant::now();
        let observes = ledger.submit_observes(
            tick0,
            view.claimed
                .iter()
                .zip(&positions)
                .enumerate()
                .filter(|(robot, _)| active.get(*robot).copied().unwrap_or(false))
                .map(|(robot, (claim, at))| (robot as u32, claim.clone(), *at))
                .collect(),
        );
        timings.ledger += clock.elapsed();

        let mut assists = 0;
        for step in 0..ticks_per_loop {
            let tick = tick0 + step;
            if step == 1 || ticks_per_loop == 1 {
                let clock = Instant::now();
                assists = submit_assists(
                    &mut *ledger,
                    &pairs,
                    &active,
                    scenario.ledger.assist_common_min,
                    tick,
                );
                timings.ledger += clock.elapsed();
            }
            let clock = Instant::now();
            ledger.run_until(tick)?;
            timings.ledger += clock.elapsed();
            let clock = Instant::now();
            meter.measure(&mut *ledger, tick, &mut timings)?;
            timings.scoring += clock.elapsed();
            team.step();
            let clock = Instant::now();
            for hook in hooks.iter_mut() {
                let mut ctx = LoopContext {
                    scenario,
                    seed,
                    loop_index,
                    tick,
                    world: &world,
                    team: &mut team,
                    view: &view,
                    ledger: &mut *ledger,
                };
                hook.on_tick(&mut ctx)?;
            }
            timings.hooks += clock.elapsed();
            progress(Progress {
                tick: tick + 1,
                ticks,
                loop_index,
                blocks: meter.records.len() as u64,
            });
        }
        loops.push(LoopRecord {
            loop_index,
            tick: tick0,
            positions,
            claimed: view.claimed.clone(),
            pairs,
            common_min,
            common_max,
            observes,
            assists,
        });
        drop(view);
    }
    let mut tick = ticks;
    let drain_end = ticks + drain_ticks(scenario);
    while ledger.pending() > 0 && tick < drain_end {
        let clock = Instant::now();
        ledger.run_until(tick)?;
        timings.ledger += clock.elapsed();
        meter.measure(&mut *ledger, tick, &mut timings)?;
        tick += 1;
    }
    // Submitting timed as ledger work above included the signing; count that apart.
    timings.signing = ledger.signing_time();
    timings.ledger = timings.ledger.saturating_sub(timings.signing);
    let hook_reports = hooks
        .iter()
        .filter_map(|hook| hook.report().map(|value| (hook.name().to_string(), value)))
        .collect();
    let ledger = ledger.finish()?;
    Ok(RunResult {
        scenario: scenario.clone(),
        source: source.clone(),
        seed,
        world,
        team,
        loops,
        blocks: meter.records,
        ledger,
        end_tick: tick,
        timings,
        hook_reports,
        baseline_navigability: Vec::new(),
        chain_stream: None,
    })
}

/// Two `Assist`s per pair that shares enough landmarks, one in each direction: the pair
/// exchanges its views of the common landmarks, and alpha is directional (`alpha(helped,
/// helper)`), so each robot records that it relied on the other. Returns how many were sent.
fn submit_assists(
    ledger: &mut dyn TeamLedger,
    pairs: &[SharedPair],
    active: &[bool],
    min_common: u32,
    tick: u64,
) -> u32 {
    let is_active = |robot: u32| active.get(robot as usize).copied().unwrap_or(false);
    let assists = pairs
        .iter()
        .filter(|pair| {
            is_active(pair.a)
                && is_active(pair.b)
                && pair.landmarks.len() as u32 >= min_common.max(1)
        })
        .flat_map(|pair| {
            [
                (pair.b, pair.a, pair.landmarks.clone()),
                (pair.a, pair.b, pair.landmarks.clone()),
            ]
        })
        .collect();
    ledger.submit_assists(tick, assists)
}

/// Pairs (a < b) that claim at least `min_common` (>= 1) common landmarks, by an inverted index
/// landmark -> robots; sorted by (a, b), landmarks sorted.
pub fn shared_pairs(claimed: &[Vec<Recognition>], min_common: u32) -> Vec<SharedPair> {
    use rayon::prelude::*;
    // Each landmark's sightings in robot order (a robot listed once per time its row names the
    // landmark), as one list cut by landmark; and where each row entry sits in its landmark's.
    let landmarks = claimed
        .iter()
        .flatten()
        .map(|r| r.landmark.0 as usize + 1)
        .max()
        .unwrap_or(0);
    let mut start = vec![0usize; landmarks + 1];
    for r in claimed.iter().flatten() {
        if let Some(count) = start.get_mut(r.landmark.0 as usize + 1) {
            *count += 1;
        }
    }
    for l in 1..start.len() {
        start[l] += start[l - 1];
    }
    let mut fill = start.clone();
    let mut sighted = vec![0u32; start.last().copied().unwrap_or(0)];
    let places: Vec<Vec<usize>> = claimed
        .iter()
        .enumerate()
        .map(|(robot, row)| {
            row.iter()
                .filter_map(|r| {
                    let at = fill.get_mut(r.landmark.0 as usize)?;
                    let place = *at;
                    *at += 1;
                    *sighted.get_mut(place)? = robot as u32;
                    Some(place)
                })
                .collect()
        })
        .collect();
    // Robot a's pairs: the robots after each of its sightings, per landmark; by (b, landmark),
    // the order of a walk of every landmark in order. Robots are independent, so in parallel,
    // concatenated in robot order.
    let min = min_common.max(1) as usize;
    let per_robot: Vec<Vec<SharedPair>> = (0..claimed.len())
        .into_par_iter()
        .map(|a| {
            let (Some(row), Some(places)) = (claimed.get(a), places.get(a)) else {
                return Vec::new();
            };
            let mut others: Vec<(u32, u32)> = Vec::new();
            for (r, &place) in row.iter().zip(places) {
                let landmark = r.landmark.0;
                let end = start.get(landmark as usize + 1).copied().unwrap_or(place);
                let after = sighted.get(place + 1..end).unwrap_or(&[]);
                others.extend(after.iter().map(|&b| (b, landmark)));
            }
            others.sort_unstable();
            others
                .chunk_by(|x, y| x.0 == y.0)
                .filter(|group| group.len() >= min)
                .map(|group| SharedPair {
                    a: a as u32,
                    b: group.first().map_or(0, |g| g.0),
                    landmarks: group.iter().map(|g| g.1).collect(),
                })
                .collect()
        })
        .collect();
    per_robot.into_iter().flatten().collect()
}

/// Fewest and most common landmarks over every pair of `n` robots (pairs not listed share 0).
pub fn common_range(n: usize, pairs: &[SharedPair]) -> (u32, u32) {
    let total_pairs = n * n.saturating_sub(1) / 2;
    let max = pairs
        .iter()
        .map(|p| p.landmarks.len() as u32)
        .max()
        .unwrap_or(0);
    let min = if pairs.len() < total_pairs {
        0
    } else {
        pairs
            .iter()
            .map(|p| p.landmarks.len() as u32)
            .min()
            .unwrap_or(0)
    };
    (min, max)
}

/// Turns newly final blocks into [`BlockRecord`]s, with the state after each block.
struct BlockMeter {
    records: Vec<BlockRecord>,
    /// The state after the last measured block, for when several blocks become final at once.
    last_state: State,
}

impl BlockMeter {
    fn new(ledger: &dyn TeamLedger) -> BlockMeter {
        BlockMeter {
            records: Vec::new(),
            last_state: ledger.state().clone(),
        }
    }

    fn measure(
        &mut self,
        ledger: &mut dyn TeamLedger,
        tick: u64,
        timings: &mut Timings,
    ) -> Result<(), SimError> {
        let fresh = ledger.new_blocks();
        let Some((last, earlier)) = fresh.split_last() else {
            return Ok(());
        };
        let stats: BTreeMap<u64, (u32, u64)> = ledger
            .final_stats()
            .into_iter()
            .map(|s: FinalStat| (s.height, (s.round, s.final_tick)))
            .collect();
        let offset = ledger.tick_offset();
        let mut state = self.last_state.clone();
        for certified in earlier {
            // Rare: two blocks final within one tick. Replay the earlier one on a copy to
            // measure the state right after it.
            let clock = Instant::now();
            state
                .apply_block(&certified.block())
                .map_err(|error| SimError::Ledger {
                    context: format!("replaying block {}", certified.block.height()),
                    reason: error.to_string(),
                })?;
            timings.ledger += clock.elapsed();
            self.records
                .push(record(certified, &state, &stats, tick, offset));
        }
        let state = ledger.state();
        self.records.push(record(last, state, &stats, tick, offset));
        self.last_state = state.clone();
        Ok(())
    }
}

fn record(
    certified: &CertifiedBlock,
    state: &State,
    stats: &BTreeMap<u64, (u32, u64)>,
    tick: u64,
    tick_offset: u64,
) -> BlockRecord {
    let block = &certified.block;
    let header = &block.header;
    let count = |kind: TxKind| block.txs.iter().filter(|tx| tx.tx.kind() == kind).count() as u32;
    let navigability = state.navigability();
    let n = navigability.len() as f64;
    let pairs = n * (n - 1.0);
    let navigability_mean = if pairs > 0.0 {
        navigability.iter().sum::<f64>() / pairs
    } else {
        0.0
    };
    let stakes = (0..state.robot_count())
        .map(|robot| state.stake_of(navchain_core::RobotId(robot)).to_f64())
        .collect();
    let (round, final_tick) = stats
        .get(&header.height)
        .copied()
        .unwrap_or((certified.certificate.round, tick));
    BlockRecord {
        height: header.height,
        hash: block.hash().to_hex(),
        proposer: header.proposer.0,
        round,
        tick: header.timestamp.saturating_sub(tick_offset),
        final_tick,
        txs: block.txs.len() as u32,
        observe: count(TxKind::Observe),
        assist: count(TxKind::Assist),
        nav_outcome: count(TxKind::NavOutcome),
        evidence: count(TxKind::Evidence),
        navigability_mean,
        stakes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Shared pairs come from an inverted index and match a direct intersection of the rows.
    #[test]
    fn shared_pairs_match_intersection() {
        let row = |landmarks: &[u32]| -> Vec<Recognition> {
            landmarks
                .iter()
                .map(|&l| {
                    Recognition::new(navchain_core::LandmarkId(l), navchain_core::Quality(5000))
                })
                .collect()
        };
        let claimed = vec![row(&[1, 2, 3]), row(&[2, 3]), row(&[9]), row(&[1, 3])];
        let pairs = shared_pairs(&claimed, 1);
        for a in 0..claimed.len() {
            for b in a + 1..claimed.len() {
                let direct = recognition::common(&claimed[a], &claimed[b]);
                let found = pairs.iter().find(|p| p.a == a as u32 && p.b == b as u32);
                match found {
                    Some(p) => assert_eq!(p.landmarks, direct),
                    None => assert!(direct.is_empty()),
                }
            }
        }
        assert_eq!(common_range(4, &pairs), (0, 2));
        assert_eq!(shared_pairs(&claimed, 2).len(), 2);
    }

    /// Every pair of robots and its landmarks, by a walk of every landmark in order through a
    /// map of pairs: the plain form `shared_pairs` must equal.
    fn pairs_by_map(claimed: &[Vec<Recognition>], min_common: u32) -> Vec<SharedPair> {
        let mut by_landmark: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        for (robot, row) in claimed.iter().enumerate() {
            for r in row {
                by_landmark
                    .entry(r.landmark.0)
                    .or_default()
                    .push(robot as u32);
            }
        }
        let mut pairs: BTreeMap<(u32, u32), Vec<u32>> = BTreeMap::new();
        for (landmark, robots) in &by_landmark {
            for (i, &a) in robots.iter().enumerate() {
                for &b in &robots[i + 1..] {
                    pairs.entry((a, b)).or_default().push(*landmark);
                }
            }
        }
        pairs
            .into_iter()
            .filter(|(_, landmarks)| landmarks.len() as u32 >= min_common.max(1))
            .map(|((a, b), landmarks)| SharedPair { a, b, landmarks })
            .collect()
    }

    // On random rows (unsorted, with repeats, empty ones), at every threshold.
    #[test]
    fn shared_pairs_equal_a_walk_of_every_landmark() {
        use rand::RngCore;
        let mut rng = crate::rng::stream(7, crate::rng::Purpose::World, 0, 0);
        for case in 0..200u64 {
            let robots = 1 + (rng.next_u64() % 40) as usize;
            let landmarks = 1 + rng.next_u64() % 30;
            let claimed: Vec<Vec<Recognition>> = (0..robots)
                .map(|_| {
                    let len = rng.next_u64() % 8;
                    (0..len)
                        .map(|_| {
                            let l = navchain_core::LandmarkId((rng.next_u64() % landmarks) as u32);
                            Recognition::new(l, navchain_core::Quality(5000))
                        })
                        .collect()
                })
                .collect();
            for min in 0..4 {
                let fast = shared_pairs(&claimed, min);
                let plain = pairs_by_map(&claimed, min);
                assert_eq!(fast.len(), plain.len(), "case {case}, min {min}");
                for (f, p) in fast.iter().zip(&plain) {
                    assert_eq!(
                        (f.a, f.b, &f.landmarks),
                        (p.a, p.b, &p.landmarks),
                        "case {case}"
                    );
                }
            }
        }
    }
}
