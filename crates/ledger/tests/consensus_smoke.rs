//! Smoke tests of the engine on the simulated network.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_ledger::simnet::{NetConfig, Simnet, team_setup};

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
    for stat in net.block_stats() {
        println!("{stat:?}");
    }
    let first: Vec<_> = net
        .chain(0)
        .iter()
        .map(|c| c.block.hash())
        .take(5)
        .collect();
    for i in 1..4 {
        let other: Vec<_> = net
            .chain(i)
            .iter()
            .map(|c| c.block.hash())
            .take(5)
            .collect();
        assert_eq!(first, other);
    }
}

// The simulated network verifies each signed consensus message once, not once per receiver:
// 16 members finalize 3 heights with at most one verification per proposal and vote (plus a
// few for late-round messages), and the rest of the checks are answered by the shared cache.
// A node with broken signatures gets no free pass: its messages reach the engines unverified,
// and the honest majority still finalizes.
#[test]
fn shared_signature_cache_verifies_each_message_once() {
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
    assert!(hits > 10 * checks, "{hits} hits for {checks} checks");

    let mut setup = team_setup(&[10; 7], NetConfig::default());
    setup.ledger.committee_size = 7;
    let mut net = Simnet::new(setup).unwrap();
    let engine = net.honest_engine(6, net.genesis_state().unwrap());
    net.replace_node(
        6,
        Box::new(navchain_ledger::mocks::BadSignature::new(engine)),
    );
    assert!(net.run_until_height(3, 2_000));
    assert!(net.safety_violations().is_empty());
    let signers: Vec<u32> = net
        .follower_chain()
        .iter()
        .flat_map(|c| c.certificate.votes.iter().map(|v| v.vote.voter))
        .collect();
    assert!(
        !signers.contains(&6),
        "a broken signature made it into a certificate"
    );
}
