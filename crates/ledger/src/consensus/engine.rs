//! The Tendermint-style engine: one height at a time, rounds of propose / prevote / precommit,
//! as a pure state machine. `Engine::handle(Input) -> Vec<Effect>` is the only entry point.
//!
//! The rules (docs/PROTOCOL.md has them with the safety argument) follow "The latest gossip on
//! BFT consensus" (Buchman, Kwon, Milosevic 2018), Algorithm 1, line numbers in comments:
//! - StartRound (l.11): the leader proposes its valid block if it has one, else a new block.
//! - Prevote (l.22, l.28): for the proposal when it is valid and we are unlocked, locked on it, or
//!   it comes with a polka newer than our lock; else nil.
//! - Precommit (l.36): on a polka (prevotes of more than 2/3 of the power) for the proposal,
//!   lock on it and precommit it; on a nil polka, precommit nil (l.44).
//! - Decide (l.49): precommits of more than 2/3 for a block we hold and find valid.
//! - Round skip (l.55): messages of more than 1/3 of the power from a later round.
//! - Timeouts (l.57, l.61, l.65) move a stuck step on; they grow with the round.
//!
//! Everything the engine learns comes in as an [`Input`]; everything it wants done goes out as an
//! [`Effect`]. It never reads a clock: the host's logical time arrives as `Input::Tick`.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use crate::block::Block;
use crate::consensus::app::{App, VoterTable};
use crate::consensus::votes::{AddOutcome, VoteKeeper, is_one_third, is_quorum};
use crate::crypto::{Hash, Keypair};
use crate::error::{LedgerError, Result};
use crate::messages::{
    Certificate, CertifiedBlock, Equivocation, Gossip, MAX_GOSSIP_PROPOSALS, MAX_GOSSIP_VOTES,
    MAX_SYNC_BLOCKS, Message, Proposal, RobotId, SignedProposal, SignedProposalId, SignedVote,
    SyncRequest, SyncResponse, Vote, VoteKind, VoterSet,
};
use crate::tx::SignedTx;

/// Votes for rounds further than this ahead of ours are dropped (a bound on the vote tally a
/// faulty node can make us hold).
pub const MAX_ROUNDS_AHEAD: u32 = 64;
/// Most distinct blocks held for one height (proposals of all rounds).
pub const MAX_BLOCKS_PER_HEIGHT: usize = 64;
/// Most messages held for heights above ours, replayed when we get there.
pub const MAX_FUTURE_MESSAGES: usize = 4_096;
/// Finalized blocks (with certificates) kept in memory to answer sync requests.
pub const SYNC_CACHE_BLOCKS: usize = 256;
/// Equivocation ids remembered, to report each one once.
pub const MAX_EVIDENCE_SEEN: usize = 4_096;
/// Rule evaluations per input; each one changes the step, so a handful suffice.
const MAX_RULE_STEPS: usize = 64;

/// Timing and cadence of the engine, in the host's logical ticks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConsensusConfig {
    /// Wait for a proposal in round 0 (added to the block-cadence wait).
    pub timeout_propose_ticks: u64,
    /// Wait after a polka of any kind before precommitting nil.
    pub timeout_prevote_ticks: u64,
    /// Wait after precommits of any kind before moving to the next round.
    pub timeout_precommit_ticks: u64,
    /// Each round adds this to every timeout, so that rounds get long enough once the network
    /// is timely again (partial synchrony).
    pub timeout_increase_ticks: u64,
    /// No timeout grows past this many ticks (by rounds; the work allowance below comes on top).
    pub timeout_max_ticks: u64,
    /// Each timeout also waits this many ticks per 1000 transactions of the block at stake (the
    /// largest block seen at the height, or what the leader will take from the mempool), so that
    /// a round is never shorter than checking its block: without it, a node whose blocks take
    /// longer to validate than `timeout_max_ticks` changes rounds forever. 0 turns it off.
    pub timeout_per_1000_txs_ticks: u64,
    /// Period of the rebroadcast of our own messages and the gossip of the round's votes.
    pub rebroadcast_ticks: u64,
    /// Least ticks between two sync requests, or two sync answers to one peer.
    pub sync_retry_ticks: u64,
    /// B: the leader proposes once this many transactions wait...
    pub block_max_txs: usize,
    /// T: ...or once this many ticks passed since the last block, whichever is first.
    pub block_interval_ticks: u64,
}

impl Default for ConsensusConfig {
    fn default() -> Self {
        ConsensusConfig {
            timeout_propose_ticks: 8,
            timeout_prevote_ticks: 4,
            timeout_precommit_ticks: 4,
            timeout_increase_ticks: 2,
            timeout_max_ticks: 60,
            timeout_per_1000_txs_ticks: 0,
            rebroadcast_ticks: 3,
            sync_retry_ticks: 4,
            block_max_txs: 1_000,
            block_interval_ticks: 10,
        }
    }
}

impl ConsensusConfig {
    /// Takes B and T from the ledger rules.
    pub fn with_cadence(mut self, config: &crate::config::LedgerConfig) -> Self {
        self.block_max_txs = config.block_max_txs as usize;
        self.block_interval_ticks = config.block_interval_ticks;
        self
    }

    fn grow(&self, base: u64, round: u32) -> u64 {
        base.saturating_add(self.timeout_increase_ticks.saturating_mul(u64::from(round)))
            .min(self.timeout_max_ticks.max(base))
            .max(1)
    }

    /// The allowance for checking a block of `txs` transactions (rounded up).
    fn work(&self, txs: usize) -> u64 {
        self.timeout_per_1000_txs_ticks
            .saturating_mul(txs as u64)
            .div_ceil(1000)
    }
}

/// The step within a round.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Step {
    Propose,
    Prevote,
    Precommit,
}

