//! The state transition on arbitrary sequences of transactions, signed validly by the fuzz team
//! (so that they get past the signature check and reach the rules) or, when the input says so,
//! signed wrongly.
//!
//! Asserted, for every block:
//! - a transaction signed by its signers verifies, and one with a corrupted or foreign signature
//!   does not;
//! - the block the state proposes from the candidates is valid on that state, and it is valid
//!   again after its encoding travelled (decode, verify, execute: the same state);
//! - the block carries only candidates, and each author's nonce moves by exactly the number of
//!   its (non-`Evidence`) transactions in the block;
//! - stake moves only as the rules say: it grows only through a `Reached` outcome (at most
//!   `reward_helper_micro` per helper), shrinks only through a contradicted claim (at most
//!   `penalty_contradicted_micro`, more only by a conviction its accusation records) or a
//!   slash (exactly `slash_bps` of the offender's stake), or moves through a `Member` (a join's
//!   bond from its sponsor to the new robot, a leave's stake out of the total into unbonding),
//!   and one slash record is kept per `Evidence`;
//! - the committee is the top K by stake;
//! - the snapshot of the new state loads back to the same state;
//! - a certificate of the committee's precommits applies the block (`apply_certified`) to the
//!   same state, and one vote short of a quorum, or a tampered `state_root`, is refused and
//!   leaves the state as it was.

use arbitrary::{Arbitrary, Unstructured};
use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId, Stake};
use navchain_ledger::block::Block;
use navchain_ledger::codec::{Encode, from_bytes};
use navchain_ledger::crypto::{Keypair, Signature};
use navchain_ledger::state::State;
use navchain_ledger::tx::{
    Assist, ContradictedClaim, EVIDENCE_NONCE, Evidence, Member, MemberOp, NavOutcome, NavResult,
    Observe, SignedTx, Transaction, TxBody,
};
use navchain_ledger::verify::{Verified, Verifier};
use navchain_ledger::votes::{Certificate, Equivocation, ProposalId, Vote, VoteKind};

use crate::team;

/// Most steps one input runs (a bound on the time of one input).
pub const STEPS_MAX: usize = 64;
/// Most candidates waiting for a block.
pub const PENDING_MAX: usize = 32;

#[derive(Arbitrary, Debug, Clone)]
pub enum Step {
    Tx(TxSpec),
    Block {
        proposer: u8,
        round: u8,
        timestamp_step: u8,
    },
}

#[derive(Arbitrary, Debug, Clone)]
pub struct TxSpec {
    pub nonce: NonceSpec,
    pub signing: Signing,
    pub body: BodySpec,
}

#[derive(Arbitrary, Debug, Clone, Copy)]
pub enum NonceSpec {
    /// The author's next nonce, counting the candidates already made for it.
    Next,
    /// That plus this many (a gap).
    Ahead(u8),
    /// That minus this many (a replay).
    Behind(u8),
    Any(u64),
}

#[derive(Arbitrary, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signing {
    /// Every signer signs.
    Valid,
    /// The author alone signs (an `Assist` without its co-signature).
    AuthorOnly,
    /// Robot `n` signs in the author's place.
    WrongKey(u8),
    /// One byte of the first signature flipped.
    Corrupt(u8),
}

#[derive(Arbitrary, Debug, Clone)]
pub enum BodySpec {
    Observe {
        robot: u8,
        tick: u16,
        recognitions: Vec<(u8, u16)>,
        sorted: bool,
    },
    Assist {
        helper: u8,
        helped: u8,
        landmarks: Vec<u8>,
        tick: u16,
        sorted: bool,
    },
    NavOutcome {
        robot: u8,
        goal: u8,
        chain: Vec<u8>,
        landmarks: Vec<u8>,
        failed: Option<(u8, Option<(u8, u8)>)>,
        tick: u16,
    },
    Evidence {
        reporter: u8,
        offender: u8,
        heights_back: u8,
        round: u8,
        proposals: bool,
        first: u8,
        second: u8,
    },
    /// `op % 3`: join (a key from `key_seed`, `bond` thousandths of a stake unit), leave,
    /// unbond.
    Member {
        robot: u8,
        op: u8,
        key_seed: u8,
        bond: u32,
    },
}

