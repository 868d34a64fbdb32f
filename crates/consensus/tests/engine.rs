//! The engine driven by scripted inputs (no network: every message is handed in by the test,
//! verified as a host verifies it), and the votes, certificates and proofs it makes.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_consensus::messages::{Gossip, Proposal, SyncResponse};
use navchain_consensus::{
    ConsensusConfig, Effect, Engine, Input, LedgerApp, Message, SignedRecord, Timer, TimerKind,
    VerifiedMessage,
};
use navchain_core::{Hash, RobotId, Stake};
use navchain_ledger::block::Block;
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::state::State;
use navchain_ledger::verify::{Verified, Verifier};
use navchain_ledger::votes::{Certificate, Equivocation, ProposalId, SignedVote, Vote, VoteKind};

const N: u32 = 4;

fn key(robot: RobotId) -> Keypair {
    Keypair::from_seed([robot.0 as u8 + 1; 32])
}

fn genesis_state() -> State {
    let robots = (0..N)
        .map(|i| GenesisRobot {
            key: key(RobotId(i)).public(),
            stake: Stake::from_units(10),
        })
        .collect();
    let genesis = Genesis {
        robots,
        landmark_count: 16,
        distinctiveness_bps: Vec::new(),
    };
    State::genesis(&genesis, &LedgerConfig::default()).unwrap()
}

fn robots() -> impl Iterator<Item = RobotId> {
    (0..N).map(RobotId)
}

/// An engine for `me` on the genesis of a 4-robot team, started at tick 100 (so the cadence
/// lets a leader propose at once), with the restart record `restored`.
fn engine_restored(
    me: RobotId,
    restored: Option<SignedRecord>,
) -> (Engine<LedgerApp>, Vec<Effect>) {
    let config = ConsensusConfig::default();
    let mut engine = Engine::new(LedgerApp::new(genesis_state()), key(me), me, config);
    // Read back from disk: checked as a host checks it.
    let mut verifier = Verifier::new(genesis_state().keys().clone(), 64);
    let restored = restored.map(|record| record.verify(&mut verifier).unwrap());
    let effects = engine.start(100, restored);
    (engine, effects)
}

fn engine(me: RobotId) -> (Engine<LedgerApp>, Vec<Effect>) {
    engine_restored(me, None)
}

fn block(state: &State, round: u32, proposer: RobotId, timestamp: u64) -> Verified<Block> {
    state.propose_block(round, proposer, timestamp, Vec::new())
}

fn vote(kind: VoteKind, round: u32, block: Option<Hash>, voter: RobotId) -> SignedVote {
    Vote {
        kind,
        height: 1,
        round,
        block,
        voter,
    }
    .sign(&key(voter))
}

/// The host boundary: the message's signatures are checked before the engine sees it; `None`
/// when the host refuses it.
fn verified(message: Message) -> Option<VerifiedMessage> {
    let mut verifier = Verifier::new(genesis_state().keys().clone(), 64);
    VerifiedMessage::verify(&mut verifier, message).ok()
}

fn deliver(engine: &mut Engine<LedgerApp>, from: RobotId, message: Message) -> Vec<Effect> {
    match verified(message) {
        Some(message) => engine.handle(Input::Message { from, message }),
        None => Vec::new(),
    }
}

fn leader(round: u32) -> RobotId {
    // Every node of the team draws the same leader at height 1.
    engine(RobotId(0)).0.leader(round).unwrap()
}

fn propose(round: u32, block: &Verified<Block>, pol_round: Option<u32>) -> Message {
    let proposer = leader(round);
    let proposal = Proposal {
        height: 1,
        round,
        block: Block::clone(block),
        pol_round,
        proposer,
    };
    Message::Proposal(proposal.sign(&key(proposer)))
}

/// The votes this node broadcast, as (kind, round, block).
fn own_votes(effects: &[Effect]) -> Vec<(VoteKind, u32, Option<Hash>)> {
    effects
        .iter()
        .filter_map(|e| match e {
            Effect::Broadcast(Message::Vote(v)) => Some((v.vote.kind, v.vote.round, v.vote.block)),
            _ => None,
        })
        .collect()
}

/// A robot that is not the leader of `round` (so the test plays the leader).
fn non_leader(round: u32) -> RobotId {
    let leader = leader(round);
    robots().find(|r| *r != leader).unwrap()
}