/// What a timer is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum TimerKind {
    /// No proposal came in time: prevote nil.
    Propose,
    /// A polka of mixed votes and no decision: precommit nil.
    Prevote,
    /// Precommits of mixed votes and no decision: next round.
    Precommit,
    /// The block cadence (T ticks since the last block) may let the leader propose now.
    Cadence,
    /// Rebroadcast our messages and gossip the round's votes.
    Rebroadcast,
}

/// A timer: the host fires `Input::Timeout(timer)` after the duration it was set with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Timer {
    pub kind: TimerKind,
    pub height: u64,
    pub round: u32,
}

/// Everything the engine can be told.
#[derive(Debug, Clone)]
pub enum Input {
    /// A message from peer `from` (the robot the transport says sent it).
    Message { from: RobotId, message: Message },
    /// A message whose consensus signatures (every item of [`Message::signed_items`]) the host
    /// already checked against the signers' keys (genesis keys: they never change). The engine
    /// skips exactly those checks; everything else is checked as for `Message`. This is how a
    /// host that hands one message to many engines (the simulated network) or that checked it
    /// on its receive thread (the node) spares each engine the same ed25519 verification.
    Verified { from: RobotId, message: Message },
    /// A transaction submitted by the local robot.
    SubmitTx(SignedTx),
    /// A timer set earlier fired.
    Timeout(Timer),
    /// The host's logical time is now `tick` (never goes back).
    Tick(u64),
}

/// Everything the engine can ask the host to do.
#[derive(Debug, Clone)]
pub enum Effect {
    Send {
        to: RobotId,
        message: Message,
    },
    Broadcast(Message),
    SetTimer {
        timer: Timer,
        duration_ticks: u64,
    },
    /// Store this block and certificate before acting on `Finalized` (it is final already).
    Persist(CertifiedBlock),
    /// A block is final at its height; the state has moved past it.
    Finalized(CertifiedBlock),
    /// An author signed two conflicting messages; an `Evidence` transaction is on its way.
    EvidenceFound(Equivocation),
    /// A transaction the local robot submitted was refused.
    TxRejected {
        tx: Hash,
        reason: LedgerError,
    },
    /// A finalized block failed to apply: the node must stop (its state and the chain disagree).
    Halted {
        height: u64,
        reason: LedgerError,
    },
}

/// A block seen at this height, and whether it is valid on top of our state (checked once).
#[derive(Debug, Clone)]
struct BlockEntry {
    block: Block,
    valid: Option<bool>,
}

/// The "for the first time" rules of a round, so each fires once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Once {
    PrevoteTimer,
    PrecommitTimer,
    Polka,
    Proposed,
}

/// The messages of the height we just finished: late conflicting messages are still pinned on
/// their author.
#[derive(Debug, Clone)]
struct Finished {
    height: u64,
    committee: VoterTable,
    proposals: BTreeMap<u32, SignedProposalId>,
    votes: VoteKeeper<SignedVote>,
}

/// One node's consensus engine over an application `A`.
pub struct Engine<A: App> {
    app: A,
    keypair: Keypair,
    me: RobotId,
    config: ConsensusConfig,
    now: u64,
    last_commit_tick: u64,
    halted: bool,
    // ---- the height being decided ----
    height: u64,
    round: u32,
    step: Step,
    locked: Option<(u32, Hash)>,
    valid: Option<(u32, Hash)>,
    committee: VoterTable,
    leader_weights: Vec<(RobotId, u64)>,
    proposals: BTreeMap<u32, SignedProposalId>,
    blocks: BTreeMap<Hash, BlockEntry>,
    votes: VoteKeeper<SignedVote>,
    once: BTreeSet<(u32, Once)>,
    own_votes: BTreeMap<(u32, VoteKind), SignedVote>,
    own_proposal: Option<SignedProposal>,
    // ---- beyond the height ----
    /// Messages for later heights, with whether their signatures were verified by the host.
    future: VecDeque<(RobotId, Message, bool)>,
    recent: VecDeque<CertifiedBlock>,
    finished: Option<Finished>,
    evidence_seen: BTreeSet<Hash>,
    evidence_order: VecDeque<Hash>,
    last_sync_request: Option<u64>,
    last_sync_answer: BTreeMap<RobotId, u64>,
    last_round_help: BTreeMap<RobotId, u64>,
    gossip_turn: u64,
}

impl<A: App> Engine<A> {
    /// An engine for robot `me` on top of `app` (the state of the last finalized block). Call
    /// [`Engine::start`] once to get the first effects.
    pub fn new(app: A, keypair: Keypair, me: RobotId, config: ConsensusConfig) -> Engine<A> {
        let mut engine = Engine {
            app,
            keypair,
            me,
            config,
            now: 0,
            last_commit_tick: 0,
            halted: false,
            height: 0,
            round: 0,
            step: Step::Propose,
            locked: None,
            valid: None,
            committee: VoterTable::default(),
            leader_weights: Vec::new(),
            proposals: BTreeMap::new(),
            blocks: BTreeMap::new(),
            votes: VoteKeeper::default(),
            once: BTreeSet::new(),
            own_votes: BTreeMap::new(),
            own_proposal: None,
            future: VecDeque::new(),
            recent: VecDeque::new(),
            finished: None,
            evidence_seen: BTreeSet::new(),
            evidence_order: VecDeque::new(),
            last_sync_request: None,
            last_sync_answer: BTreeMap::new(),
            last_round_help: BTreeMap::new(),
            gossip_turn: 0,
        };
        engine.enter_height();
        engine
    }

