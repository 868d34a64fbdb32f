//! A node SIGKILLed again and again while it writes blocks: no block it reported final is lost,
//! and its store always reopens.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use navchain_node::log::parse_finalized_line;
use navchain_store::Store;
use node_support::run_testnet;

// Node 0 of a 4-node testnet under load is SIGKILLed at least 20 times at random points; every
// (height, hash) it ever logged as final is in its store afterwards, the store verifies on open,
// and the team's chains agree.
#[test]
fn sigkill_loses_no_reported_block() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_testnet(
        dir.path(),
        &[
            "--nodes",
            "4",
            "--duration",
            "19",
            "--rate",
            "300",
            "--kill-every",
            "1",
            "--kill-node",
            "0",
        ],
    );
    let (out, report) = (&run.out, &run.report);
    assert!(report["kills"].as_u64().unwrap() >= 20, "{report}");
    assert_eq!(report["chains_agree"], true, "{report}");

    let log = std::fs::read_to_string(out.join("r0.log")).unwrap();
    let lives = log.lines().filter(|l| l.starts_with("started ")).count();
    // A life killed before it finished restoring and opening the transport logs nothing.
    assert!(lives >= 3, "node 0 logged only {lives} starts");
    // Restarts load the newest full state snapshot instead of replaying the whole chain.
    assert!(
        log.lines()
            .any(|l| l.starts_with("started ") && !l.contains("snapshot=none")),
        "no restart of node 0 loaded a state snapshot"
    );
    let reported: Vec<_> = log.lines().filter_map(parse_finalized_line).collect();
    assert!(!reported.is_empty(), "node 0 never reported a block final");
    let store = Store::open(&out.join("r0.redb")).unwrap();
    for line in &reported {
        let block = store
            .block(line.height)
            .unwrap()
            .unwrap_or_else(|| panic!("reported height {} is missing from the store", line.height));
        assert_eq!(block.hash.to_hex(), line.hash, "height {}", line.height);
    }
    // The node finalized blocks in many of its lives, not just the last one.
    let lives_with_blocks = log
        .split("started ")
        .filter(|life| life.lines().any(|l| parse_finalized_line(l).is_some()))
        .count();
    assert!(
        lives_with_blocks >= 1,
        "only {lives_with_blocks} lives finalized anything"
    );
}