/// Moves `engine` into `round` by delivering prevotes for nil of that round from 2 others
/// (more than 1/3 of the power: the round-skip rule).
fn skip_to(engine: &mut Engine<LedgerApp>, round: u32) -> Vec<Effect> {
    let me = engine.id();
    let mut effects = Vec::new();
    for voter in robots().filter(|r| *r != me).take(2) {
        effects.extend(deliver(
            engine,
            voter,
            Message::Vote(vote(VoteKind::Prevote, round, None, voter)),
        ));
    }
    effects
}

/// The last record of what the engine signed, as a host persists it.
fn last_record(effects: &[Effect]) -> Option<SignedRecord> {
    effects.iter().rev().find_map(|e| match e {
        Effect::RecordSigned(record) => Some(record.clone()),
        _ => None,
    })
}

/// Hands the node, as one gossip bundle, a prevote for `hash` in `round` from every other
/// robot: a polka without the node's own vote.
fn gossip_polka(node: &mut Engine<LedgerApp>, round: u32, hash: Hash) {
    let me = node.id();
    let others: Vec<RobotId> = robots().filter(|v| *v != me).collect();
    let votes: Vec<SignedVote> = others
        .iter()
        .map(|v| vote(VoteKind::Prevote, round, Some(hash), *v))
        .collect();
    deliver(
        node,
        others[0],
        Message::Gossip(Gossip {
            height: 1,
            proposals: vec![],
            votes,
        }),
    );
}

/// Round 0's leader proposes a block and two others prevote it: with the node's own prevote a
/// polka, so the node (not round 0's leader) locks on it. Returns the block.
fn lock_in_round_0(node: &mut Engine<LedgerApp>, state: &State) -> Verified<Block> {
    let me = node.id();
    let b = block(state, 0, leader(0), 100);
    deliver(node, leader(0), propose(0, &b, None));
    for voter in robots().filter(|v| *v != me).take(2) {
        deliver(
            node,
            voter,
            Message::Vote(vote(VoteKind::Prevote, 0, Some(b.hash()), voter)),
        );
    }
    assert_eq!(node.locked(), Some((0, b.hash())));
    b
}

/// Moves the node into round 1, whose leader proposes a fresh block with no polka behind it.
/// Returns the block and the node's effects of that proposal.
fn offer_in_round_1(node: &mut Engine<LedgerApp>, state: &State) -> (Verified<Block>, Vec<Effect>) {
    skip_to(node, 1);
    assert_eq!(node.round(), 1);
    let c = block(state, 1, leader(1), 101);
    let effects = deliver(node, leader(1), propose(1, &c, None));
    (c, effects)
}

// A valid proposal and a polka for it make a node precommit it and lock on it.
#[test]
fn polka_locks_and_precommits() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let b = block(&genesis_state(), 0, leader(0), 100);
    let effects = deliver(&mut node, leader(0), propose(0, &b, None));
    assert_eq!(
        own_votes(&effects),
        vec![(VoteKind::Prevote, 0, Some(b.hash()))]
    );
    let mut effects = Vec::new();
    for voter in robots().filter(|v| *v != me).take(2) {
        effects.extend(deliver(
            &mut node,
            voter,
            Message::Vote(vote(VoteKind::Prevote, 0, Some(b.hash()), voter)),
        ));
    }
    assert_eq!(
        own_votes(&effects),
        vec![(VoteKind::Precommit, 0, Some(b.hash()))]
    );
    assert_eq!(node.locked(), Some((0, b.hash())));
}

// A node locked on a block prevotes nil for a different fresh proposal in a later round, and
// prevotes the new block once a later-round polka justifies it (unlock only on a later polka).
#[test]
fn lock_holds_until_a_later_polka() {
    let (l0, l1, l2) = (leader(0), leader(1), leader(2));
    // Three leaders among four robots: one robot leads none of the rounds.
    let me = robots().find(|r| ![l0, l1, l2].contains(r)).unwrap();
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let b = lock_in_round_0(&mut node, &state);

    // Round 1: another block, no polka behind it -> prevote nil.
    let (c, effects) = offer_in_round_1(&mut node, &state);
    assert_eq!(own_votes(&effects)[0], (VoteKind::Prevote, 1, None));
    assert_eq!(node.locked(), Some((0, b.hash())));

    // A polka for c in round 1 (from the three others), then c re-proposed in round 2 with
    // pol_round 1: the lock (round 0) is older than the polka, so the node prevotes c.
    gossip_polka(&mut node, 1, c.hash());
    skip_to(&mut node, 2);
    assert_eq!(node.round(), 2);
    let effects = deliver(&mut node, l2, propose(2, &c, Some(1)));
    assert_eq!(
        own_votes(&effects),
        vec![(VoteKind::Prevote, 2, Some(c.hash()))]
    );
}