    /// Starts round 0 of the next height and the rebroadcast timer.
    pub fn start(&mut self, now: u64) -> Vec<Effect> {
        let mut out = Vec::new();
        self.now = now;
        self.last_commit_tick = now;
        self.start_round(0, &mut out);
        self.set_timer(
            TimerKind::Rebroadcast,
            self.config.rebroadcast_ticks,
            &mut out,
        );
        self.advance(&mut out);
        out
    }

    /// The single entry point.
    pub fn handle(&mut self, input: Input) -> Vec<Effect> {
        let mut out = Vec::new();
        if self.halted {
            return out;
        }
        match input {
            Input::Tick(tick) => {
                self.now = self.now.max(tick);
                self.try_propose(&mut out);
            }
            Input::SubmitTx(tx) => self.on_submit(tx, &mut out),
            Input::Timeout(timer) => self.on_timeout(timer, &mut out),
            Input::Message { from, message } => self.on_message(from, message, false, &mut out),
            Input::Verified { from, message } => self.on_message(from, message, true, &mut out),
        }
        self.advance(&mut out);
        out
    }

    // ------------------------------------------------------------------ accessors

    pub fn app(&self) -> &A {
        &self.app
    }

    pub fn app_mut(&mut self) -> &mut A {
        &mut self.app
    }

    pub fn id(&self) -> RobotId {
        self.me
    }

    pub fn keypair(&self) -> &Keypair {
        &self.keypair
    }

    /// The height being decided (one above the last finalized block).
    pub fn height(&self) -> u64 {
        self.height
    }

    pub fn round(&self) -> u32 {
        self.round
    }

    pub fn step(&self) -> Step {
        self.step
    }

    pub fn locked(&self) -> Option<(u32, Hash)> {
        self.locked
    }

    pub fn now(&self) -> u64 {
        self.now
    }

    pub fn is_halted(&self) -> bool {
        self.halted
    }

    pub fn committee(&self) -> &VoterTable {
        &self.committee
    }

    /// Whether this node votes at the current height.
    pub fn is_member(&self) -> bool {
        self.committee.contains(self.me)
    }

    /// Hands the engine finalized blocks it did not finalize itself (a host that restarts from
    /// its store), so that it can answer sync requests for them. Only the last
    /// [`SYNC_CACHE_BLOCKS`] are kept; blocks above our finalized height are ignored.
    pub fn preload_recent(&mut self, blocks: impl IntoIterator<Item = CertifiedBlock>) {
        for certified in blocks {
            if certified.block.header.height >= self.height {
                continue;
            }
            if self.recent.len() >= SYNC_CACHE_BLOCKS {
                self.recent.pop_front();
            }
            self.recent.push_back(certified);
        }
    }

    /// The finalized blocks still held in memory (the last [`SYNC_CACHE_BLOCKS`]).
    pub fn recent_blocks(&self) -> impl Iterator<Item = &CertifiedBlock> {
        self.recent.iter()
    }

    /// The leader of `round` at the current height: a draw weighted by the Proof-of-Navigation
    /// leader weights, seeded by blake3(parent hash, height, round).
    pub fn leader(&self, round: u32) -> Option<RobotId> {
        draw_leader(
            &self.leader_weights,
            &self.app.last_hash(),
            self.height,
            round,
        )
    }

    // ------------------------------------------------------------------ height and round

    fn enter_height(&mut self) {
        self.height = self.app.height().saturating_add(1);
        self.round = 0;
        self.step = Step::Propose;
        self.locked = None;
        self.valid = None;
        self.committee = VoterTable::new(self.app.committee());
        self.leader_weights =
            leader_weights_in_committee(&self.app.leader_weights(), &self.committee);
        self.proposals.clear();
        self.blocks.clear();
        self.votes = VoteKeeper::default();
        self.once.clear();
        self.own_votes.clear();
        self.own_proposal = None;
    }

    /// StartRound (l.11).
    fn start_round(&mut self, round: u32, out: &mut Vec<Effect>) {
        self.round = round;
        self.step = Step::Propose;
        if !self.is_member() {
            return;
        }
        let wait = self.cadence_wait();
        let pending = self.app.pending_txs().min(self.config.block_max_txs);
        let propose_timeout = self
            .config
            .grow(self.config.timeout_propose_ticks, round)
            .saturating_add(self.config.work(pending.max(self.largest_block_txs())));
        if self.leader(round) == Some(self.me) {
            if round == 0 && wait > 0 {
                self.set_timer(TimerKind::Cadence, wait, out);
            }
            self.try_propose(out);
        }
        let extra = if round == 0 { wait } else { 0 };
        self.set_timer(
            TimerKind::Propose,
            propose_timeout.saturating_add(extra),
            out,
        );
    }

    /// Transactions in the largest block seen at this height (the work a round may have to do).
    fn largest_block_txs(&self) -> usize {
        self.blocks
            .values()
            .map(|entry| entry.block.txs.len())
            .max()
            .unwrap_or(0)
    }

    /// Ticks the leader of round 0 still waits for the block cadence (0 when it may propose).
    fn cadence_wait(&self) -> u64 {
        if self.app.pending_txs() >= self.config.block_max_txs {
            return 0;
        }
        let since = self.now.saturating_sub(self.last_commit_tick);
        self.config.block_interval_ticks.saturating_sub(since)
    }

