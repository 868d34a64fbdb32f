//! The load test of `navchain testnet --nodes N`: run the team, feed it, disturb it (kills,
//! network faults), stop it, and measure it from the stores and the node logs (testnet.json).
//!
//! The run, in order:
//! 1. the signer draws, signs and encodes the run's transactions ahead of the clock
//!    ([`super::signer`]);
//! 2. the fault proxies bind (with `--faults`), the nodes start, the feeder waits until every
//!    node is online, and the follower starts reading the chain ([`super::follow`]);
//! 3. every `SLOT_MS` the feeder publishes what the rate makes due, sends again what the book says
//!    is due ([`super::book`]), takes in the followed blocks, kills and restarts nodes on
//!    schedule, and samples every node's memory each second; the fault driver runs the fault
//!    schedule on its own task ([`super::faultnet`]);
//! 4. after `--duration` every fault is healed and the drain begins: the nodes keep running and
//!    the feeder keeps sending again what is not final, until the followed chain holds every
//!    accepted transaction or `DRAIN_MS_MAX` has passed, then `DRAIN_MS` more;
//! 5. every node is stopped with SIGTERM, every store is read, and the report is counted.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use navchain_consensus::TxBatch;
use navchain_core::Hash;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::tx::TxBody;
use navchain_net::{NetConfig, Transport};
use navchain_store::Store;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::book::{Book, Histogram, Tally};
use super::faultnet::{self, Episode, FaultKind, FaultNet, Op};
use super::follow::{ApiTarget, Follower};
use super::process::{NodeProcess, Reports, park_if_stopping, spawn_node};
use super::refusals::{self, Heard, RefusalReport};
use super::signer::Signer;
use super::world::World;
use super::{Layout, Links, wait_online};
use crate::chain;
use crate::error::NodeError;
use crate::files::{self, TeamGenesis};
use crate::log::{FinalizedLine, unix_ms};

/// Feeder time slot: transactions are sent in bursts of `rate * SLOT_MS / 1000`.
pub const SLOT_MS: u64 = 10;
/// After feeding, the nodes run at least this long, to finalize what is in flight.
pub const DRAIN_MS: u64 = 2_000;
/// Longest wait after feeding for every accepted transaction to be seen final.
pub const DRAIN_MS_MAX: u64 = 60_000;
/// How often the feeder looks for transactions to send again.
pub const RESUBMIT_CHECK_MS: u64 = 500;
/// What the feeder sends again per second at most, as a share of the offered rate, percent
/// (a node verifies every signature it gets, resubmitted or not).
pub const RESUBMIT_SHARE_PERCENT: u64 = 50;
/// ...and at least this many per check, whatever the rate.
pub const RESUBMIT_PER_CHECK_MIN: usize = 200;
/// After each heal (a fault's end, a node restarted) every node must finalize a block above the
/// highest height at the heal within this many milliseconds, or the run fails.
pub const HEAL_FINALIZE_MS_BOUND: u64 = 15_000;
/// A quorumless partition's first this many milliseconds may still finalize what was in flight.
pub const PARTITION_GRACE_MS: u64 = 500;
/// How often each node's resident memory is sampled.
pub const RSS_SAMPLE_MS: u64 = 1_000;
/// Most points of each node's memory series in testnet.json (the samples are thinned evenly).
pub const RSS_SERIES_POINTS_MAX: usize = 240;

/// What to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub exe: PathBuf,
    pub duration: Duration,
    pub rate_tx_per_s: u64,
    /// SIGKILL and restart one node every this long (jittered by up to half).
    pub kill_every: Option<Duration>,
    /// Kill this node every time instead of a random one.
    pub kill_node: Option<usize>,
    /// SIGKILL every node at once, and restart them all, every this long.
    pub kill_all_every: Option<Duration>,
    /// Network faults between the nodes (needs a layout set up with `Links::Proxied`).
    pub faults: Vec<FaultKind>,
    pub seed: u64,
    /// Most transactions the feeder puts in one message (1..=`TX_BATCH_TXS_MAX`; 1 sends each
    /// alone, as kind 6).
    pub tx_batch_max: usize,
}

/// The feeder's default `tx_batch_max`: a whole slot's transactions in one message up to a
/// batch's bound.
pub const TX_BATCH_DEFAULT: usize = navchain_consensus::messages::TX_BATCH_TXS_MAX as usize;

/// One heal and how long the team took to finalize after it.
#[derive(Debug, Clone, Serialize)]
pub struct Heal {
    /// A fault kind, `kill` (one node SIGKILLed and restarted) or `kill_all`.
    pub kind: String,
    /// From and to, milliseconds after the start of feeding (a kill's are the same).
    pub start_ms: u64,
    pub end_ms: u64,
    pub detail: String,
    /// The highest height any node had finalized at the heal.
    pub height_at_heal: u64,
    /// From the heal until the first node, and until every node, finalized a higher block.
    pub finalize_any_ms: Option<u64>,
    pub finalize_all_ms: Option<u64>,
    /// Heights first finalized during the fault (after `PARTITION_GRACE_MS`).
    pub blocks_during: u64,
    /// For a partition: whether one side held more than 2/3 of the stake.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quorum_side: Option<bool>,
}

