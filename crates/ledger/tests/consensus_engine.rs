//! The engine driven by scripted inputs, and the consensus messages checked directly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_ledger::block::Block;
use navchain_ledger::consensus::{
    ConsensusConfig, Effect, Engine, Input, LedgerApp, Timer, TimerKind, VoterTable,
};
use navchain_ledger::crypto::{Hash, Keypair};
use navchain_ledger::messages::{
    Certificate, Equivocation, Gossip, Message, Proposal, ProposalId, RobotId, SignedVote, Vote,
    VoteKind,
};
use navchain_ledger::mocks;
use navchain_ledger::simnet::{NetConfig, Partition, Simnet, team_key, team_setup};
use navchain_ledger::state::State;
use navchain_ledger::tx::{Observe, Transaction, TxBody};

const N: usize = 4;

fn genesis_state() -> State {
    let setup = team_setup(&[10; N], NetConfig::default());
    State::genesis(&setup.genesis, &setup.ledger).unwrap()
}

/// An engine for `me` on the genesis of a 4-robot team, started at tick 100 (so the cadence
/// lets a leader propose at once).
fn engine(me: RobotId) -> (Engine<LedgerApp>, Vec<Effect>) {
    let config = ConsensusConfig::default();
    let mut engine = Engine::new(LedgerApp::new(genesis_state()), team_key(me), me, config);
    let effects = engine.start(100);
    (engine, effects)
}

fn block(state: &State, round: u32, proposer: RobotId, timestamp: u64) -> Block {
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
    .sign(&team_key(voter))
}

fn deliver(engine: &mut Engine<LedgerApp>, from: RobotId, message: Message) -> Vec<Effect> {
    engine.handle(Input::Message { from, message })
}

fn propose(round: u32, block: Block, pol_round: Option<u32>) -> Message {
    // Every node of the team draws the same leader at height 1.
    let proposer = engine(0).0.leader(round).unwrap();
    let proposal = Proposal {
        height: 1,
        round,
        block,
        pol_round,
        proposer,
    };
    Message::Proposal(proposal.sign(&team_key(proposer)))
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
    let (probe, _) = engine(0);
    let leader = probe.leader(round).unwrap();
    (0..N as RobotId).find(|r| *r != leader).unwrap()
}

/// Moves `engine` into `round` by delivering prevotes for nil of that round from 2 others
/// (more than 1/3 of the power: the round-skip rule).
fn skip_to(engine: &mut Engine<LedgerApp>, round: u32) -> Vec<Effect> {
    let me = engine.id();
    let others: Vec<RobotId> = (0..N as RobotId).filter(|r| *r != me).take(2).collect();
    let mut effects = Vec::new();
    for voter in others {
        effects.extend(deliver(
            engine,
            voter,
            Message::Vote(vote(VoteKind::Prevote, round, None, voter)),
        ));
    }
    effects
}

// A valid proposal and a polka for it make a node precommit it and lock on it.
#[test]
fn polka_locks_and_precommits() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let leader = node.leader(0).unwrap();
    let b = block(&state, 0, leader, 100);
    let effects = deliver(&mut node, leader, propose(0, b.clone(), None));
    assert_eq!(
        own_votes(&effects),
        vec![(VoteKind::Prevote, 0, Some(b.hash()))]
    );
    let mut effects = Vec::new();
    for voter in (0..N as RobotId).filter(|v| *v != me).take(2) {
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
    // A node that is not the leader of rounds 0 and 1 (the test plays both leaders).
    let (probe, _) = engine(0);
    let (l0, l1, l2) = (
        probe.leader(0).unwrap(),
        probe.leader(1).unwrap(),
        probe.leader(2).unwrap(),
    );
    // Three leaders among four robots: one robot leads none of the rounds.
    let me = (0..N as RobotId)
        .find(|r| ![l0, l1, l2].contains(r))
        .unwrap();
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let b = block(&state, 0, l0, 100);
    deliver(&mut node, l0, propose(0, b.clone(), None));
    for voter in (0..N as RobotId).filter(|v| *v != me).take(2) {
        deliver(
            &mut node,
            voter,
            Message::Vote(vote(VoteKind::Prevote, 0, Some(b.hash()), voter)),
        );
    }
    assert_eq!(node.locked(), Some((0, b.hash())));

    // Round 1: another block, no polka behind it -> prevote nil.
    skip_to(&mut node, 1);
    assert_eq!(node.round(), 1);
    let c = block(&state, 1, l1, 101);
    let effects = deliver(&mut node, l1, propose(1, c.clone(), None));
    {
        // Prevote nil (and, with the two nil prevotes that pulled us into round 1, a nil polka
        // follows: precommit nil).
        assert_eq!(own_votes(&effects)[0], (VoteKind::Prevote, 1, None));
    }
    assert_eq!(node.locked(), Some((0, b.hash())));

    // A polka for c in round 1 (from the three others), then c re-proposed in round 2 with
    // pol_round 1: the lock (round 0) is older than the polka, so the node prevotes c.
    let others: Vec<RobotId> = (0..N as RobotId).filter(|v| *v != me).collect();
    let votes: Vec<SignedVote> = others
        .iter()
        .map(|v| vote(VoteKind::Prevote, 1, Some(c.hash()), *v))
        .collect();
    deliver(
        &mut node,
        others[0],
        Message::Gossip(Gossip {
            height: 1,
            proposals: vec![],
            votes,
        }),
    );
    skip_to(&mut node, 2);
    assert_eq!(node.round(), 2);
    {
        let effects = deliver(&mut node, l2, propose(2, c.clone(), Some(1)));
        assert_eq!(
            own_votes(&effects),
            vec![(VoteKind::Prevote, 2, Some(c.hash()))]
        );
    }
}