    /// The leader proposes once per round; in round 0 only when the cadence allows.
    fn try_propose(&mut self, out: &mut Vec<Effect>) {
        if self.step != Step::Propose
            || !self.is_member()
            || self.leader(self.round) != Some(self.me)
            || self.once.contains(&(self.round, Once::Proposed))
            || (self.round == 0 && self.cadence_wait() > 0)
        {
            return;
        }
        let block = match self.valid.and_then(|(_, hash)| self.blocks.get(&hash)) {
            Some(entry) => entry.block.clone(),
            None => match self.app.propose(self.round, self.me, self.now) {
                Ok(block) => block,
                // Nothing to propose this round; the propose timeout moves everyone on.
                Err(_) => return,
            },
        };
        self.once.insert((self.round, Once::Proposed));
        let proposal = Proposal {
            height: self.height,
            round: self.round,
            pol_round: self.valid.map(|(round, _)| round),
            proposer: self.me,
            block,
        };
        let signed = proposal.sign(&self.keypair);
        out.push(Effect::Broadcast(Message::Proposal(signed.clone())));
        // A re-proposal carries its justification: the polka of `pol_round`, which nodes that
        // missed it need before they may prevote for a block they are not locked on (l.28).
        if let Some(gossip) = self.polka_bundle() {
            out.push(Effect::Broadcast(Message::Gossip(gossip)));
        }
        self.own_proposal = Some(signed.clone());
        // Our own signature: no need to check it.
        self.on_proposal(self.me, signed, true, out);
    }

    fn set_timer(&self, kind: TimerKind, duration_ticks: u64, out: &mut Vec<Effect>) {
        let timer = Timer {
            kind,
            height: self.height,
            round: self.round,
        };
        out.push(Effect::SetTimer {
            timer,
            duration_ticks: duration_ticks.max(1),
        });
    }

    // ------------------------------------------------------------------ inputs

    fn on_submit(&mut self, tx: SignedTx, out: &mut Vec<Effect>) {
        let id = tx.id();
        match self.app.submit_tx(tx.clone()) {
            Ok(()) => {
                out.push(Effect::Broadcast(Message::Tx(tx)));
                self.try_propose(out);
            }
            Err(reason) => out.push(Effect::TxRejected { tx: id, reason }),
        }
    }

    fn on_timeout(&mut self, timer: Timer, out: &mut Vec<Effect>) {
        if timer.kind == TimerKind::Rebroadcast {
            self.rebroadcast(out);
            self.set_timer(TimerKind::Rebroadcast, self.config.rebroadcast_ticks, out);
            return;
        }
        if timer.height != self.height || timer.round != self.round {
            return;
        }
        match timer.kind {
            TimerKind::Cadence => self.try_propose(out),
            // l.57: no proposal in time.
            TimerKind::Propose if self.step == Step::Propose => {
                self.cast(VoteKind::Prevote, None, out);
                self.step = Step::Prevote;
            }
            // l.61: polka of mixed votes, no decision.
            TimerKind::Prevote if self.step == Step::Prevote => {
                self.cast(VoteKind::Precommit, None, out);
                self.step = Step::Precommit;
            }
            // l.65: precommits of mixed votes, no decision.
            TimerKind::Precommit => self.start_round(self.round.saturating_add(1), out),
            _ => {}
        }
    }

    /// `verified`: the host already checked the message's consensus signatures (see
    /// [`Input::Verified`]).
    fn on_message(
        &mut self,
        from: RobotId,
        message: Message,
        verified: bool,
        out: &mut Vec<Effect>,
    ) {
        if let Some(height) = message.height() {
            if height > self.height {
                self.hold_future(from, message, verified);
                self.request_sync(from, out);
                return;
            }
            if height < self.height {
                self.on_stale(from, height, message, verified, out);
                return;
            }
        }
        match message {
            Message::Proposal(signed) => {
                self.help_lagging_round(from, signed.proposal.round, out);
                self.on_proposal(from, signed, verified, out);
            }
            Message::Vote(signed) => {
                if signed.vote.voter == from {
                    self.help_lagging_round(from, signed.vote.round, out);
                }
                self.on_vote(signed, verified, out);
            }
            Message::Gossip(gossip) => self.on_gossip(from, gossip, verified, out),
            Message::SyncRequest(request) => self.on_sync_request(from, request, out),
            Message::SyncResponse(response) => self.on_sync_response(response, out),
            Message::Tx(tx) => {
                // A peer already broadcast it; do not echo it.
                let _ = if verified {
                    self.app.submit_verified_tx(tx)
                } else {
                    self.app.submit_tx(tx)
                };
            }
        }
    }

    fn hold_future(&mut self, from: RobotId, message: Message, verified: bool) {
        if self.future.len() >= MAX_FUTURE_MESSAGES {
            self.future.pop_front();
        }
        self.future.push_back((from, message, verified));
    }

    /// A message for a height we finished: the sender may be behind (help it catch up), and the
    /// message may still prove an equivocation at that height.
    ///
    /// Only a sender more than one height behind gets blocks unasked. A message of the height we
    /// just finished is most often a late vote of a peer that finishes in the same tick (with a
    /// committee of 100, a third of the precommits arrive after our quorum), and answering each
    /// one sent the whole block to ~33 peers per height. A peer that truly missed the final
    /// precommits still catches up: our messages of the next height reach it, and it asks with a
    /// `SyncRequest` (`on_message` -> `request_sync`), which `on_sync_request` answers.
    fn on_stale(
        &mut self,
        from: RobotId,
        height: u64,
        message: Message,
        verified: bool,
        out: &mut Vec<Effect>,
    ) {
        if height.saturating_add(1) < self.height {
            self.answer_sync(from, height, out);
        }
        let Some(finished) = self.finished.as_mut() else {
            return;
        };
        if finished.height != height {
            return;
        }
        let mut found = Vec::new();
        let mut check_vote = |finished: &mut Finished, signed: SignedVote| {
            let vote = signed.vote;
            let Some((key, power)) = finished.committee.member(vote.voter) else {
                return;
            };
            if !verified && signed.verify(&key).is_err() {
                return;
            }
            if let AddOutcome::Conflict(first) = finished
                .votes
                .add(vote.round, vote.kind, vote.voter, power, vote.block, signed)
            {
                found.push(Equivocation::votes(first, signed));
            }
        };
        match message {
            Message::Vote(signed) => check_vote(finished, signed),
            Message::Gossip(gossip) => {
                for signed in gossip.votes {
                    check_vote(finished, signed);
                }
                for id in gossip.proposals {
                    if let Some(first) = finished.proposals.get(&id.id.round)
                        && first.id != id.id
                        && finished.committee.contains(id.id.proposer)
                    {
                        found.push(Equivocation::proposals(*first, id));
                    }
                }
            }
            Message::Proposal(signed) => {
                let id = signed.signed_id();
                if let Some(first) = finished.proposals.get(&id.id.round)
                    && first.id != id.id
                {
                    found.push(Equivocation::proposals(*first, id));
                }
            }
            _ => {}
        }
        for evidence in found {
            self.report(evidence, out);
        }
    }

