//! The consensus engine on arbitrary input sequences: four engines (robots 0 to 3, equal
//! stake), a network whose every delivery, drop, duplicate, replay and timer the input decides,
//! crashes and restarts from each node's disk (its persisted blocks and the last
//! `SignedRecord`), and robot 3 Byzantine besides: the input signs votes, proposals and sync
//! requests with its key on top of what its engine sends. Robots 0, 1 and 2 are honest, and
//! hold 3/4 of the power.
//!
//! Asserted:
//! - safety: no two engines finalize (or persist a certificate for) different blocks at one
//!   height, and each node's chain grows one height at a time;
//! - an honest robot never signs two different votes of one kind, or two different proposals,
//!   for one height and round, crashes and restarts included (what the signed record is for);
//! - every equivocation an engine reports is robot 3's;
//! - no engine halts (a finalized block that fails to apply).

use std::collections::{BTreeMap, VecDeque};

use arbitrary::{Arbitrary, Unstructured};
use navchain_consensus::messages::{Proposal, SyncRequest, SyncResponse};
use navchain_consensus::{
    ConsensusConfig, Effect, Engine, Input, LedgerApp, Message, SignedRecord, Timer,
    VerifiedMessage,
};
use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId};
use navchain_ledger::block::{Block, CertifiedBlock};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::mempool::Pooled;
use navchain_ledger::state::State;
use navchain_ledger::tx::{Observe, Transaction, TxBody};
use navchain_ledger::verify::{Verified, Verifier};
use navchain_ledger::votes::{Vote, VoteKind};

use crate::team;

/// Most steps one input runs.
pub const STEPS_MAX: usize = 160;
/// Most messages in flight; past it the oldest is lost.
pub const IN_FLIGHT_MAX: usize = 1024;
/// Most messages one `Flush` delivers.
pub const FLUSH_MAX: usize = 96;
/// Messages kept for replays, and blocks kept for Byzantine proposals and votes.
pub const HISTORY_MAX: usize = 64;
/// The Byzantine robot.
pub const BYZANTINE: RobotId = RobotId(3);
const NODES: usize = team::ROBOTS as usize;

#[derive(Arbitrary, Debug, Clone)]
pub enum Step {
    Deliver(u8),
    Duplicate(u8),
    Drop(u8),
    /// Deliver everything in flight in order (up to a bound), then a tick and the due timers.
    Flush,
    /// Logical time moves on by 1 + n % 16 ticks; every engine is told.
    Advance(u8),
    FireDue,
    /// A node's timer fires now, due or not.
    FireEarly(u8, u8),
    Crash(u8),
    Restart(u8),
    /// Robot n's node submits an observation of robot n.
    Submit(u8, u8),
    /// A message delivered before goes again to a node.
    Replay(u8, u8),
    /// Node `source` answers node `target`'s (unasked) sync from `from_height`.
    Sync {
        source: u8,
        target: u8,
        from_height: u8,
    },
    ByzVote {
        precommit: bool,
        height: u8,
        round: u8,
        block: BlockChoice,
        targets: u8,
    },
    ByzProposal {
        height: u8,
        round: u8,
        pol_round: Option<u8>,
        block: BlockChoice,
        targets: u8,
    },
    ByzSyncRequest {
        from_height: u8,
        targets: u8,
    },
}

#[derive(Arbitrary, Debug, Clone, Copy)]
pub enum BlockChoice {
    Nil,
    /// A block seen in a proposal before.
    Seen(u8),
    /// A new (valid) block on the state of node n, with this timestamp step.
    Fresh(u8, u8),
    /// A hash of no block.
    Unknown(u8),
}

/// What a node keeps across a crash.
#[derive(Default)]
struct Disk {
    chain: Vec<Verified<CertifiedBlock>>,
    record: Option<SignedRecord>,
}

struct Node {
    engine: Option<Engine<LedgerApp>>,
    timers: Vec<(u64, Timer)>,
    disk: Disk,
}

