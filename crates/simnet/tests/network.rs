//! The engines on the simulated network: agreement, followers, catch-up, crash-restarts from
//! disk, the signature policy at the network's door, and Byzantine nodes slashed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_core::{Hash, RobotId};
use navchain_ledger::tx::{Observe, Transaction, TxBody};
use navchain_simnet::{NetConfig, Partition, Simnet, mocks, team_key, team_setup};

fn hashes(net: &Simnet, node: usize, take: usize) -> Vec<Hash> {
    net.chain(node)
        .iter()
        .map(|c| c.block.hash())
        .take(take)
        .collect()
}

// Four honest nodes on a perfect network finalize the same five blocks.
#[test]
fn four_honest_nodes_agree() {
    let setup = team_setup(&[10, 10, 10, 10], NetConfig::default());
    let mut net = Simnet::new(setup).unwrap();
    assert!(
        net.run_until_height(5, 1_000),
        "stuck at {}",
        net.min_honest_height()
    );
    assert!(net.safety_violations().is_empty());
    let first = hashes(&net, 0, 5);
    for i in 1..4 {
        assert_eq!(first, hashes(&net, i, 5));
    }
}

// The simulated network checks each signed consensus message once, where it enters, not once
// per receiver: 16 members finalize 3 heights with at most one verification per proposal and
// vote (plus a few for late-round messages), and the rest is answered by the verifier's cache.
// A node with broken signatures gets no free pass: its messages are refused at the door, and
// the honest majority still finalizes without them.
#[test]
fn each_signature_is_checked_once_at_the_door() {
    let mut setup = team_setup(&[10; 16], NetConfig::default());
    setup.ledger.committee_size = 16;
    let mut net = Simnet::new(setup).unwrap();
    assert!(net.run_until_height(3, 1_000));
    let (checks, hits) = net.signature_counts();
    let heights = net.min_honest_height();
    // Per height: one proposal and 16 prevotes and 16 precommits per round.
    let rounds: u64 = net
        .block_stats()
        .iter()
        .map(|s| u64::from(s.round) + 1)
        .sum();
    assert!(checks <= rounds * 33 + heights * 33, "{checks} checks");
    assert!(hits > checks, "{hits} hits for {checks} checks");
    assert_eq!(net.messages_refused(), 0);

    let mut setup = team_setup(&[10; 7], NetConfig::default());
    setup.ledger.committee_size = 7;
    let mut net = Simnet::new(setup).unwrap();
    let engine = net.honest_engine(RobotId(6), net.genesis_state().clone());
    net.replace_node(6, Box::new(mocks::BadSignature::new(engine)));
    assert!(net.run_until_height(3, 2_000));
    assert!(net.safety_violations().is_empty());
    assert!(
        net.messages_refused() > 0,
        "the broken signatures were refused"
    );
    let signers: Vec<RobotId> = net
        .follower_chain()
        .iter()
        .flat_map(|c| c.certificate.votes.iter().map(|v| v.vote.voter))
        .collect();
    assert!(
        !signers.contains(&RobotId(6)),
        "a broken signature made it into a certificate"
    );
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
    let chain = hashes(&net, 0, 4);
    for follower in [4, 5] {
        assert!(!net.engine(follower).unwrap().is_member());
        assert_eq!(hashes(&net, follower, 4), chain);
    }
    for c in net.chain(0) {
        assert!(
            c.certificate.votes.iter().all(|v| v.vote.voter.0 < 4),
            "only members vote"
        );
    }
}

// Light followers share one chain equal to the committee's (40 robots, 10 voting), and a
// follower's transaction gets into it.
#[test]
fn light_followers_share_the_chain() {
    let mut setup = team_setup(&[10; 40], NetConfig::default());
    setup.ledger.committee_size = 10;
    let mut net = Simnet::new(setup).unwrap();
    let body = TxBody::Observe(Observe {
        robot: RobotId(30),
        tick: 0,
        recognitions: Vec::new(),
    });
    let tx = Transaction { nonce: 0, body }.sign(&team_key(30), None);
    let id = tx.id();
    let tx = net.check(tx).unwrap();
    net.submit(30, tx);
    assert!(net.run_until_height(3, 2_000));
    assert!(!net.runs_engine(30));
    assert!(
        net.follower_chain()
            .iter()
            .any(|c| c.block.txs.iter().any(|t| t.id() == id))
    );
    assert_eq!(net.state(0).next_nonce(RobotId(30)), 1);
    assert_eq!(hashes(&net, 0, 3), hashes(&net, 30, 3));
    assert_eq!(net.state(30).height(), net.follower_chain().len() as u64);
}

// A node cut off while the others finalize many heights catches up by sync after the heal,
// answered from its peers' disks, many blocks per answer.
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
        hashes(&net, 3, ahead as usize),
        hashes(&net, 0, ahead as usize)
    );
    assert!(net.safety_violations().is_empty());
}

// Two of four nodes crash at once (the other two hold less than 2/3 of the stake, so the chain
// stops), come back from their disk, and the chain goes on; then all four crash and come back,
// again and again, and it still goes on, with no two honest nodes ever disagreeing. Before the
// restart rule moved into the engine, a node abstained for the whole height it had voted at,
// and such rounds of restarts halted the chain for good.
#[test]
fn the_chain_survives_crashes_of_half_and_of_all_the_nodes() {
    let mut net = Simnet::new(team_setup(&[10, 10, 10, 10], NetConfig::default())).unwrap();
    assert!(net.run_until_height(3, 500));
    for wave in 0..6 {
        let crashed: Vec<usize> = if wave % 2 == 0 {
            vec![0, 1]
        } else {
            vec![0, 1, 2, 3]
        };
        for node in &crashed {
            assert!(net.crash(*node));
        }
        let stopped_at = net.follower_chain().len() as u64;
        net.run_until_tick(net.now() + 20);
        assert_eq!(
            net.follower_chain().len() as u64,
            stopped_at,
            "wave {wave}: the chain cannot move with half the stake down"
        );
        for node in &crashed {
            assert!(net.restart(*node).unwrap());
        }
        let target = stopped_at + 2;
        assert!(
            net.run_until_height(target, net.now() + 400),
            "wave {wave}: stuck at {} after the restart",
            net.min_honest_height()
        );
    }
    assert_eq!(net.restarts(), 18);
    assert!(net.safety_violations().is_empty());
    assert!(
        net.evidence_found().is_empty(),
        "a restarted node equivocated"
    );
}

// An equivocating proposer and twins are caught, and the evidence slashes them on chain.
#[test]
fn equivocators_are_slashed_on_chain() {
    for twins in [false, true] {
        let mut net = Simnet::new(team_setup(&[10, 10, 10, 10], NetConfig::default())).unwrap();
        let genesis = net.genesis_state().clone();
        let offender = RobotId(2);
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