    /// A proposal for our height: from the round's leader, correctly signed, block matching.
    fn on_proposal(
        &mut self,
        from: RobotId,
        signed: SignedProposal,
        verified: bool,
        out: &mut Vec<Effect>,
    ) {
        let _ = from;
        let id = signed.signed_id();
        if !self.accept_proposal_id(&id, verified, out) {
            return;
        }
        let hash = id.id.block_hash;
        if signed.proposal.block.header.height != self.height {
            return;
        }
        if !self.blocks.contains_key(&hash) && self.blocks.len() < MAX_BLOCKS_PER_HEIGHT {
            self.blocks.insert(
                hash,
                BlockEntry {
                    block: signed.proposal.block,
                    valid: None,
                },
            );
        }
    }

    /// Checks a signed proposal id (leader, signature, round bound) and records it; a second,
    /// different one from the same leader for the same round is an equivocation. Returns
    /// whether the id is the round's proposal.
    fn accept_proposal_id(
        &mut self,
        signed: &SignedProposalId,
        verified: bool,
        out: &mut Vec<Effect>,
    ) -> bool {
        let id = signed.id;
        if id.height != self.height || id.round > self.round.saturating_add(MAX_ROUNDS_AHEAD) {
            return false;
        }
        if self.leader(id.round) != Some(id.proposer) {
            return false;
        }
        if id.pol_round.is_some_and(|pol| pol >= id.round) {
            return false;
        }
        if let Some(first) = self.proposals.get(&id.round) {
            if first.id == id {
                return true;
            }
            if first.signature == signed.signature {
                return false;
            }
        }
        let Some((key, power)) = self.committee.member(id.proposer) else {
            return false;
        };
        if !verified && signed.verify(&key).is_err() {
            return false;
        }
        if let Some(first) = self.proposals.get(&id.round).copied() {
            self.report(Equivocation::proposals(first, *signed), out);
            return false;
        }
        self.proposals.insert(id.round, *signed);
        self.votes.note_author(id.round, id.proposer, power);
        true
    }

    fn on_vote(&mut self, signed: SignedVote, verified: bool, out: &mut Vec<Effect>) {
        let vote = signed.vote;
        if vote.height != self.height || vote.round > self.round.saturating_add(MAX_ROUNDS_AHEAD) {
            return;
        }
        let Some((key, power)) = self.committee.member(vote.voter) else {
            return;
        };
        // A vote we hold already needs no second signature check.
        let held = self
            .votes
            .round(vote.round)
            .is_some_and(|t| t.kind(vote.kind).holds(vote.voter, &vote.block));
        if held {
            return;
        }
        if !verified && signed.verify(&key).is_err() {
            return;
        }
        if let AddOutcome::Conflict(first) = self
            .votes
            .add(vote.round, vote.kind, vote.voter, power, vote.block, signed)
        {
            self.report(Equivocation::votes(first, signed), out);
        }
    }

    fn on_gossip(&mut self, from: RobotId, gossip: Gossip, verified: bool, out: &mut Vec<Effect>) {
        let _ = from;
        for id in gossip.proposals.iter().take(MAX_GOSSIP_PROPOSALS as usize) {
            self.accept_proposal_id(id, verified, out);
        }
        for vote in gossip.votes.into_iter().take(MAX_GOSSIP_VOTES as usize) {
            self.on_vote(vote, verified, out);
        }
    }

    // ------------------------------------------------------------------ voting

    /// Signs and broadcasts our vote (members only) and counts it.
    fn cast(&mut self, kind: VoteKind, block: Option<Hash>, out: &mut Vec<Effect>) {
        if !self.is_member() || self.own_votes.contains_key(&(self.round, kind)) {
            return;
        }
        let vote = Vote {
            kind,
            height: self.height,
            round: self.round,
            block,
            voter: self.me,
        };
        let signed = vote.sign(&self.keypair);
        self.own_votes.insert((self.round, kind), signed);
        out.push(Effect::Broadcast(Message::Vote(signed)));
        let power = self.committee.power(self.me);
        self.votes
            .add(self.round, kind, self.me, power, block, signed);
    }

    /// Whether the block is valid on top of our state (checked once per block).
    fn is_valid(&mut self, hash: &Hash) -> Option<bool> {
        let entry = self.blocks.get(hash)?;
        if let Some(valid) = entry.valid {
            return Some(valid);
        }
        let valid = entry.block.header.height == self.height
            && entry.block.header.parent == self.app.last_hash()
            && self.app.validate(&entry.block).is_ok();
        if let Some(entry) = self.blocks.get_mut(hash) {
            entry.valid = Some(valid);
        }
        Some(valid)
    }

    /// Applies the rules until none fires.
    fn advance(&mut self, out: &mut Vec<Effect>) {
        for _ in 0..MAX_RULE_STEPS {
            if self.halted || !self.step_rules(out) {
                break;
            }
        }
    }