// Precommits of more than 2/3 for a held, valid block finalize it with a certificate that
// verifies against the committee.
#[test]
fn precommit_quorum_finalizes_with_a_verifiable_certificate() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let leader = node.leader(0).unwrap();
    let b = block(&state, 0, leader, 100);
    deliver(&mut node, leader, propose(0, b.clone(), None));
    let mut effects = Vec::new();
    for voter in (0..N as RobotId).filter(|v| *v != me) {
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
    assert_eq!(certified.block, b);
    let committee = VoterTable::new(
        state
            .committee()
            .members
            .iter()
            .map(|m| (m.id, m.key, m.power))
            .collect(),
    );
    certified.certificate.verify(&committee).unwrap();
    assert_eq!(node.height(), 2);
    assert_eq!(node.app().state().height(), 1);
    // Persist comes before Finalized.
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

// Two different signed prevotes of one voter in one round are reported as an equivocation,
// and the engine puts an Evidence transaction into its mempool.
#[test]
fn double_vote_becomes_evidence() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let offender = (0..N as RobotId).find(|v| *v != me).unwrap();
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
    evidence[0].verify(&team_key(offender).public()).unwrap();
    assert!(
        effects
            .iter()
            .any(|e| matches!(e, Effect::Broadcast(Message::Tx(_))))
    );
    assert_eq!(navchain_ledger::consensus::App::pending_txs(node.app()), 1);
}

// Votes with a bad signature, from a non-member, or for another height are not counted.
#[test]
fn bad_votes_are_ignored() {
    let me = non_leader(0);
    let (mut node, _) = engine(me);
    let state = genesis_state();
    let leader = node.leader(0).unwrap();
    let b = block(&state, 0, leader, 100);
    deliver(&mut node, leader, propose(0, b.clone(), None));
    for voter in (0..N as RobotId).filter(|v| *v != me) {
        let mut bad = vote(VoteKind::Precommit, 0, Some(b.hash()), voter);
        bad.signature.0[5] ^= 1;
        deliver(&mut node, voter, Message::Vote(bad));
        // Signed by the wrong key.
        let forged = Vote {
            kind: VoteKind::Precommit,
            height: 1,
            round: 0,
            block: Some(b.hash()),
            voter,
        }
        .sign(&Keypair::from_seed([7; 32]));
        deliver(&mut node, voter, Message::Vote(forged));
        let stranger = Vote {
            kind: VoteKind::Precommit,
            height: 1,
            round: 0,
            block: Some(b.hash()),
            voter: 99,
        }
        .sign(&team_key(99));
        deliver(&mut node, voter, Message::Vote(stranger));
    }
    assert_eq!(node.height(), 1, "no bad vote may finalize");
}

// Certificate checks: a good one verifies; missing power, a duplicate voter, a prevote, a
// vote for another block and a broken signature are each refused.
#[test]
fn certificate_verification() {
    let state = genesis_state();
    let committee = VoterTable::new(
        state
            .committee()
            .members
            .iter()
            .map(|m| (m.id, m.key, m.power))
            .collect(),
    );
    let hash = Hash([3; 32]);
    let pc = |voter| vote(VoteKind::Precommit, 0, Some(hash), voter);
    let cert = |votes| Certificate {
        height: 1,
        round: 0,
        block_hash: hash,
        votes,
    };
    cert(vec![pc(0), pc(1), pc(2)]).verify(&committee).unwrap();
    assert!(cert(vec![pc(0), pc(1)]).verify(&committee).is_err());
    assert!(cert(vec![pc(0), pc(1), pc(1)]).verify(&committee).is_err());
    assert!(
        cert(vec![
            pc(0),
            pc(1),
            vote(VoteKind::Prevote, 0, Some(hash), 2)
        ])
        .verify(&committee)
        .is_err()
    );
    assert!(
        cert(vec![
            pc(0),
            pc(1),
            vote(VoteKind::Precommit, 0, Some(Hash([4; 32])), 2)
        ])
        .verify(&committee)
        .is_err()
    );
    let mut broken = pc(2);
    broken.signature.0[0] ^= 1;
    assert!(cert(vec![pc(0), pc(1), broken]).verify(&committee).is_err());
    assert!(
        cert(vec![
            pc(0),
            pc(1),
            vote(VoteKind::Precommit, 1, Some(hash), 2)
        ])
        .verify(&committee)
        .is_err()
    );
}