/// A robot id from a fuzz byte: mostly the team's, sometimes one past it (unknown).
fn robot_id(byte: u8) -> RobotId {
    RobotId(u32::from(byte) % (team::ROBOTS + 1))
}

fn landmark_id(byte: u8) -> LandmarkId {
    LandmarkId(u32::from(byte) % (team::LANDMARKS + 1))
}

/// Sorted and without repeats, unless `sorted` is false (which the rules must refuse).
fn landmarks(bytes: &[u8], sorted: bool) -> Vec<LandmarkId> {
    let mut out: Vec<LandmarkId> = bytes.iter().take(16).map(|b| landmark_id(*b)).collect();
    if sorted {
        out.sort();
        out.dedup();
    }
    out
}

fn recognitions(pairs: &[(u8, u16)], sorted: bool) -> Vec<Recognition> {
    let mut out: Vec<Recognition> = pairs
        .iter()
        .take(16)
        .map(|(l, q)| Recognition::new(landmark_id(*l), Quality(q % 10_002)))
        .collect();
    if sorted {
        out.sort_by_key(|r| r.landmark);
        out.dedup_by_key(|r| r.landmark);
    }
    out
}

/// The keys a `Member` join can bring in, one per `key_seed`, made once.
fn join_keys() -> &'static [Keypair] {
    static KEYS: std::sync::OnceLock<Vec<Keypair>> = std::sync::OnceLock::new();
    KEYS.get_or_init(|| (0..=255u8).map(|s| Keypair::from_seed([s; 32])).collect())
}

thread_local! {
    /// For each robot that joined (ids from `team::ROBOTS` on), which of [`join_keys`] is its.
    static JOINED: std::cell::RefCell<Vec<Option<usize>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The key of a team robot, or of a robot that joined in this run, so that joined robots sign
/// their transactions and votes too.
fn key_of(robot: RobotId) -> Option<&'static Keypair> {
    if let Some(key) = team::keys().get(robot.index()) {
        return Some(key);
    }
    let joined = robot.index().checked_sub(team::ROBOTS as usize)?;
    JOINED
        .with(|j| j.borrow().get(joined).copied().flatten())
        .and_then(|k| join_keys().get(k))
}

/// Notes which join key each robot that joined holds, from `state`.
fn note_joined(state: &State) {
    let joined = (team::ROBOTS..state.robot_count())
        .map(|r| {
            let public = state.public_key(RobotId(r))?;
            join_keys().iter().position(|k| k.public() == public)
        })
        .collect();
    JOINED.with(|j| *j.borrow_mut() = joined);
}

/// Two conflicting (or, when `first == second`, identical) signed messages of `offender`.
fn equivocation(offender: RobotId, height: u64, round: u32, spec: (bool, u8, u8)) -> Equivocation {
    let (proposals, first, second) = spec;
    let signer = key_of(offender).unwrap_or(&team::keys()[0]);
    if proposals {
        let id = |b: u8| ProposalId {
            height,
            round,
            pol_round: None,
            proposer: offender,
            block_hash: Hash([b; 32]),
        };
        Equivocation::proposals(id(first).sign(signer), id(second).sign(signer))
    } else {
        let vote = |b: u8| Vote {
            kind: VoteKind::Prevote,
            height,
            round,
            block: (b != 0).then_some(Hash([b; 32])),
            voter: offender,
        };
        Equivocation::votes(vote(first).sign(signer), vote(second).sign(signer))
    }
}