    /// Tries each rule once, in protocol order; returns whether one changed the state.
    fn step_rules(&mut self, out: &mut Vec<Effect>) -> bool {
        let total = self.committee.total_power();
        if self.rule_decide(total, out) {
            return true;
        }
        // l.55: more than 1/3 of the power is in a later round: join it.
        let later = self
            .votes
            .rounds()
            .filter(|(round, tally)| {
                **round > self.round && is_one_third(tally.author_power(), total)
            })
            .map(|(round, _)| *round)
            .last();
        if let Some(round) = later {
            self.start_round(round, out);
            return true;
        }
        if !self.is_member() {
            return false;
        }
        let round = self.round;
        if self.step == Step::Propose && self.rule_prevote(round, total, out) {
            return true;
        }
        // l.34: a polka of any kind in our round starts the prevote timeout.
        if self.step == Step::Prevote
            && is_quorum(self.votes.power_any(round, VoteKind::Prevote), total)
            && self.once.insert((round, Once::PrevoteTimer))
        {
            let ticks = self
                .config
                .grow(self.config.timeout_prevote_ticks, round)
                .saturating_add(self.config.work(self.largest_block_txs()));
            self.set_timer(TimerKind::Prevote, ticks, out);
        }
        if self.step >= Step::Prevote && self.rule_polka(round, total, out) {
            return true;
        }
        // l.44: a nil polka: precommit nil.
        if self.step == Step::Prevote
            && is_quorum(self.votes.power_for(round, VoteKind::Prevote, &None), total)
        {
            self.cast(VoteKind::Precommit, None, out);
            self.step = Step::Precommit;
            return true;
        }
        // l.47: precommits of any kind in our round start the precommit timeout.
        if is_quorum(self.votes.power_any(round, VoteKind::Precommit), total)
            && self.once.insert((round, Once::PrecommitTimer))
        {
            let ticks = self
                .config
                .grow(self.config.timeout_precommit_ticks, round)
                .saturating_add(self.config.work(self.largest_block_txs()));
            self.set_timer(TimerKind::Precommit, ticks, out);
        }
        false
    }

    /// l.22 and l.28: prevote on the round's proposal.
    fn rule_prevote(&mut self, round: u32, total: u64, out: &mut Vec<Effect>) -> bool {
        let Some(id) = self.proposals.get(&round).map(|p| p.id) else {
            return false;
        };
        let hash = id.block_hash;
        let Some(valid) = self.is_valid(&hash) else {
            return false;
        };
        let vote = match id.pol_round {
            None => {
                let free = self.locked.is_none_or(|(_, locked)| locked == hash);
                (valid && free).then_some(hash)
            }
            Some(pol) => {
                if !is_quorum(
                    self.votes.power_for(pol, VoteKind::Prevote, &Some(hash)),
                    total,
                ) {
                    return false;
                }
                let free = self
                    .locked
                    .is_none_or(|(lr, locked)| lr <= pol || locked == hash);
                (valid && free).then_some(hash)
            }
        };
        self.cast(VoteKind::Prevote, vote, out);
        self.step = Step::Prevote;
        true
    }

    /// l.36: a polka for the round's proposal: lock and precommit it (in the prevote step), and
    /// remember it as the valid block either way.
    fn rule_polka(&mut self, round: u32, total: u64, out: &mut Vec<Effect>) -> bool {
        if self.once.contains(&(round, Once::Polka)) {
            return false;
        }
        let Some(hash) = self.proposals.get(&round).map(|p| p.id.block_hash) else {
            return false;
        };
        if !is_quorum(
            self.votes.power_for(round, VoteKind::Prevote, &Some(hash)),
            total,
        ) {
            return false;
        }
        if self.is_valid(&hash) != Some(true) {
            return false;
        }
        self.once.insert((round, Once::Polka));
        if self.step == Step::Prevote {
            self.locked = Some((round, hash));
            self.cast(VoteKind::Precommit, Some(hash), out);
            self.step = Step::Precommit;
        }
        self.valid = Some((round, hash));
        true
    }

    /// l.49: precommits of more than 2/3 for a block we hold and find valid: decide it.
    fn rule_decide(&mut self, total: u64, out: &mut Vec<Effect>) -> bool {
        let candidate = self
            .votes
            .rounds()
            .find_map(|(round, tally)| tally.precommits.quorum_block(total).map(|h| (*round, h)));
        let Some((round, hash)) = candidate else {
            return false;
        };
        match self.is_valid(&hash) {
            Some(true) => {}
            // Final by the certificate, but we do not have the block: fetch it from a voter.
            None => {
                let peer = self.votes.round(round).and_then(|tally| {
                    tally
                        .precommits
                        .votes_for(&Some(hash))
                        .iter()
                        .map(|v| v.vote.voter)
                        .find(|v| *v != self.me)
                });
                if let Some(peer) = peer {
                    self.request_sync(peer, out);
                }
                return false;
            }
            // More than 2/3 precommitted a block we find invalid: faulty power is not below 1/3
            // or our state is wrong. Refuse to go on rather than break safety.
            Some(false) => return false,
        }
        let votes = self
            .votes
            .round(round)
            .map(|tally| tally.precommits.votes_for(&Some(hash)))
            .unwrap_or_default();
        let certificate = Certificate {
            height: self.height,
            round,
            block_hash: hash,
            votes,
        };
        let Some(block) = self.blocks.get(&hash).map(|entry| entry.block.clone()) else {
            return false;
        };
        self.commit(CertifiedBlock { block, certificate }, out);
        true
    }