// Precommits of more than 2/3 for a held, valid block finalize it with a certificate that is a
// quorum of the committee and whose signatures a fresh verifier accepts; Persist comes first.
#[test]
fn precommit_quorum_finalizes_with_a_valid_certificate() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let b = block(&state, 0, leader(0), 100);
    deliver(&mut node, leader(0), propose(0, &b, None));
    let mut effects = Vec::new();
    for voter in robots().filter(|v| *v != me) {
        effects.extend(deliver(
            &mut node,
            voter,
            Message::Vote(vote(VoteKind::Precommit, 0, Some(b.hash()), voter)),
        ));
    }
    let finalized: Vec<_> = effects
        .iter()
        .filter_map(|e| match e {
            Effect::Finalized(c) => Some(c.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(finalized.len(), 1);
    let certified = &finalized[0];
    assert_eq!(certified.block, *b);
    certified
        .certificate
        .check_quorum(state.committee())
        .unwrap();
    state.keys().verify(certified.certificate.clone()).unwrap();
    assert_eq!(node.height(), 2);
    assert_eq!(node.app().state().height(), 1);
    let persist = effects
        .iter()
        .position(|e| matches!(e, Effect::Persist(_)))
        .unwrap();
    let fin = effects
        .iter()
        .position(|e| matches!(e, Effect::Finalized(_)))
        .unwrap();
    assert!(persist < fin);
}

// A silent leader costs a round: the propose timeout makes the node prevote nil.
#[test]
fn propose_timeout_prevotes_nil() {
    let me = non_leader(0);
    let (mut node, start) = engine(me);
    let timer = start
        .iter()
        .find_map(|e| match e {
            Effect::SetTimer { timer, .. } if timer.kind == TimerKind::Propose => Some(*timer),
            _ => None,
        })
        .unwrap();
    let effects = node.handle(Input::Timeout(timer));
    assert_eq!(own_votes(&effects), vec![(VoteKind::Prevote, 0, None)]);
    // A stale timer (another round) does nothing.
    let stale = Timer { round: 5, ..timer };
    assert!(own_votes(&node.handle(Input::Timeout(stale))).is_empty());
}

// Every vote and proposal the engine signs is recorded before it is sent.
#[test]
fn what_is_signed_is_recorded_before_it_is_sent() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let b = block(&genesis_state(), 0, leader(0), 100);
    let effects = deliver(&mut node, leader(0), propose(0, &b, None));
    let record = effects
        .iter()
        .position(|e| matches!(e, Effect::RecordSigned(_)))
        .unwrap();
    let sent = effects
        .iter()
        .position(|e| matches!(e, Effect::Broadcast(Message::Vote(_))))
        .unwrap();
    assert!(
        record < sent,
        "the record must be persisted before the vote goes out"
    );
    let last = last_record(&effects).unwrap();
    assert_eq!((last.height, last.round), (1, 0));
    assert_eq!(last.votes.len(), 1);
    assert_eq!(last.votes[0].vote.block, Some(b.hash()));
}

// A node restarted with its record re-sends the vote it signed and never signs a different one
// for the same round, even when a different proposal comes first after the restart.
#[test]
fn a_restarted_node_resends_its_vote_and_signs_no_other() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let b = block(&state, 0, leader(0), 100);
    let effects = deliver(&mut node, leader(0), propose(0, &b, None));
    let record = last_record(&effects).unwrap();
    drop(node);

    let (mut restarted, start) = engine_restored(me, Some(record.clone()));
    assert!(
        own_votes(&start).is_empty(),
        "nothing is signed anew at start"
    );
    // The same round's proposal (or another block for it) gets no second prevote.
    let effects = deliver(&mut restarted, leader(0), propose(0, &b, None));
    assert!(own_votes(&effects).is_empty(), "{:?}", own_votes(&effects));
    // The rebroadcast timer sends the recorded vote again, the very same bytes.
    let timer = Timer {
        kind: TimerKind::Rebroadcast,
        height: 1,
        round: 0,
    };
    let resent: Vec<SignedVote> = restarted
        .handle(Input::Timeout(timer))
        .into_iter()
        .filter_map(|e| match e {
            Effect::Broadcast(Message::Vote(v)) => Some(v),
            _ => None,
        })
        .collect();
    assert_eq!(resent, record.votes);
    // A polka for b still makes it precommit (it goes on voting, it does not abstain).
    let mut effects = Vec::new();
    for voter in robots().filter(|v| *v != me).take(2) {
        effects.extend(deliver(
            &mut restarted,
            voter,
            Message::Vote(vote(VoteKind::Prevote, 0, Some(b.hash()), voter)),
        ));
    }
    assert_eq!(
        own_votes(&effects),
        vec![(VoteKind::Precommit, 0, Some(b.hash()))]
    );
}

