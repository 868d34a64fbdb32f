//! The robot agent: what a node signs for its robot, the Assist agreement between two agents,
//! and the nonce rules that keep a robot's transactions flowing (docs/ROBOT_API.md,
//! docs/NETWORK.md section 6). Two agents talk through values handed over by the test, verified
//! as a host verifies them.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_consensus::robot::{
    AgentConfig, AgentError, Decline, OutcomeReport, ReportedResult, RobotAgent, TxStatus,
};
use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId, Stake};
use navchain_ledger::assist::{AssistOffer, AssistRefusal};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::mempool::Pooled;
use navchain_ledger::state::State;
use navchain_ledger::tx::{NavResult, TxBody};
use navchain_ledger::verify::Verified;

const TEAM: Hash = Hash([5; 32]);

fn key(robot: u32) -> Keypair {
    Keypair::from_seed([robot as u8 + 11; 32])
}

fn genesis_state(robots: u32) -> State {
    let genesis = Genesis {
        robots: (0..robots)
            .map(|i| GenesisRobot {
                key: key(i).public(),
                stake: Stake::from_units(10),
            })
            .collect(),
        landmark_count: 32,
        distinctiveness_bps: Vec::new(),
    };
    State::genesis(&genesis, &LedgerConfig::default()).unwrap()
}

fn agent(robot: u32, state: &State) -> RobotAgent {
    RobotAgent::new(
        RobotId(robot),
        key(robot),
        TEAM,
        AgentConfig::default(),
        state,
    )
}

fn seen(landmarks: &[u32]) -> Vec<Recognition> {
    landmarks
        .iter()
        .map(|&l| Recognition::new(LandmarkId(l), Quality(8000)))
        .collect()
}

/// Finalizes `txs` (in this order) as the next block and tells every agent.
fn commit(state: &mut State, agents: &mut [&mut RobotAgent], txs: &[Pooled]) -> usize {
    let candidates = txs.iter().map(|p| Verified::clone(&p.tx)).collect();
    let block = state.propose_block(0, RobotId(0), state.height() + 1, candidates);
    let included = block.txs.len();
    state.apply_block(&block).unwrap();
    for agent in agents.iter_mut() {
        agent.on_block(state, &block);
    }
    included
}

#[test]
fn observe_is_checked_before_anything_is_signed() {
    // Proves that a bad observation is refused with the field named and no nonce used, and that
    // a good one (given unsorted) is signed sorted with the robot's next nonce.
    let state = genesis_state(2);
    let mut a = agent(0, &state);
    let twice = a.observe(&state, 5, seen(&[3, 3]));
    assert!(
        matches!(twice, Err(AgentError::BadRequest { ref field, .. }) if field == "recognitions")
    );
    let out_of_range = a.observe(&state, 5, seen(&[40]));
    assert!(
        matches!(out_of_range, Err(AgentError::BadRequest { ref reason, .. }) if reason.contains("landmark")),
        "{out_of_range:?}"
    );
    assert_eq!((a.next_nonce(), a.pending()), (0, 0), "nothing was signed");
    let tx = a.observe(&state, 5, seen(&[9, 2])).unwrap();
    let TxBody::Observe(o) = &tx.tx.tx.body else {
        panic!("not an Observe")
    };
    assert_eq!(tx.tx.tx.nonce, 0);
    assert_eq!(o.recognitions, seen(&[2, 9]));
    assert_eq!(a.status(&tx.id), Some(TxStatus::Pending));
    assert_eq!(a.next_nonce(), 1);
}