// Equivocation proofs: conflicting messages verify; the same message twice, two authors or two
// rounds do not.
#[test]
fn equivocation_verification() {
    let key = team_key(1).public();
    let a = vote(VoteKind::Prevote, 0, Some(Hash([1; 32])), 1);
    let b = vote(VoteKind::Prevote, 0, None, 1);
    Equivocation::votes(a, b).verify(&key).unwrap();
    assert!(Equivocation::votes(a, a).verify(&key).is_err());
    assert!(
        Equivocation::votes(a, vote(VoteKind::Prevote, 1, None, 1))
            .verify(&key)
            .is_err()
    );
    assert!(
        Equivocation::votes(a, vote(VoteKind::Precommit, 0, None, 1))
            .verify(&key)
            .is_err()
    );
    assert!(
        Equivocation::votes(a, vote(VoteKind::Prevote, 0, None, 2))
            .verify(&key)
            .is_err()
    );
    assert_eq!(
        Equivocation::votes(a, b),
        Equivocation::votes(b, a),
        "the proof is canonical"
    );
    let id = |block: u8| ProposalId {
        height: 1,
        round: 0,
        pol_round: None,
        proposer: 1,
        block_hash: Hash([block; 32]),
    };
    let p = Equivocation::proposals(id(1).sign(&team_key(1)), id(2).sign(&team_key(1)));
    p.verify(&key).unwrap();
    assert!(p.verify(&team_key(2).public()).is_err());
}

// Non-members run the same engine as followers: they never vote, and finalize the same chain.
#[test]
fn followers_finalize_the_committee_chain() {
    let mut setup = team_setup(
        &[10, 10, 10, 10, 5, 5],
        NetConfig {
            light_followers: false,
            ..NetConfig::default()
        },
    );
    setup.ledger.committee_size = 4;
    let mut net = Simnet::new(setup).unwrap();
    assert!(net.run_until_height(4, 2_000));
    let chain: Vec<Hash> = net
        .chain(0)
        .iter()
        .map(|c| c.block.hash())
        .take(4)
        .collect();
    for follower in [4, 5] {
        assert!(!net.engine(follower).unwrap().is_member());
        let theirs: Vec<Hash> = net
            .chain(follower)
            .iter()
            .map(|c| c.block.hash())
            .take(4)
            .collect();
        assert_eq!(theirs, chain);
    }
    for c in net.chain(0) {
        assert!(
            c.certificate.votes.iter().all(|v| v.vote.voter < 4),
            "only members vote"
        );
    }
}

// Light followers share one verified chain equal to the committee's (40 robots, 10 voting),
// and a follower's transaction gets into it.
#[test]
fn light_followers_share_the_chain() {
    let mut setup = team_setup(&[10; 40], NetConfig::default());
    setup.ledger.committee_size = 10;
    let mut net = Simnet::new(setup).unwrap();
    // A follower's transaction reaches the committee and is finalized.
    let body = TxBody::Observe(Observe {
        robot: 30,
        tick: 0,
        recognitions: Vec::new(),
    });
    let tx = Transaction { nonce: 0, body }.sign(&team_key(30), None);
    let id = tx.id();
    net.submit(30, tx);
    assert!(net.run_until_height(3, 2_000));
    assert!(!net.runs_engine(30));
    assert!(
        net.follower_chain()
            .iter()
            .any(|c| c.block.txs.iter().any(|t| t.id() == id))
    );
    assert_eq!(net.state(0).next_nonce(30), 1);
    let committee: Vec<Hash> = net
        .chain(0)
        .iter()
        .map(|c| c.block.hash())
        .take(3)
        .collect();
    let follower: Vec<Hash> = net
        .chain(30)
        .iter()
        .map(|c| c.block.hash())
        .take(3)
        .collect();
    assert_eq!(committee, follower);
    assert_eq!(net.state(30).height(), net.follower_chain().len() as u64);
}

