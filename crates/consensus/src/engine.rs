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
//! [`Effect`]. It never reads a clock: the host's logical time arrives as `Input::Tick`. Every
//! message it takes is a [`VerifiedMessage`] (signatures checked where it entered the node), so
//! the engine checks no signature.
//!
//! Restart: before it sends a proposal or vote it has just signed, the engine asks the host to
//! record what it signed at the height ([`Effect::RecordSigned`], a [`SignedRecord`]). A host
//! that restarts hands the last record back to [`Engine::start`]; the engine then re-sends those
//! messages instead of signing anything that could contradict them, takes back its lock, and
//! votes on (CometBFT's privval last-sign-state, with the lock). It never signs at a height or
//! round below the record's.
//!
//! Catch-up: a node that sees messages of a later height, or a precommit quorum for a block it
//! does not hold, sends a signed [`SyncRequest`]; a node asked for blocks it has (or that sees a
//! peer more than one height behind) asks its host to send them ([`Effect::SendBlocks`]), at
//! most once per `sync_retry_ticks` per robot. The host reads them from its store and sends as
//! many as fit one message; the asker asks again for the rest.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use navchain_core::{Hash, RobotId};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::block::{Block, Txs};
use navchain_ledger::codec::{Decode, Encode, Reader, put_list, put_u32, put_u64, put_version};
use navchain_ledger::committee::Committee;
use navchain_ledger::committee::{is_one_third, is_quorum};
use navchain_ledger::crypto::Keypair;
use navchain_ledger::error::{DecodeError, LedgerError};
use navchain_ledger::mempool::Pooled;
use navchain_ledger::tx::SignedTx;
use navchain_ledger::verify::{Verified, Verifier};
use navchain_ledger::votes::{
    CERTIFICATE_VOTES_MAX, Certificate, Equivocation, ProposalId, SignedProposalId, SignedVote,
    Vote, VoteKind,
};

use crate::app::App;
use crate::error::{ConsensusError, Result};
use crate::messages::{
    GOSSIP_PROPOSALS_MAX, GOSSIP_VOTES_MAX, Gossip, Message, Proposal, SYNC_BLOCKS_MAX,
    SignedProposal, SyncRequest, VerifiedMessage, VerifiedProposal,
};
use crate::tally::{AddOutcome, VoteKeeper};

/// Votes for rounds further than this ahead of ours are dropped (a bound on the vote tally a
/// faulty node can make us hold).
pub const ROUNDS_AHEAD_MAX: u32 = 64;
/// Most distinct blocks held for one height (proposals of all rounds).
pub const BLOCKS_PER_HEIGHT_MAX: usize = 64;
/// Most messages held for heights above ours, replayed when we get there.
pub const FUTURE_MESSAGES_MAX: usize = 4_096;
/// Equivocation ids remembered, to report each one once.
pub const EVIDENCE_SEEN_MAX: usize = 4_096;
/// Rounds of our own votes a signed record keeps (the newest); older rounds no peer still waits
/// in once the team has moved this far.
pub const RECORD_ROUNDS_MAX: u32 = 128;
/// Robots whose last sync answer time is remembered (for the per-robot rate limit).
pub const SYNC_PEERS_MAX: usize = 4_096;
/// Rule evaluations per input; each one changes the step, so a handful suffice.
const RULE_STEPS_MAX: usize = 64;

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
    pub timeout_ticks_max: u64,
    /// Each timeout also waits this many ticks per 1000 transactions of the block at stake (the
    /// largest block seen at the height, or what the leader will take from the mempool), so that
    /// a round is never shorter than checking its block: without it, a node whose blocks take
    /// longer to validate than `timeout_ticks_max` changes rounds forever. 0 turns it off.
    pub timeout_ticks_per_1000_txs: u64,
    /// Period of the rebroadcast of our own messages and the gossip of the round's votes.
    pub rebroadcast_ticks: u64,
    /// Least ticks between two sync requests, or two sync answers to one peer.
    pub sync_retry_ticks: u64,
    /// B: the leader proposes once this many transactions wait...
    pub block_txs_max: usize,
    /// T: ...or once this many ticks passed since the last block, whichever is first.
    pub block_interval_ticks: u64,
    /// Eager proposals: the leader of round 0 proposes as soon as a transaction waits (at the
    /// height's start, at a tick, or on a submit), instead of waiting out T. A host that
    /// receives transactions in bursts hands the engine a `Tick` after each burst, so the
    /// burst goes into one block. A node's choice, not a
    /// ledger rule: blocks are valid either way. Under load the block in flight batches what
    /// arrives meanwhile, so blocks grow with the rate; with few transactions there are more,
    /// smaller blocks. Off by default (the paper's cadence).
    pub propose_eagerly: bool,
}

impl Default for ConsensusConfig {
    fn default() -> Self {
        ConsensusConfig {
            timeout_propose_ticks: 8,
            timeout_prevote_ticks: 4,
            timeout_precommit_ticks: 4,
            timeout_increase_ticks: 2,
            timeout_ticks_max: 60,
            timeout_ticks_per_1000_txs: 0,
            rebroadcast_ticks: 3,
            sync_retry_ticks: 4,
            block_txs_max: 1_000,
            block_interval_ticks: 10,
            propose_eagerly: false,
        }
    }
}

impl ConsensusConfig {
    /// Takes B and T from the ledger rules.
    pub fn with_cadence(mut self, config: &navchain_ledger::config::LedgerConfig) -> Self {
        self.block_txs_max = config.block_txs_max as usize;
        self.block_interval_ticks = config.block_interval_ticks;
        self
    }