fn body(spec: &BodySpec, state: &State) -> TxBody {
    match spec {
        BodySpec::Observe {
            robot,
            tick,
            recognitions: r,
            sorted,
        } => TxBody::Observe(Observe {
            robot: robot_id(*robot),
            tick: u64::from(*tick),
            recognitions: recognitions(r, *sorted),
        }),
        BodySpec::Assist {
            helper,
            helped,
            landmarks: l,
            tick,
            sorted,
        } => TxBody::Assist(Assist {
            helper: robot_id(*helper),
            helped: robot_id(*helped),
            landmarks: landmarks(l, *sorted),
            tick: u64::from(*tick),
        }),
        BodySpec::NavOutcome {
            robot,
            goal,
            chain,
            landmarks: l,
            failed,
            tick,
        } => TxBody::NavOutcome(NavOutcome {
            robot: robot_id(*robot),
            goal: landmark_id(*goal),
            chain: chain.iter().take(8).map(|b| robot_id(*b)).collect(),
            landmarks: landmarks(l, false),
            result: match failed {
                None => NavResult::Reached,
                Some((hop, claim)) => NavResult::Failed {
                    hop: u32::from(*hop % 10),
                    contradicted: claim.map(|(c, l)| ContradictedClaim {
                        claimant: robot_id(c),
                        landmark: landmark_id(l),
                    }),
                },
            },
            tick: u64::from(*tick),
            recovered: Vec::new(),
        }),
        BodySpec::Evidence {
            reporter,
            offender,
            heights_back,
            round,
            proposals,
            first,
            second,
        } => {
            let offender = robot_id(*offender);
            let height = (state.height() + 1).saturating_sub(u64::from(heights_back % 4));
            TxBody::Evidence(Evidence {
                reporter: robot_id(*reporter),
                equivocation: equivocation(
                    offender,
                    height,
                    u32::from(round % 4),
                    (*proposals, *first, *second),
                ),
            })
        }
        BodySpec::Member {
            robot,
            op,
            key_seed,
            bond,
        } => TxBody::Member(Member {
            robot: robot_id(*robot),
            op: match op % 3 {
                0 => MemberOp::Join {
                    // Seed 0 is a team robot's key (a key the book already has: refused).
                    key: Keypair::from_seed([*key_seed; 32]).public(),
                    bond: Stake(u64::from(*bond) * 1_000),
                },
                1 => MemberOp::Leave,
                _ => MemberOp::Unbond,
            },
        }),
    }
}

/// Signs `tx` as `signing` says. Returns the transaction and whether every signature in it is
/// the right signer's over the right bytes.
fn sign(tx: Transaction, signing: Signing) -> (SignedTx, bool) {
    let signers: Vec<RobotId> = tx.signers().as_slice().iter().map(|(r, _)| *r).collect();
    let author = key_of(tx.author());
    let cosigner = signers.get(1).and_then(|r| key_of(*r));
    // An Evidence transaction also carries the offender's two signatures.
    let offender_known = match &tx.body {
        TxBody::Evidence(e) => key_of(e.equivocation.offender()).is_some(),
        _ => true,
    };
    let all_known = offender_known && signers.iter().all(|r| key_of(*r).is_some());
    match (signing, author) {
        (_, None) => (tx.sign(&team::keys()[0], None), false),
        (Signing::Valid, Some(author)) => (tx.sign(author, cosigner), all_known),
        (Signing::AuthorOnly, Some(author)) => {
            (tx.sign(author, None), all_known && signers.len() == 1)
        }
        (Signing::WrongKey(n), Some(_)) => {
            let other = team::robot(n);
            let wrong = key_of(other).unwrap_or(&team::keys()[0]);
            let right = other == tx.author() && all_known;
            (tx.sign(wrong, cosigner), right)
        }
        (Signing::Corrupt(n), Some(author)) => {
            let mut signed = tx.sign(author, cosigner);
            if let Some(sig) = signed.signatures.first_mut() {
                let mut bytes = sig.0;
                bytes[usize::from(n) % bytes.len()] ^= 1 << (n % 8);
                *sig = Signature(bytes);
            }
            (signed, false)
        }
    }
}

/// What the harness carries between steps.
struct Run {
    state: State,
    verifier: Verifier,
    pending: Vec<Verified<SignedTx>>,
    /// The next nonce `NonceSpec::Next` gives each robot.
    planned: Vec<u64>,
}

impl Run {
    fn new() -> Run {
        let state = team::genesis_state();
        note_joined(&state);
        Run {
            verifier: Verifier::new(state.keys().clone(), 4096),
            planned: vec![0; team::ROBOTS as usize],
            pending: Vec::new(),
            state,
        }
    }