/// One node's resident memory over the run, KiB.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Rss {
    pub first: u64,
    pub min: u64,
    pub median: u64,
    pub max: u64,
    pub last: u64,
}

/// The measured outcome, as written to `testnet.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub nodes: usize,
    pub robots: usize,
    pub finalized_height: Vec<u64>,
    pub chains_agree: bool,
    pub tx_per_s: f64,
    pub finality_ms_p50: Option<u64>,
    pub finality_ms_p99: Option<u64>,
    /// Where finality went (`None` without a chain).
    pub finality_breakdown: Option<FinalityBreakdown>,
    pub duration_s: f64,
    pub rate_tx_per_s: u64,
    /// Most transactions per message the feeder sent (`--tx-batch`).
    pub tx_batch_max: usize,
    /// Every transaction published (the same as `txs_accepted`; kept for older readers).
    pub txs_submitted: u64,
    /// Transactions in the longest chain.
    pub txs_committed: u64,
    pub blocks: u64,
    pub kills: u64,
    pub kills_all: u64,
    pub clean_stops: usize,
    pub faults: Vec<FaultKind>,
    pub txs_accepted: u64,
    pub txs_final: u64,
    pub txs_final_twice: u64,
    pub txs_lost: u64,
    pub txs_resubmitted: u64,
    /// Held back at least once because the followed chain was more than `NONCE_AHEAD_MAX`
    /// behind their nonce (a node would refuse them), and sent once it caught up.
    pub txs_held: u64,
    /// Still held at the end: never sent (a chain that stopped for good).
    pub txs_unsent: u64,
    /// The chain applied an author's nonce above the next one (must be 0).
    pub txs_out_of_order: u64,
    /// Signed too late for their slot (the signer fell behind the rate).
    pub txs_signed_late: u64,
    /// From the end of feeding until every accepted transaction was seen final.
    pub drain_ms: u64,
    pub heals: Vec<Heal>,
    pub heal_finalize_ms_max: Option<u64>,
    pub heal_finalize_ms_bound: u64,
    /// Nodes that exited without being told to (their `r<i>.err` says why).
    pub node_exits: u64,
    pub rss_kb: Vec<Rss>,
    /// Per node, `[seconds after the start of feeding, KiB]`, at most `RSS_SERIES_POINTS_MAX`.
    pub rss_kb_series: Vec<Vec<[u64; 2]>>,
    /// The transactions the nodes refused, as the feeder heard them on its `refused` channel
    /// and as the nodes counted them.
    pub refusals: RefusalReport,
    /// Why the run failed; empty when it passed.
    pub failures: Vec<String>,
}

/// A kill the run made, for its heal record.
struct Kill {
    all: bool,
    node: usize,
    at_ms: u64,
}

/// Everything a running load test holds.
struct Running<'a> {
    layout: &'a Layout,
    options: &'a RunOptions,
    runtime: tokio::runtime::Runtime,
    /// The feeder's session (taken when the run stops).
    transport: Option<Transport>,
    /// The refusals the feeder heard.
    heard: Arc<Mutex<Heard>>,
    reports: Reports,
    processes: Vec<Option<NodeProcess>>,
    book: Book,
    follower: Follower,
    rss: Vec<Vec<[u64; 2]>>,
    kills: Vec<Kill>,
    kill_rng: ChaCha8Rng,
    node_exits: u64,
    /// Unix ms and `Instant` of the start of feeding.
    start_ms: u64,
    start: Instant,
    /// The team's genesis hash, for the envelopes of batches.
    team_hash: Hash,
}