    fn grow(&self, base: u64, round: u32) -> u64 {
        base.saturating_add(self.timeout_increase_ticks.saturating_mul(u64::from(round)))
            .min(self.timeout_ticks_max.max(base))
            .max(1)
    }

    /// The allowance for checking a block of `txs` transactions (rounded up).
    fn work(&self, txs: usize) -> u64 {
        self.timeout_ticks_per_1000_txs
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
    /// A message from peer `from` (the robot the transport says sent it; informational, the
    /// engine trusts signatures, not names), its signatures checked by the host.
    Message {
        from: RobotId,
        message: VerifiedMessage,
    },
    /// A transaction submitted by the local robot (signed by its node, checked like any other).
    SubmitTx(Pooled),
    /// A timer set earlier fired.
    Timeout(Timer),
    /// The host's logical time is now `tick` (never goes back).
    Tick(u64),
}

/// Everything the engine can ask the host to do, in order.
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
    /// Persist this record of what we signed at the height, replacing the last one, before
    /// carrying out any effect that follows (they send what it records). See [`SignedRecord`].
    RecordSigned(SignedRecord),
    /// Store this block and certificate before acting on `Finalized` (it is final already).
    Persist(Verified<CertifiedBlock>),
    /// A block is final at its height; the state has moved past it.
    Finalized(Verified<CertifiedBlock>),
    /// Send robot `to` our finalized blocks from `from_height` on, as many as one
    /// `SyncResponse` holds (`SyncResponse::fill`), from the host's store.
    SendBlocks {
        to: RobotId,
        from_height: u64,
    },
    /// An author signed two conflicting messages; an `Evidence` transaction is on its way.
    EvidenceFound(Equivocation),
    /// The pool refused a transaction: one the local robot submitted (`from: None`), or one a
    /// peer gossiped (`from: Some(peer)`, whatever the reason, duplicates included). A host
    /// tells the sender why (docs/NETWORK.md, "Refusals").
    TxRejected {
        tx: Hash,
        from: Option<RobotId>,
        reason: LedgerError,
    },
    /// A finalized block failed to apply: the node must stop (its state and the chain disagree).
    Halted {
        height: u64,
        reason: LedgerError,
    },
}

/// What this node signed at one height, for the host to persist before sending it and to hand
/// back after a restart: the highest round it signed in, its proposal id of that round, its
/// votes of every round of the height (the newest [`RECORD_ROUNDS_MAX`] rounds), and its lock
/// with the proof behind it (the newest non-nil precommit of the height, which Tendermint's lock
/// follows, the locked block and the polka of prevotes that justified it). That is enough never
/// to contradict itself and to keep the team live after a crash: the engine signs only in its
/// current round, which never goes back, so nothing below `round` is signed again; it re-sends
/// what it signed, also to a peer still in an earlier round (which may need exactly those votes
/// to move on); and a locked node that leads re-proposes its locked block with its polka, which
/// every node may prevote. Bounded: one proposal, two votes per recorded round, one lock, one
/// block and one polka (a committee's prevotes). Encoding in docs/FORMAT.md.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SignedRecord {
    pub height: u64,
    pub round: u32,
    pub proposals: Vec<SignedProposalId>,
    pub votes: Vec<SignedVote>,
    pub lock: Option<SignedVote>,
    pub lock_polka: Vec<SignedVote>,
    pub lock_block: Option<Block>,
}

impl Encode for SignedRecord {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u64(out, self.height);
        put_u32(out, self.round);
        put_list(out, &self.proposals);
        put_list(out, &self.votes);
        navchain_ledger::codec::put_option(out, &self.lock);
        put_list(out, &self.lock_polka);
        navchain_ledger::codec::put_option(out, &self.lock_block);
    }
}

impl Decode for SignedRecord {
    fn decode(r: &mut Reader<'_>) -> std::result::Result<Self, DecodeError> {
        r.version("signed record")?;
        Ok(SignedRecord {
            height: r.u64("signed record height")?,
            round: r.u32("signed record round")?,
            proposals: r.list(1, "signed record proposals")?,
            votes: r.list(2 * RECORD_ROUNDS_MAX, "signed record votes")?,
            lock: r.option("signed record lock")?,
            lock_polka: r.list(CERTIFICATE_VOTES_MAX, "signed record polka")?,
            lock_block: r.option("signed record block")?,
        })
    }
}

impl SignedRecord {
    /// Checks every signature of a record read back from disk (a boundary like the network):
    /// the proposal ids, the votes, the lock, its polka and its block's transactions.
    pub fn verify(self, verifier: &mut Verifier) -> Result<VerifiedRecord> {
        let mut all = |votes: Vec<SignedVote>| {
            verifier
                .verify_all(votes)
                .into_iter()
                .collect::<std::result::Result<Vec<_>, LedgerError>>()
        };
        let votes = all(self.votes)?;
        let lock_polka = all(self.lock_polka)?;
        let lock = all(self.lock.into_iter().collect())?.pop();
        let proposals = verifier
            .verify_all(self.proposals)
            .into_iter()
            .collect::<std::result::Result<Vec<_>, LedgerError>>()?;
        let lock_block = match self.lock_block {
            Some(block) => Some(verifier.verify(block)?),
            None => None,
        };
        Ok(VerifiedRecord {
            height: self.height,
            round: self.round,
            proposals,
            votes,
            lock,
            lock_polka,
            lock_block,
        })
    }
}

