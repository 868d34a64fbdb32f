//! A deterministic simulated network that hosts many consensus engines in one process.
//!
//! Everything is driven by one logical clock and one seeded PRNG ([`SplitMix64`]), so a run is
//! a pure function of its setup: a failure found here replays exactly from its seed. The network
//! delays each message by a latency drawn in `[latency_ticks_min, latency_ticks_max]` (so
//! messages reorder), drops it with probability `loss_ppm`, delivers it twice with probability
//! `duplicate_ppm`, and drops every message between the sides of an active partition
//! (partitions heal at their `until_tick`).
//!
//! Hosting, as a real node hosts its engine:
//! - signatures are checked where a message enters: every message an engine sends is checked
//!   once, when it is sent, by the network's one `crypto::Verifier` (its cache makes a vote seen
//!   again in gossip, or a transaction seen again in a block, a look-up), and every receiver gets
//!   the same `VerifiedMessage`. A message with a bad signature is dropped there, as a node's
//!   receive thread drops it. With `encode_messages`, each message crosses its wire bytes and is
//!   decoded and checked at each receiver instead;
//! - each node has a disk: the blocks it persisted (`Effect::Persist`) and the last record of
//!   what it signed (`Effect::RecordSigned`). [`Simnet::crash`] drops a node's engine, its
//!   timers and the messages in flight to it; [`Simnet::restart`] rebuilds it from its disk
//!   alone and hands the record back to `Engine::start`, exactly as `navchain node` restarts;
//! - a node asked for blocks (`Effect::SendBlocks`) answers from its disk.
//!
//! Scale: committee members run full engines. Every other robot is a *light follower*: all
//! followers share one follower chain, which takes each block once, when the first honest
//! engine finalizes it, after checking its certificate's quorum against the committee once. A
//! follower that enters the committee (its stake grew) gets a full engine started from the
//! follower state. Engines share pure verdicts ([`SharedVerdicts`]) and one pool of waiting
//! transactions, each engine's mempool a view of it ([`SharedPool`]).

use std::collections::BTreeMap;
use std::sync::Arc;

use navchain_consensus::messages::SyncResponse;
use navchain_consensus::{
    ConsensusConfig, Effect, Engine, Input, LedgerApp, Message, NetMessage, SignedRecord, Timer,
    VerifiedMessage, VerifiedRecord, admission,
};
use navchain_core::{Hash, RobotId};
use navchain_ledger::block::Block;
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::error::Result;
use navchain_ledger::genesis::Genesis;
use navchain_ledger::mempool::Pooled;
use navchain_ledger::state::State;
use navchain_ledger::tx::SignedTx;
use navchain_ledger::verify::{SIG_CACHE_CAPACITY, Verified, Verifier};
use navchain_ledger::votes::Equivocation;

use crate::pool::{PoolView, SharedPool};
use crate::rng::SplitMix64;
use crate::shared::SharedVerdicts;

/// The app every hosted engine runs: the ledger, with verdicts shared across the network and
/// its mempool a view of the network's one pool.
pub type SimApp = LedgerApp<SharedVerdicts, PoolView>;
/// A hosted engine.
pub type SimEngine = Engine<SimApp>;

/// Most events the simulated network holds at once; past it, new messages are dropped (as a
/// congested network would).
pub const PENDING_EVENTS_MAX: usize = 4_000_000;

/// A network split from `from_tick` until `until_tick` (exclusive): messages between nodes of
/// different groups are dropped. A node in no group is cut off from everyone.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partition {
    pub from_tick: u64,
    pub until_tick: u64,
    /// Groups of node indices.
    pub groups: Vec<Vec<usize>>,
}

impl Partition {
    fn side(&self, node: usize) -> Option<usize> {
        self.groups.iter().position(|g| g.contains(&node))
    }

    fn separates(&self, tick: u64, a: usize, b: usize) -> bool {
        if tick < self.from_tick || tick >= self.until_tick {
            return false;
        }
        match (self.side(a), self.side(b)) {
            (Some(x), Some(y)) => x != y,
            _ => true,
        }
    }
}

/// The faults of the simulated network.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetConfig {
    pub seed: u64,
    pub latency_ticks_min: u64,
    pub latency_ticks_max: u64,
    /// Probability that a message is lost, per million.
    pub loss_ppm: u32,
    /// Probability that a message is delivered twice, per million.
    pub duplicate_ppm: u32,
    pub partitions: Vec<Partition>,
    /// Round-trip every message through its wire encoding (`NetMessage`), decoded and checked
    /// at each receiver, as a real network would; slower, and it tests the codec on every
    /// message.
    pub encode_messages: bool,
    /// Robots outside the committee follow the shared light chain instead of running engines.
    pub light_followers: bool,
}