/// Runs the testnet laid out in `layout` and measures it.
pub fn run(layout: &Layout, options: &RunOptions) -> Result<Report, NodeError> {
    let team = TeamGenesis::read(&layout.genesis)?;
    let keys: Vec<Keypair> = layout
        .keys
        .iter()
        .map(|k| files::read_key_file(k))
        .collect::<Result<_, _>>()?;
    let robots = keys.len();
    let nodes = layout.configs.len();
    if !options.faults.is_empty() && layout.links() != Links::Proxied {
        return Err(NodeError::Runtime(
            "faults need a testnet set up with proxied links".into(),
        ));
    }
    let total =
        u64::try_from(u128::from(options.rate_tx_per_s) * options.duration.as_millis() / 1000)
            .unwrap_or(u64::MAX)
            .min(super::FEED_TXS_MAX);
    let world = World::new(options.seed, keys, team.genesis.landmark_count);
    let signer = Signer::start(world, total, options.rate_tx_per_s);
    signer.wait_presigned();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))?;
    let faultnet = match options.faults.is_empty() {
        true => None,
        false => Some(Arc::new(runtime.block_on(FaultNet::start(
            nodes,
            &layout.proxies,
            &layout.listen_ports,
        ))?)),
    };
    let reports: Reports = Arc::new(Mutex::new(vec![BTreeMap::new(); nodes]));
    let mut processes = Vec::with_capacity(nodes);
    for i in 0..nodes {
        park_if_stopping();
        processes.push(Some(spawn_node(
            &options.exe,
            i,
            &layout.configs[i],
            &layout.logs[i],
            &reports,
        )?));
    }
    let mut feeder_config = NetConfig::new(&team.team, "feeder").connect(layout.endpoints.clone());
    // The feeder reaches every node straight; it must not tell them each other's real ports.
    feeder_config.gossip_scouting = layout.links() == Links::Direct;
    let transport = runtime.block_on(Transport::open(feeder_config))?;
    let heard = Arc::new(Mutex::new(Heard::default()));
    let refused_in = runtime.block_on(transport.subscribe_refusals())?;
    runtime.spawn(refusals::listen(refused_in, Arc::clone(&heard)));
    runtime.block_on(wait_online(&transport, nodes));
    let targets = layout
        .nodes
        .iter()
        .zip(&layout.api_endpoints)
        .map(|(&robot, endpoint)| ApiTarget {
            endpoint: endpoint.clone(),
            robot: TeamGenesis::robot_name(navchain_core::RobotId(robot as u32)),
        })
        .collect();
    let follower = Follower::start(&runtime, team.team.clone(), targets);
    let mut running = Running {
        layout,
        options,
        runtime,
        transport: Some(transport),
        heard,
        reports,
        processes,
        book: Book::new(robots),
        follower,
        rss: vec![Vec::new(); nodes],
        kills: Vec::new(),
        kill_rng: ChaCha8Rng::seed_from_u64(options.seed ^ 0x6b696c6c),
        node_exits: 0,
        start_ms: unix_ms(),
        start: Instant::now(),
        team_hash: team.hash(),
    };
    let schedule = faultnet::schedule(
        &options.faults,
        nodes,
        options.duration.as_millis() as u64,
        options.seed,
    );
    let healed = Arc::new(Mutex::new(Vec::new()));
    let driver = faultnet.as_ref().map(|net| {
        running.runtime.spawn(faultnet::drive(
            Arc::clone(net),
            schedule.clone(),
            tokio::time::Instant::from_std(running.start),
            Arc::clone(&healed),
        ))
    });
    let signed_late = running.feed(&signer)?;
    let feed_end_ms = unix_ms();
    if let Some(driver) = driver {
        driver.abort();
    }
    if let Some(net) = &faultnet {
        net.apply(&Op::HealAll);
    }
    let drain_ms = running.drain();
    let (clean_stops, kills, node_exits) = running.stop();
    let healed = healed.lock().map(|h| h.clone()).unwrap_or_default();
    let heals = heals(
        &schedule.episodes,
        &healed,
        &running.kills,
        running.start_ms,
        &running.reports,
    );
    let reports = running
        .reports
        .lock()
        .map(|r| r.clone())
        .unwrap_or_default();
    let measured = Measured {
        reports,
        window: (running.start_ms, feed_end_ms),
        kills,
        clean_stops,
        node_exits,
        drain_ms,
        signed_late,
        heals,
        rss: std::mem::take(&mut running.rss),
        refusals: running
            .heard
            .lock()
            .map(|heard| RefusalReport::new(&heard, &layout.logs))
            .unwrap_or_default(),
    };
    measure(layout, options, &running.book, measured)
}