// A node restarted after it precommitted (and so locked on) a block keeps the lock: in a later
// round it prevotes nil for another fresh proposal, as before the crash.
#[test]
fn a_restarted_node_keeps_its_lock() {
    let (l0, l1, l2) = (leader(0), leader(1), leader(2));
    let me = robots().find(|r| ![l0, l1, l2].contains(r)).unwrap();
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let b = block(&state, 0, l0, 100);
    let mut effects = deliver(&mut node, l0, propose(0, &b, None));
    for voter in robots().filter(|v| *v != me).take(2) {
        effects.extend(deliver(
            &mut node,
            voter,
            Message::Vote(vote(VoteKind::Prevote, 0, Some(b.hash()), voter)),
        ));
    }
    assert_eq!(node.locked(), Some((0, b.hash())));
    let record = last_record(&effects).unwrap();
    assert!(record.lock.is_some());

    let (mut restarted, _) = engine_restored(me, Some(record));
    assert_eq!(restarted.locked(), Some((0, b.hash())));
    skip_to(&mut restarted, 1);
    let c = block(&state, 1, l1, 101);
    let effects = deliver(&mut restarted, l1, propose(1, &c, None));
    assert_eq!(own_votes(&effects)[0], (VoteKind::Prevote, 1, None));
}

// A record of a height the node has not reached (its store lost blocks) makes it sign nothing
// below that height.
#[test]
fn a_record_ahead_of_the_chain_forbids_signing_below_it() {
    let me = non_leader(0);
    let ahead = SignedRecord {
        height: 5,
        ..SignedRecord::default()
    };
    let (mut node, _) = engine_restored(me, Some(ahead));
    let b = block(&genesis_state(), 0, leader(0), 100);
    let effects = deliver(&mut node, leader(0), propose(0, &b, None));
    assert!(own_votes(&effects).is_empty());
}

// Two different signed prevotes of one voter in one round are reported as an equivocation,
// and the engine puts an Evidence transaction into its mempool.
#[test]
fn double_vote_becomes_evidence() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let offender = robots().find(|v| *v != me).unwrap();
    deliver(
        &mut node,
        offender,
        Message::Vote(vote(VoteKind::Prevote, 0, Some(Hash([1; 32])), offender)),
    );
    let effects = deliver(
        &mut node,
        offender,
        Message::Vote(vote(VoteKind::Prevote, 0, None, offender)),
    );
    let evidence: Vec<Equivocation> = effects
        .iter()
        .filter_map(|e| match e {
            Effect::EvidenceFound(eq) => Some(*eq),
            _ => None,
        })
        .collect();
    assert_eq!(evidence.len(), 1);
    assert_eq!(evidence[0].offender(), offender);
    evidence[0].check_conflict().unwrap();
    genesis_state().keys().verify(evidence[0]).unwrap();
    assert!(
        effects
            .iter()
            .any(|e| matches!(e, Effect::Broadcast(Message::Tx(_))))
    );
    assert_eq!(navchain_consensus::App::pending_txs(node.app()), 1);
}