    /// Applies a final block, reports it, and moves to the next height.
    fn commit(&mut self, certified: CertifiedBlock, out: &mut Vec<Effect>) {
        if let Err(reason) = self.app.commit(&certified.block) {
            self.halted = true;
            out.push(Effect::Halted {
                height: self.height,
                reason,
            });
            return;
        }
        out.push(Effect::Persist(certified.clone()));
        out.push(Effect::Finalized(certified.clone()));
        // Spread our view of the finished height once, so that conflicting votes of one author
        // that went to different nodes meet somewhere.
        if self.is_member() {
            let gossip = self.gossip_bundle(None);
            if let Some(peer) = self.next_gossip_peer() {
                out.push(Effect::Send {
                    to: peer,
                    message: Message::Gossip(gossip),
                });
            }
        }
        self.finished = Some(Finished {
            height: self.height,
            committee: std::mem::take(&mut self.committee),
            proposals: std::mem::take(&mut self.proposals),
            votes: std::mem::take(&mut self.votes),
        });
        if self.recent.len() >= SYNC_CACHE_BLOCKS {
            self.recent.pop_front();
        }
        self.recent.push_back(certified);
        self.last_commit_tick = self.now;
        self.enter_height();
        self.start_round(0, out);
        // Replay what arrived early for this height (and keep the rest).
        let held = std::mem::take(&mut self.future);
        for (from, message, verified) in held {
            match message.height() {
                Some(h) if h == self.height => self.on_message(from, message, verified, out),
                Some(h) if h > self.height => self.future.push_back((from, message, verified)),
                _ => {}
            }
        }
    }

    // ------------------------------------------------------------------ evidence

    fn report(&mut self, evidence: Equivocation, out: &mut Vec<Effect>) {
        let id = evidence.id();
        if !self.evidence_seen.insert(id) {
            return;
        }
        self.evidence_order.push_back(id);
        if self.evidence_order.len() > MAX_EVIDENCE_SEEN
            && let Some(old) = self.evidence_order.pop_front()
        {
            self.evidence_seen.remove(&old);
        }
        out.push(Effect::EvidenceFound(evidence));
        if let Some(tx) = self.app.evidence_tx(&evidence, self.me, &self.keypair)
            && self.app.submit_tx(tx.clone()).is_ok()
        {
            out.push(Effect::Broadcast(Message::Tx(tx)));
        }
    }

    // ------------------------------------------------------------------ gossip and sync

    /// Our own messages of the round again (they may have been lost), and every vote we hold
    /// for the round to one peer in turn.
    fn rebroadcast(&mut self, out: &mut Vec<Effect>) {
        if !self.is_member() {
            return;
        }
        if let Some(own) = &self.own_proposal
            && own.proposal.round == self.round
            && own.proposal.height == self.height
        {
            out.push(Effect::Broadcast(Message::Proposal(own.clone())));
        }
        for kind in [VoteKind::Prevote, VoteKind::Precommit] {
            if let Some(vote) = self.own_votes.get(&(self.round, kind)) {
                out.push(Effect::Broadcast(Message::Vote(*vote)));
            }
        }
        let gossip = self.gossip_bundle(Some(self.round));
        if let Some(peer) = self.next_gossip_peer() {
            out.push(Effect::Send {
                to: peer,
                message: Message::Gossip(gossip),
            });
            if let Some(polka) = self.polka_bundle() {
                out.push(Effect::Send {
                    to: peer,
                    message: Message::Gossip(polka),
                });
            }
        }
    }

    /// A peer at our height sends messages of an earlier round: it lacks what moved us on (a
    /// precommit quorum, or the messages of a later round). Send it every vote we hold from its
    /// round to ours, at most once per `sync_retry_ticks`.
    fn help_lagging_round(&mut self, peer: RobotId, peer_round: u32, out: &mut Vec<Effect>) {
        if peer_round >= self.round || peer == self.me || !self.committee.contains(peer) {
            return;
        }
        let last = self.last_round_help.get(&peer).copied();
        if last.is_some_and(|t| self.now < t + self.config.sync_retry_ticks) {
            return;
        }
        self.last_round_help.insert(peer, self.now);
        let mut votes = Vec::new();
        for (round, tally) in self.votes.rounds() {
            if *round < peer_round || *round > self.round {
                continue;
            }
            votes.extend(tally.prevotes.all_votes());
            votes.extend(tally.precommits.all_votes());
        }
        // The newest rounds matter most (they can pull the peer forward): keep those.
        if votes.len() > MAX_GOSSIP_VOTES as usize {
            votes.drain(..votes.len() - MAX_GOSSIP_VOTES as usize);
        }
        let proposals = self
            .proposals
            .range(peer_round..)
            .map(|(_, p)| *p)
            .take(MAX_GOSSIP_PROPOSALS as usize)
            .collect();
        let gossip = Gossip {
            height: self.height,
            proposals,
            votes,
        };
        out.push(Effect::Send {
            to: peer,
            message: Message::Gossip(gossip),
        });
    }

    /// The prevotes of the polka behind our valid block (Tendermint's proof-of-lock), if any.
    fn polka_bundle(&self) -> Option<Gossip> {
        let (round, hash) = self.valid?;
        let votes = self.votes.round(round)?.prevotes.votes_for(&Some(hash));
        let proposals = self
            .proposals
            .get(&round)
            .map(|p| vec![*p])
            .unwrap_or_default();
        Some(Gossip {
            height: self.height,
            proposals,
            votes,
        })
    }

    /// The proposals and votes we hold, for one round or for all.
    fn gossip_bundle(&self, round: Option<u32>) -> Gossip {
        let proposals: Vec<SignedProposalId> = self
            .proposals
            .iter()
            .filter(|(r, _)| round.is_none_or(|want| **r == want))
            .map(|(_, p)| *p)
            .take(MAX_GOSSIP_PROPOSALS as usize)
            .collect();
        let mut votes = Vec::new();
        for (r, tally) in self.votes.rounds() {
            if round.is_some_and(|want| *r != want) {
                continue;
            }
            votes.extend(tally.prevotes.all_votes());
            votes.extend(tally.precommits.all_votes());
        }
        votes.truncate(MAX_GOSSIP_VOTES as usize);
        Gossip {
            height: self.height,
            proposals,
            votes,
        }
    }