    fn tx(&mut self, spec: &TxSpec) {
        if self.pending.len() >= PENDING_MAX {
            return;
        }
        let body = body(&spec.body, &self.state);
        let evidence = matches!(body, TxBody::Evidence(_));
        let author = body_author(&body);
        let next = self.planned.get(author.index()).copied().unwrap_or(0);
        let nonce = match (spec.nonce, evidence) {
            (NonceSpec::Next, true) => EVIDENCE_NONCE,
            (NonceSpec::Next, false) => next,
            (NonceSpec::Ahead(n), _) => next.saturating_add(u64::from(n)),
            (NonceSpec::Behind(n), _) => next.saturating_sub(u64::from(n)),
            (NonceSpec::Any(n), _) => n,
        };
        if !evidence && nonce == next {
            if let Some(planned) = self.planned.get_mut(author.index()) {
                *planned += 1;
            }
        }
        let (signed, well_signed) = sign(Transaction { nonce, body }, spec.signing);
        match self.verifier.verify(signed.clone()) {
            Ok(verified) => {
                assert!(
                    well_signed || spec.signing == Signing::AuthorOnly,
                    "a transaction signed {:?} verified: {signed:?}",
                    spec.signing
                );
                let _ = self.state.check_tx(&verified);
                self.pending.push(verified);
            }
            Err(e) => assert!(
                !well_signed,
                "a transaction signed by its signers did not verify ({e}): {signed:?}"
            ),
        }
    }

    fn block(&mut self, proposer: u8, round: u8, timestamp_step: u8) {
        let committee = self.state.committee().clone();
        let Some(member) = committee
            .members
            .get(usize::from(proposer) % committee.members.len().max(1))
        else {
            return;
        };
        let timestamp = self.state.last_timestamp() + u64::from(timestamp_step);
        let round = u32::from(round % 4);
        let candidates = self.pending.clone();
        let block = self
            .state
            .propose_block(round, member.id, timestamp, candidates);
        let after = match self.state.after_block(&block) {
            Ok(after) => after,
            Err(e) => panic!("a block the state proposed is invalid on it: {e}"),
        };
        check_wire(&self.state, &block, &after, &mut self.verifier);
        check_accounting(&self.state, &block, &after, &self.pending);
        check_committee(&after);
        check_snapshot(&after);
        check_tampered(&self.state, &block);
        self.certify(&block, &after, round);
        self.state = after;
        // Robots that joined sign from the next block on.
        note_joined(&self.state);
        self.verifier.set_keys(self.state.keys().clone());
        let state = &self.state;
        self.pending.retain(|tx| !state.is_spent(tx));
        self.planned.resize(state.robot_count() as usize, 0);
        for (planned, robot) in self.planned.iter_mut().zip(0u32..) {
            *planned = (*planned).max(state.next_nonce(RobotId(robot)));
        }
    }

    /// The committee's precommits make a certificate that applies the block; one short of a
    /// quorum does not.
    fn certify(&mut self, block: &Verified<Block>, after: &State, round: u32) {
        let hash = block.hash();
        let height = block.header.height;
        let votes: Vec<_> = self
            .state
            .committee()
            .members
            .iter()
            .filter_map(|m| {
                let vote = Vote {
                    kind: VoteKind::Precommit,
                    height,
                    round,
                    block: Some(hash),
                    voter: m.id,
                };
                key_of(m.id).map(|k| vote.sign(k))
            })
            .collect();
        let certified = |votes: Vec<_>| navchain_ledger::block::CertifiedBlock {
            block: Block::clone(block.get()),
            certificate: Certificate {
                height,
                round,
                block_hash: hash,
                votes,
            },
        };
        let full = match self.verifier.verify(certified(votes.clone())) {
            Ok(full) => full,
            Err(e) => panic!("a certificate of the committee's precommits did not verify: {e}"),
        };
        let mut applied = self.state.clone();
        if let Err(e) = applied.apply_certified(&full) {
            panic!("a certified proposed block did not apply: {e}");
        }
        assert_eq!(&applied, after, "apply_certified and after_block disagree");
        // Only the smallest member's vote: never 2/3 of a committee of three.
        let committee = self.state.committee();
        let smallest = votes
            .iter()
            .min_by_key(|v| committee.power_of(v.vote.voter))
            .copied();
        if let Some(smallest) = smallest
            && committee.members.len() > 1
            && !committee.is_quorum(committee.power_of(smallest.vote.voter))
        {
            let short = match self.verifier.verify(certified(vec![smallest])) {
                Ok(short) => short,
                Err(e) => panic!("one signed precommit did not verify: {e}"),
            };
            let mut refused = self.state.clone();
            assert!(
                refused.apply_certified(&short).is_err(),
                "a certificate short of a quorum applied"
            );
            assert_eq!(refused, self.state, "a refused block changed the state");
        }
    }
}