// Votes with a bad signature never pass the host's check; votes of a non-member or for
// another height are not counted by the engine.
#[test]
fn bad_votes_are_refused_or_ignored() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let b = block(&genesis_state(), 0, leader(0), 100);
    deliver(&mut node, leader(0), propose(0, &b, None));
    for voter in robots().filter(|v| *v != me) {
        let mut bad = vote(VoteKind::Precommit, 0, Some(b.hash()), voter);
        bad.signature.0[5] ^= 1;
        assert!(verified(Message::Vote(bad)).is_none());
        // Signed by the wrong key.
        let forged = Vote {
            kind: VoteKind::Precommit,
            height: 1,
            round: 0,
            block: Some(b.hash()),
            voter,
        }
        .sign(&Keypair::from_seed([77; 32]));
        assert!(verified(Message::Vote(forged)).is_none());
        // A robot the team does not know.
        let stranger = Vote {
            kind: VoteKind::Precommit,
            height: 1,
            round: 0,
            block: Some(b.hash()),
            voter: RobotId(99),
        }
        .sign(&key(RobotId(99)));
        assert!(verified(Message::Vote(stranger)).is_none());
        // The right voter's vote for another height is checked fine, and ignored.
        let other_height = Vote {
            kind: VoteKind::Precommit,
            height: 7,
            round: 0,
            block: Some(b.hash()),
            voter,
        }
        .sign(&key(voter));
        deliver(&mut node, voter, Message::Vote(other_height));
    }
    assert_eq!(node.height(), 1, "no bad vote may finalize");
}

// Certificate checks: a quorum of precommits for the block passes; missing power, a duplicate
// voter, a prevote, a vote for another block or round are refused; a broken signature is
// refused by the verifier.
#[test]
fn certificate_checks() {
    let state = genesis_state();
    let committee = state.committee();
    let hash = Hash([3; 32]);
    let pc = |voter| vote(VoteKind::Precommit, 0, Some(hash), RobotId(voter));
    let cert = |votes| Certificate {
        height: 1,
        round: 0,
        block_hash: hash,
        votes,
    };
    cert(vec![pc(0), pc(1), pc(2)])
        .check_quorum(committee)
        .unwrap();
    assert!(cert(vec![pc(0), pc(1)]).check_quorum(committee).is_err());
    assert!(
        cert(vec![pc(0), pc(1), pc(1)])
            .check_quorum(committee)
            .is_err()
    );
    let prevote = vote(VoteKind::Prevote, 0, Some(hash), RobotId(2));
    assert!(
        cert(vec![pc(0), pc(1), prevote])
            .check_quorum(committee)
            .is_err()
    );
    let other = vote(VoteKind::Precommit, 0, Some(Hash([4; 32])), RobotId(2));
    assert!(
        cert(vec![pc(0), pc(1), other])
            .check_quorum(committee)
            .is_err()
    );
    let later = vote(VoteKind::Precommit, 1, Some(hash), RobotId(2));
    assert!(
        cert(vec![pc(0), pc(1), later])
            .check_quorum(committee)
            .is_err()
    );
    let mut broken = pc(2);
    broken.signature.0[0] ^= 1;
    assert!(
        state
            .keys()
            .verify(cert(vec![pc(0), pc(1), broken]))
            .is_err()
    );
}

// Equivocation proofs: conflicting messages are a conflict; the same message twice, two
// authors, two rounds or two kinds are not; a proof signed by another key fails the verifier.
#[test]
fn equivocation_checks() {
    let keys = genesis_state().keys().clone();
    let r = RobotId;
    let a = vote(VoteKind::Prevote, 0, Some(Hash([1; 32])), r(1));
    let b = vote(VoteKind::Prevote, 0, None, r(1));
    Equivocation::votes(a, b).check_conflict().unwrap();
    keys.verify(Equivocation::votes(a, b)).unwrap();
    assert!(Equivocation::votes(a, a).check_conflict().is_err());
    let later = vote(VoteKind::Prevote, 1, None, r(1));
    assert!(Equivocation::votes(a, later).check_conflict().is_err());
    let precommit = vote(VoteKind::Precommit, 0, None, r(1));
    assert!(Equivocation::votes(a, precommit).check_conflict().is_err());
    let other = vote(VoteKind::Prevote, 0, None, r(2));
    assert!(Equivocation::votes(a, other).check_conflict().is_err());
    assert_eq!(
        Equivocation::votes(a, b),
        Equivocation::votes(b, a),
        "the proof is canonical"
    );
    let id = |block: u8| ProposalId {
        height: 1,
        round: 0,
        pol_round: None,
        proposer: r(1),
        block_hash: Hash([block; 32]),
    };
    let p = Equivocation::proposals(id(1).sign(&key(r(1))), id(2).sign(&key(r(1))));
    p.check_conflict().unwrap();
    keys.verify(p).unwrap();
    let forged = Equivocation::proposals(id(1).sign(&key(r(2))), id(2).sign(&key(r(2))));
    assert!(keys.verify(forged).is_err());
}