#[test]
fn two_agents_agree_on_an_assist_and_it_applies() {
    // Proves the whole agreement: A sees B's observation, asks for the common landmarks, B
    // offers only what it recognizes, A co-signs, and the ledger applies the Assist (alpha
    // counts it for the pair).
    let mut state = genesis_state(3);
    let (mut a, mut b) = (agent(0, &state), agent(1, &state));
    let obs_a = a.observe(&state, 10, seen(&[1, 2, 3])).unwrap();
    let obs_b = b.observe(&state, 10, seen(&[2, 3, 4])).unwrap();
    a.on_tx(&obs_b);
    b.on_tx(&obs_a);
    let asks = a.asks(&state, 11);
    assert_eq!(asks.len(), 1, "one teammate shares landmarks");
    let ask = state.keys().verify(asks[0].clone()).unwrap();
    assert_eq!(ask.helper, RobotId(1));
    assert_eq!(ask.landmarks, vec![LandmarkId(2), LandmarkId(3)]);
    assert!(
        a.asks(&state, 11).is_empty(),
        "the same pair of observations is asked once"
    );
    let offer = b.on_ask(&state, 11, &ask).unwrap();
    let offer = state.keys().verify(offer).unwrap();
    let assist = a.on_offer(&state, 12, offer).unwrap();
    b.on_tx(&assist);
    let included = commit(
        &mut state,
        &mut [&mut a, &mut b],
        &[obs_a, obs_b, assist.clone()],
    );
    assert_eq!(included, 3);
    assert_eq!(state.alpha_count(RobotId(0), RobotId(1)), 1);
    assert_eq!(b.status(&assist.id), Some(TxStatus::Final { height: 1 }));
    assert_eq!(b.pending(), 0);
    assert_eq!((a.counters().cosigned, b.counters().offers_made), (1, 1));
}

#[test]
fn a_helper_refuses_what_its_robot_does_not_see_and_uses_no_nonce() {
    // Proves the refusals: no observation yet, landmarks this robot does not recognize, an ask
    // meant for another robot, and too many asks from one teammate; none takes a nonce.
    let state = genesis_state(3);
    let mut a = agent(0, &state);
    a.observe(&state, 10, seen(&[1, 2])).unwrap();
    // A claim of robot 1 reaches A (signed by robot 1's key, as gossip brings it).
    let claim = agent(1, &state).observe(&state, 10, seen(&[1, 2])).unwrap();
    a.on_tx(&claim);
    let ask = state.keys().verify(a.asks(&state, 10).remove(0)).unwrap();

    let mut b = agent(1, &state);
    assert_eq!(
        b.on_ask(&state, 10, &ask),
        Err(AssistRefusal::NoObservation)
    );
    b.observe(&state, 10, seen(&[7])).unwrap();
    let nonce = b.next_nonce();
    assert_eq!(b.on_ask(&state, 10, &ask), Err(AssistRefusal::NotSeen));
    assert_eq!(b.next_nonce(), nonce, "a refusal takes no nonce");
    let mut c = agent(2, &state);
    c.observe(&state, 10, seen(&[1, 2])).unwrap();
    assert_eq!(c.on_ask(&state, 10, &ask), Err(AssistRefusal::Invalid));

    // A fresh helper: the burst is 4 asks, the fifth before a refill is refused.
    let mut d = agent(1, &state);
    d.observe(&state, 10, seen(&[3])).unwrap();
    for _ in 0..4 {
        assert_eq!(d.on_ask(&state, 10, &ask), Err(AssistRefusal::NotSeen));
    }
    assert_eq!(d.on_ask(&state, 10, &ask), Err(AssistRefusal::RateLimited));
    let refill = AgentConfig::default().ask_refill_ticks;
    assert_eq!(
        d.on_ask(&state, 10 + refill, &ask),
        Err(AssistRefusal::NotSeen)
    );
    assert_eq!(d.counters().refused(AssistRefusal::RateLimited), 1);
    assert_eq!(d.counters().asks_received, 6);
}