impl Running<'_> {
    fn elapsed_ms(&self) -> u64 {
        self.start.elapsed().as_millis() as u64
    }

    /// Feeds the run's transactions at the rate, for the duration; returns how many were signed
    /// too late for their slot.
    fn feed(&mut self, signer: &Signer) -> Result<u64, NodeError> {
        let options = self.options;
        let mut next_kill = options.kill_every.map(|every| self.start + every);
        let mut next_kill_all = options.kill_all_every.map(|every| self.start + every);
        let mut next_resubmit = self.start;
        let mut next_rss = self.start;
        let mut sent = 0u64;
        let mut signed_late = 0u64;
        let mut slot = 0u64;
        while self.start.elapsed() < options.duration {
            park_if_stopping();
            slot += 1;
            let due =
                (options.rate_tx_per_s.saturating_mul(slot * SLOT_MS) / 1000).min(signer.total);
            let mut batch = Vec::new();
            while sent + (batch.len() as u64) < due {
                match signer.queue.try_recv() {
                    Ok(signed) => batch.push(signed),
                    Err(_) => {
                        signed_late += 1;
                        break;
                    }
                }
            }
            sent += batch.len() as u64;
            let now_ms = self.elapsed_ms();
            let mut out: Vec<Vec<u8>> = batch
                .into_iter()
                .filter_map(|signed| {
                    self.book
                        .offer(signed.author, signed.nonce, signed.bytes, now_ms)
                })
                .collect();
            self.take_followed();
            out.extend(self.book.release(now_ms));
            self.publish(out);
            let now = Instant::now();
            if now >= next_resubmit {
                self.resubmit();
                next_resubmit = now + Duration::from_millis(RESUBMIT_CHECK_MS);
            }
            if now >= next_rss {
                self.sample();
                next_rss = now + Duration::from_millis(RSS_SAMPLE_MS);
            }
            if let Some(every) = options.kill_all_every
                && next_kill_all.is_some_and(|at| now >= at)
            {
                self.kill_all()?;
                next_kill_all = next_kill_all.map(|at| at + every);
            } else if let Some(every) = options.kill_every
                && next_kill.is_some_and(|at| now >= at)
            {
                self.kill_one()?;
                // Jitter the next kill so kills land at every point of a block's write.
                let jitter_ms = self.kill_rng.gen_range(0..=every.as_millis() as u64 / 2);
                next_kill = Some(Instant::now() + every / 2 + Duration::from_millis(jitter_ms));
            }
            let slot_end = self.start + Duration::from_millis(slot * SLOT_MS);
            if let Some(wait) = slot_end.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        Ok(signed_late)
    }

    /// Publishes transactions (each its canonical bytes) to the team, in batches of up to
    /// `tx_batch_max` a message. A failed publish is like a lost message: the book sends it
    /// again.
    fn publish(&self, txs: Vec<Vec<u8>>) {
        let Some(transport) = self.transport.as_ref() else {
            return;
        };
        if txs.is_empty() {
            return;
        }
        let payloads: Vec<&[u8]> = txs.iter().map(Vec::as_slice).collect();
        let messages = TxBatch::envelopes(&self.team_hash, &payloads, self.options.tx_batch_max);
        self.runtime.block_on(async {
            for bytes in messages {
                let _ = transport.publish_tx(bytes).await;
            }
        });
    }

    /// Takes in what the follower read: the book marks it final.
    fn take_followed(&mut self) {
        while let Ok(block) = self.follower.blocks.try_recv() {
            self.book.block_followed();
            for (author, nonce) in block.txs {
                self.book.finalized(author, nonce);
            }
        }
    }

    /// Sends again what the book says is due, bounded per check; what a node refused as a
    /// replay (its nonce spent there) is not sent again.
    fn resubmit(&mut self) {
        let spent = self
            .heard
            .lock()
            .map(|mut heard| heard.take_spent())
            .unwrap_or_default();
        for (author, nonce) in spent {
            self.book.spent(author, nonce);
        }
        let per_s = self.options.rate_tx_per_s * RESUBMIT_SHARE_PERCENT / 100;
        let max = usize::try_from(per_s * RESUBMIT_CHECK_MS / 1000)
            .unwrap_or(usize::MAX)
            .max(RESUBMIT_PER_CHECK_MIN);
        let due = self.book.due(self.elapsed_ms(), max);
        self.publish(due);
    }

    /// Samples every node's memory; a node that exited by itself is counted (and not restarted).
    fn sample(&mut self) {
        let at_s = self.start.elapsed().as_secs();
        for node in 0..self.processes.len() {
            let Some(process) = self.processes[node].as_mut() else {
                continue;
            };
            if !process.running() {
                self.node_exits += 1;
                self.processes[node] = None;
                continue;
            }
            if let Some(kb) = process.rss_kb() {
                self.rss[node].push([at_s, kb]);
            }
        }
    }

    fn respawn(&mut self, node: usize) -> Result<(), NodeError> {
        park_if_stopping();
        self.processes[node] = Some(spawn_node(
            &self.options.exe,
            node,
            &self.layout.configs[node],
            &self.layout.logs[node],
            &self.reports,
        )?);
        self.follower.restarted(node);
        Ok(())
    }

    fn kill_one(&mut self) -> Result<(), NodeError> {
        let nodes = self.processes.len();
        let victim = self
            .options
            .kill_node
            .unwrap_or_else(|| self.kill_rng.gen_range(0..nodes));
        if let Some(process) = self.processes[victim].take() {
            process.kill();
        }
        self.respawn(victim)?;
        self.kills.push(Kill {
            all: false,
            node: victim,
            at_ms: unix_ms(),
        });
        Ok(())
    }

    /// SIGKILLs every node at the same moment, then restarts them all on their stores.
    fn kill_all(&mut self) -> Result<(), NodeError> {
        for process in self.processes.iter_mut().flatten() {
            process.send_kill();
        }
        for node in 0..self.processes.len() {
            if let Some(process) = self.processes[node].take() {
                process.kill();
            }
        }
        for node in 0..self.processes.len() {
            self.respawn(node)?;
        }
        self.kills.push(Kill {
            all: true,
            node: 0,
            at_ms: unix_ms(),
        });
        Ok(())
    }

    /// Keeps the nodes running until the followed chain holds every accepted transaction (or
    /// `DRAIN_MS_MAX`), sending again what is due, then `DRAIN_MS` more. Returns how long the
    /// first part took.
    fn drain(&mut self) -> u64 {
        let drain_start = Instant::now();
        let mut next_resubmit = drain_start;
        let mut next_rss = drain_start;
        let mut drained_ms = None;
        loop {
            park_if_stopping();
            self.take_followed();
            let released = self.book.release(self.elapsed_ms());
            self.publish(released);
            let now = Instant::now();
            let elapsed_ms = now.duration_since(drain_start).as_millis() as u64;
            if drained_ms.is_none() && (self.book.pending() == 0 || elapsed_ms >= DRAIN_MS_MAX) {
                drained_ms = Some(elapsed_ms);
            }
            if let Some(drained) = drained_ms
                && elapsed_ms >= drained + DRAIN_MS
            {
                return drained;
            }
            if now >= next_resubmit {
                self.resubmit();
                next_resubmit = now + Duration::from_millis(RESUBMIT_CHECK_MS);
            }
            if now >= next_rss {
                self.sample();
                next_rss = now + Duration::from_millis(RSS_SAMPLE_MS);
            }
            std::thread::sleep(Duration::from_millis(SLOT_MS));
        }
    }

    /// Stops the follower, the feeder and every node; returns the clean stops, the kills and
    /// the nodes that had exited by themselves.
    fn stop(&mut self) -> (usize, (u64, u64), u64) {
        park_if_stopping();
        self.follower.stop();
        let clean = self
            .processes
            .iter_mut()
            .filter_map(Option::take)
            .map(NodeProcess::stop)
            .filter(|clean| *clean)
            .count();
        // The feeder listens until the nodes stopped: it hears the refusals they send last.
        if let Some(transport) = self.transport.take() {
            let _ = self.runtime.block_on(transport.close());
        }
        let all = self.kills.iter().filter(|k| k.all).count() as u64;
        let one = self.kills.len() as u64 - all;
        (clean, (one, all), self.node_exits)
    }
}