// A node that missed every final precommit of height 1 still catches up: a late precommit of
// the finished height gets no unasked block, but the next height's messages make the lagging
// node ask with a signed SyncRequest, and the host's answer from its store finalizes height 1.
#[test]
fn a_node_that_missed_the_final_precommits_catches_up() {
    let lead = leader(0);
    let mut others = robots().filter(|r| *r != lead);
    let (ahead_id, behind_id) = (others.next().unwrap(), others.next().unwrap());
    let (mut ahead, _) = engine(ahead_id);
    let (mut behind, _) = engine(behind_id);
    let b = block(&genesis_state(), 0, lead, 100);
    deliver(&mut ahead, lead, propose(0, &b, None));
    deliver(&mut behind, lead, propose(0, &b, None));
    let mut store: Vec<CertifiedBlock> = Vec::new();
    for voter in robots().filter(|v| *v != ahead_id) {
        let precommit = vote(VoteKind::Precommit, 0, Some(b.hash()), voter);
        for effect in deliver(&mut ahead, voter, Message::Vote(precommit)) {
            if let Effect::Persist(certified) = effect {
                store.push(certified.into_inner());
            }
        }
    }
    assert_eq!(ahead.height(), 2, "the precommits finalized height 1");
    assert_eq!(behind.height(), 1, "the lagging node got none of them");
    assert_eq!(store.len(), 1);

    let late = vote(VoteKind::Precommit, 0, Some(b.hash()), behind_id);
    let answer = deliver(&mut ahead, behind_id, Message::Vote(late));
    assert!(
        !answer
            .iter()
            .any(|e| matches!(e, Effect::SendBlocks { .. })),
        "a late vote of the height just finished is not answered with the block"
    );

    let timer = Timer {
        kind: TimerKind::Propose,
        height: 2,
        round: 0,
    };
    let next = ahead.handle(Input::Timeout(timer));
    let prevote = next
        .iter()
        .find_map(|e| match e {
            Effect::Broadcast(m @ Message::Vote(_)) => Some(m.clone()),
            _ => None,
        })
        .expect("the node ahead prevotes nil at height 2");
    let asked = deliver(&mut behind, ahead_id, prevote);
    let request = asked
        .iter()
        .find_map(|e| match e {
            Effect::Send {
                to,
                message: m @ Message::SyncRequest(_),
            } if *to == ahead_id => Some(m.clone()),
            _ => None,
        })
        .expect("a message of the next height makes the lagging node ask");
    let answered = deliver(&mut ahead, behind_id, request);
    assert!(
        answered.iter().any(|e| matches!(
            e,
            Effect::SendBlocks { to, from_height: 1 } if *to == behind_id
        )),
        "a signed SyncRequest is answered from the store"
    );
    // The host answers: as many stored blocks as one response holds.
    let response = Message::SyncResponse(SyncResponse::fill(store));
    let caught_up = deliver(&mut behind, ahead_id, response);
    assert!(
        caught_up
            .iter()
            .any(|e| matches!(e, Effect::Finalized(c) if c.block == *b))
    );
    assert_eq!(behind.height(), 2);
    assert_eq!(
        behind.app().state().last_hash(),
        ahead.app().state().last_hash()
    );
}