#[test]
fn an_offer_never_cosigned_has_its_nonce_filled() {
    // Proves the nonce rule: an offer that is never co-signed is replaced, after the wait, by a
    // copy of the helper's previous Observe at the same nonce; the chain takes it and the
    // helper's later transactions apply. A co-signature arriving after the filler loses
    // cleanly: exactly one transaction takes the nonce.
    let mut state = genesis_state(2);
    let (mut a, mut b) = (agent(0, &state), agent(1, &state));
    a.observe(&state, 10, seen(&[1, 2])).unwrap();
    let obs_b = b.observe(&state, 10, seen(&[1, 2])).unwrap();
    a.on_tx(&obs_b);
    let ask = state.keys().verify(a.asks(&state, 10).remove(0)).unwrap();
    let offer: AssistOffer = b.on_ask(&state, 10, &ask).unwrap();
    let offered_nonce = offer.tx.nonce;
    assert_eq!(offered_nonce, 1);
    let later = b.observe(&state, 15, seen(&[1, 2, 5])).unwrap();
    assert_eq!(later.tx.tx.nonce, 2);
    let wait = AgentConfig::default().offer_wait_ticks;
    assert!(b.due(&state, 10 + wait - 1).fill.is_empty(), "not yet due");
    let due = b.due(&state, 10 + wait);
    assert_eq!(due.fill.len(), 1);
    let filler = &due.fill[0];
    let (TxBody::Observe(copy), TxBody::Observe(first)) = (&filler.tx.tx.body, &obs_b.tx.tx.body)
    else {
        panic!("the filler is an Observe");
    };
    assert_eq!(filler.tx.tx.nonce, offered_nonce);
    assert_eq!(copy, first, "the filler repeats the previous Observe");
    // The asker co-signs late (its robot still sees the landmarks): both the Assist and the
    // filler hold nonce 1.
    a.observe(&state, 10 + wait, seen(&[1, 2])).unwrap();
    let late = a
        .on_offer(&state, 10 + wait, state.keys().verify(offer).unwrap())
        .unwrap();
    let included = commit(
        &mut state,
        &mut [&mut a, &mut b],
        &[obs_b, filler.clone(), late.clone(), later.clone()],
    );
    assert_eq!(included, 3, "one of the two nonce-1 transactions applied");
    assert_eq!(state.next_nonce(RobotId(1)), 3);
    assert_eq!(b.status(&later.id), Some(TxStatus::Final { height: 1 }));
    assert_eq!(b.counters().offers_filled, 1);
}

#[test]
fn an_offer_for_landmarks_no_longer_seen_is_declined() {
    // Proves the asker co-signs only what its robot recognizes when the offer arrives, and only
    // offers it asked for.
    let state = genesis_state(2);
    let (mut a, mut b) = (agent(0, &state), agent(1, &state));
    a.observe(&state, 10, seen(&[1, 2])).unwrap();
    let obs_b = b.observe(&state, 10, seen(&[1, 2])).unwrap();
    a.on_tx(&obs_b);
    let ask = state.keys().verify(a.asks(&state, 10).remove(0)).unwrap();
    let offer = state
        .keys()
        .verify(b.on_ask(&state, 10, &ask).unwrap())
        .unwrap();
    a.observe(&state, 11, seen(&[9])).unwrap();
    assert_eq!(
        a.on_offer(&state, 11, offer.clone()).unwrap_err(),
        Decline::NotSeen
    );
    assert_eq!(
        a.on_offer(&state, 11, offer).unwrap_err(),
        Decline::Unasked,
        "the ask was answered once"
    );
}