/// A [`SignedRecord`] whose signatures were checked where it was read: what the engine takes
/// back after a restart.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct VerifiedRecord {
    pub height: u64,
    pub round: u32,
    pub proposals: Vec<Verified<SignedProposalId>>,
    pub votes: Vec<Verified<SignedVote>>,
    pub lock: Option<Verified<SignedVote>>,
    pub lock_polka: Vec<Verified<SignedVote>>,
    pub lock_block: Option<Verified<Block>>,
}

impl VerifiedRecord {
    /// A record that says only "sign nothing below `height`" (a store that kept no more).
    pub fn floor(height: u64) -> VerifiedRecord {
        VerifiedRecord {
            height,
            ..VerifiedRecord::default()
        }
    }
}

/// A block seen at this height, and whether it is valid on top of our state (checked once).
#[derive(Debug, Clone)]
struct BlockEntry {
    block: Verified<Block>,
    valid: Option<bool>,
}

/// The "for the first time" rules of a round, so each fires once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Once {
    PrevoteTimer,
    PrecommitTimer,
    Polka,
    Proposed,
    /// We sent this round's leader the proposal and polka of our valid block.
    AidedLeader,
}

/// The messages of the height we just finished: late conflicting messages are still pinned on
/// their author.
#[derive(Debug, Clone)]
struct Finished {
    height: u64,
    committee: Committee,
    proposals: BTreeMap<u32, SignedProposalId>,
    votes: VoteKeeper<Verified<SignedVote>>,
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
    /// The precommit behind `locked` (for the signed record).
    lock_vote: Option<SignedVote>,
    valid: Option<(u32, Hash)>,
    committee: Committee,
    leader_weights: Vec<(RobotId, u64)>,
    proposals: BTreeMap<u32, SignedProposalId>,
    blocks: BTreeMap<Hash, BlockEntry>,
    votes: VoteKeeper<Verified<SignedVote>>,
    once: BTreeSet<(u32, Once)>,
    own_votes: BTreeMap<(u32, VoteKind), SignedVote>,
    /// Our proposal of this height: its id signed here, its block built from the pool's checked
    /// transactions (see [`Engine::own_proposal_checked`]); broadcast as `signed()`.
    own_proposal: Option<VerifiedProposal>,
    /// Our proposal ids of this height by round (also those restored after a restart, whose
    /// block we may no longer hold).
    own_proposal_ids: BTreeMap<u32, SignedProposalId>,
    /// The record handed back after a restart, for a height we have not reached yet: nothing is
    /// signed below its height, and it is applied on entering it.
    restored: Option<VerifiedRecord>,
    // ---- beyond the height ----
    /// Messages for later heights.
    future: VecDeque<(RobotId, VerifiedMessage)>,
    finished: Option<Finished>,
    evidence_seen: BTreeSet<Hash>,
    evidence_order: VecDeque<Hash>,
    last_sync_request: Option<u64>,
    last_sync_answer: BTreeMap<RobotId, u64>,
    last_round_help: BTreeMap<RobotId, u64>,
    gossip_turn: u64,
    /// Which voter of a block we lack is asked next.
    sync_turn: u64,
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
            lock_vote: None,
            valid: None,
            committee: Committee::default(),
            leader_weights: Vec::new(),
            proposals: BTreeMap::new(),
            blocks: BTreeMap::new(),
            votes: VoteKeeper::default(),
            once: BTreeSet::new(),
            own_votes: BTreeMap::new(),
            own_proposal: None,
            own_proposal_ids: BTreeMap::new(),
            restored: None,
            future: VecDeque::new(),
            finished: None,
            evidence_seen: BTreeSet::new(),
            evidence_order: VecDeque::new(),
            last_sync_request: None,
            last_sync_answer: BTreeMap::new(),
            last_round_help: BTreeMap::new(),
            gossip_turn: 0,
            sync_turn: 0,
        };
        engine.enter_height();
        engine
    }

    /// Starts the engine: round 0 of the next height (or, after a restart, the round of the last
    /// [`SignedRecord`] the host persisted, with what it records) and the rebroadcast timer.
    pub fn start(&mut self, now: u64, restored: Option<VerifiedRecord>) -> Vec<Effect> {
        let mut out = Vec::new();
        self.now = now;
        self.last_commit_tick = now;
        self.restored = restored.filter(|record| record.height >= self.height);
        let round = self.restore_signed();
        self.start_round(round, &mut out);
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
            // A peer's transaction changes only the pool, and no rule reads the pool: the
            // rules stood at their fixed point after the last input, so they are not run
            // again. A team at full load hands every engine one of these per transaction.
            Input::Message {
                from,
                message: VerifiedMessage::Tx(tx),
            } => {
                self.on_peer_tx(from, tx, &mut out);
                return out;
            }
            Input::Message { from, message } => self.on_message(from, message, &mut out),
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

    pub fn committee(&self) -> &Committee {
        &self.committee
    }

    /// Whether this node votes at the current height.
    pub fn is_member(&self) -> bool {
        self.committee.is_member(self.me)
    }

    /// Whether this node may sign at the current height: not below the height of a record
    /// handed back after a restart that it has not reached yet.
    fn may_sign(&self) -> bool {
        self.restored
            .as_ref()
            .is_none_or(|record| record.height <= self.height)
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
        self.lock_vote = None;
        self.valid = None;
        self.committee = self.app.committee();
        self.leader_weights =
            leader_weights_in_committee(&self.app.leader_weights(), &self.committee);
        self.proposals.clear();
        self.blocks.clear();
        self.votes = VoteKeeper::default();
        self.once.clear();
        self.own_votes.clear();
        self.own_proposal = None;
        self.own_proposal_ids.clear();
    }

    /// Takes back what a restart record says we signed at this height (see [`SignedRecord`]):
    /// our votes (counted again), our proposal ids (never proposed again), our lock with its
    /// block and polka (so we may re-propose it). Returns the round to start in. A record for a
    /// later height waits (we sign nothing until then).
    fn restore_signed(&mut self) -> u32 {
        let Some(record) = self.restored.take() else {
            return 0;
        };
        if record.height != self.height {
            if record.height > self.height {
                self.restored = Some(record);
            }
            return 0;
        }
        for signed in record.proposals.iter().filter(|p| p.id.proposer == self.me) {
            self.own_proposal_ids.insert(signed.id.round, **signed);
            self.once.insert((signed.id.round, Once::Proposed));
        }
        if let Some(block) = record.lock_block {
            let hash = block.hash();
            if block.header.height == self.height {
                self.blocks.insert(hash, BlockEntry { block, valid: None });
            }
        }
        let mine =
            |v: &Verified<SignedVote>| v.vote.voter == self.me && v.vote.height == self.height;
        let own: Vec<Verified<SignedVote>> = record
            .votes
            .into_iter()
            .chain(record.lock.clone())
            .filter(|v| mine(v))
            .collect();
        for signed in own.iter().chain(&record.lock_polka) {
            let vote = signed.vote;
            if vote.height != self.height {
                continue;
            }
            let power = self.committee.power_of(vote.voter);
            self.votes.add(
                vote.round,
                vote.kind,
                vote.voter,
                power,
                vote.block,
                signed.clone(),
            );
        }
        for signed in &own {
            self.own_votes
                .insert((signed.vote.round, signed.vote.kind), **signed);
        }
        if let Some(lock) = record.lock.filter(|l| mine(l))
            && let Some(block) = lock.vote.block
        {
            self.locked = Some((lock.vote.round, block));
            // The polka behind the lock makes it our valid block too (Tendermint's validValue is
            // never older than the lock), so we re-propose it when we lead.
            self.valid = Some((lock.vote.round, block));
            self.lock_vote = Some(*lock);
        }
        record.round
    }

    /// The record of what we signed at this height so far (see [`SignedRecord`]).
    fn signed_record(&self) -> SignedRecord {
        let round = self
            .own_votes
            .keys()
            .map(|(round, _)| *round)
            .chain(self.own_proposal_ids.keys().copied())
            .max()
            .unwrap_or(self.round);
        SignedRecord {
            height: self.height,
            round,
            proposals: self
                .own_proposal_ids
                .get(&round)
                .copied()
                .into_iter()
                .collect(),
            votes: self
                .own_votes
                .iter()
                .filter(|((r, _), _)| r.saturating_add(RECORD_ROUNDS_MAX) > round)
                .map(|(_, vote)| *vote)
                .collect(),
            lock: self.lock_vote,
            lock_polka: self
                .locked
                .and_then(|(round, hash)| {
                    let tally = self.votes.round(round)?;
                    Some(tally.prevotes.votes_for(&Some(hash)))
                })
                .unwrap_or_default()
                .into_iter()
                .map(|v| *v)
                .collect(),
            lock_block: self
                .locked
                .and_then(|(_, hash)| self.blocks.get(&hash))
                .map(|entry| Block::clone(&entry.block)),
        }
    }

    /// StartRound (l.11).
    fn start_round(&mut self, round: u32, out: &mut Vec<Effect>) {
        self.round = round;
        self.step = Step::Propose;
        if !self.is_member() {
            return;
        }
        let wait = self.cadence_wait();
        let pending = self.app.pending_txs().min(self.config.block_txs_max);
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
        let pending = self.app.pending_txs();
        if pending >= self.config.block_txs_max || (self.config.propose_eagerly && pending > 0) {
            return 0;
        }
        let since = self.now.saturating_sub(self.last_commit_tick);
        self.config.block_interval_ticks.saturating_sub(since)
    }

    /// The leader proposes once per round; in round 0 only when the cadence allows.
    fn try_propose(&mut self, out: &mut Vec<Effect>) {
        if self.step != Step::Propose
            || !self.is_member()
            || !self.may_sign()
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
        let id = ProposalId {
            height: self.height,
            round: self.round,
            pol_round: self.valid.map(|(round, _)| round),
            proposer: self.me,
            block_hash: block.hash(),
        };
        let Ok(signed_id) = Verified::<SignedProposalId>::sign(id, &self.keypair, self.app.keys())
        else {
            return;
        };
        self.once.insert((self.round, Once::Proposed));
        self.own_proposal_ids.insert(self.round, *signed_id);
        out.push(Effect::RecordSigned(self.signed_record()));
        let proposal = VerifiedProposal {
            id: signed_id,
            block,
        };
        out.push(Effect::Broadcast(Message::Proposal(proposal.signed())));
        // A re-proposal carries its justification: the polka of `pol_round`, which nodes that
        // missed it need before they may prevote for a block they are not locked on (l.28).
        if let Some(gossip) = self.polka_bundle() {
            out.push(Effect::Broadcast(Message::Gossip(gossip)));
        }
        self.own_proposal = Some(proposal.clone());
        self.on_proposal(proposal, out);
    }

    /// `signed` in its checked form, when it is exactly this engine's own proposal of this
    /// height as it broadcast it (same signed id and signature, same header, the same shared
    /// transaction list): its id was signed here and its block was built from transactions the
    /// pool holds checked, so checking it again would only repeat those checks. The simulated
    /// network uses it at its door; anything else (another proposal, a changed copy) is `None`
    /// and is checked as usual.
    pub fn own_proposal_checked(&self, signed: &SignedProposal) -> Option<VerifiedProposal> {
        let own = self.own_proposal.as_ref()?;
        let same = *own.id.get() == signed.signed_id()
            && own.block.header == signed.proposal.block.header
            && Txs::ptr_eq(&own.block.txs, &signed.proposal.block.txs);
        same.then(|| own.clone())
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

    fn on_submit(&mut self, pooled: Pooled, out: &mut Vec<Effect>) {
        let id = pooled.id;
        let tx = SignedTx::clone(&pooled.tx);
        match self.app.submit_tx(pooled) {
            Ok(()) => {
                out.push(Effect::Broadcast(Message::Tx(tx)));
                self.try_propose(out);
            }
            Err(reason) => out.push(Effect::TxRejected {
                tx: id,
                from: None,
                reason,
            }),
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

    fn on_message(&mut self, from: RobotId, message: VerifiedMessage, out: &mut Vec<Effect>) {
        if let Some(height) = message.height() {
            if height > self.height {
                self.hold_future(from, message);
                let _ = self.request_sync(from, out);
                return;
            }
            if height < self.height {
                self.on_stale(from, height, message, out);
                return;
            }
        }
        match message {
            VerifiedMessage::Proposal(proposal) => {
                self.help_lagging_round(from, proposal.id.id.round, out);
                self.on_proposal(*proposal, out);
            }
            VerifiedMessage::Vote(signed) => {
                if signed.vote.voter == from {
                    self.help_lagging_round(from, signed.vote.round, out);
                }
                self.on_vote(signed, out);
            }
            VerifiedMessage::Gossip {
                proposals, votes, ..
            } => self.on_gossip(proposals, votes, out),
            VerifiedMessage::SyncRequest(request) => self.on_sync_request(request, out),
            VerifiedMessage::SyncResponse(blocks) => self.on_sync_response(blocks, out),
            VerifiedMessage::Tx(tx) => self.on_peer_tx(from, tx, out),
        }
    }

    /// A transaction a peer gossiped: into the pool. A peer already broadcast it, so it is not
    /// echoed.
    fn on_peer_tx(&mut self, from: RobotId, tx: Pooled, out: &mut Vec<Effect>) {
        let id = tx.id;
        if let Err(reason) = self.app.submit_tx(tx) {
            out.push(Effect::TxRejected {
                tx: id,
                from: Some(from),
                reason,
            });
        }
    }

    fn hold_future(&mut self, from: RobotId, message: VerifiedMessage) {
        if self.future.len() >= FUTURE_MESSAGES_MAX {
            self.future.pop_front();
        }
        self.future.push_back((from, message));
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
        message: VerifiedMessage,
        out: &mut Vec<Effect>,
    ) {
        if height.saturating_add(1) < self.height {
            // Only a sender that signed something in the message is answered: a name alone
            // proves nothing, and made-up names must not each cost us an answer.
            if signed_by(&message, from) {
                self.answer_sync(from, height, out);
            }
        }
        let Some(finished) = self.finished.as_mut() else {
            return;
        };
        if finished.height != height {
            return;
        }
        let mut found = Vec::new();
        let mut check_vote = |finished: &mut Finished, signed: Verified<SignedVote>| {
            let vote = signed.vote;
            let Some(power) = finished.committee.member(vote.voter).map(|m| m.power) else {
                return;
            };
            let second = *signed;
            if let AddOutcome::Conflict(first) = finished
                .votes
                .add(vote.round, vote.kind, vote.voter, power, vote.block, signed)
            {
                found.push(Equivocation::votes(*first, second));
            }
        };
        match message {
            VerifiedMessage::Vote(signed) => check_vote(finished, signed),
            VerifiedMessage::Gossip {
                proposals, votes, ..
            } => {
                for signed in votes {
                    check_vote(finished, signed);
                }
                for id in proposals {
                    if let Some(first) = finished.proposals.get(&id.id.round)
                        && first.id.proposer == id.id.proposer
                        && first.id != id.id
                        && finished.committee.is_member(id.id.proposer)
                    {
                        found.push(Equivocation::proposals(*first, *id));
                    }
                }
            }
            VerifiedMessage::Proposal(proposal) => {
                let id = *proposal.id;
                // The round's proposal was its leader's: another robot's proposal for that
                // round is no equivocation of the leader (found by fuzzing: it framed one).
                if let Some(first) = finished.proposals.get(&id.id.round)
                    && first.id.proposer == id.id.proposer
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

    /// A proposal for our height: from the round's leader, block matching its signed hash.
    fn on_proposal(&mut self, proposal: VerifiedProposal, out: &mut Vec<Effect>) {
        if !self.accept_proposal_id(&proposal.id, out) {
            return;
        }
        let hash = proposal.id.id.block_hash;
        if proposal.block.hash() != hash || proposal.block.header.height != self.height {
            return;
        }
        let id = proposal.id.id;
        if !self.blocks.contains_key(&hash) && self.blocks.len() < BLOCKS_PER_HEIGHT_MAX {
            self.blocks.insert(
                hash,
                BlockEntry {
                    block: proposal.block,
                    valid: None,
                },
            );
        }
        self.aid_leader(&id, out);
    }

    /// The leader of our round proposes a block other than our valid one, and justifies it
    /// with no polka as recent as ours: it missed the polka we hold (a leader that restarted,
    /// or was cut off, in that round). Unless it learns of it, every node locked on our valid
    /// block prevotes nil on whatever it proposes, and when only such leaders are drawn (the
    /// draw is weighted, and a robot with no navigability never leads) the height never ends
    /// (found by the 100,000-seed campaign: seed 24837). Tendermint's gossip assumption says
    /// every correct node gets every proposal and vote; we give it the one that matters: the
    /// proposal of our valid round, with its polka, once per round.
    fn aid_leader(&mut self, id: &ProposalId, out: &mut Vec<Effect>) {
        let Some((valid_round, valid_hash)) = self.valid else {
            return;
        };
        if id.round != self.round
            || id.proposer == self.me
            || id.block_hash == valid_hash
            || id.pol_round.is_some_and(|pol| pol >= valid_round)
            || self.once.contains(&(self.round, Once::AidedLeader))
        {
            return;
        }
        let Some(signed_id) = self.proposals.get(&valid_round).copied() else {
            return;
        };
        let Some(entry) = self.blocks.get(&valid_hash) else {
            return;
        };
        if signed_id.id.block_hash != valid_hash {
            return;
        }
        self.once.insert((self.round, Once::AidedLeader));
        let proposal = SignedProposal {
            proposal: Proposal {
                height: self.height,
                round: valid_round,
                block: Block::clone(&entry.block),
                pol_round: signed_id.id.pol_round,
                proposer: signed_id.id.proposer,
            },
            signature: signed_id.signature,
        };
        out.push(Effect::Send {
            to: id.proposer,
            message: Message::Proposal(proposal),
        });
        if let Some(polka) = self.polka_bundle() {
            out.push(Effect::Send {
                to: id.proposer,
                message: Message::Gossip(polka),
            });
        }
    }

    /// Checks a signed proposal id (leader, round bound) and records it; a second, different
    /// one from the same leader for the same round is an equivocation. Returns whether the id
    /// is the round's proposal.
    fn accept_proposal_id(
        &mut self,
        signed: &Verified<SignedProposalId>,
        out: &mut Vec<Effect>,
    ) -> bool {
        let id = signed.id;
        if id.height != self.height || id.round > self.round.saturating_add(ROUNDS_AHEAD_MAX) {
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
        let Some(power) = self.committee.member(id.proposer).map(|m| m.power) else {
            return false;
        };
        if let Some(first) = self.proposals.get(&id.round).copied() {
            self.report(Equivocation::proposals(first, **signed), out);
            return false;
        }
        self.proposals.insert(id.round, **signed);
        self.votes.note_author(id.round, id.proposer, power);
        true
    }

    fn on_vote(&mut self, signed: Verified<SignedVote>, out: &mut Vec<Effect>) {
        let vote = signed.vote;
        if vote.height != self.height || vote.round > self.round.saturating_add(ROUNDS_AHEAD_MAX) {
            return;
        }
        let Some(power) = self.committee.member(vote.voter).map(|m| m.power) else {
            return;
        };
        let second = *signed;
        if let AddOutcome::Conflict(first) = self
            .votes
            .add(vote.round, vote.kind, vote.voter, power, vote.block, signed)
        {
            self.report(Equivocation::votes(*first, second), out);
        }
    }

    fn on_gossip(
        &mut self,
        proposals: Vec<Verified<SignedProposalId>>,
        votes: Vec<Verified<SignedVote>>,
        out: &mut Vec<Effect>,
    ) {
        for id in proposals.iter().take(GOSSIP_PROPOSALS_MAX as usize) {
            self.accept_proposal_id(id, out);
        }
        for vote in votes.into_iter().take(GOSSIP_VOTES_MAX as usize) {
            self.on_vote(vote, out);
        }
    }

    // ------------------------------------------------------------------ voting

    /// Signs and broadcasts our vote (members only) and counts it.
    /// Records what we signed before it goes out ([`Effect::RecordSigned`]).
    fn cast(&mut self, kind: VoteKind, block: Option<Hash>, out: &mut Vec<Effect>) {
        if !self.is_member() || !self.may_sign() || self.own_votes.contains_key(&(self.round, kind))
        {
            return;
        }
        let vote = Vote {
            kind,
            height: self.height,
            round: self.round,
            block,
            voter: self.me,
        };
        let Ok(signed) = Verified::<SignedVote>::sign(vote, &self.keypair, self.app.keys()) else {
            return;
        };
        self.own_votes.insert((self.round, kind), *signed);
        if kind == VoteKind::Precommit && block.is_some() {
            self.lock_vote = Some(*signed);
        }
        out.push(Effect::RecordSigned(self.signed_record()));
        out.push(Effect::Broadcast(Message::Vote(*signed)));
        let power = self.committee.power_of(self.me);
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
        for _ in 0..RULE_STEPS_MAX {
            if self.halted || !self.step_rules(out) {
                break;
            }
        }
    }

    /// Tries each rule once, in protocol order; returns whether one changed the state.
    fn step_rules(&mut self, out: &mut Vec<Effect>) -> bool {
        let total = self.committee.total_power;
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
        if self.rule_valid_earlier(round, total) {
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

    /// A polka of an earlier round than ours, newer than our valid block, for a block we hold
    /// and find valid (its votes came late: after a restart, a partition, or from a peer that
    /// aids us as leader) becomes our valid block, so that we re-propose it when we lead
    /// (CometBFT does the same; l.36 looks at the current round only). Safety rests on locks,
    /// which this leaves alone: a re-proposal is checked by every receiver against its lock and
    /// the polka it names.
    fn rule_valid_earlier(&mut self, round: u32, total: u64) -> bool {
        let newer_than = self.valid.map(|(r, _)| r);
        let found = self
            .votes
            .rounds()
            .filter(|(r, _)| **r < round && newer_than.is_none_or(|v| **r > v))
            .filter_map(|(r, tally)| tally.prevotes.quorum_block(total).map(|h| (*r, h)))
            .last();
        let Some((polka_round, hash)) = found else {
            return false;
        };
        if self.is_valid(&hash) != Some(true) {
            return false;
        }
        self.valid = Some((polka_round, hash));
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
            // Final by the certificate, but we do not have the block: fetch it from a voter,
            // a different one each time (a voter that crashed since may have lost it too).
            None => {
                let voters: Vec<RobotId> = self
                    .votes
                    .round(round)
                    .map(|tally| {
                        tally
                            .precommits
                            .votes_for(&Some(hash))
                            .iter()
                            .map(|v| v.vote.voter)
                            .filter(|v| *v != self.me)
                            .collect()
                    })
                    .unwrap_or_default();
                let turn = usize::try_from(self.sync_turn).unwrap_or(0);
                if let Some(peer) = voters.get(turn % voters.len().max(1)).copied()
                    && self.request_sync(peer, out)
                {
                    self.sync_turn = self.sync_turn.wrapping_add(1);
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
        let certificate = Verified::<Certificate>::assemble(self.height, round, hash, votes);
        let Some(block) = self.blocks.get(&hash).map(|entry| entry.block.clone()) else {
            return false;
        };
        self.commit(Verified::<CertifiedBlock>::new(block, certificate), out);
        true
    }

    /// Applies a final block, reports it, and moves to the next height.
    fn commit(&mut self, certified: Verified<CertifiedBlock>, out: &mut Vec<Effect>) {
        if let Err(reason) = self.app.commit(&certified.block()) {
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
        self.last_commit_tick = self.now;
        self.enter_height();
        let round = self.restore_signed();
        self.start_round(round, out);
        // Replay what arrived early for this height (and keep the rest).
        let held = std::mem::take(&mut self.future);
        for (from, message) in held {
            match message.height() {
                Some(h) if h == self.height => self.on_message(from, message, out),
                Some(h) if h > self.height => self.future.push_back((from, message)),
                _ => {}
            }
        }
    }

    // ------------------------------------------------------------------ evidence

    fn report(&mut self, evidence: Equivocation, out: &mut Vec<Effect>) {
        // The ledger's own rule of what an equivocation is, checked again where one is made:
        // a proof that is none would pin an honest author (and its Evidence is refused).
        if evidence.check_conflict().is_err() {
            return;
        }
        let id = evidence.id();
        if !self.evidence_seen.insert(id) {
            return;
        }
        self.evidence_order.push_back(id);
        if self.evidence_order.len() > EVIDENCE_SEEN_MAX
            && let Some(old) = self.evidence_order.pop_front()
        {
            self.evidence_seen.remove(&old);
        }
        out.push(Effect::EvidenceFound(evidence));
        if let Some(tx) = self.app.evidence_tx(&evidence, self.me, &self.keypair) {
            let signed = SignedTx::clone(&tx);
            if self.app.submit_tx(Pooled::new(tx)).is_ok() {
                out.push(Effect::Broadcast(Message::Tx(signed)));
            }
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
            && own.id.id.round == self.round
            && own.id.id.height == self.height
        {
            out.push(Effect::Broadcast(Message::Proposal(own.signed())));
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
        if peer_round >= self.round || peer == self.me || !self.committee.is_member(peer) {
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
            votes.extend(tally.prevotes.all_votes().into_iter().map(|v| *v));
            votes.extend(tally.precommits.all_votes().into_iter().map(|v| *v));
        }
        // The newest rounds matter most (they can pull the peer forward): keep those.
        if votes.len() > GOSSIP_VOTES_MAX as usize {
            votes.drain(..votes.len() - GOSSIP_VOTES_MAX as usize);
        }
        let proposals = self
            .proposals
            .range(peer_round..)
            .map(|(_, p)| *p)
            .take(GOSSIP_PROPOSALS_MAX as usize)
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
        let votes = self
            .votes
            .round(round)?
            .prevotes
            .votes_for(&Some(hash))
            .into_iter()
            .map(|v| *v)
            .collect();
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
            .take(GOSSIP_PROPOSALS_MAX as usize)
            .collect();
        let mut votes = Vec::new();
        for (r, tally) in self.votes.rounds() {
            if round.is_some_and(|want| *r != want) {
                continue;
            }
            votes.extend(tally.prevotes.all_votes().into_iter().map(|v| *v));
            votes.extend(tally.precommits.all_votes().into_iter().map(|v| *v));
        }
        votes.truncate(GOSSIP_VOTES_MAX as usize);
        Gossip {
            height: self.height,
            proposals,
            votes,
        }
    }

    /// Members in turn, skipping ourselves, so that over a few periods every member hears from
    /// every other.
    fn next_gossip_peer(&mut self) -> Option<RobotId> {
        let others: Vec<RobotId> = self
            .committee
            .members
            .iter()
            .map(|m| m.id)
            .filter(|id| *id != self.me)
            .collect();
        if others.is_empty() {
            return None;
        }
        let start = others.iter().position(|id| *id > self.me).unwrap_or(0);
        let turn = (self.gossip_turn % others.len() as u64) as usize;
        self.gossip_turn = self.gossip_turn.wrapping_add(1);
        others.get((start + turn) % others.len()).copied()
    }

    /// Asks `peer` for the blocks from our height on, at most once per `sync_retry_ticks`;
    /// returns whether it asked.
    fn request_sync(&mut self, peer: RobotId, out: &mut Vec<Effect>) -> bool {
        if self
            .last_sync_request
            .is_some_and(|t| self.now < t + self.config.sync_retry_ticks)
        {
            return false;
        }
        let request = SyncRequest::sign(self.height, self.me, &self.keypair);
        self.last_sync_request = Some(self.now);
        out.push(Effect::Send {
            to: peer,
            message: Message::SyncRequest(request),
        });
        true
    }

    /// A signed request for blocks we have: answered to its signer, a robot of the team (the
    /// name a message came under proves nothing; a signature does).
    fn on_sync_request(&mut self, request: Verified<SyncRequest>, out: &mut Vec<Effect>) {
        if request.from_height < self.height {
            self.answer_sync(request.requester, request.from_height, out);
        }
    }

    /// Asks the host to send `peer` our finalized blocks from `from_height` on, at most once
    /// per `sync_retry_ticks` per robot.
    fn answer_sync(&mut self, peer: RobotId, from_height: u64, out: &mut Vec<Effect>) {
        if peer == self.me || from_height >= self.height {
            return;
        }
        let last = self.last_sync_answer.get(&peer).copied();
        if last.is_some_and(|t| self.now < t + self.config.sync_retry_ticks) {
            return;
        }
        if self.last_sync_answer.len() >= SYNC_PEERS_MAX && last.is_none() {
            // Forget the oldest answer time (at most one per robot of the team is kept).
            let oldest = self
                .last_sync_answer
                .iter()
                .min_by_key(|(_, t)| **t)
                .map(|(robot, _)| *robot);
            if let Some(robot) = oldest {
                self.last_sync_answer.remove(&robot);
            }
        }
        self.last_sync_answer.insert(peer, self.now);
        out.push(Effect::SendBlocks {
            to: peer,
            from_height,
        });
    }

    /// Applies certified blocks in order: each certificate is checked against the committee of
    /// its height, and each block against the state, before it is applied. A full response
    /// means there may be more: ask again at once.
    fn on_sync_response(&mut self, blocks: Vec<Verified<CertifiedBlock>>, out: &mut Vec<Effect>) {
        let full = blocks.len() >= SYNC_BLOCKS_MAX as usize;
        let start = self.height;
        let mut source = None;
        for certified in blocks.into_iter().take(SYNC_BLOCKS_MAX as usize) {
            let height = certified.block.header.height;
            if height < self.height {
                continue;
            }
            if self.check_certified(&certified).is_err() {
                return;
            }
            source = certified
                .certificate
                .votes
                .iter()
                .map(|v| v.vote.voter)
                .find(|v| *v != self.me);
            self.commit(certified, out);
            if self.halted {
                return;
            }
        }
        if full
            && self.height > start
            && let Some(peer) = source
        {
            self.last_sync_request = None;
            let _ = self.request_sync(peer, out);
        }
    }

    /// A certified block for our height: the certificate is for this block at this height and
    /// holds more than 2/3 of the committee's power, and the block is valid.
    pub fn check_certified(&mut self, certified: &Verified<CertifiedBlock>) -> Result<()> {
        let block = &certified.block;
        let certificate = &certified.certificate;
        if block.header.height != self.height || certificate.height != self.height {
            return Err(ConsensusError::SyncOutOfOrder {
                block_height: block.header.height,
                expected_height: self.height,
            });
        }
        certified.check_matches()?;
        certificate.check_quorum(&self.committee)?;
        self.app.validate(&certified.block())?;
        Ok(())
    }
}

/// Whether robot `from` signed a vote or proposal id that `message` carries.
fn signed_by(message: &VerifiedMessage, from: RobotId) -> bool {
    match message {
        VerifiedMessage::Vote(v) => v.vote.voter == from,
        VerifiedMessage::Proposal(p) => p.id.id.proposer == from,
        VerifiedMessage::Gossip {
            proposals, votes, ..
        } => {
            votes.iter().any(|v| v.vote.voter == from)
                || proposals.iter().any(|p| p.id.proposer == from)
        }
        _ => false,
    }
}

/// Leader weights restricted to committee members with a positive weight; when none is left
/// (every weight 0), the members' voting power stands in, so a round always has a leader.
pub fn leader_weights_in_committee(
    weights: &[(RobotId, u64)],
    committee: &Committee,
) -> Vec<(RobotId, u64)> {
    let mut kept: Vec<(RobotId, u64)> = weights
        .iter()
        .filter(|(id, w)| *w > 0 && committee.is_member(*id))
        .copied()
        .collect();
    kept.sort_by_key(|(id, _)| *id);
    kept.dedup_by_key(|(id, _)| *id);
    if kept.is_empty() {
        kept = committee.members.iter().map(|m| (m.id, m.power)).collect();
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