// Found by fuzzing: after a height is final, a proposal for its round from a robot that was not
// the round's leader (here via a proposal and via gossip) is no equivocation of the leader, and
// nothing is reported; before, the two proposals of two authors were reported and one of them
// pinned on the honest leader.
#[test]
fn another_robots_late_proposal_frames_no_leader() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let lead = leader(0);
    let b = block(&state, 0, lead, 100);
    deliver(&mut node, lead, propose(0, &b, None));
    for voter in robots().filter(|v| *v != me) {
        deliver(
            &mut node,
            voter,
            Message::Vote(vote(VoteKind::Precommit, 0, Some(b.hash()), voter)),
        );
    }
    assert_eq!(node.height(), 2, "height 1 is final");
    let other = robots().find(|r| *r != lead && *r != me).unwrap();
    let c = block(&state, 0, other, 105);
    let theirs = Proposal {
        height: 1,
        round: 0,
        block: Block::clone(&c),
        pol_round: None,
        proposer: other,
    }
    .sign(&key(other));
    let gossip = Gossip {
        height: 1,
        proposals: vec![theirs.signed_id()],
        votes: Vec::new(),
    };
    let mut effects = deliver(&mut node, other, Message::Proposal(theirs));
    effects.extend(deliver(&mut node, other, Message::Gossip(gossip)));
    let reported: Vec<RobotId> = effects
        .iter()
        .filter_map(|e| match e {
            Effect::EvidenceFound(eq) => Some(eq.offender()),
            _ => None,
        })
        .collect();
    assert!(
        reported.is_empty(),
        "reported equivocations of {reported:?}"
    );
}

/// The messages this node sent to `to` alone.
fn sent_to(effects: &[Effect], to: RobotId) -> Vec<&Message> {
    effects
        .iter()
        .filter_map(|e| match e {
            Effect::Send { to: t, message } if *t == to => Some(message),
            _ => None,
        })
        .collect()
}

// A locked node, offered a different block by a leader that never saw its polka (pol_round
// older than its valid round), sends that leader, once per round, the signed proposal of its
// valid round and the polka behind it, so that the leader can re-propose it (campaign seed
// 24837: a leader restarted without the block, and the locked nodes prevoted nil forever).
#[test]
fn a_locked_node_hands_a_leader_that_missed_the_polka_its_block_and_polka() {
    let (l0, l1) = (leader(0), leader(1));
    let me = robots().find(|r| ![l0, l1].contains(r)).unwrap();
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let b = lock_in_round_0(&mut node, &state);
    let (c, effects) = offer_in_round_1(&mut node, &state);
    assert_eq!(own_votes(&effects)[0], (VoteKind::Prevote, 1, None));
    let sent = sent_to(&effects, l1);
    assert_eq!(sent.len(), 2, "{sent:?}");
    match sent[0] {
        Message::Proposal(p) => {
            assert_eq!(p.proposal.round, 0);
            assert_eq!(p.proposal.proposer, l0);
            assert_eq!(p.proposal.block.hash(), b.hash());
        }
        other => panic!("not the valid round's proposal: {other:?}"),
    }
    match sent[1] {
        Message::Gossip(g) => {
            assert!(g.votes.len() >= 3, "{g:?}");
            assert!(g.votes.iter().all(|v| v.vote.kind == VoteKind::Prevote
                && v.vote.round == 0
                && v.vote.block == Some(b.hash())));
        }
        other => panic!("not the polka: {other:?}"),
    }
    // Once per round: the leader's proposal again sends nothing more.
    let again = deliver(&mut node, l1, propose(1, &c, None));
    assert!(sent_to(&again, l1).is_empty(), "{again:?}");
}

// A polka of an earlier round, seen late, for a block the node holds makes that block the
// node's valid value (not its lock), so the node re-proposes it with that pol_round when it
// leads: without it, a node that missed the polka while it happened proposes a fresh block
// the locked nodes refuse.
#[test]
fn a_polka_seen_late_makes_the_block_valid_and_the_leader_re_proposes_it() {
    let (l0, l1) = (leader(0), leader(1));
    let round = (2..64).find(|r| ![l0, l1].contains(&leader(*r))).unwrap();
    let me = leader(round);
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let b = block(&state, 0, l0, 100);
    deliver(&mut node, l0, propose(0, &b, None));
    skip_to(&mut node, 1);
    assert_eq!(node.round(), 1);
    gossip_polka(&mut node, 0, b.hash());
    // Valid, not locked: the node never precommitted b.
    assert_eq!(node.locked(), None);
    let effects = skip_to(&mut node, round);
    assert_eq!(node.round(), round);
    let proposals: Vec<&Proposal> = effects
        .iter()
        .filter_map(|e| match e {
            Effect::Broadcast(Message::Proposal(p)) => Some(&p.proposal),
            _ => None,
        })
        .collect();
    assert_eq!(proposals.len(), 1, "{effects:?}");
    assert_eq!(proposals[0].round, round);
    assert_eq!(proposals[0].block.hash(), b.hash());
    assert_eq!(proposals[0].pol_round, Some(0));
}

