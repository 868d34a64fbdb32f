//! `navchain testnet --faults` and the kill schedules over real node processes (debug build, a
//! few seconds each): the chains agree, every accepted transaction is final exactly once, and
//! the team finalizes again after every heal (issue 15: real-network faults, sustained load).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use node_support::run_testnet;

fn heals(report: &serde_json::Value) -> &Vec<serde_json::Value> {
    report["heals"].as_array().unwrap()
}

fn assert_every_transaction_final_once(report: &serde_json::Value) {
    assert_eq!(report["chains_agree"], true, "{report}");
    assert_eq!(report["txs_final_twice"], 0, "{report}");
    assert_eq!(report["txs_lost"], 0, "{report}");
    assert_eq!(report["txs_out_of_order"], 0, "{report}");
    assert!(report["txs_accepted"].as_u64().unwrap() > 0, "{report}");
    assert_eq!(report["txs_final"], report["txs_accepted"], "{report}");
    assert_eq!(report["failures"].as_array().unwrap().len(), 0, "{report}");
    assert_eq!(report["clean_stops"], 4, "{report}");
    // Memory was sampled for every node.
    for rss in report["rss_kb"].as_array().unwrap() {
        assert!(rss["max"].as_u64().unwrap() > 0, "{report}");
    }
}

// 4 nodes under partition, delay and loss for 15 s (one episode of each, drawn from the seed):
// safe, every transaction final once after the drain, and after each heal every node finalized
// a block above the height at the heal within the bound; a partition of two against two
// finalized nothing (no byte crossed the cut).
#[test]
fn faults_partition_delay_loss_stay_safe_and_heal() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_testnet(
        dir.path(),
        &[
            "--nodes",
            "4",
            "--duration",
            "15",
            "--rate",
            "200",
            "--faults",
            "partition,delay,loss",
            "--seed",
            "5",
        ],
    );
    let report = &run.report;
    assert_every_transaction_final_once(report);
    let kinds: Vec<&str> = heals(report)
        .iter()
        .map(|h| h["kind"].as_str().unwrap())
        .collect();
    for kind in ["partition", "delay", "loss"] {
        assert!(kinds.contains(&kind), "no {kind} episode: {report}");
    }
    let bound = report["heal_finalize_ms_bound"].as_u64().unwrap();
    for heal in heals(report) {
        let after = heal["finalize_all_ms"].as_u64();
        assert!(after.is_some_and(|ms| ms <= bound), "{heal}");
        if heal["quorum_side"] == false {
            assert_eq!(
                heal["blocks_during"], 0,
                "a cut without quorum finalized: {heal}"
            );
        }
    }
    assert!(report["heal_finalize_ms_max"].as_u64().unwrap() <= bound);
}

// 4 nodes with a random node SIGKILLed every ~3 s and all four SIGKILLed together every 7 s:
// nothing lost, nothing final twice, and the team finalizes again after every kill.
#[test]
fn kills_of_one_and_of_all_nodes_lose_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_testnet(
        dir.path(),
        &[
            "--nodes",
            "4",
            "--duration",
            "15",
            "--rate",
            "300",
            "--kill-every",
            "3",
            "--kill-all-every",
            "7",
        ],
    );
    let report = &run.report;
    assert_every_transaction_final_once(report);
    assert!(report["kills"].as_u64().unwrap() >= 2, "{report}");
    assert_eq!(report["kills_all"], 2, "{report}");
    let bound = report["heal_finalize_ms_bound"].as_u64().unwrap();
    let kill_alls: Vec<&serde_json::Value> = heals(report)
        .iter()
        .filter(|h| h["kind"] == "kill_all")
        .collect();
    assert_eq!(kill_alls.len(), 2, "{report}");
    for heal in heals(report) {
        assert!(
            heal["finalize_all_ms"]
                .as_u64()
                .is_some_and(|ms| ms <= bound),
            "{heal}"
        );
    }
}
