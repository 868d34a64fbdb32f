//! `navchain testnet` with 4 node processes on loopback: blocks are finalized under load and
//! every node's chain is the same.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use std::process::Command;

use node_support::{navchain, run_testnet};

// A 4-node testnet fed transactions finalizes blocks on every node, the chains agree, and the
// report carries throughput and finality figures.
#[test]
fn four_node_testnet_finalizes_and_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_testnet(
        dir.path(),
        &["--nodes", "4", "--duration", "8", "--rate", "500"],
    );
    let (stdout, report) = (&run.stdout, &run.report);
    assert!(stdout.contains("chains agree: true"), "{stdout}");
    assert_eq!(report["nodes"], 4);
    assert_eq!(report["chains_agree"], true);
    let heights: Vec<u64> = report["finalized_height"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h.as_u64().unwrap())
        .collect();
    assert_eq!(heights.len(), 4);
    assert!(heights.iter().all(|&h| h >= 5), "{heights:?}");
    assert!(report["txs_committed"].as_u64().unwrap() > 500, "{report}");
    assert!(report["tx_per_s"].as_f64().unwrap() > 0.0, "{report}");
    assert!(report["finality_ms_p50"].as_u64().is_some(), "{report}");
    assert!(
        report["finality_ms_p99"].as_u64().unwrap() >= report["finality_ms_p50"].as_u64().unwrap()
    );
    assert_eq!(
        report["clean_stops"], 4,
        "every node must stop cleanly on SIGTERM: {report}"
    );
}

// A bad testnet argument is an input error: exit code 2 and one line naming the flag.
#[test]
fn bad_arguments_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(navchain())
        .args(["testnet", "--nodes", "0", "--out"])
        .arg(dir.path().join("x"))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.starts_with("navchain: --nodes"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}
