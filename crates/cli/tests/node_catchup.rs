//! A node that starts (or restarts) after the others moved on catches up from its peers.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use std::time::Duration;

use navchain_store::Store;
use node_support::Team;

// Node 3 stops, the three others finalize 30 more blocks, node 3 restarts from its store and
// reaches their height; then every node stops cleanly and the stores hold one chain.
#[test]
fn restarted_node_catches_up() {
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(3, 5, Duration::from_secs(30));
    assert!(team.stop(3), "node 3 must stop cleanly");
    let stopped_at = team.height(3);
    team.wait_height(0, stopped_at + 30, Duration::from_secs(30));
    let target = team.height(0);
    team.start(3);
    team.wait_height(3, target, Duration::from_secs(20));
    team.stop_all_cleanly();
    let chains: Vec<Vec<navchain_core::Hash>> = (0..4)
        .map(|n| {
            let store = Store::open(&team.store(n)).unwrap();
            (1..=store.tip().height)
                .map(|h| store.block(h).unwrap().unwrap().hash)
                .collect()
        })
        .collect();
    let longest = chains.iter().map(Vec::len).max().unwrap();
    assert!(chains[3].len() as u64 >= target);
    for chain in &chains {
        assert!(
            chain.len() + 5 >= longest,
            "a node fell behind: {} of {longest}",
            chain.len()
        );
        assert!(
            chain.iter().zip(&chains[0]).all(|(a, b)| a == b),
            "chains differ"
        );
    }
}