struct Net {
    nodes: Vec<Node>,
    genesis: State,
    config: ConsensusConfig,
    verifier: Verifier,
    now: u64,
    in_flight: VecDeque<(RobotId, usize, VerifiedMessage)>,
    history: VecDeque<(RobotId, VerifiedMessage)>,
    blocks: VecDeque<Verified<Block>>,
    /// The block each height finalized, as the first node to finalize it saw it.
    finalized: BTreeMap<u64, Hash>,
    /// Every honest vote seen: (voter, height, round, kind) -> block.
    honest_votes: BTreeMap<(RobotId, u64, u32, VoteKind), Option<Hash>>,
    /// Every honest proposal id seen: (proposer, height, round) -> (block, pol_round).
    honest_proposals: BTreeMap<(RobotId, u64, u32), (Hash, Option<u32>)>,
    next_nonce: Vec<u64>,
}

pub fn ledger_config() -> LedgerConfig {
    LedgerConfig {
        committee_size: 4,
        block_txs_max: 8,
        block_interval_ticks: 2,
        mempool_capacity: 64,
        ..LedgerConfig::default()
    }
}

fn genesis_state() -> State {
    match State::genesis(&team::genesis_with(&[10, 10, 10, 10]), &ledger_config()) {
        Ok(state) => state,
        Err(e) => unreachable!("the engine team's genesis is valid: {e}"),
    }
}

fn is_honest(robot: RobotId) -> bool {
    robot != BYZANTINE
}

impl Net {
    fn new() -> Net {
        let genesis = genesis_state();
        let config = ConsensusConfig::default().with_cadence(genesis.config());
        let mut net = Net {
            nodes: Vec::new(),
            verifier: Verifier::new(genesis.keys().clone(), 8192),
            config,
            now: 0,
            in_flight: VecDeque::new(),
            history: VecDeque::new(),
            blocks: VecDeque::new(),
            finalized: BTreeMap::new(),
            honest_votes: BTreeMap::new(),
            honest_proposals: BTreeMap::new(),
            next_nonce: vec![0; NODES],
            genesis,
        };
        for index in 0..NODES {
            net.nodes.push(Node {
                engine: None,
                timers: Vec::new(),
                disk: Disk::default(),
            });
            net.boot(index);
        }
        net
    }

    /// Starts node `index` from its disk alone (genesis, then its persisted blocks), handing
    /// the engine its last signed record, as a restarted `navchain node` does.
    fn boot(&mut self, index: usize) {
        let mut state = self.genesis.clone();
        for certified in &self.nodes[index].disk.chain {
            if let Err(e) = state.apply_block(&certified.block()) {
                panic!("node {index}'s own persisted chain does not replay: {e}");
            }
        }
        let restored = self.nodes[index].disk.record.clone().map(|record| {
            match record.verify(&mut self.verifier) {
                Ok(record) => record,
                Err(e) => panic!("node {index}'s own signed record does not verify: {e}"),
            }
        });
        let robot = RobotId(index as u32);
        let key = team::keys()[index].clone();
        let mut engine = Engine::new(LedgerApp::new(state), key, robot, self.config.clone());
        let effects = engine.start(self.now, restored);
        self.nodes[index].engine = Some(engine);
        self.apply(index, effects);
    }

    fn crash(&mut self, index: usize) {
        let node = &mut self.nodes[index];
        node.engine = None;
        node.timers.clear();
        self.in_flight.retain(|(_, to, _)| *to != index);
    }

    fn input(&mut self, index: usize, input: Input) {
        let Some(engine) = self.nodes[index].engine.as_mut() else {
            return;
        };
        let effects = engine.handle(input);
        self.apply(index, effects);
    }

    /// Checks what an honest robot signed against everything it signed before.
    fn note_signed(&mut self, message: &VerifiedMessage) {
        let mut votes = Vec::new();
        let mut proposals = Vec::new();
        match message {
            VerifiedMessage::Vote(v) => votes.push(v.vote),
            VerifiedMessage::Proposal(p) => proposals.push(p.id.id),
            VerifiedMessage::Gossip {
                proposals: p,
                votes: v,
                ..
            } => {
                votes.extend(v.iter().map(|v| v.vote));
                proposals.extend(p.iter().map(|p| p.id));
            }
            _ => {}
        }
        for vote in votes.into_iter().filter(|v| is_honest(v.voter)) {
            let key = (vote.voter, vote.height, vote.round, vote.kind);
            let first = *self.honest_votes.entry(key).or_insert(vote.block);
            assert_eq!(
                first, vote.block,
                "honest robot {} signed two {:?}s at height {} round {}",
                vote.voter, vote.kind, vote.height, vote.round
            );
        }
        for id in proposals.into_iter().filter(|p| is_honest(p.proposer)) {
            let key = (id.proposer, id.height, id.round);
            let value = (id.block_hash, id.pol_round);
            let first = *self.honest_proposals.entry(key).or_insert(value);
            assert_eq!(
                first, value,
                "honest robot {} signed two proposals at height {} round {}",
                id.proposer, id.height, id.round
            );
        }
        if let VerifiedMessage::Proposal(p) = message {
            self.remember_block(p.block.clone());
        }
    }