impl Default for NetConfig {
    fn default() -> Self {
        NetConfig {
            seed: 0,
            latency_ticks_min: 1,
            latency_ticks_max: 2,
            loss_ppm: 0,
            duplicate_ppm: 0,
            partitions: Vec::new(),
            encode_messages: false,
            light_followers: true,
        }
    }
}

impl NetConfig {
    /// The tick after which no partition is active.
    pub fn healed_at(&self) -> u64 {
        self.partitions
            .iter()
            .map(|p| p.until_tick)
            .max()
            .unwrap_or(0)
    }
}

/// One hosted node: an honest engine, or a Byzantine behaviour around one (see `mocks`).
pub trait Node {
    fn start(&mut self, now: u64, restored: Option<VerifiedRecord>) -> Vec<Effect>;
    fn handle(&mut self, input: Input) -> Vec<Effect>;
    fn engine(&self) -> &SimEngine;
    /// Honest nodes are the ones the safety check holds to agreement.
    fn is_honest(&self) -> bool {
        true
    }
    /// How many conflicting pairs of signed messages this node sent (Byzantine mocks count
    /// theirs; honest nodes send none).
    fn equivocations_sent(&self) -> u64 {
        0
    }
    /// A short name of the behaviour, for reports.
    fn behaviour(&self) -> &'static str {
        "honest"
    }
}

impl Node for SimEngine {
    fn start(&mut self, now: u64, restored: Option<VerifiedRecord>) -> Vec<Effect> {
        Engine::start(self, now, restored)
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        Engine::handle(self, input)
    }

    fn engine(&self) -> &SimEngine {
        self
    }
}

/// Everything a network needs to start.
#[derive(Clone)]
pub struct SimnetSetup {
    pub genesis: Genesis,
    pub ledger: LedgerConfig,
    pub consensus: ConsensusConfig,
    /// One key per robot, in genesis order.
    pub keys: Vec<Keypair>,
    pub net: NetConfig,
}

/// What the network learned about one finalized height.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BlockStat {
    pub height: u64,
    pub hash: Hash,
    pub proposer: RobotId,
    /// The round whose precommits made it final.
    pub round: u32,
    pub txs: usize,
    /// The block's logical timestamp (when its leader built it).
    pub timestamp: u64,
    /// When the first honest node finalized it.
    pub first_final_tick: u64,
    /// When the last honest engine (so far) finalized it.
    pub last_final_tick: u64,
    /// `first_final_tick - timestamp`.
    pub latency_ticks: u64,
}

/// Two honest nodes finalized different blocks at one height.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SafetyViolation {
    pub height: u64,
    pub node: usize,
    pub expected: Hash,
    pub found: Hash,
}

#[derive(Debug, Clone)]
enum Payload {
    Checked(Arc<VerifiedMessage>),
    Encoded(Arc<Vec<u8>>),
}

#[derive(Debug, Clone)]
enum Event {
    Deliver {
        to: usize,
        from: RobotId,
        payload: Payload,
    },
    Timer {
        node: usize,
        /// The life of the node the timer was set by (a restarted node does not see the timers
        /// of the engine it replaced).
        life: u64,
        timer: Timer,
    },
    /// A follower's transaction, checked once at submission, reaches the mempools of the
    /// members `to` (in this order) at one tick: one event for all the members it reaches at
    /// that tick, not one per member (a committee of 100 made 100 queue entries per
    /// transaction). A transaction makes no effects, so this runs exactly as one event per
    /// member in a row would.
    Transaction {
        to: Vec<usize>,
        from: RobotId,
        tx: Pooled,
    },
}

/// What a node keeps on its disk: survives a crash.
#[derive(Debug, Clone, Default)]
struct Disk {
    chain: Vec<Verified<CertifiedBlock>>,
    signed: Option<SignedRecord>,
}

struct Slot {
    robot: RobotId,
    /// `None` for a light follower, and while a node is down.
    node: Option<Box<dyn Node>>,
    /// The node runs an honest engine that [`Simnet::restart`] can rebuild from its disk.
    restartable: bool,
    /// Bumped at every restart; timers of an earlier life are dropped.
    life: u64,
    down: bool,
    last_tick: u64,
    disk: Disk,
    started: bool,
}