    /// Members in turn, skipping ourselves, so that over a few periods every member hears from
    /// every other.
    fn next_gossip_peer(&mut self) -> Option<RobotId> {
        let others: Vec<RobotId> = self.committee.ids().filter(|id| *id != self.me).collect();
        if others.is_empty() {
            return None;
        }
        let start = others.iter().position(|id| *id > self.me).unwrap_or(0);
        let turn = (self.gossip_turn % others.len() as u64) as usize;
        self.gossip_turn = self.gossip_turn.wrapping_add(1);
        others.get((start + turn) % others.len()).copied()
    }

    fn request_sync(&mut self, peer: RobotId, out: &mut Vec<Effect>) {
        if self
            .last_sync_request
            .is_some_and(|t| self.now < t + self.config.sync_retry_ticks)
        {
            return;
        }
        self.last_sync_request = Some(self.now);
        let request = SyncRequest {
            from_height: self.height,
        };
        out.push(Effect::Send {
            to: peer,
            message: Message::SyncRequest(request),
        });
    }

    fn on_sync_request(&mut self, from: RobotId, request: SyncRequest, out: &mut Vec<Effect>) {
        if request.from_height < self.height {
            self.answer_sync(from, request.from_height, out);
        }
    }

    /// Sends `peer` our finalized blocks from `from_height` on (at most [`MAX_SYNC_BLOCKS`]),
    /// at most once per `sync_retry_ticks`.
    fn answer_sync(&mut self, peer: RobotId, from_height: u64, out: &mut Vec<Effect>) {
        if peer == self.me {
            return;
        }
        let last = self.last_sync_answer.get(&peer).copied();
        if last.is_some_and(|t| self.now < t + self.config.sync_retry_ticks) {
            return;
        }
        let blocks: Vec<CertifiedBlock> = self
            .recent
            .iter()
            .filter(|c| c.block.header.height >= from_height)
            .take(MAX_SYNC_BLOCKS as usize)
            .cloned()
            .collect();
        if blocks.is_empty() {
            return;
        }
        self.last_sync_answer.insert(peer, self.now);
        out.push(Effect::Send {
            to: peer,
            message: Message::SyncResponse(SyncResponse { blocks }),
        });
    }

    /// Applies certified blocks in order: each certificate is checked against the committee of
    /// its height, and each block against the state, before it is applied.
    fn on_sync_response(&mut self, response: SyncResponse, out: &mut Vec<Effect>) {
        for certified in response.blocks.into_iter().take(MAX_SYNC_BLOCKS as usize) {
            let height = certified.block.header.height;
            if height < self.height {
                continue;
            }
            if self.check_certified(&certified).is_err() {
                return;
            }
            self.commit(certified, out);
            if self.halted {
                return;
            }
        }
    }

    /// A certified block for our height: the certificate is for this block at this height and
    /// holds more than 2/3 of the committee's power with valid signatures, and the block is valid.
    pub fn check_certified(&mut self, certified: &CertifiedBlock) -> Result<()> {
        let block = &certified.block;
        let certificate = &certified.certificate;
        if block.header.height != self.height || certificate.height != self.height {
            return Err(LedgerError::SyncOutOfOrder {
                block_height: block.header.height,
                expected_height: self.height,
            });
        }
        let hash = block.hash();
        if certificate.block_hash != hash {
            return Err(LedgerError::ProposalBlockMismatch {
                block: hash,
                signed: certificate.block_hash,
            });
        }
        certificate.verify(&self.committee)?;
        self.app.validate(block)
    }
}

/// Leader weights restricted to committee members with a positive weight; when none is left
/// (every weight 0), the members' voting power stands in, so a round always has a leader.
pub fn leader_weights_in_committee(
    weights: &[(RobotId, u64)],
    committee: &VoterTable,
) -> Vec<(RobotId, u64)> {
    let mut kept: Vec<(RobotId, u64)> = weights
        .iter()
        .filter(|(id, w)| *w > 0 && committee.contains(*id))
        .copied()
        .collect();
    kept.sort_by_key(|(id, _)| *id);
    kept.dedup_by_key(|(id, _)| *id);
    if kept.is_empty() {
        kept = committee
            .ids()
            .map(|id| (id, committee.power(id)))
            .collect();
    }
    kept
}

/// The deterministic weighted draw: `x = u128(blake3(parent || height || round)[..16]) mod
/// total`, then the first robot (in id order) whose cumulative weight exceeds `x`.
pub fn draw_leader(
    weights: &[(RobotId, u64)],
    parent: &Hash,
    height: u64,
    round: u32,
) -> Option<RobotId> {
    let total: u128 = weights.iter().map(|(_, w)| u128::from(*w)).sum();
    if total == 0 {
        return None;
    }
    let mut seed = Vec::with_capacity(32 + 8 + 4);
    seed.extend_from_slice(&parent.0);
    seed.extend_from_slice(&height.to_le_bytes());
    seed.extend_from_slice(&round.to_le_bytes());
    let digest = Hash::of(&seed);
    let mut low = [0u8; 16];
    low.copy_from_slice(&digest.0[..16]);
    let x = u128::from_le_bytes(low) % total;
    let mut cumulative: u128 = 0;
    for (id, weight) in weights {
        cumulative += u128::from(*weight);
        if x < cumulative {
            return Some(*id);
        }
    }
    weights.last().map(|(id, _)| *id)
}