/// The heals of a run: each fault episode's (at the time its driver healed it) and each kill's.
fn heals(
    episodes: &[Episode],
    healed_ms: &[u64],
    kills: &[Kill],
    start_ms: u64,
    reports: &Reports,
) -> Vec<Heal> {
    let reports = reports.lock().map(|r| r.clone()).unwrap_or_default();
    let mut out = Vec::new();
    for (episode, &heal_ms) in episodes.iter().zip(healed_ms) {
        let from_ms = start_ms + episode.start_ms;
        out.push(heal(
            &reports,
            episode.kind.name().to_string(),
            episode.detail.clone(),
            (from_ms, heal_ms),
            start_ms,
            episode.quorum_side,
        ));
    }
    for kill in kills {
        let (kind, detail) = match kill.all {
            true => ("kill_all", "every node SIGKILLed and restarted".to_string()),
            false => (
                "kill",
                format!("node {} SIGKILLed and restarted", kill.node),
            ),
        };
        out.push(heal(
            &reports,
            kind.to_string(),
            detail,
            (kill.at_ms, kill.at_ms),
            start_ms,
            None,
        ));
    }
    out.sort_by_key(|h| h.start_ms);
    out
}

fn heal(
    reports: &[BTreeMap<u64, FinalizedLine>],
    kind: String,
    detail: String,
    (from_ms, heal_ms): (u64, u64),
    start_ms: u64,
    quorum_side: Option<bool>,
) -> Heal {
    let height_at_heal = reports
        .iter()
        .flat_map(|node| node.values())
        .filter(|r| r.unix_ms <= heal_ms)
        .map(|r| r.height)
        .max()
        .unwrap_or(0);
    // Per node, when it first finalized a block above the height at the heal.
    let after: Vec<Option<u64>> = reports
        .iter()
        .map(|node| {
            node.range(height_at_heal + 1..)
                .map(|(_, r)| r.unix_ms)
                .min()
        })
        .collect();
    let finalize_any_ms = after
        .iter()
        .flatten()
        .min()
        .map(|t| t.saturating_sub(heal_ms));
    let finalize_all_ms = match after.iter().all(Option::is_some) {
        true => after
            .iter()
            .flatten()
            .max()
            .map(|t| t.saturating_sub(heal_ms)),
        false => None,
    };
    // Heights whose first report anywhere fell inside the fault (after the grace).
    let mut first: BTreeMap<u64, u64> = BTreeMap::new();
    for node in reports {
        for (height, report) in node {
            let at = first.entry(*height).or_insert(report.unix_ms);
            *at = (*at).min(report.unix_ms);
        }
    }
    let blocks_during = first
        .values()
        .filter(|&&at| at > from_ms + PARTITION_GRACE_MS && at <= heal_ms)
        .count() as u64;
    Heal {
        kind,
        start_ms: from_ms.saturating_sub(start_ms),
        end_ms: heal_ms.saturating_sub(start_ms),
        detail,
        height_at_heal,
        finalize_any_ms,
        finalize_all_ms,
        blocks_during,
        quorum_side,
    }
}