/// The simulated network.
pub struct Simnet {
    setup: SimnetSetup,
    team: Hash,
    rng: SplitMix64,
    now: u64,
    seq: u64,
    events: BTreeMap<(u64, u64), Event>,
    /// Whether a node may be waiting for [`Simnet::start`] (one was added or replaced).
    unstarted: bool,
    slots: Vec<Slot>,
    robot_nodes: BTreeMap<RobotId, Vec<usize>>,
    engine_nodes: Vec<usize>,
    follower: SimApp,
    verdicts: SharedVerdicts,
    pool: SharedPool,
    verifier: Verifier,
    genesis_state: State,
    follower_chain: Vec<Verified<CertifiedBlock>>,
    stats: BTreeMap<u64, BlockStat>,
    violations: Vec<SafetyViolation>,
    evidence: Vec<(usize, Equivocation)>,
    messages_sent: u64,
    messages_dropped: u64,
    messages_refused: u64,
    restarts: u64,
}

impl Simnet {
    /// Builds the network: one slot per robot (node index = robot id); committee members get
    /// honest engines, the others follow (see the module docs). Nothing runs until
    /// [`Simnet::run_until_tick`] or [`Simnet::start`].
    pub fn new(setup: SimnetSetup) -> Result<Simnet> {
        let state = State::genesis(&setup.genesis, &setup.ledger)?;
        let team = state.genesis_hash();
        let verdicts = SharedVerdicts::default();
        let pool = SharedPool::default();
        let capacity = state.config().mempool_capacity as usize;
        let follower = LedgerApp::with_pool(state.clone(), verdicts.clone(), pool.view(capacity));
        // Room for every transaction a mempool can hold, and the votes of many heights.
        let cache = SIG_CACHE_CAPACITY.max(2 * setup.ledger.mempool_capacity as usize);
        let mut net = Simnet {
            verifier: Verifier::new(state.keys().clone(), cache),
            verdicts,
            pool,
            rng: SplitMix64::new(setup.net.seed),
            team,
            now: 0,
            seq: 0,
            events: BTreeMap::new(),
            unstarted: true,
            slots: Vec::new(),
            robot_nodes: BTreeMap::new(),
            engine_nodes: Vec::new(),
            follower,
            genesis_state: state.clone(),
            follower_chain: Vec::new(),
            stats: BTreeMap::new(),
            violations: Vec::new(),
            evidence: Vec::new(),
            messages_sent: 0,
            messages_dropped: 0,
            messages_refused: 0,
            restarts: 0,
            setup,
        };
        for robot in 0..net.setup.keys.len() {
            let robot = RobotId(robot as u32);
            let member = state.committee().is_member(robot);
            let node: Option<Box<dyn Node>> = if member || !net.setup.net.light_followers {
                Some(Box::new(net.honest_engine(robot, state.clone())))
            } else {
                None
            };
            net.push_slot(robot, node, true);
        }
        Ok(net)
    }

    fn push_slot(&mut self, robot: RobotId, node: Option<Box<dyn Node>>, honest: bool) -> usize {
        let index = self.slots.len();
        if node.is_some() {
            self.engine_nodes.push(index);
        }
        self.slots.push(Slot {
            robot,
            node,
            restartable: honest,
            life: 0,
            down: false,
            last_tick: 0,
            disk: Disk::default(),
            started: false,
        });
        self.robot_nodes.entry(robot).or_default().push(index);
        self.unstarted = true;
        index
    }

    /// An honest engine for `robot` on top of `state`.
    pub fn honest_engine(&self, robot: RobotId, state: State) -> SimEngine {
        let key = self
            .setup
            .keys
            .get(robot.index())
            .cloned()
            .unwrap_or_else(|| Keypair::from_seed([0; 32]));
        let config = self.setup.consensus.clone();
        let capacity = state.config().mempool_capacity as usize;
        let app = LedgerApp::with_pool(state, self.verdicts.clone(), self.pool.view(capacity));
        Engine::new(app, key, robot, config)
    }

    /// The genesis state, for building nodes.
    pub fn genesis_state(&self) -> &State {
        &self.genesis_state
    }

    /// Replaces node `index` (before the run starts) with another behaviour; it is not
    /// restarted after a crash (a Byzantine node has no honest disk to come back from).
    pub fn replace_node(&mut self, index: usize, node: Box<dyn Node>) {
        if let Some(slot) = self.slots.get_mut(index) {
            if slot.node.is_none() {
                self.engine_nodes.push(index);
            }
            slot.restartable = node.is_honest();
            slot.node = Some(node);
        }
        self.unstarted = true;
    }

    /// Adds a second node that holds the same key as `robot` (twins): both run honest engines,
    /// so together they sign conflicting messages. Returns the new node's index.
    pub fn add_node(&mut self, robot: RobotId, node: Box<dyn Node>) -> usize {
        let honest = node.is_honest();
        self.push_slot(robot, Some(node), honest)
    }

    pub fn now(&self) -> u64 {
        self.now
    }

    pub fn team(&self) -> Hash {
        self.team
    }