    fn remember_block(&mut self, block: Verified<Block>) {
        if self.blocks.len() >= HISTORY_MAX {
            self.blocks.pop_front();
        }
        self.blocks.push_back(block);
    }

    /// Puts a checked message in flight from `from` to each of `targets`.
    fn send(&mut self, from: RobotId, message: VerifiedMessage, targets: &[usize]) {
        self.note_signed(&message);
        if self.history.len() >= HISTORY_MAX {
            self.history.pop_front();
        }
        self.history.push_back((from, message.clone()));
        for &to in targets {
            if to == from.index() {
                continue;
            }
            if self.in_flight.len() >= IN_FLIGHT_MAX {
                self.in_flight.pop_front();
            }
            self.in_flight.push_back((from, to, message.clone()));
        }
    }

    /// Checks a message an engine sent, as the network's entry does.
    fn verify(&mut self, index: usize, message: Message) -> VerifiedMessage {
        match VerifiedMessage::verify(&mut self.verifier, message) {
            Ok(verified) => verified,
            Err(e) => panic!("engine {index} sent a message that does not verify: {e}"),
        }
    }

    fn apply(&mut self, index: usize, effects: Vec<Effect>) {
        let robot = RobotId(index as u32);
        let everyone: Vec<usize> = (0..NODES).collect();
        for effect in effects {
            match effect {
                Effect::Send { to, message } => {
                    let message = self.verify(index, message);
                    if to.index() < NODES {
                        self.send(robot, message, &[to.index()]);
                    }
                }
                Effect::Broadcast(message) => {
                    let message = self.verify(index, message);
                    self.send(robot, message, &everyone);
                }
                Effect::SetTimer {
                    timer,
                    duration_ticks,
                } => {
                    let at = self.now.saturating_add(duration_ticks.max(1));
                    self.nodes[index].timers.push((at, timer));
                }
                Effect::RecordSigned(record) => self.nodes[index].disk.record = Some(record),
                Effect::Persist(certified) => {
                    let chain = &mut self.nodes[index].disk.chain;
                    let height = certified.block.header.height;
                    assert_eq!(
                        height,
                        chain.len() as u64 + 1,
                        "node {index} persisted height {height} on a chain of {}",
                        chain.len()
                    );
                    self.check_final(index, &certified);
                    self.nodes[index].disk.chain.push(certified);
                }
                Effect::Finalized(certified) => self.check_final(index, &certified),
                Effect::SendBlocks { to, from_height } => {
                    self.answer_sync(index, to.index(), from_height);
                }
                Effect::EvidenceFound(evidence) => assert_eq!(
                    evidence.offender(),
                    BYZANTINE,
                    "engine {index} pinned an equivocation on an honest robot: {evidence:?}"
                ),
                Effect::TxRejected { .. } => {}
                Effect::Halted { height, reason } => {
                    panic!("engine {index} halted at height {height}: {reason}")
                }
            }
        }
    }

    fn check_final(&mut self, index: usize, certified: &Verified<CertifiedBlock>) {
        let height = certified.block.header.height;
        let hash = certified.block.hash();
        assert_eq!(
            certified.certificate.block_hash, hash,
            "node {index} finalized a block its certificate does not name"
        );
        let first = *self.finalized.entry(height).or_insert(hash);
        assert_eq!(
            first, hash,
            "safety: node {index} finalized another block at height {height}"
        );
    }

    fn answer_sync(&mut self, source: usize, target: usize, from_height: u64) {
        if target >= NODES {
            return;
        }
        let chain = &self.nodes[source].disk.chain;
        let first = usize::try_from(from_height.saturating_sub(1)).unwrap_or(usize::MAX);
        let held: Vec<Verified<CertifiedBlock>> = chain.get(first..).unwrap_or(&[]).to_vec();
        if held.is_empty() {
            return;
        }
        let count = SyncResponse::fill(held.iter().map(|c| CertifiedBlock::clone(c.get())))
            .blocks
            .len();
        let blocks = held.into_iter().take(count).collect();
        self.send(
            RobotId(source as u32),
            VerifiedMessage::SyncResponse(blocks),
            &[target],
        );
    }