/// Where a transaction's finality went, over every (transaction, node) pair of the longest
/// chain whose node logged the block's timing (docs/NODE.md, "A load test").
#[derive(Debug, Clone, Serialize)]
pub struct FinalityBreakdown {
    /// From the feeder's publish to the node holding the block's proposal: the hop to the
    /// leader, the wait in its pool for the block (the cadence, or the block in flight), and
    /// the proposal's hop to the node.
    pub until_proposal_ms_p50: Option<u64>,
    pub until_proposal_ms_p99: Option<u64>,
    /// From holding the proposal to the block final on that node: checking it, two rounds of
    /// votes over the network, and the store write.
    pub proposal_to_final_ms_p50: Option<u64>,
    pub proposal_to_final_ms_p99: Option<u64>,
    /// The store write of a block (per block and node), microseconds.
    pub persist_us_p50: Option<u64>,
    pub persist_us_p99: Option<u64>,
}

/// One store's chain: its block hashes, the tally of its transactions, and their finality.
struct ChainRead {
    hashes: Vec<Hash>,
    tally: Tally,
    txs: u64,
    latencies: Histogram,
    until_proposal: Histogram,
    after_proposal: Histogram,
    persist_us: Histogram,
    /// Transactions in blocks first finalized (by any node) before the end of feeding.
    txs_in_window: u64,
}

/// The chain of one store: (hash, block's transactions as (author, nonce)) by height.
pub type ChainView = Vec<(Hash, Vec<(u32, u64)>)>;

/// Reads a node's whole chain from its store (verifying it on open).
pub fn read_chain(path: &Path) -> Result<ChainView, NodeError> {
    let mut chain = Vec::new();
    visit_chain(path, |hash, txs| chain.push((hash, txs.to_vec())))?;
    Ok(chain)
}

/// Calls `visit` with every block of a store in height order: its hash and its transactions as
/// (author, nonce). Evidence is included; an absent store is an empty chain.
fn visit_chain(path: &Path, mut visit: impl FnMut(Hash, &[(u32, u64)])) -> Result<(), NodeError> {
    visit_blocks(path, |hash, txs| {
        let keys: Vec<(u32, u64)> = txs.iter().map(|(a, n, _)| (*a, *n)).collect();
        visit(hash, &keys);
    })
}

/// [`visit_chain`] with each transaction's (author, nonce, is Evidence).
fn visit_blocks(
    path: &Path,
    mut visit: impl FnMut(Hash, &[(u32, u64, bool)]),
) -> Result<(), NodeError> {
    if !path.exists() {
        return Ok(());
    }
    let store = Store::open(path)?;
    for height in 1..=store.tip().height {
        let Some(certified) = chain::read_certified(&store, height)? else {
            break;
        };
        let txs: Vec<(u32, u64, bool)> = certified
            .block
            .txs
            .iter()
            .map(|stx| {
                let evidence = matches!(stx.tx.body, TxBody::Evidence(_));
                (stx.tx.author().0, stx.tx.nonce, evidence)
            })
            .collect();
        visit(certified.block.hash(), &txs);
    }
    Ok(())
}

/// Reads one store, counting its transactions against the book and timing them with the
/// nodes' reports.
fn read_counted(
    path: &Path,
    book: &Book,
    reports: &[BTreeMap<u64, FinalizedLine>],
    (start_ms, feed_end_ms): (u64, u64),
    authors: usize,
) -> Result<ChainRead, NodeError> {
    let mut read = ChainRead {
        hashes: Vec::new(),
        tally: Tally::new(authors),
        txs: 0,
        latencies: Histogram::default(),
        until_proposal: Histogram::default(),
        after_proposal: Histogram::default(),
        persist_us: Histogram::default(),
        txs_in_window: 0,
    };
    visit_blocks(path, |hash, txs| {
        read.hashes.push(hash);
        let height = read.hashes.len() as u64;
        read.txs += txs.len() as u64;
        let keys: Vec<(u32, u64)> = txs
            .iter()
            .filter(|(_, _, evidence)| !evidence)
            .map(|(a, n, _)| (*a, *n))
            .collect();
        read.tally.block(&keys);
        let finals: Vec<u64> = reports
            .iter()
            .filter_map(|node| node.get(&height))
            .map(|r| r.unix_ms)
            .collect();
        // (proposal held, final) on each node that logged the block's timing.
        let timed: Vec<(u64, u64)> = reports
            .iter()
            .filter_map(|node| node.get(&height))
            .filter_map(|r| {
                let timing = r.timing?;
                read.persist_us.add(timing.persist_us);
                Some((timing.proposal_unix_ms?, r.unix_ms))
            })
            .collect();
        if finals.iter().min().is_some_and(|&t| t <= feed_end_ms) {
            read.txs_in_window += txs.len() as u64;
        }
        for (author, nonce) in &keys {
            let Some(sent_ms) = book.first_sent_ms(*author, *nonce) else {
                continue;
            };
            for final_ms in &finals {
                read.latencies
                    .add(final_ms.saturating_sub(start_ms + sent_ms));
            }
            for (proposal_ms, final_ms) in &timed {
                read.until_proposal
                    .add(proposal_ms.saturating_sub(start_ms + sent_ms));
                read.after_proposal
                    .add(final_ms.saturating_sub(*proposal_ms));
            }
        }
    })?;
    Ok(read)
}