fn body_author(body: &TxBody) -> RobotId {
    match body {
        TxBody::Observe(o) => o.robot,
        TxBody::Assist(a) => a.helper,
        TxBody::NavOutcome(n) => n.robot,
        TxBody::Evidence(e) => e.reporter,
        TxBody::Member(m) => m.robot,
    }
}

/// The block's bytes decode to the same block, verify, and execute to the same state.
fn check_wire(state: &State, block: &Verified<Block>, after: &State, verifier: &mut Verifier) {
    let bytes = block.to_bytes();
    let decoded: Block = match from_bytes(&bytes) {
        Ok(decoded) => decoded,
        Err(e) => panic!("a proposed block does not decode: {e}"),
    };
    assert_eq!(&decoded, block.get(), "a block changed on the wire");
    let verified = match verifier.verify(decoded) {
        Ok(verified) => verified,
        Err(e) => panic!("a proposed block's signatures do not verify: {e}"),
    };
    match state.after_block(&verified) {
        Ok(again) => assert_eq!(&again, after, "one block, two states"),
        Err(e) => panic!("a proposed block is invalid after the wire: {e}"),
    }
}

fn check_accounting(
    state: &State,
    block: &Verified<Block>,
    after: &State,
    pending: &[Verified<SignedTx>],
) {
    let config = state.config();
    let mut nonces_used = vec![0u64; state.robot_count() as usize];
    let (mut helpers_rewardable, mut contradicted, mut evidence) = (0u64, 0u64, 0usize);
    // Membership moves stake too: a join from its sponsor to the new robot (the total
    // unchanged), a leave out of the total into unbonding, an unbond out of the ledger (from
    // unbonding, so not from the total). The robots whose stake a Member may lower, and what
    // leaves may take from the total at most (their whole stake before the block, plus what
    // the block paid them).
    let mut members: Vec<RobotId> = Vec::new();
    let mut leaving_max = 0u64;
    for tx in block.txs.iter() {
        assert!(
            pending.iter().any(|p| p.get() == tx),
            "a proposed block carries a transaction that was no candidate"
        );
        match &tx.tx.body {
            TxBody::Evidence(_) => evidence += 1,
            TxBody::Member(m) => {
                members.push(m.robot);
                if m.op == MemberOp::Leave {
                    leaving_max += state.stake_of(m.robot).0;
                }
            }
            TxBody::NavOutcome(n) => match n.result {
                NavResult::Reached => helpers_rewardable += n.chain.len() as u64,
                NavResult::Failed {
                    contradicted: Some(_),
                    ..
                } => contradicted += 1,
                NavResult::Failed { .. } => {}
            },
            _ => {}
        }
        if !matches!(tx.tx.body, TxBody::Evidence(_))
            && let Some(n) = nonces_used.get_mut(tx.tx.author().index())
        {
            *n += 1;
        }
    }
    for (robot, used) in (0u32..).zip(&nonces_used) {
        let robot = RobotId(robot);
        assert_eq!(
            after.next_nonce(robot),
            state.next_nonce(robot) + used,
            "robot {robot}'s nonce moved by other than its transactions"
        );
    }
    let new_slashes = &after.slashes()[state.slashes().len()..];
    assert_eq!(
        new_slashes.len(),
        evidence,
        "slash records are not one per Evidence"
    );
    let slashed: u64 = new_slashes.iter().map(|s| s.amount.0).sum();
    let before = state.total_stake().0;
    let total = after.total_stake().0;
    let grown_max = before + helpers_rewardable * config.reward_helper_micro;
    assert!(
        total <= grown_max,
        "total stake {total} grew past {grown_max}"
    );
    // A conviction (outcome rule 6) takes more than the blame: what the block's accusations
    // record beyond `penalty_contradicted_micro` each.
    let convicted: u64 = after
        .accusations()
        .filter(|a| a.height == after.height())
        .map(|a| a.amount.0.saturating_sub(config.penalty_contradicted_micro))
        .sum();
    let left = match leaving_max {
        0 => 0,
        stake => stake + helpers_rewardable * config.reward_helper_micro,
    };
    let shrunk_min = before
        .saturating_sub(contradicted * config.penalty_contradicted_micro)
        .saturating_sub(convicted)
        .saturating_sub(slashed)
        .saturating_sub(left);
    assert!(
        total >= shrunk_min,
        "total stake {total} shrank past {shrunk_min}"
    );
    for (robot, (a, b)) in (0u32..).zip(state.accounts().iter().zip(after.accounts())) {
        assert!(
            b.stake <= a.stake || helpers_rewardable > 0,
            "robot {robot}'s stake grew with no Reached outcome"
        );
        assert!(
            b.stake >= a.stake
                || contradicted > 0
                || evidence > 0
                || helpers_rewardable > 0
                || members.contains(&RobotId(robot)),
            "robot {robot}'s stake shrank with no penalty, slash, reward paid or Member"
        );
    }
    let mut stakes: Vec<Stake> = state.accounts().iter().map(|a| a.stake).collect();
    for slash in new_slashes {
        let Some(stake) = stakes.get_mut(slash.offender.index()) else {
            panic!("a slash of an unknown robot {}", slash.offender);
        };
        // Penalties in the same block may come before the slash; the slash is the fraction of
        // what was left, which is at most the fraction of the stake before the block.
        assert!(
            slash.amount <= config.slash_fraction().of_stake(*stake),
            "slash of {} exceeds slash_bps of its stake",
            slash.offender
        );
        *stake = stake.saturating_sub(slash.amount);
    }
}

