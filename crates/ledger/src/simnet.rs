//! A deterministic simulated network that hosts many consensus engines in one process.
//!
//! Everything is driven by one logical clock and one seeded PRNG (splitmix64, below), so a run
//! is a pure function of its setup: a failure found here replays exactly from its seed.
//! The network delays each message by a latency drawn in `[latency_min_ticks,
//! latency_max_ticks]` (so messages reorder), drops it with probability `loss_ppm`, delivers it
//! twice with probability `duplicate_ppm`, and drops every message between the sides of an
//! active partition (partitions heal at their `until_tick`).
//!
//! Scale: committee members run full engines. Every other robot is a *light follower*: all
//! followers share one follower chain, which takes each block once, when the first honest
//! engine finalizes it, after checking its certificate against the committee once (one
//! verification shared by all followers instead of one per follower). A follower that enters
//! the committee (its stake grew) gets a full engine started from the follower state.
//!
//! Shared signature checks: every message an engine sends is checked once, when it is sent,
//! through one [`SigCache`] for the whole network (each consensus signature against the signer's
//! genesis key), and delivered as `Input::Verified` when all of them hold, as a plain
//! `Input::Message` otherwise (the engine then checks, and refuses, the bad ones itself). A
//! broadcast to a committee of 100 is thus one verification, not 99, and a vote that comes back
//! in gossip is a cache hit.

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::block::Block;
use crate::config::LedgerConfig;
use crate::consensus::app::App;
use crate::consensus::engine::{ConsensusConfig, Effect, Engine, Input, Timer};
use crate::consensus::ledger_app::{LedgerApp, SharedVerdicts};
use crate::crypto::{Hash, Keypair, SigCache};
use crate::error::Result;
use crate::genesis::Genesis;
use crate::messages::{CertifiedBlock, Equivocation, Message, NetMessage, RobotId};
use crate::state::State;
use crate::tx::SignedTx;

/// Most events the simulated network holds at once; past it, new messages are dropped (as a
/// congested network would).
pub const MAX_PENDING_EVENTS: usize = 4_000_000;

/// Engines share block verdicts (one validation per block for the whole network, see
/// `SharedVerdicts`), and a follower's transaction is checked once, not by every member. Sound
/// because every engine here runs the same deterministic state machine; a constant so that the
/// slow path (every node checks everything itself) stays one edit away for a comparison.
const SHARE_VERIFICATION: bool = true;

/// A deterministic PRNG (splitmix64): small, fast, and the same on every platform.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[low, high]` (inclusive); `low` when `high <= low`.
    pub fn range(&mut self, low: u64, high: u64) -> u64 {
        if high <= low {
            return low;
        }
        let span = high - low + 1;
        low + self.next_u64() % span
    }

    /// True with probability `ppm` per million.
    pub fn chance_ppm(&mut self, ppm: u32) -> bool {
        ppm > 0 && (self.next_u64() % 1_000_000) < u64::from(ppm)
    }
}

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
    pub latency_min_ticks: u64,
    pub latency_max_ticks: u64,
    /// Probability that a message is lost, per million.
    pub loss_ppm: u32,
    /// Probability that a message is delivered twice, per million.
    pub duplicate_ppm: u32,
    pub partitions: Vec<Partition>,
    /// Round-trip every message through its wire encoding (`NetMessage`), as a real network
    /// would; slower, and it tests the codec on every message.
    pub encode_messages: bool,
    /// Robots outside the committee follow the shared light chain instead of running engines.
    pub light_followers: bool,
}