/// What the run saw, for [`measure`].
struct Measured {
    reports: Vec<BTreeMap<u64, FinalizedLine>>,
    /// Unix ms of the start and the end of feeding.
    window: (u64, u64),
    /// Single kills, all-node kills.
    kills: (u64, u64),
    clean_stops: usize,
    node_exits: u64,
    drain_ms: u64,
    signed_late: u64,
    heals: Vec<Heal>,
    rss: Vec<Vec<[u64; 2]>>,
    refusals: RefusalReport,
}

fn rss_summary(series: &[[u64; 2]]) -> Rss {
    let mut sorted: Vec<u64> = series.iter().map(|[_, kb]| *kb).collect();
    sorted.sort_unstable();
    Rss {
        first: series.first().map_or(0, |[_, kb]| *kb),
        min: sorted.first().copied().unwrap_or(0),
        median: sorted.get(sorted.len() / 2).copied().unwrap_or(0),
        max: sorted.last().copied().unwrap_or(0),
        last: series.last().map_or(0, |[_, kb]| *kb),
    }
}

/// Every `k`-th sample, so at most `RSS_SERIES_POINTS_MAX`, and always the last.
fn thin(series: &[[u64; 2]]) -> Vec<[u64; 2]> {
    let step = series.len().div_ceil(RSS_SERIES_POINTS_MAX).max(1);
    let mut out: Vec<[u64; 2]> = series.iter().step_by(step).copied().collect();
    if let Some(last) = series.last()
        && out.last() != Some(last)
    {
        out.push(*last);
    }
    out
}