/// Every member holds at least the stake of every robot outside the committee.
fn check_committee(state: &State) {
    let committee = state.committee();
    let members: Vec<Stake> = committee
        .members
        .iter()
        .map(|m| state.stake_of(m.id))
        .collect();
    let least_member = members.iter().min().copied().unwrap_or(Stake::ZERO);
    for (robot, account) in (0u32..).zip(state.accounts()) {
        let robot = RobotId(robot);
        if !committee.is_member(robot) && account.stake.0 > 0 {
            assert!(
                account.stake <= least_member
                    || committee.members.len() < state.config().committee_size as usize,
                "robot {robot} with stake {} is outside a committee whose least stake is {}",
                account.stake.0,
                least_member.0
            );
        }
    }
}

fn check_snapshot(state: &State) {
    let bytes = state.snapshot_bytes();
    match State::from_snapshot(&team::genesis(), state.config(), &bytes) {
        Ok(loaded) => assert_eq!(&loaded, state, "a snapshot loads to another state"),
        Err(e) => panic!("a state's own snapshot does not load: {e}"),
    }
}

/// A block whose `state_root` is wrong is refused and the state is left as it was.
fn check_tampered(state: &State, block: &Verified<Block>) {
    let mut header = block.header.clone();
    header.state_root.0[0] ^= 1;
    let txs: Vec<Verified<SignedTx>> = block.verified_txs().map(|t| t.cloned()).collect();
    let tampered = Verified::<Block>::assemble(header, txs);
    let mut copy = state.clone();
    assert!(
        copy.apply_block(&tampered).is_err(),
        "a block with a wrong state_root applied"
    );
    assert_eq!(&copy, state, "a refused block changed the state");
}

/// One input: a sequence of steps, then a last block of what is still waiting.
pub fn run(data: &[u8]) {
    let mut u = Unstructured::new(data);
    let mut steps = Vec::new();
    for _ in 0..STEPS_MAX {
        let Ok(step) = Step::arbitrary(&mut u) else {
            break;
        };
        steps.push(step);
        if u.is_empty() {
            break;
        }
    }
    run_steps(&steps);
}

/// [`run`] on steps already drawn (a test names them directly); returns the last state.
pub fn run_steps(steps: &[Step]) -> State {
    let mut run = Run::new();
    for step in steps.iter().take(STEPS_MAX) {
        match step {
            Step::Tx(spec) => run.tx(spec),
            Step::Block {
                proposer,
                round,
                timestamp_step,
            } => run.block(*proposer, *round, *timestamp_step),
        }
    }
    if !run.pending.is_empty() {
        run.block(0, 0, 1);
    }
    run.state
}