impl Default for NetConfig {
    fn default() -> Self {
        NetConfig {
            seed: 0,
            latency_min_ticks: 1,
            latency_max_ticks: 2,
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
    fn start(&mut self, now: u64) -> Vec<Effect>;
    fn handle(&mut self, input: Input) -> Vec<Effect>;
    fn engine(&self) -> &Engine<LedgerApp>;
    fn engine_mut(&mut self) -> &mut Engine<LedgerApp>;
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

impl Node for Engine<LedgerApp> {
    fn start(&mut self, now: u64) -> Vec<Effect> {
        Engine::start(self, now)
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        Engine::handle(self, input)
    }

    fn engine(&self) -> &Engine<LedgerApp> {
        self
    }

    fn engine_mut(&mut self) -> &mut Engine<LedgerApp> {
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
    Decoded(Arc<Message>),
    Encoded(Arc<Vec<u8>>),
}

#[derive(Debug, Clone)]
enum Event {
    Deliver {
        to: usize,
        from: RobotId,
        payload: Payload,
        /// The host checked every consensus signature of the message (see the module docs).
        verified: bool,
    },
    Timer {
        node: usize,
        timer: Timer,
    },
    /// A follower's transaction, checked once at submission, reaches the mempools of the
    /// members `to` (in this order) at one tick: one event for all the members it reaches at
    /// that tick, not one per member (a committee of 100 made 100 queue entries per transaction).
    /// Inserting makes no effects, so this runs exactly as one event per member in a row would.
    InsertTx {
        to: Vec<usize>,
        /// `tx.id()`, computed once for every member.
        id: Hash,
        tx: Arc<SignedTx>,
    },
}

struct Slot {
    robot: RobotId,
    /// `None` for a light follower.
    node: Option<Box<dyn Node>>,
    last_tick: u64,
    chain: Vec<CertifiedBlock>,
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
    slots: Vec<Slot>,
    robot_nodes: BTreeMap<RobotId, Vec<usize>>,
    engine_nodes: Vec<usize>,
    follower: LedgerApp,
    verdicts: SharedVerdicts,
    signatures: SigCache,
    follower_chain: Vec<CertifiedBlock>,
    stats: BTreeMap<u64, BlockStat>,
    violations: Vec<SafetyViolation>,
    evidence: Vec<(usize, Equivocation)>,
    messages_sent: u64,
    messages_dropped: u64,
}

impl Simnet {
    /// Builds the network: one slot per robot (node index = robot id); committee members get
    /// honest engines, the others follow (see the module docs). Nothing runs until
    /// [`Simnet::run_until_tick`] or [`Simnet::start`].
    pub fn new(setup: SimnetSetup) -> Result<Simnet> {
        let state = State::genesis(&setup.genesis, &setup.ledger)?;
        let team = state.genesis_hash();
        let verdicts = SharedVerdicts::default();
        let mut follower = LedgerApp::new(state.clone());
        if SHARE_VERIFICATION {
            follower = follower.with_shared_verdicts(verdicts.clone());
        }
        let mut net = Simnet {
            verdicts,
            signatures: SigCache::default(),
            rng: SplitMix64::new(setup.net.seed),
            team,
            now: 0,
            seq: 0,
            events: BTreeMap::new(),
            slots: Vec::new(),
            robot_nodes: BTreeMap::new(),
            engine_nodes: Vec::new(),
            follower,
            follower_chain: Vec::new(),
            stats: BTreeMap::new(),
            violations: Vec::new(),
            evidence: Vec::new(),
            messages_sent: 0,
            messages_dropped: 0,
            setup,
        };
        for robot in 0..net.setup.keys.len() {
            let robot = robot as RobotId;
            let member = state.committee().is_member(robot);
            let node: Option<Box<dyn Node>> = if member || !net.setup.net.light_followers {
                Some(Box::new(net.honest_engine(robot, state.clone())))
            } else {
                None
            };
            net.push_slot(robot, node);
        }
        Ok(net)
    }

    fn push_slot(&mut self, robot: RobotId, node: Option<Box<dyn Node>>) -> usize {
        let index = self.slots.len();
        if node.is_some() {
            self.engine_nodes.push(index);
        }
        self.slots.push(Slot {
            robot,
            node,
            last_tick: 0,
            chain: Vec::new(),
            started: false,
        });
        self.robot_nodes.entry(robot).or_default().push(index);
        index
    }

    /// An honest engine for `robot` on top of `state`.
    pub fn honest_engine(&self, robot: RobotId, state: State) -> Engine<LedgerApp> {
        let key = self
            .setup
            .keys
            .get(robot as usize)
            .cloned()
            .unwrap_or_else(|| Keypair::from_seed([0; 32]));
        let config = self.setup.consensus.clone();
        let mut app = LedgerApp::new(state);
        if SHARE_VERIFICATION {
            app = app.with_shared_verdicts(self.verdicts.clone());
        }
        Engine::new(app, key, robot, config)
    }

    /// The genesis state, for building nodes.
    pub fn genesis_state(&self) -> Result<State> {
        State::genesis(&self.setup.genesis, &self.setup.ledger)
    }

    /// Replaces node `index` (before the run starts) with another behaviour.
    pub fn replace_node(&mut self, index: usize, node: Box<dyn Node>) {
        if let Some(slot) = self.slots.get_mut(index) {
            if slot.node.is_none() {
                self.engine_nodes.push(index);
            }
            slot.node = Some(node);
        }
    }

    /// Adds a second node that holds the same key as `robot` (twins): both run honest engines,
    /// so together they sign conflicting messages. Returns the new node's index.
    pub fn add_node(&mut self, robot: RobotId, node: Box<dyn Node>) -> usize {
        self.push_slot(robot, Some(node))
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

    /// Whether node `index` runs an engine (a committee member, or a Byzantine behaviour).
    pub fn runs_engine(&self, index: usize) -> bool {
        self.slots.get(index).is_some_and(|s| s.node.is_some())
    }

    pub fn is_honest(&self, index: usize) -> bool {
        self.slots
            .get(index)
            .is_some_and(|s| s.node.as_ref().is_none_or(|n| n.is_honest()))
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
            s.node.as_ref().map_or("follower", |n| n.behaviour())
        })
    }

    /// The finalized chain node `index` holds (the shared follower chain for a follower).
    pub fn chain(&self, index: usize) -> &[CertifiedBlock] {
        match self.slots.get(index) {
            Some(slot) if slot.node.is_some() => &slot.chain,
            Some(_) => &self.follower_chain,
            None => &[],
        }
    }

    /// The finalized height of node `index`.
    pub fn height(&self, index: usize) -> u64 {
        self.chain(index).len() as u64
    }

    /// The ledger state of node `index`.
    pub fn state(&self, index: usize) -> &State {
        match self.slots.get(index).and_then(|s| s.node.as_ref()) {
            Some(node) => node.engine().app().state(),
            None => self.follower.state(),
        }
    }

    /// The engine of node `index`, when it runs one.
    pub fn engine(&self, index: usize) -> Option<&Engine<LedgerApp>> {
        self.slots
            .get(index)
            .and_then(|s| s.node.as_ref())
            .map(|n| n.engine())
    }

    /// The shared follower chain (every finalized block, in order).
    pub fn follower_chain(&self) -> &[CertifiedBlock] {
        &self.follower_chain
    }

    /// The follower state (the state after the follower chain).
    pub fn follower_state(&self) -> &State {
        self.follower.state()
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

    /// (signatures verified, signature checks answered by the shared cache) over the run.
    pub fn signature_counts(&self) -> (u64, u64) {
        self.signatures.counts()
    }

    /// (messages sent, messages dropped by loss or partition).
    pub fn message_counts(&self) -> (u64, u64) {
        (self.messages_sent, self.messages_dropped)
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
        for index in self.engine_nodes.clone() {
            self.start_node(index);
        }
    }

    fn start_node(&mut self, index: usize) {
        let now = self.now;
        let effects = match self.slots.get_mut(index) {
            Some(slot) if !slot.started => {
                slot.started = true;
                slot.last_tick = now;
                slot.node.as_mut().map(|n| n.start(now)).unwrap_or_default()
            }
            _ => return,
        };
        self.apply_effects(index, effects);
    }

    /// The local robot of node `index` submits a transaction: an engine takes it (and gossips
    /// it); a follower sends it to every engine over the simulated network (checked once, at
    /// submission, against the follower state).
    pub fn submit(&mut self, index: usize, tx: SignedTx) {
        self.submit_with(index, tx, false);
    }

    /// [`Simnet::submit`] for a transaction whose signatures the host verified already (for
    /// example in a batch, on other threads: see `State::verify_tx_signatures`). A follower's
    /// transaction then gets every check but the signatures; an engine's own checks as usual.
    pub fn submit_verified(&mut self, index: usize, tx: SignedTx) {
        self.submit_with(index, tx, true);
    }

    fn submit_with(&mut self, index: usize, tx: SignedTx, verified: bool) {
        self.start();
        let Some(slot) = self.slots.get(index) else {
            return;
        };
        if slot.node.is_some() {
            self.deliver_input(index, Input::SubmitTx(tx));
        } else if SHARE_VERIFICATION {
            let checked = if verified {
                self.follower.check_unsigned(&tx)
            } else {
                self.follower.check(&tx)
            };
            if checked.is_err() {
                return;
            }
            let id = tx.id();
            let tx = Arc::new(tx);
            // Members grouped by arrival tick, each group in member order (as one event per
            // member, scheduled in this order, would run).
            let mut arrivals: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
            for to in self.engine_nodes.clone() {
                if let Some(at) = self.transit(index, to) {
                    arrivals.entry(at).or_default().push(to);
                }
            }
            for (at, to) in arrivals {
                let tx = tx.clone();
                self.schedule(at, Event::InsertTx { to, id, tx });
            }
        } else {
            let robot = slot.robot;
            let message = Arc::new(Message::Tx(tx));
            for to in self.engine_nodes.clone() {
                self.send(index, robot, to, message.clone(), false);
            }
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
                Event::Deliver {
                    to,
                    from,
                    payload,
                    verified,
                } => {
                    let message = match payload {
                        Payload::Decoded(m) => Message::clone(&m),
                        Payload::Encoded(bytes) => match NetMessage::decode(&bytes, &self.team) {
                            Ok(decoded) => decoded.message,
                            Err(_) => continue,
                        },
                    };
                    let input = if verified {
                        Input::Verified { from, message }
                    } else {
                        Input::Message { from, message }
                    };
                    self.deliver_input(to, input);
                }
                Event::Timer { node, timer } => self.deliver_input(node, Input::Timeout(timer)),
                Event::InsertTx { to, id, tx } => {
                    for to in to {
                        if let Some(node) = self.slots.get_mut(to).and_then(|s| s.node.as_mut()) {
                            let app = node.engine_mut().app_mut();
                            let _ = app.insert_checked_shared(id, tx.clone());
                        }
                    }
                }
            }
        }
        self.now = self.now.max(tick);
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

    fn deliver_input(&mut self, index: usize, input: Input) {
        let now = self.now;
        let mut effects = Vec::new();
        if let Some(slot) = self.slots.get_mut(index) {
            let Some(node) = slot.node.as_mut() else {
                return;
            };
            if slot.last_tick < now {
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
                    let verified = self.check_signatures(&message);
                    let message = Arc::new(message);
                    for target in self.robot_nodes.get(&to).cloned().unwrap_or_default() {
                        if target != index {
                            self.send(index, robot, target, message.clone(), verified);
                        }
                    }
                }
                Effect::Broadcast(message) => {
                    let verified = self.check_signatures(&message);
                    let message = Arc::new(message);
                    for target in self.engine_nodes.clone() {
                        if target != index {
                            self.send(index, robot, target, message.clone(), verified);
                        }
                    }
                }
                Effect::SetTimer {
                    timer,
                    duration_ticks,
                } => {
                    let at = self.now.saturating_add(duration_ticks.max(1));
                    self.schedule(at, Event::Timer { node: index, timer });
                }
                Effect::Persist(_) => {}
                Effect::Finalized(certified) => self.on_finalized(index, certified),
                Effect::EvidenceFound(evidence) => self.evidence.push((index, evidence)),
                Effect::TxRejected { .. } | Effect::Halted { .. } => {}
            }
        }
    }

    /// Whether every consensus signature of `message` holds against its signer's genesis key,
    /// checked through the network's shared cache (module docs). Off with `SHARE_VERIFICATION`.
    fn check_signatures(&mut self, message: &Message) -> bool {
        if !SHARE_VERIFICATION {
            return false;
        }
        let robots = &self.setup.genesis.robots;
        message
            .signed_items()
            .iter()
            .all(|(signer, namespace, bytes, signature)| {
                robots.get(*signer as usize).is_some_and(|robot| {
                    self.signatures
                        .verify(&robot.key, *namespace, bytes, signature)
                        .is_ok()
                })
            })
    }

    fn send(
        &mut self,
        from_index: usize,
        from: RobotId,
        to: usize,
        message: Arc<Message>,
        verified: bool,
    ) {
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
            || self.events.len() >= MAX_PENDING_EVENTS
        {
            self.messages_dropped += 1;
            return;
        }
        let copies = if self.rng.chance_ppm(self.setup.net.duplicate_ppm) {
            2
        } else {
            1
        };
        let payload = if self.setup.net.encode_messages {
            let envelope = NetMessage {
                team: self.team,
                message: Message::clone(&message),
            };
            match envelope.encode() {
                Ok(bytes) => Payload::Encoded(Arc::new(bytes)),
                Err(_) => return,
            }
        } else {
            Payload::Decoded(message)
        };
        for _ in 0..copies {
            let latency = self.rng.range(
                self.setup.net.latency_min_ticks,
                self.setup.net.latency_max_ticks,
            );
            let at = now.saturating_add(latency.max(1));
            self.schedule(
                at,
                Event::Deliver {
                    to,
                    from,
                    payload: payload.clone(),
                    verified,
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
            || self.events.len() >= MAX_PENDING_EVENTS
        {
            self.messages_dropped += 1;
            return None;
        }
        let latency = self.rng.range(
            self.setup.net.latency_min_ticks,
            self.setup.net.latency_max_ticks,
        );
        Some(now.saturating_add(latency.max(1)))
    }

    fn schedule(&mut self, at: u64, event: Event) {
        self.seq += 1;
        self.events.insert((at, self.seq), event);
    }

    fn on_finalized(&mut self, index: usize, certified: CertifiedBlock) {
        let honest = self.is_honest(index);
        let height = certified.block.header.height;
        let hash = certified.block.hash();
        if let Some(slot) = self.slots.get_mut(index) {
            slot.chain.push(certified.clone());
        }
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

    /// The light followers take the block once: certificate checked against their committee
    /// (one shared verification), block applied to the shared follower state.
    fn follow(&mut self, certified: CertifiedBlock) {
        if certified.block.header.height != self.follower.height() + 1 {
            return;
        }
        let committee = crate::consensus::app::VoterTable::new(self.follower.committee());
        if certified
            .certificate
            .verify_cached(&committee, &mut self.signatures)
            .is_err()
            || certified.certificate.block_hash != certified.block.hash()
        {
            return;
        }
        if self.follower.validate(&certified.block).is_err()
            || self.follower.commit(&certified.block).is_err()
        {
            return;
        }
        self.follower_chain.push(certified);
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
            if self.slots.get(index).is_some_and(|s| s.node.is_none()) {
                let engine = self.honest_engine(robot, self.follower.state().clone());
                if let Some(slot) = self.slots.get_mut(index) {
                    slot.node = Some(Box::new(engine));
                    slot.chain = self.follower_chain.clone();
                }
                self.engine_nodes.push(index);
                self.start_node(index);
            }
        }
    }
}

/// The chain of a node, as blocks.
pub fn blocks_of(chain: &[CertifiedBlock]) -> impl Iterator<Item = &Block> {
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
        .map(|(key, stake)| crate::genesis::GenesisRobot {
            key: key.public(),
            stake: crate::fixed::Stake::from_units(*stake),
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