fn measure(
    layout: &Layout,
    options: &RunOptions,
    book: &Book,
    measured: Measured,
) -> Result<Report, NodeError> {
    let authors = layout.keys.len();
    let chains = layout
        .stores
        .iter()
        .map(|s| read_counted(s, book, &measured.reports, measured.window, authors))
        .collect::<Result<Vec<_>, _>>()?;
    let longest = chains.iter().max_by_key(|c| c.hashes.len());
    let longest_hashes: &[Hash] = longest.map_or(&[], |c| &c.hashes);
    let chains_agree = chains
        .iter()
        .all(|chain| chain.hashes.iter().zip(longest_hashes).all(|(a, b)| a == b));
    let published = book.published();
    let txs_accepted = book.accepted_count();
    let (txs_final, txs_final_twice, txs_out_of_order) = longest.map_or((0, 0, 0), |c| {
        (
            c.tally.final_count(&published),
            c.tally.final_twice,
            c.tally.out_of_order,
        )
    });
    let txs_lost = txs_accepted.saturating_sub(txs_final);
    let (start_ms, feed_end_ms) = measured.window;
    let last_final_ms = measured
        .reports
        .iter()
        .flat_map(|node| node.range(1..=longest_hashes.len() as u64))
        .map(|(_, r)| r.unix_ms)
        .max()
        .unwrap_or(start_ms);
    let duration_s = (last_final_ms.max(feed_end_ms).saturating_sub(start_ms)) as f64 / 1000.0;
    // Throughput over the feeding window: what the chain took in while load was offered.
    let feed_s = (feed_end_ms.saturating_sub(start_ms)).max(1) as f64 / 1000.0;
    let heal_finalize_ms_max = measured
        .heals
        .iter()
        .filter_map(|h| h.finalize_all_ms)
        .max();
    let mut failures = Vec::new();
    if !chains_agree {
        failures.push("the nodes' finalized chains differ".to_string());
    }
    if txs_final_twice > 0 {
        failures.push(format!("{txs_final_twice} transactions final twice"));
    }
    if txs_out_of_order > 0 {
        failures.push(format!(
            "{txs_out_of_order} transactions final out of their author's nonce order"
        ));
    }
    if txs_lost > 0 {
        failures.push(format!(
            "{txs_lost} accepted transactions never final (after a drain of {} ms)",
            measured.drain_ms
        ));
    }
    if book.unsent() > 0 {
        failures.push(format!(
            "{} transactions never sent: the chain never came within reach of their nonce",
            book.unsent()
        ));
    }
    if book.followed_anomalies() > 0 {
        failures.push(format!(
            "the followed chain repeated or skipped {} nonces",
            book.followed_anomalies()
        ));
    }
    for heal in &measured.heals {
        match heal.finalize_all_ms {
            Some(ms) if ms <= HEAL_FINALIZE_MS_BOUND => {}
            Some(ms) => failures.push(format!(
                "{} healed at {} ms: every node finalized again only after {ms} ms (bound {HEAL_FINALIZE_MS_BOUND} ms)",
                heal.kind, heal.end_ms
            )),
            None => failures.push(format!(
                "{} healed at {} ms: not every node finalized a block above height {} afterwards",
                heal.kind, heal.end_ms, heal.height_at_heal
            )),
        }
        if heal.quorum_side == Some(false) && heal.blocks_during > 0 {
            failures.push(format!(
                "partition {} from {} ms: {} blocks finalized without a quorum side (traffic bypassed the cut)",
                heal.detail, heal.start_ms, heal.blocks_during
            ));
        }
    }
    if measured.node_exits > 0 {
        failures.push(format!(
            "{} node processes exited by themselves (see r<i>.err)",
            measured.node_exits
        ));
    }
    Ok(Report {
        nodes: layout.configs.len(),
        robots: authors,
        finalized_height: chains.iter().map(|c| c.hashes.len() as u64).collect(),
        chains_agree,
        tx_per_s: longest.map_or(0, |c| c.txs_in_window) as f64 / feed_s,
        finality_ms_p50: longest.and_then(|c| c.latencies.percentile(50.0)),
        finality_ms_p99: longest.and_then(|c| c.latencies.percentile(99.0)),
        finality_breakdown: longest.map(|c| FinalityBreakdown {
            until_proposal_ms_p50: c.until_proposal.percentile(50.0),
            until_proposal_ms_p99: c.until_proposal.percentile(99.0),
            proposal_to_final_ms_p50: c.after_proposal.percentile(50.0),
            proposal_to_final_ms_p99: c.after_proposal.percentile(99.0),
            persist_us_p50: c.persist_us.percentile(50.0),
            persist_us_p99: c.persist_us.percentile(99.0),
        }),
        duration_s,
        rate_tx_per_s: options.rate_tx_per_s,
        tx_batch_max: options.tx_batch_max,
        txs_submitted: txs_accepted,
        txs_committed: longest.map_or(0, |c| c.txs),
        blocks: longest_hashes.len() as u64,
        kills: measured.kills.0,
        kills_all: measured.kills.1,
        clean_stops: measured.clean_stops,
        faults: options.faults.clone(),
        txs_accepted,
        txs_final,
        txs_final_twice,
        txs_lost,
        txs_resubmitted: book.resubmitted(),
        txs_held: book.held(),
        txs_unsent: book.unsent(),
        txs_out_of_order,
        txs_signed_late: measured.signed_late,
        drain_ms: measured.drain_ms,
        heals: measured.heals,
        heal_finalize_ms_max,
        heal_finalize_ms_bound: HEAL_FINALIZE_MS_BOUND,
        node_exits: measured.node_exits,
        rss_kb: measured.rss.iter().map(|s| rss_summary(s)).collect(),
        rss_kb_series: measured.rss.iter().map(|s| thin(s)).collect(),
        refusals: measured.refusals,
        failures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(height: u64, unix_ms: u64) -> FinalizedLine {
        FinalizedLine {
            height,
            hash: String::new(),
            txs: 0,
            unix_ms,
            timing: None,
        }
    }

    // After a heal, the time to finalize counts from the heal to the first block above the
    // height at the heal, on the first node and on the last; blocks inside the fault are counted.
    #[test]
    fn heal_times_count_from_the_heal() {
        let reports = vec![
            BTreeMap::from([(1, line(1, 100)), (2, line(2, 1_100)), (3, line(3, 5_000))]),
            BTreeMap::from([(1, line(1, 120)), (2, line(2, 1_150)), (3, line(3, 6_500))]),
        ];
        let h = heal(
            &reports,
            "partition".into(),
            "cut".into(),
            (1_000, 4_000),
            0,
            Some(false),
        );
        assert_eq!(h.height_at_heal, 2);
        assert_eq!(h.finalize_any_ms, Some(1_000));
        assert_eq!(h.finalize_all_ms, Some(2_500));
        // Height 2 was first final at 1 100, inside the grace after the start at 1 000.
        assert_eq!(h.blocks_during, 0);
        let late = heal(&reports, "delay".into(), String::new(), (0, 4_000), 0, None);
        assert_eq!(late.blocks_during, 1, "height 2, after the grace");
        // A node that never finalizes past the heal leaves finalize_all_ms empty.
        let stuck = vec![reports[0].clone(), BTreeMap::from([(1, line(1, 120))])];
        let h = heal(
            &stuck,
            "kill".into(),
            String::new(),
            (2_000, 2_000),
            0,
            None,
        );
        assert_eq!(h.finalize_all_ms, None);
    }

    // The memory summary and the thinned series keep the first, the last and the extremes.
    #[test]
    fn rss_summaries_and_thinning() {
        let series: Vec<[u64; 2]> = (0..1_000).map(|t| [t, 100 + (t % 7)]).collect();
        let summary = rss_summary(&series);
        assert_eq!((summary.first, summary.min, summary.max), (100, 100, 106));
        assert_eq!(summary.last, 100 + 999 % 7);
        let thinned = thin(&series);
        assert!(thinned.len() <= RSS_SERIES_POINTS_MAX + 1);
        assert_eq!(thinned.first(), series.first());
        assert_eq!(thinned.last(), series.last());
        assert_eq!(rss_summary(&[]).max, 0);
    }
}