    pub fn node_count(&self) -> usize {
        self.slots.len()
    }

    /// The robot that node `index` speaks for.
    pub fn robot_of(&self, index: usize) -> Option<RobotId> {
        self.slots.get(index).map(|s| s.robot)
    }

    /// Whether node `index` runs an engine (a committee member, or a Byzantine behaviour), or
    /// ran one before it went down.
    pub fn runs_engine(&self, index: usize) -> bool {
        self.engine_nodes.contains(&index)
    }

    /// Followers and crashed nodes count as honest (only honest engines are crashed).
    pub fn is_honest(&self, index: usize) -> bool {
        self.slots
            .get(index)
            .is_some_and(|s| s.node.as_ref().is_none_or(|n| n.is_honest()))
    }

    /// Whether node `index` is down (crashed and not restarted yet).
    pub fn is_down(&self, index: usize) -> bool {
        self.slots.get(index).is_some_and(|s| s.down)
    }

    /// Conflicting message pairs node `index` sent (see [`Node::equivocations_sent`]).
    pub fn equivocations_sent(&self, index: usize) -> u64 {
        self.slots
            .get(index)
            .and_then(|s| s.node.as_ref())
            .map_or(0, |n| n.equivocations_sent())
    }

    pub fn behaviour(&self, index: usize) -> &'static str {
        self.slots.get(index).map_or("none", |s| {
            s.node
                .as_ref()
                .map_or(if s.down { "down" } else { "follower" }, |n| n.behaviour())
        })
    }

    /// The finalized chain node `index` holds (the shared follower chain for a follower).
    pub fn chain(&self, index: usize) -> &[Verified<CertifiedBlock>] {
        match self.slots.get(index) {
            Some(slot) if self.engine_nodes.contains(&index) => &slot.disk.chain,
            Some(_) => &self.follower_chain,
            None => &[],
        }
    }

    /// The finalized height of node `index`.
    pub fn height(&self, index: usize) -> u64 {
        self.chain(index).len() as u64
    }

    /// The ledger state of node `index` (the follower state for a follower or a node that is
    /// down).
    pub fn state(&self, index: usize) -> &State {
        match self.slots.get(index).and_then(|s| s.node.as_ref()) {
            Some(node) => node.engine().app().state(),
            None => self.follower.state(),
        }
    }

    /// The engine of node `index`, when it runs one.
    pub fn engine(&self, index: usize) -> Option<&SimEngine> {
        self.slots
            .get(index)
            .and_then(|s| s.node.as_ref())
            .map(|n| n.engine())
    }

    /// The shared follower chain (every finalized block, in order).
    pub fn follower_chain(&self) -> &[Verified<CertifiedBlock>] {
        &self.follower_chain
    }

    /// The follower state (the state after the follower chain).
    pub fn follower_state(&self) -> &State {
        self.follower.state()
    }

    /// The network's signature verifier (the host boundary every message passes).
    pub fn verifier(&mut self) -> &mut Verifier {
        &mut self.verifier
    }

    /// Checks a transaction's signatures, as a node checks what its robot or a peer hands it.
    pub fn check(&mut self, tx: SignedTx) -> Result<Verified<SignedTx>> {
        self.verifier.verify(tx)
    }

    /// Per finalized height: proposer, round, timestamps, latency.
    pub fn block_stats(&self) -> Vec<BlockStat> {
        self.stats.values().cloned().collect()
    }

    pub fn safety_violations(&self) -> &[SafetyViolation] {
        &self.violations
    }

    /// Every equivocation an engine reported, with the reporting node.
    pub fn evidence_found(&self) -> &[(usize, Equivocation)] {
        &self.evidence
    }

    /// (signatures verified, signature checks answered by the verifier's cache) over the run.
    pub fn signature_counts(&self) -> (u64, u64) {
        self.verifier.counts()
    }

    /// (messages sent, messages dropped by loss, partition or a crashed receiver).
    pub fn message_counts(&self) -> (u64, u64) {
        (self.messages_sent, self.messages_dropped)
    }

    /// Messages refused where they entered because a signature did not hold.
    pub fn messages_refused(&self) -> u64 {
        self.messages_refused
    }

    /// Crash-restarts so far.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// Lowest finalized height among honest engine nodes.
    pub fn min_honest_height(&self) -> u64 {
        self.engine_nodes
            .iter()
            .filter(|i| self.is_honest(**i))
            .map(|i| self.height(*i))
            .min()
            .unwrap_or(self.follower_chain.len() as u64)
    }

    /// Starts every node (idempotent).
    pub fn start(&mut self) {
        // Called at every submission and every run: only a node added or replaced since the
        // last call can be waiting (a restarted one is started by `restart`).
        if !self.unstarted {
            return;
        }
        self.unstarted = false;
        for member in 0..self.engine_nodes.len() {
            if let Some(&index) = self.engine_nodes.get(member) {
                self.start_node(index);
            }
        }
    }

    fn start_node(&mut self, index: usize) {
        let now = self.now;
        let effects = match self.slots.get_mut(index) {
            Some(slot) if !slot.started && !slot.down => {
                slot.started = true;
                slot.last_tick = now;
                // Read back from the disk, checked as a node checks what it reads.
                let restored = slot
                    .disk
                    .signed
                    .clone()
                    .and_then(|record| record.verify(&mut self.verifier).ok());
                slot.node
                    .as_mut()
                    .map(|n| n.start(now, restored))
                    .unwrap_or_default()
            }
            _ => return,
        };
        self.apply_effects(index, effects);
    }

    /// Crashes node `index`: its engine, pending timers and everything in flight to it are lost;
    /// its disk (persisted blocks, signed record) stays. Returns whether a running node crashed.
    pub fn crash(&mut self, index: usize) -> bool {
        let Some(slot) = self.slots.get_mut(index) else {
            return false;
        };
        if slot.down || slot.node.is_none() || !slot.restartable {
            return false;
        }
        slot.node = None;
        slot.down = true;
        slot.started = false;
        slot.life += 1;
        true
    }

    /// Restarts a crashed node from its disk alone: the state is its persisted chain replayed
    /// from genesis, and its signed record goes back to its engine (see `Engine::start`).
    pub fn restart(&mut self, index: usize) -> Result<bool> {
        let Some(slot) = self.slots.get(index) else {
            return Ok(false);
        };
        if !slot.down {
            return Ok(false);
        }
        let robot = slot.robot;
        let mut state = self.genesis_state.clone();
        for certified in &slot.disk.chain {
            state.apply_block(&certified.block())?;
        }
        let engine = self.honest_engine(robot, state);
        if let Some(slot) = self.slots.get_mut(index) {
            slot.node = Some(Box::new(engine));
            slot.down = false;
        }
        self.restarts += 1;
        self.start_node(index);
        Ok(true)
    }

    /// The local robot of node `index` submits a verified transaction: an engine takes it (and
    /// gossips it); a follower sends it to every engine over the simulated network (its
    /// admission checked once, at submission, against the follower state).
    pub fn submit(&mut self, index: usize, tx: Verified<SignedTx>) {
        self.submit_pooled(index, Pooled::new(tx));
    }

    /// [`Simnet::submit`] of a transaction whose id the caller computed already.
    pub fn submit_pooled(&mut self, index: usize, tx: Pooled) {
        self.start();
        let Some(slot) = self.slots.get(index) else {
            return;
        };
        let robot = slot.robot;
        let engine = slot.node.is_some();
        // Its statements are verified, so meeting them again costs a look-up: an engine
        // broadcasts the transaction (checked at the door), and when messages travel as bytes
        // every receiver checks the blocks that carry it. A follower's transaction reaches the
        // engines checked, and an honest engine's proposal enters the network checked
        // (`own_proposal_checked`): there only a Byzantine node's proposal would meet it again,
        // and is checked in full.
        if engine || self.setup.net.encode_messages {
            self.verifier.remember(&tx.tx);
        }
        if slot.down {
            return;
        }
        if engine {
            self.deliver_input(index, Input::SubmitTx(tx), true);
            return;
        }
        if admission(self.follower.state(), &tx.tx).is_err() {
            return;
        }
        // Members grouped by arrival tick, each group in member order (as one event per
        // member, scheduled in this order, would run): the draws in member order, then a
        // stable sort by tick.
        let mut arrivals: Vec<(u64, usize)> = Vec::with_capacity(self.engine_nodes.len());
        for member in 0..self.engine_nodes.len() {
            let Some(&to) = self.engine_nodes.get(member) else {
                break;
            };
            if let Some(tick) = self.transit(index, to) {
                arrivals.push((tick, to));
            }
        }
        arrivals.sort_by_key(|&(tick, _)| tick);
        for group in arrivals.chunk_by(|a, b| a.0 == b.0) {
            let Some(&(at, _)) = group.first() else {
                continue;
            };
            self.schedule(
                at,
                Event::Transaction {
                    to: group.iter().map(|&(_, to)| to).collect(),
                    from: robot,
                    tx: tx.clone(),
                },
            );
        }
    }

    /// Runs every event up to and including `tick`.
    pub fn run_until_tick(&mut self, tick: u64) {
        self.start();
        while let Some(entry) = self.events.first_entry() {
            if entry.key().0 > tick {
                break;
            }
            let ((at, _), event) = entry.remove_entry();
            self.now = self.now.max(at);
            match event {
                Event::Deliver { to, from, payload } => {
                    let message = match payload {
                        Payload::Checked(m) => VerifiedMessage::clone(&m),
                        Payload::Encoded(bytes) => match self.decode(&bytes) {
                            Some(message) => message,
                            None => continue,
                        },
                    };
                    self.deliver_input(to, Input::Message { from, message }, true);
                }
                Event::Timer { node, life, timer } => {
                    if self.slots.get(node).is_some_and(|s| s.life == life) {
                        self.deliver_input(node, Input::Timeout(timer), true);
                    }
                }
                Event::Transaction { to, from, tx } => {
                    for to in to {
                        let message = VerifiedMessage::Tx(tx.clone());
                        self.deliver_input(to, Input::Message { from, message }, false);
                    }
                }
            }
        }
        self.now = self.now.max(tick);
    }

    /// A receiver's decode and check of wire bytes (`encode_messages`).
    fn decode(&mut self, bytes: &[u8]) -> Option<VerifiedMessage> {
        let message = NetMessage::decode(bytes, &self.team).ok()?.message;
        match VerifiedMessage::verify(&mut self.verifier, message) {
            Ok(message) => Some(message),
            Err(_) => {
                self.messages_refused += 1;
                None
            }
        }
    }

    /// Runs until every honest engine has finalized `height`, or until `tick_max`. Returns
    /// whether the height was reached.
    pub fn run_until_height(&mut self, height: u64, tick_max: u64) -> bool {
        self.start();
        while self.min_honest_height() < height {
            if self.now >= tick_max {
                return false;
            }
            let next = self.now + 1;
            self.run_until_tick(next);
        }
        true
    }

    /// Hands `input` to node `index`; with `timed`, first the new logical time (once per tick).
    /// A transaction gossiped to a member carries no time: it changes no rule's outcome.
    fn deliver_input(&mut self, index: usize, input: Input, timed: bool) {
        let now = self.now;
        let mut effects = Vec::new();
        if let Some(slot) = self.slots.get_mut(index) {
            let Some(node) = slot.node.as_mut() else {
                if slot.down {
                    self.messages_dropped += u64::from(matches!(input, Input::Message { .. }));
                }
                return;
            };
            if timed && slot.last_tick < now {
                slot.last_tick = now;
                effects.extend(node.handle(Input::Tick(now)));
            }
            effects.extend(node.handle(input));
        }
        self.apply_effects(index, effects);
    }

    fn apply_effects(&mut self, index: usize, effects: Vec<Effect>) {
        let Some(robot) = self.robot_of(index) else {
            return;
        };
        for effect in effects {
            match effect {
                Effect::Send { to, message } => {
                    let targets = self.robot_nodes.get(&to).cloned().unwrap_or_default();
                    self.send_message(index, robot, message, targets);
                }
                Effect::Broadcast(message) => {
                    let targets = self.engine_nodes.clone();
                    // An engine's own proposal enters the network checked: its id was signed
                    // there and its block is made of transactions checked when they entered.
                    if let Some(checked) = self.own_proposal_checked(index, &message) {
                        self.send_all(index, robot, checked, targets);
                        continue;
                    }
                    self.send_message(index, robot, message, targets);
                }
                Effect::SetTimer {
                    timer,
                    duration_ticks,
                } => {
                    let at = self.now.saturating_add(duration_ticks.max(1));
                    let life = self.slots.get(index).map_or(0, |s| s.life);
                    self.schedule(
                        at,
                        Event::Timer {
                            node: index,
                            life,
                            timer,
                        },
                    );
                }
                Effect::RecordSigned(record) => {
                    if let Some(slot) = self.slots.get_mut(index) {
                        slot.disk.signed = Some(record);
                    }
                }
                Effect::Persist(certified) => {
                    if let Some(slot) = self.slots.get_mut(index) {
                        slot.disk.chain.push(certified);
                    }
                }
                Effect::Finalized(certified) => self.on_finalized(index, certified),
                Effect::SendBlocks { to, from_height } => self.send_blocks(index, to, from_height),
                Effect::EvidenceFound(evidence) => self.evidence.push((index, evidence)),
                Effect::TxRejected { .. } | Effect::Halted { .. } => {}
            }
        }
    }

    /// `message` as a checked payload when it is node `index`'s engine's own proposal, exactly
    /// as the engine made it (`Engine::own_proposal_checked`); `None` for anything else, and
    /// when messages travel as bytes (each receiver then decodes and checks them).
    fn own_proposal_checked(&self, index: usize, message: &Message) -> Option<Payload> {
        let Message::Proposal(signed) = message else {
            return None;
        };
        if self.setup.net.encode_messages {
            return None;
        }
        let node = self.slots.get(index)?.node.as_ref()?;
        let checked = node.engine().own_proposal_checked(signed)?;
        Some(Payload::Checked(Arc::new(VerifiedMessage::Proposal(
            Box::new(checked),
        ))))
    }

    /// Node `index` answers robot `to` from its disk, as many blocks as one response holds.
    fn send_blocks(&mut self, index: usize, to: RobotId, from_height: u64) {
        let Some(robot) = self.robot_of(index) else {
            return;
        };
        let chain = self.chain(index);
        let first = usize::try_from(from_height.saturating_sub(1)).unwrap_or(usize::MAX);
        let held: Vec<Verified<CertifiedBlock>> = chain.get(first..).unwrap_or(&[]).to_vec();
        if held.is_empty() {
            return;
        }
        let response = SyncResponse::fill(held.iter().map(|c| CertifiedBlock::clone(c.get())));
        let count = response.blocks.len();
        let verified: Vec<Verified<CertifiedBlock>> = held.into_iter().take(count).collect();
        let targets = self.robot_nodes.get(&to).cloned().unwrap_or_default();
        let payload = if self.setup.net.encode_messages {
            self.encoded(Message::SyncResponse(response))
        } else {
            // The blocks are verified already (they are on this node's disk as `Verified`).
            Some(Payload::Checked(Arc::new(VerifiedMessage::SyncResponse(
                verified,
            ))))
        };
        if let Some(payload) = payload {
            self.send_all(index, robot, payload, targets);
        }
    }

    /// Checks `message` once (the sender's message enters the network here) and sends it to
    /// every target but the sender. A message with a bad signature is dropped at the door,
    /// once: every receiver would refuse it.
    fn send_message(
        &mut self,
        index: usize,
        robot: RobotId,
        message: Message,
        targets: Vec<usize>,
    ) {
        let payload = if self.setup.net.encode_messages {
            self.encoded(message)
        } else {
            match VerifiedMessage::verify(&mut self.verifier, message) {
                Ok(checked) => Some(Payload::Checked(Arc::new(checked))),
                Err(_) => {
                    self.messages_refused += 1;
                    None
                }
            }
        };
        if let Some(payload) = payload {
            self.send_all(index, robot, payload, targets);
        }
    }

    /// The wire bytes of `message`; `None` when it is over its bound (no peer would take it).
    fn encoded(&self, message: Message) -> Option<Payload> {
        let envelope = NetMessage {
            team: self.team,
            message,
        };
        envelope
            .encode()
            .ok()
            .map(|bytes| Payload::Encoded(Arc::new(bytes)))
    }

    fn send_all(&mut self, index: usize, robot: RobotId, payload: Payload, targets: Vec<usize>) {
        for target in targets {
            if target != index {
                self.send(index, robot, target, payload.clone());
            }
        }
    }

    fn send(&mut self, from_index: usize, from: RobotId, to: usize, payload: Payload) {
        self.messages_sent += 1;
        let now = self.now;
        let cut = self
            .setup
            .net
            .partitions
            .iter()
            .any(|p| p.separates(now, from_index, to));
        if cut
            || self.rng.chance_ppm(self.setup.net.loss_ppm)
            || self.events.len() >= PENDING_EVENTS_MAX
        {
            self.messages_dropped += 1;
            return;
        }
        let copies = if self.rng.chance_ppm(self.setup.net.duplicate_ppm) {
            2
        } else {
            1
        };
        for _ in 0..copies {
            let latency = self.rng.range(
                self.setup.net.latency_ticks_min,
                self.setup.net.latency_ticks_max,
            );
            let at = now.saturating_add(latency.max(1));
            self.schedule(
                at,
                Event::Deliver {
                    to,
                    from,
                    payload: payload.clone(),
                },
            );
        }
    }

    /// When a message sent now from `from` reaches `to`, or `None` when the network drops it
    /// (loss, partition, congestion). Duplicates are not drawn here.
    fn transit(&mut self, from: usize, to: usize) -> Option<u64> {
        self.messages_sent += 1;
        let now = self.now;
        let cut = self
            .setup
            .net
            .partitions
            .iter()
            .any(|p| p.separates(now, from, to));
        if cut
            || self.rng.chance_ppm(self.setup.net.loss_ppm)
            || self.events.len() >= PENDING_EVENTS_MAX
        {
            self.messages_dropped += 1;
            return None;
        }
        let latency = self.rng.range(
            self.setup.net.latency_ticks_min,
            self.setup.net.latency_ticks_max,
        );
        Some(now.saturating_add(latency.max(1)))
    }

    fn schedule(&mut self, at: u64, event: Event) {
        self.seq += 1;
        self.events.insert((at, self.seq), event);
    }

    fn on_finalized(&mut self, index: usize, certified: Verified<CertifiedBlock>) {
        let honest = self.is_honest(index);
        let height = certified.block.header.height;
        let hash = certified.block.hash();
        if !honest {
            return;
        }
        match self.stats.get_mut(&height) {
            Some(stat) => {
                if stat.hash != hash {
                    self.violations.push(SafetyViolation {
                        height,
                        node: index,
                        expected: stat.hash,
                        found: hash,
                    });
                }
                stat.last_final_tick = self.now;
            }
            None => {
                let header = &certified.block.header;
                self.stats.insert(
                    height,
                    BlockStat {
                        height,
                        hash,
                        proposer: header.proposer,
                        round: certified.certificate.round,
                        txs: certified.block.txs.len(),
                        timestamp: header.timestamp,
                        first_final_tick: self.now,
                        last_final_tick: self.now,
                        latency_ticks: self.now.saturating_sub(header.timestamp),
                    },
                );
            }
        }
        self.follow(certified);
    }

    /// The light followers take the block once: its certificate's quorum checked against their
    /// committee (its signatures were checked where they entered), the block applied to the
    /// shared follower state.
    fn follow(&mut self, certified: Verified<CertifiedBlock>) {
        use navchain_consensus::App;
        if certified.block.header.height != self.follower.height() + 1 {
            return;
        }
        let committee = self.follower.committee();
        if certified.certificate.check_quorum(&committee).is_err()
            || certified.certificate.block_hash != certified.block.hash()
        {
            return;
        }
        let block: Verified<Block> = certified.block();
        if self.follower.validate(&block).is_err() || self.follower.commit(&block).is_err() {
            return;
        }
        self.follower_chain.push(certified);
        // A join adds a key: the network's door checks the newcomer's signatures from now on.
        let keys = self.follower.state().keys();
        if keys.len() != self.verifier.keys().len() {
            self.verifier.set_keys(keys.clone());
        }
        if self.setup.net.light_followers {
            self.promote_followers();
        }
    }

    /// Followers that entered the committee get an engine started from the follower state.
    fn promote_followers(&mut self) {
        let members: Vec<RobotId> = self
            .follower
            .state()
            .committee()
            .members
            .iter()
            .map(|m| m.id)
            .collect();
        for robot in members {
            let Some(index) = self
                .robot_nodes
                .get(&robot)
                .and_then(|v| v.first())
                .copied()
            else {
                continue;
            };
            let follower = self
                .slots
                .get(index)
                .is_some_and(|s| s.node.is_none() && !s.down);
            if follower {
                let engine = self.honest_engine(robot, self.follower.state().clone());
                if let Some(slot) = self.slots.get_mut(index) {
                    slot.node = Some(Box::new(engine));
                    slot.disk.chain = self.follower_chain.clone();
                }
                self.engine_nodes.push(index);
                self.start_node(index);
            }
        }
    }
}

