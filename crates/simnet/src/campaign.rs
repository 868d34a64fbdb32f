//! Seeded fault campaigns: one seed picks a team, Byzantine behaviours (stake below 1/3),
//! network faults, a partition that heals, and crash-restarts of honest nodes (several at once,
//! so that the rest may hold less than 2/3 of the stake for a while), runs it on the simulated
//! network, and checks the three properties the protocol promises:
//! - safety: no two honest nodes finalize different blocks at one height;
//! - liveness after healing: every honest node finalizes new blocks within a bounded number of
//!   rounds (and ticks) after the last partition heals and the last crashed node is back;
//! - accountability: every equivocation an honest node detects ends as an `Evidence`
//!   transaction in a later block, and the offender's stake is slashed.
//!
//! The tests run many seeds of this; `navchain check` runs longer campaigns.

use std::collections::BTreeMap;

use navchain_core::{Hash, RobotId};
use navchain_ledger::error::Result;
use navchain_ledger::state::State;
use navchain_ledger::tx::{Observe, Transaction, TxBody, TxKind};

use crate::mocks;
use crate::net::{NetConfig, Partition, Simnet, team_setup};
use crate::rng::SplitMix64;

/// Rounds within which a height must finalize once the network has healed (checked on the first
/// height every honest node finalizes after the heal).
pub const ROUNDS_AFTER_HEAL_MAX: u32 = 12;
/// Ticks within which every honest node must finalize a new height once the network healed.
pub const TICKS_AFTER_HEAL_MAX: u64 = 600;
/// Ticks a run may take to include the evidence it found.
pub const EVIDENCE_TICKS: u64 = 600;
/// Ticks a run goes on after the last equivocation any node sent, so that its halves reach the
/// honest nodes (latency at most 3 ticks) before the run can end: an equivocation sent in the
/// run's last tick was never seen, so never detected (lossless campaign, seed 127 once the
/// leader draws moved).
pub const EQUIVOCATION_SETTLE_TICKS: u64 = 10;
/// Most crash waves one seed draws.
pub const CRASH_WAVES_MAX: u64 = 3;
/// Latest tick a crash wave starts at.
pub const CRASH_TICK_MAX: u64 = 80;
/// Longest a crashed node stays down, in ticks.
pub const DOWN_TICKS_MAX: u64 = 40;

/// Nodes that crash together at `at_tick` and come back at `restart_tick`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CrashWave {
    pub at_tick: u64,
    pub restart_tick: u64,
    pub nodes: Vec<usize>,
}

/// What a campaign may vary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CampaignConfig {
    pub nodes_min: usize,
    pub nodes_max: usize,
    /// Highest message loss drawn, per million.
    pub loss_ppm_max: u32,
    /// Heights every honest node must finalize.
    pub heights: u64,
    /// Draw Byzantine nodes (stake below 1/3).
    pub byzantine: bool,
    /// Draw a partition that heals.
    pub partitions: bool,
    /// Round-trip messages through their wire bytes.
    pub encode_messages: bool,
    /// Draw crash-restarts of honest nodes (see [`CrashWave`]).
    pub restarts: bool,
}

impl Default for CampaignConfig {
    fn default() -> Self {
        CampaignConfig {
            nodes_min: 4,
            nodes_max: 40,
            loss_ppm_max: 300_000,
            heights: 3,
            byzantine: true,
            partitions: true,
            encode_messages: false,
            restarts: true,
        }
    }
}

/// The outcome of one seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedReport {
    pub seed: u64,
    pub nodes: usize,
    pub byzantine: Vec<(usize, &'static str)>,
    pub loss_ppm: u32,
    /// The tick after the last partition healed and the last crashed node restarted.
    pub healed_at: u64,
    pub crashes: Vec<CrashWave>,
    /// Crash-restarts run (one per node per wave).
    pub restarts: u64,
    pub ticks: u64,
    /// Lowest finalized height among honest nodes at the end.
    pub height: u64,
    /// Highest certificate round of any finalized block.
    pub round_max: u32,
    /// Rounds the first height after the heal took: its certificate round, less the highest
    /// round an honest node had reached at that height when the network healed.
    pub rounds_after_heal: Option<u32>,
    pub safety_violations: usize,
    /// Byzantine robots that sent conflicting signed messages (mocks count them).
    pub offenders_equivocated: Vec<RobotId>,
    /// Offenders whose equivocation an honest node detected.
    pub offenders_detected: Vec<RobotId>,
    /// Offenders with an Evidence transaction in the chain and a lower stake than at genesis.
    pub offenders_slashed: Vec<RobotId>,
    /// Replayed transactions that were finalized twice (must be 0).
    pub duplicate_txs: usize,
    /// What went wrong, if anything.
    pub failures: Vec<String>,
}