// A node cut off while the others finalize many heights catches up by sync after the heal.
#[test]
fn a_node_cut_off_catches_up_by_sync() {
    let partition = Partition {
        from_tick: 1,
        until_tick: 150,
        groups: vec![vec![0, 1, 2]],
    };
    let net_config = NetConfig {
        partitions: vec![partition],
        ..NetConfig::default()
    };
    let mut net = Simnet::new(team_setup(&[10, 10, 10, 1], net_config)).unwrap();
    net.run_until_tick(150);
    let ahead = net.height(0);
    assert!(ahead >= 5, "the majority kept finalizing: {ahead}");
    assert_eq!(net.height(3), 0, "the cut-off node finalized nothing");
    assert!(
        net.run_until_height(ahead + 1, 400),
        "stuck at {}",
        net.height(3)
    );
    assert_eq!(
        net.chain(3)[..ahead as usize],
        net.chain(0)[..ahead as usize]
    );
    assert!(net.safety_violations().is_empty());
}

// An equivocating proposer and twins are caught, and the evidence slashes them on chain.
#[test]
fn equivocators_are_slashed_on_chain() {
    for twins in [false, true] {
        let mut net = Simnet::new(team_setup(&[10, 10, 10, 10], NetConfig::default())).unwrap();
        let genesis = net.genesis_state().unwrap();
        let offender: RobotId = 2;
        let engine = net.honest_engine(offender, genesis.clone());
        if twins {
            net.replace_node(2, Box::new(mocks::Twin::new(engine)));
            let second = net.honest_engine(offender, genesis.clone());
            net.add_node(offender, Box::new(mocks::Twin::new(second)));
        } else {
            net.replace_node(2, Box::new(mocks::Equivocator::new(engine)));
        }
        let mut slashed = false;
        for _ in 0..60 {
            net.run_until_tick(net.now() + 10);
            if net.follower_state().stake_of(offender) < genesis.stake_of(offender) {
                slashed = true;
                break;
            }
        }
        assert!(
            slashed,
            "twins={twins}: offender not slashed by tick {}",
            net.now()
        );
        assert!(net.safety_violations().is_empty());
        assert!(
            net.evidence_found()
                .iter()
                .any(|(_, e)| e.offender() == offender)
        );
    }
}

// A node that missed every final precommit of height 1 still catches up: a late precommit of
// the finished height gets no unasked block, but the next height's messages make the lagging
// node ask with a SyncRequest, and the answer finalizes height 1 there.
#[test]
fn a_node_that_missed_the_final_precommits_catches_up() {
    let leader = engine(0).0.leader(0).unwrap();
    let mut others = (0..N as RobotId).filter(|r| *r != leader);
    let (ahead_id, behind_id) = (others.next().unwrap(), others.next().unwrap());
    let (mut ahead, _) = engine(ahead_id);
    let (mut behind, _) = engine(behind_id);
    let b = block(&genesis_state(), 0, leader, 100);
    deliver(&mut ahead, leader, propose(0, b.clone(), None));
    deliver(&mut behind, leader, propose(0, b.clone(), None));
    for voter in (0..N as RobotId).filter(|v| *v != ahead_id) {
        let precommit = vote(VoteKind::Precommit, 0, Some(b.hash()), voter);
        deliver(&mut ahead, voter, Message::Vote(precommit));
    }
    assert_eq!(ahead.height(), 2, "the precommits finalized height 1");
    assert_eq!(behind.height(), 1, "the lagging node got none of them");

    let late = vote(VoteKind::Precommit, 0, Some(b.hash()), behind_id);
    let answer = deliver(&mut ahead, behind_id, Message::Vote(late));
    assert!(
        !answer.iter().any(|e| matches!(
            e,
            Effect::Send {
                message: Message::SyncResponse(_),
                ..
            }
        )),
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
    let request = sent_to(&asked, ahead_id, |m| matches!(m, Message::SyncRequest(_)))
        .expect("a message of the next height makes the lagging node ask");
    let answered = deliver(&mut ahead, behind_id, request);
    let response = sent_to(&answered, behind_id, |m| {
        matches!(m, Message::SyncResponse(_))
    })
    .expect("a SyncRequest is answered");
    let caught_up = deliver(&mut behind, ahead_id, response);
    assert!(
        caught_up
            .iter()
            .any(|e| matches!(e, Effect::Finalized(c) if c.block == b))
    );
    assert_eq!(behind.height(), 2);
    assert_eq!(
        behind.app().state().last_hash(),
        ahead.app().state().last_hash()
    );
}

/// The first message among `effects` sent to `to` that `wanted` accepts.
fn sent_to(effects: &[Effect], to: RobotId, wanted: fn(&Message) -> bool) -> Option<Message> {
    effects.iter().find_map(|e| match e {
        Effect::Send { to: t, message } if *t == to && wanted(message) => Some(message.clone()),
        _ => None,
    })
}