/// The chain of a node, as blocks.
pub fn blocks_of(chain: &[Verified<CertifiedBlock>]) -> impl Iterator<Item = &Block> {
    chain.iter().map(|c| &c.block)
}

/// The key of robot `index` in a generated test team: the seed is
/// blake3("navchain-simnet-key" || index), so every run and every tool builds the same keys.
pub fn team_key(index: u32) -> Keypair {
    let mut bytes = b"navchain-simnet-key".to_vec();
    bytes.extend_from_slice(&index.to_le_bytes());
    Keypair::from_seed(Hash::of(&bytes).0)
}

/// A team of `stakes.len()` robots with generated keys ([`team_key`]) and the given stakes (in
/// whole stake units), no landmarks, default rules; for tests, the check command and benchmarks.
pub fn team_setup(stakes: &[u64], net: NetConfig) -> SimnetSetup {
    let keys: Vec<Keypair> = (0..stakes.len() as u32).map(team_key).collect();
    let robots = keys
        .iter()
        .zip(stakes)
        .map(|(key, stake)| navchain_ledger::genesis::GenesisRobot {
            key: key.public(),
            stake: navchain_core::Stake::from_units(*stake),
        })
        .collect();
    let genesis = Genesis {
        robots,
        landmark_count: 16,
        distinctiveness_bps: Vec::new(),
    };
    let ledger = LedgerConfig::default();
    let consensus = ConsensusConfig::default().with_cadence(&ledger);
    SimnetSetup {
        genesis,
        ledger,
        consensus,
        keys,
        net,
    }
}