impl SeedReport {
    pub fn ok(&self) -> bool {
        self.failures.is_empty()
    }
}

/// Runs one seed.
pub fn run_seed(seed: u64, config: &CampaignConfig) -> Result<SeedReport> {
    let mut rng = SplitMix64::new(seed ^ 0x6E61_7663_6861_696E);
    let lo = config.nodes_min.max(1) as u64;
    let hi = config.nodes_max.max(config.nodes_min) as u64;
    let n = rng.range(lo, hi) as usize;
    let stakes: Vec<u64> = (0..n).map(|_| rng.range(1, 10)).collect();
    let total: u64 = stakes.iter().sum();

    // Byzantine nodes, in random order, while their stake stays below 1/3.
    let mut byzantine: Vec<(usize, &'static str)> = Vec::new();
    if config.byzantine {
        let mut order: Vec<usize> = (0..n).collect();
        for i in (1..order.len()).rev() {
            let j = rng.range(0, i as u64) as usize;
            order.swap(i, j);
        }
        let wanted = rng.range(0, (n as u64).div_ceil(3));
        let mut stake = 0u64;
        for index in order {
            if byzantine.len() as u64 >= wanted {
                break;
            }
            if 3 * (stake + stakes[index]) >= total {
                continue;
            }
            stake += stakes[index];
            let names = [mocks::BEHAVIOURS.as_slice(), &["twin"]].concat();
            let name = names[rng.range(0, names.len() as u64 - 1) as usize];
            byzantine.push((index, name));
        }
    }

    let loss_ppm = rng.range(0, u64::from(config.loss_ppm_max)) as u32;
    let latency_max = rng.range(1, 3);
    let mut partitions = Vec::new();
    if config.partitions && rng.range(0, 1) == 1 {
        let from_tick = rng.range(5, 40);
        let until_tick = from_tick + rng.range(10, 80);
        let mut groups = vec![Vec::new(), Vec::new()];
        for index in 0..n {
            groups[rng.range(0, 1) as usize].push(index);
        }
        if groups[1].is_empty()
            && let Some(moved) = groups[0].pop()
        {
            groups[1].push(moved);
        }
        partitions.push(Partition {
            from_tick,
            until_tick,
            groups,
        });
    }
    let net = NetConfig {
        seed,
        latency_ticks_min: 1,
        latency_ticks_max: latency_max,
        loss_ppm,
        duplicate_ppm: rng.range(0, 50_000) as u32,
        partitions,
        encode_messages: config.encode_messages,
        light_followers: true,
    };
    let byzantine_ids: Vec<usize> = byzantine.iter().map(|(i, _)| *i).collect();
    let honest: Vec<usize> = (0..n).filter(|i| !byzantine_ids.contains(i)).collect();
    // Crashes come from their own stream, so that a seed keeps its team and faults whether
    // restarts are drawn or not.
    let crashes = if config.restarts {
        draw_crashes(seed, &honest)
    } else {
        Vec::new()
    };
    let restarted_at = crashes.iter().map(|c| c.restart_tick).max().unwrap_or(0);
    let healed_at = net.healed_at().max(restarted_at);
    let setup = team_setup(&stakes, net);
    let keys = setup.keys.clone();
    let mut simnet = Simnet::new(setup)?;
    let genesis_state = simnet.genesis_state().clone();
    for (index, name) in &byzantine {
        let robot = RobotId(*index as u32);
        let engine = simnet.honest_engine(robot, genesis_state.clone());
        if *name == "twin" {
            simnet.replace_node(*index, Box::new(mocks::Twin::new(engine)));
            let second = simnet.honest_engine(robot, genesis_state.clone());
            simnet.add_node(robot, Box::new(mocks::Twin::new(second)));
        } else if let Some(node) = mocks::by_name(name, engine) {
            simnet.replace_node(*index, node);
        }
    }

    // Run: honest robots submit an Observe now and then; stop once every honest node has the
    // wanted heights, the network has healed, and the evidence found is in the chain.
    let mut nonces: BTreeMap<RobotId, u64> = BTreeMap::new();
    let tick_max = healed_at + TICKS_AFTER_HEAL_MAX + EVIDENCE_TICKS;
    let mut heights_at_heal: Option<u64> = None;
    // The round the team had reached at that height when it healed: rounds spent while nodes
    // were down or cut off are not rounds after the heal.
    let mut round_at_heal = 0u32;
    let mut healed_height_tick: Option<u64> = None;
    let mut evidence_done_at: Option<u64> = None;
    let mut equivocations_sent = 0u64;
    let mut equivocated_at: Option<u64> = None;
    loop {
        let now = simnet.now();
        for wave in &crashes {
            if wave.at_tick == now {
                for node in &wave.nodes {
                    simnet.crash(*node);
                }
            }
            if wave.restart_tick == now {
                for node in &wave.nodes {
                    simnet.restart(*node)?;
                }
            }
        }
        if now % 4 == 0 && !honest.is_empty() {
            let index = honest[rng.range(0, honest.len() as u64 - 1) as usize];
            // A robot whose node is down submits nothing (its nonce waits for it).
            if !simnet.is_down(index) {
                let robot = RobotId(index as u32);
                let nonce = nonces.entry(robot).or_insert(0);
                let body = TxBody::Observe(Observe {
                    robot,
                    tick: now,
                    recognitions: Vec::new(),
                });
                let tx = Transaction {
                    nonce: *nonce,
                    body,
                }
                .sign(&keys[index], None);
                *nonce += 1;
                let tx = simnet.check(tx)?;
                simnet.submit(index, tx);
            }
        }
        simnet.run_until_tick(now + 1);
        let now = simnet.now();
        let min_height = simnet.min_honest_height();
        if now >= healed_at && heights_at_heal.is_none() {
            heights_at_heal = Some(min_height);
            round_at_heal = (0..simnet.node_count())
                .filter(|i| simnet.is_honest(*i))
                .filter_map(|i| simnet.engine(i))
                .filter(|e| e.height() == min_height + 1)
                .map(|e| e.round())
                .max()
                .unwrap_or(0);
        }
        if let Some(at_heal) = heights_at_heal
            && healed_height_tick.is_none()
            && min_height > at_heal
        {
            healed_height_tick = Some(now);
        }
        let sent: u64 = (0..simnet.node_count())
            .map(|i| simnet.equivocations_sent(i))
            .sum();
        if sent != equivocations_sent {
            equivocations_sent = sent;
            equivocated_at = Some(now);
        }
        let settled = equivocated_at.is_none_or(|at| now >= at + EQUIVOCATION_SETTLE_TICKS);
        let detected = offenders_detected(&simnet);
        let slashed = offenders_slashed(&simnet, &genesis_state);
        if evidence_done_at.is_none() && detected.iter().all(|o| slashed.contains(o)) {
            evidence_done_at = Some(now);
        } else if !detected.iter().all(|o| slashed.contains(o)) {
            evidence_done_at = None;
        }
        let done = min_height >= config.heights
            && healed_height_tick.is_some()
            && evidence_done_at.is_some()
            && settled;
        if done || now >= tick_max {
            break;
        }
    }

    let stats = simnet.block_stats();
    let round_max = stats.iter().map(|s| s.round).max().unwrap_or(0);
    let rounds_after_heal = heights_at_heal
        .and_then(|h| stats.iter().find(|s| s.height == h + 1))
        .map(|s| s.round.saturating_sub(round_at_heal));
    let offenders_detected = offenders_detected(&simnet);
    let offenders_slashed = offenders_slashed(&simnet, &genesis_state);
    let mut offenders_equivocated: Vec<RobotId> = (0..simnet.node_count())
        .filter(|i| simnet.equivocations_sent(*i) > 0)
        .filter_map(|i| simnet.robot_of(i))
        .collect();
    offenders_equivocated.dedup();
    let duplicate_txs = duplicate_txs(&simnet);
    let height = simnet.min_honest_height();
    let mut failures = Vec::new();
    if !simnet.safety_violations().is_empty() {
        failures.push(format!("safety: {:?}", simnet.safety_violations()));
    }
    if height < config.heights {
        failures.push(format!(
            "liveness: honest nodes reached height {height} of {}",
            config.heights
        ));
    }
    match (healed_height_tick, rounds_after_heal) {
        (None, _) => failures.push(format!(
            "liveness: no new height within {TICKS_AFTER_HEAL_MAX} ticks after the heal at {healed_at}"
        )),
        (Some(tick), _) if tick > healed_at + TICKS_AFTER_HEAL_MAX => failures.push(format!(
            "liveness: first height after the heal at tick {tick}, heal at {healed_at}"
        )),
        (_, Some(rounds)) if rounds > ROUNDS_AFTER_HEAL_MAX => failures.push(format!(
            "liveness: the first height after the heal took {rounds} rounds (bound {ROUNDS_AFTER_HEAL_MAX})"
        )),
        _ => {}
    }
    for offender in &offenders_detected {
        if !offenders_slashed.contains(offender) {
            failures.push(format!(
                "accountability: equivocation of robot {offender} not slashed"
            ));
        }
    }
    if duplicate_txs > 0 {
        failures.push(format!(
            "replay: {duplicate_txs} transactions finalized twice"
        ));
    }
    Ok(SeedReport {
        seed,
        nodes: n,
        byzantine,
        loss_ppm,
        healed_at,
        restarts: simnet.restarts(),
        crashes,
        ticks: simnet.now(),
        height,
        round_max,
        rounds_after_heal,
        safety_violations: simnet.safety_violations().len(),
        offenders_equivocated,
        offenders_detected,
        offenders_slashed,
        duplicate_txs,
        failures,
    })
}

/// Up to [`CRASH_WAVES_MAX`] waves, each crashing one to half of the honest nodes (more than a
/// third of the stake may go down: the chain must stop, then go on once they are back).
fn draw_crashes(seed: u64, honest: &[usize]) -> Vec<CrashWave> {
    let mut rng = SplitMix64::new(seed ^ 0x6372_6173_6872_6573);
    let waves = rng.range(0, CRASH_WAVES_MAX);
    let mut out = Vec::new();
    for _ in 0..waves {
        if honest.is_empty() {
            break;
        }
        let at_tick = rng.range(5, CRASH_TICK_MAX);
        let restart_tick = at_tick + rng.range(1, DOWN_TICKS_MAX);
        let count = rng.range(1, (honest.len() as u64 / 2).max(1)) as usize;
        let mut pool = honest.to_vec();
        let mut nodes = Vec::with_capacity(count);
        for _ in 0..count {
            let pick = rng.range(0, pool.len() as u64 - 1) as usize;
            nodes.push(pool.swap_remove(pick));
        }
        nodes.sort_unstable();
        out.push(CrashWave {
            at_tick,
            restart_tick,
            nodes,
        });
    }
    out
}

/// Robots whose equivocation an honest node reported.
fn offenders_detected(simnet: &Simnet) -> Vec<RobotId> {
    let mut out: Vec<RobotId> = simnet
        .evidence_found()
        .iter()
        .filter(|(index, _)| simnet.is_honest(*index))
        .map(|(_, e)| e.offender())
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Robots with an Evidence transaction against them in the follower chain and a stake below
/// their genesis stake.
fn offenders_slashed(simnet: &Simnet, genesis: &State) -> Vec<RobotId> {
    let state = simnet.follower_state();
    let mut out: Vec<RobotId> = simnet
        .follower_chain()
        .iter()
        .flat_map(|c| c.block.txs.iter())
        .filter_map(|tx| match &tx.tx.body {
            TxBody::Evidence(e) if tx.tx.kind() == TxKind::Evidence => {
                Some(e.equivocation.offender())
            }
            _ => None,
        })
        .filter(|offender| state.stake_of(*offender) < genesis.stake_of(*offender))
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Transactions that appear more than once in the finalized chain.
fn duplicate_txs(simnet: &Simnet) -> usize {
    let mut seen: BTreeMap<Hash, usize> = BTreeMap::new();
    for certified in simnet.follower_chain() {
        for tx in &certified.block.txs {
            *seen.entry(tx.id()).or_insert(0) += 1;
        }
    }
    seen.values().filter(|count| **count > 1).count()
}

/// A summary of many seeds.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CampaignSummary {
    pub seeds: u64,
    pub failed: Vec<u64>,
    pub safety_violations: usize,
    pub heights: u64,
    pub round_max: u32,
    pub rounds_after_heal_max: u32,
    pub offenders_equivocated: usize,
    /// Offenders that sent conflicting messages no honest node detected.
    pub offenders_undetected: usize,
    pub offenders_detected: usize,
    pub offenders_slashed: usize,
    pub byzantine_nodes: usize,
    /// Crash-restarts run over all seeds.
    pub restarts: u64,
}

impl CampaignSummary {
    pub fn add(&mut self, report: &SeedReport) {
        self.seeds += 1;
        if !report.ok() {
            self.failed.push(report.seed);
        }
        self.safety_violations += report.safety_violations;
        self.heights += report.height;
        self.round_max = self.round_max.max(report.round_max);
        self.rounds_after_heal_max = self
            .rounds_after_heal_max
            .max(report.rounds_after_heal.unwrap_or(0));
        self.offenders_equivocated += report.offenders_equivocated.len();
        self.offenders_undetected += report
            .offenders_equivocated
            .iter()
            .filter(|o| !report.offenders_detected.contains(o))
            .count();
        self.offenders_detected += report.offenders_detected.len();
        self.offenders_slashed += report.offenders_slashed.len();
        self.byzantine_nodes += report.byzantine.len();
        self.restarts += report.restarts;
    }
}