#[test]
fn outcomes_name_the_claimant_of_the_hop() {
    // Proves the outcome rules: the route must start at this robot, the failed hop must be on
    // it, the claimant defaults to the robot homed toward and must belong to the hop, and the
    // NavOutcome applies.
    let mut state = genesis_state(4);
    let mut a = agent(0, &state);
    let route = |result| OutcomeReport {
        robots: vec![RobotId(0), RobotId(2), RobotId(3)],
        landmarks: vec![LandmarkId(4), LandmarkId(5), LandmarkId(9)],
        result,
    };
    let failed = |hop, claimant| ReportedResult::Failed {
        hop,
        absent: Some(LandmarkId(5)),
        claimant,
    };
    let (tx, outcome) = a.outcome(&state, 20, &route(failed(1, None))).unwrap();
    let NavResult::Failed {
        hop: 1,
        contradicted: Some(claim),
    } = outcome.result
    else {
        panic!("{:?}", outcome.result)
    };
    assert_eq!(claim.claimant, RobotId(3), "the robot homed toward");
    assert_eq!(outcome.goal, LandmarkId(9));
    assert_eq!(outcome.chain, vec![RobotId(2), RobotId(3)]);
    let (_, named) = a
        .outcome(&state, 20, &route(failed(1, Some(RobotId(2)))))
        .unwrap();
    assert!(
        matches!(named.result, NavResult::Failed { contradicted: Some(c), .. } if c.claimant == RobotId(2))
    );
    for (bad, field) in [
        (route(failed(3, None)), "hop"),
        (route(failed(1, Some(RobotId(1)))), "claimant"),
        (
            OutcomeReport {
                robots: vec![RobotId(1), RobotId(2)],
                ..route(ReportedResult::Reached)
            },
            "route.robots",
        ),
        (
            OutcomeReport {
                landmarks: vec![LandmarkId(1)],
                ..route(ReportedResult::Reached)
            },
            "route.landmarks",
        ),
    ] {
        let err = a.outcome(&state, 20, &bad).unwrap_err();
        assert!(
            matches!(&err, AgentError::BadRequest { field: f, .. } if f == field),
            "{err:?}"
        );
    }
    assert_eq!(a.next_nonce(), 2, "only the two good outcomes were signed");
    let mut agents: [&mut RobotAgent; 1] = [&mut a];
    assert_eq!(commit(&mut state, &mut agents, &[tx]), 1);
}

#[test]
fn a_robot_with_a_full_outbox_is_busy() {
    // Proves the bound: at most NONCE_AHEAD_MAX transactions wait; the next request is refused
    // as busy (nothing signed) until a block takes some.
    let mut state = genesis_state(1);
    let mut a = agent(0, &state);
    let mut sent = Vec::new();
    for tick in 0..navchain_consensus::NONCE_AHEAD_MAX {
        sent.push(a.observe(&state, tick, seen(&[1])).unwrap());
    }
    let busy = a.observe(&state, 100, seen(&[1]));
    assert!(matches!(busy, Err(AgentError::Busy { .. })), "{busy:?}");
    commit(&mut state, &mut [&mut a], &sent[..10]);
    assert!(a.observe(&state, 100, seen(&[1])).is_ok());
    assert_eq!(
        a.pending(),
        navchain_consensus::NONCE_AHEAD_MAX as usize - 9
    );
}

// Membership through the agent (the robot API's `member`): robot 0 sponsors a new key with a
// bond of 4 of its 10 units, then leaves; an over-large bond is refused before anything is
// signed (no nonce used).
#[test]
fn an_agent_signs_membership_and_the_state_applies_it() {
    use navchain_ledger::tx::MemberOp;
    let mut state = genesis_state(4);
    let mut a0 = agent(0, &state);
    let too_much = MemberOp::Join {
        key: key(9).public(),
        bond: Stake::from_units(11),
    };
    assert!(
        a0.member(&state, too_much).is_err(),
        "a bond over its stake"
    );
    assert_eq!(a0.next_nonce(), 0, "nothing was signed");
    let join = a0
        .member(
            &state,
            MemberOp::Join {
                key: key(9).public(),
                bond: Stake::from_units(4),
            },
        )
        .unwrap();
    assert_eq!(commit(&mut state, &mut [&mut a0], &[join]), 1);
    assert_eq!(state.robot_count(), 5);
    assert_eq!(state.stake_of(RobotId(4)), Stake::from_units(4));
    assert_eq!(state.stake_of(RobotId(0)), Stake::from_units(6));
    let leave = a0.member(&state, MemberOp::Leave).unwrap();
    assert_eq!(commit(&mut state, &mut [&mut a0], &[leave]), 1);
    assert_eq!(state.stake_of(RobotId(0)), Stake::ZERO);
}
