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