    fn deliver(&mut self, index: usize, keep: bool) {
        let Some(position) = index.checked_rem(self.in_flight.len()) else {
            return;
        };
        let entry = if keep {
            self.in_flight.get(position).cloned()
        } else {
            self.in_flight.remove(position)
        };
        if let Some((from, to, message)) = entry {
            self.input(to, Input::Message { from, message });
        }
    }

    fn advance(&mut self, ticks: u64) {
        self.now += ticks;
        for index in 0..NODES {
            self.input(index, Input::Tick(self.now));
        }
    }

    fn fire_due(&mut self) {
        for index in 0..NODES {
            let now = self.now;
            let timers = &mut self.nodes[index].timers;
            timers.sort_by_key(|(at, _)| *at);
            let due: Vec<Timer> = timers
                .iter()
                .filter(|(at, _)| *at <= now)
                .map(|(_, t)| *t)
                .collect();
            timers.retain(|(at, _)| *at > now);
            for timer in due {
                self.input(index, Input::Timeout(timer));
            }
        }
    }

    fn fire_early(&mut self, node: u8, which: u8) {
        let index = usize::from(node) % NODES;
        let timers = &mut self.nodes[index].timers;
        let Some(position) = usize::from(which).checked_rem(timers.len()) else {
            return;
        };
        let (_, timer) = timers.remove(position);
        self.input(index, Input::Timeout(timer));
    }

    fn flush(&mut self) {
        for _ in 0..FLUSH_MAX {
            let Some((from, to, message)) = self.in_flight.pop_front() else {
                break;
            };
            self.input(to, Input::Message { from, message });
        }
        self.advance(1);
        self.fire_due();
    }

    fn submit(&mut self, robot: u8, landmark: u8) {
        let robot = team::robot(robot);
        let nonce = self.next_nonce[robot.index()];
        self.next_nonce[robot.index()] += 1;
        let tx = Transaction {
            nonce,
            body: TxBody::Observe(Observe {
                robot,
                tick: self.now,
                recognitions: vec![Recognition::new(
                    LandmarkId(u32::from(landmark) % team::LANDMARKS),
                    Quality(5_000),
                )],
            }),
        }
        .sign(&team::keys()[robot.index()], None);
        match self.verifier.verify(tx) {
            Ok(tx) => self.input(robot.index(), Input::SubmitTx(Pooled::new(tx))),
            Err(e) => panic!("a transaction signed by its robot did not verify: {e}"),
        }
    }

    fn replay(&mut self, which: u8, to: u8) {
        let Some(position) = usize::from(which).checked_rem(self.history.len()) else {
            return;
        };
        if let Some((from, message)) = self.history.get(position).cloned() {
            self.input(usize::from(to) % NODES, Input::Message { from, message });
        }
    }

    /// The height a Byzantine message is about: around the height of node `of`.
    fn height_near(&self, of: u8) -> u64 {
        let base = self.nodes[usize::from(of) % NODES]
            .engine
            .as_ref()
            .map_or(1, |e| e.height());
        match of / 64 {
            0 => base,
            1 => base + 1,
            2 => base.saturating_sub(1).max(1),
            _ => base + 2,
        }
    }

    fn block_hash(&mut self, choice: BlockChoice, height: u64, round: u32) -> Option<Hash> {
        match choice {
            BlockChoice::Nil => None,
            BlockChoice::Unknown(b) => Some(Hash([b; 32])),
            choice => self.block(choice, height, round).map(|b| b.hash()),
        }
    }

    /// A block for a Byzantine proposal or vote.
    fn block(&mut self, choice: BlockChoice, height: u64, round: u32) -> Option<Verified<Block>> {
        match choice {
            BlockChoice::Seen(i) => {
                let position = usize::from(i).checked_rem(self.blocks.len())?;
                self.blocks.get(position).cloned()
            }
            BlockChoice::Fresh(node, step) => {
                let engine = self.nodes[usize::from(node) % NODES].engine.as_ref()?;
                let state = engine.app().state();
                if state.height() + 1 != height {
                    return None;
                }
                let timestamp = state.last_timestamp() + u64::from(step);
                let block = state.propose_block(round, BYZANTINE, timestamp, Vec::new());
                self.remember_block(block.clone());
                Some(block)
            }
            BlockChoice::Nil | BlockChoice::Unknown(_) => None,
        }
    }