/// The leader of round 0, its cadence far away (T = 1,000,000 ticks), handed one transaction
/// by its robot and then a tick: the engine and every effect it gave.
fn leader_with_one_tx(eager: bool) -> (Engine<LedgerApp>, Vec<Effect>) {
    use navchain_core::{LandmarkId, Quality, Recognition};
    use navchain_ledger::mempool::Pooled;
    use navchain_ledger::tx::{Observe, Transaction, TxBody};
    let me = leader(0);
    let config = ConsensusConfig {
        block_interval_ticks: 1_000_000,
        propose_eagerly: eager,
        ..ConsensusConfig::default()
    };
    let mut engine = Engine::new(LedgerApp::new(genesis_state()), key(me), me, config);
    let mut effects = engine.start(100, None);
    let tx = Transaction {
        nonce: 0,
        body: TxBody::Observe(Observe {
            robot: me,
            tick: 1,
            recognitions: vec![Recognition {
                landmark: LandmarkId(3),
                quality: Quality(9_000),
            }],
        }),
    }
    .sign(&key(me), None);
    let mut verifier = Verifier::new(genesis_state().keys().clone(), 64);
    let tx = verifier.verify(tx).unwrap();
    effects.extend(engine.handle(Input::SubmitTx(Pooled::new(tx))));
    effects.extend(engine.handle(Input::Tick(101)));
    (engine, effects)
}

/// A leader whose cadence has not come (T far away) and one transaction waiting: with
/// `propose_eagerly` it proposes at once; without, it waits for T (or B).
#[test]
fn an_eager_leader_proposes_as_soon_as_a_transaction_waits() {
    let proposals = |eager: bool| {
        let (_, effects) = leader_with_one_tx(eager);
        effects
            .iter()
            .filter_map(|e| match e {
                Effect::Broadcast(Message::Proposal(p)) => Some(p.proposal.block.txs.len()),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(
        proposals(true),
        vec![1],
        "eager: one block, with the transaction"
    );
    assert_eq!(
        proposals(false),
        Vec::<usize>::new(),
        "cadence: it waits for T"
    );
}

/// An engine's own proposal, exactly as it broadcast it, comes back in the checked form the
/// network's door would give it (the simulated network then skips that check); a copy with
/// another signature or another (equal) transaction list, and another engine, give nothing.
#[test]
fn an_engines_own_proposal_comes_back_checked_and_nothing_else() {
    use navchain_ledger::block::Txs;
    use navchain_ledger::crypto::Signature;
    let (leader_engine, effects) = leader_with_one_tx(true);
    let own = effects
        .iter()
        .find_map(|e| match e {
            Effect::Broadcast(Message::Proposal(p)) => Some(p.clone()),
            _ => None,
        })
        .expect("the eager leader proposed");
    let checked = leader_engine
        .own_proposal_checked(&own)
        .expect("its own proposal, as broadcast");
    assert_eq!(checked.block.txs.len(), 1);
    assert_eq!(
        Some(VerifiedMessage::Proposal(Box::new(checked))),
        verified(Message::Proposal(own.clone())),
        "the same as the door's check"
    );

    let mut resigned = own.clone();
    resigned.signature = Signature([7; 64]);
    assert!(leader_engine.own_proposal_checked(&resigned).is_none());
    let mut copied = own.clone();
    copied.proposal.block.txs = Txs::new(own.proposal.block.txs.to_vec());
    assert_eq!(copied, own, "equal contents");
    assert!(
        leader_engine.own_proposal_checked(&copied).is_none(),
        "another list is checked as usual"
    );
    let (other, _) = engine(non_leader(0));
    assert!(other.own_proposal_checked(&own).is_none());
}