    fn byz_send(&mut self, message: Message, targets: u8) {
        let message = match VerifiedMessage::verify(&mut self.verifier, message) {
            Ok(message) => message,
            Err(e) => panic!("a message signed with robot 3's key did not verify: {e}"),
        };
        let targets: Vec<usize> = (0..NODES).filter(|i| targets & (1 << i) != 0).collect();
        self.send(BYZANTINE, message, &targets);
    }

    fn byz_vote(&mut self, precommit: bool, height: u8, round: u8, block: BlockChoice, to: u8) {
        let height = self.height_near(height);
        let round = u32::from(round % 8);
        let vote = Vote {
            kind: if precommit {
                VoteKind::Precommit
            } else {
                VoteKind::Prevote
            },
            height,
            round,
            block: self.block_hash(block, height, round),
            voter: BYZANTINE,
        };
        let signed = vote.sign(&team::keys()[BYZANTINE.index()]);
        self.byz_send(Message::Vote(signed), to);
    }

    fn byz_proposal(
        &mut self,
        height: u8,
        round: u8,
        pol_round: Option<u8>,
        block: BlockChoice,
        to: u8,
    ) {
        let height = self.height_near(height);
        let round = u32::from(round % 8);
        let Some(block) = self.block(block, height, round) else {
            return;
        };
        let proposal = Proposal {
            height,
            round,
            block: block.into_inner(),
            pol_round: pol_round.map(|r| u32::from(r % 8)),
            proposer: BYZANTINE,
        };
        let signed = proposal.sign(&team::keys()[BYZANTINE.index()]);
        self.byz_send(Message::Proposal(signed), to);
    }

    fn step(&mut self, step: Step) {
        match step {
            Step::Deliver(i) => self.deliver(usize::from(i), false),
            Step::Duplicate(i) => self.deliver(usize::from(i), true),
            Step::Drop(i) => {
                if let Some(position) = usize::from(i).checked_rem(self.in_flight.len()) {
                    self.in_flight.remove(position);
                }
            }
            Step::Flush => self.flush(),
            Step::Advance(n) => self.advance(1 + u64::from(n % 16)),
            Step::FireDue => self.fire_due(),
            Step::FireEarly(node, which) => self.fire_early(node, which),
            Step::Crash(n) => self.crash(usize::from(n) % NODES),
            Step::Restart(n) => {
                let index = usize::from(n) % NODES;
                if self.nodes[index].engine.is_none() {
                    self.boot(index);
                }
            }
            Step::Submit(robot, landmark) => self.submit(robot, landmark),
            Step::Replay(which, to) => self.replay(which, to),
            Step::Sync {
                source,
                target,
                from_height,
            } => self.answer_sync(
                usize::from(source) % NODES,
                usize::from(target) % NODES,
                u64::from(from_height % 8),
            ),
            Step::ByzVote {
                precommit,
                height,
                round,
                block,
                targets,
            } => self.byz_vote(precommit, height, round, block, targets),
            Step::ByzProposal {
                height,
                round,
                pol_round,
                block,
                targets,
            } => self.byz_proposal(height, round, pol_round, block, targets),
            Step::ByzSyncRequest {
                from_height,
                targets,
            } => {
                let request = SyncRequest::sign(
                    u64::from(from_height % 8),
                    BYZANTINE,
                    &team::keys()[BYZANTINE.index()],
                );
                self.byz_send(Message::SyncRequest(request), targets);
            }
        }
    }
}

/// One input: a sequence of steps. Returns the highest finalized height (for the seed test).
pub fn run(data: &[u8]) -> u64 {
    let mut u = Unstructured::new(data);
    let mut net = Net::new();
    for _ in 0..STEPS_MAX {
        if u.is_empty() {
            break;
        }
        let Ok(step) = Step::arbitrary(&mut u) else {
            break;
        };
        net.step(step);
    }
    net.finalized.keys().next_back().copied().unwrap_or(0)
}
