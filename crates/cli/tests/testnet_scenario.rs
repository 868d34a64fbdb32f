//! `navchain testnet --scenario FILE`: a scenario run over real node processes, driven through
//! their robot APIs, writes the outputs of `navchain sim` with `chains_agree`, and every kind a
//! robot team makes (Observe, Assist, NavOutcome) is final on the chain.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::process::Command;

/// A small team that navigates: 5 robots that see most of a small world, 4 loops, 3 tasks a
/// loop (from the second loop on, teammates' observations are final and routes exist).
const SCENARIO: &str = r#"
name = "live-check"
loops = 4
ticks_per_loop = 12

[world]
width = 100.0
height = 100.0
landmarks = 12

[[robot_types]]
name = "rover"
count = 5
range = 60.0
recognition_probability = 0.9
quality = { model = "uniform", min = 0.5, max = 1.0 }
speed = 4.0
stake = 100

[ledger]
block_txs = 20
block_ticks = 6
assist_common_min = 2

[navigation]
tasks_per_loop = 3

[output]
plots = false
mcap = false
"#;

fn navchain() -> Command {
    Command::new(env!("CARGO_BIN_EXE_navchain"))
}

#[test]
fn a_scenario_runs_over_real_nodes_and_compares_with_the_simulator() {
    // Proves the live run end to end: the nodes finalize one chain (every store read), the
    // robots' Observes and NavOutcomes and the nodes' own Assists are all final, report.json
    // has every field of the in-process report plus chains_agree and live, and comparison.md
    // compares the two runs.
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("live-check.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let out = dir.path().join("live");
    let output = navchain()
        .args(["testnet", "--quiet", "--scenario"])
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "testnet --scenario failed: {} {}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["chains_agree"], true, "{report}");
    assert_eq!(report["safety_violations"], 0);
    let kinds = &report["transactions_by_kind"];
    for kind in ["Observe", "Assist", "NavOutcome"] {
        assert!(
            kinds[kind].as_u64().unwrap() > 0,
            "no {kind} final: {kinds}"
        );
    }
    assert_eq!(report["live"]["api"]["errors"], 0, "{}", report["live"]);
    let nodes = report["live"]["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 5);
    assert!(nodes.iter().all(|n| n["clean_stop"] == true), "{nodes:?}");

    // The in-process run of the same scenario: the live report has each of its fields.
    let sim_out = dir.path().join("sim");
    let status = navchain()
        .args(["sim", "--quiet", "--scenario"])
        .arg(&scenario)
        .arg("--out")
        .arg(&sim_out)
        .status()
        .unwrap();
    assert!(status.success());
    let sim: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sim_out.join("report.json")).unwrap())
            .unwrap();
    for key in sim.as_object().unwrap().keys() {
        assert!(report.get(key).is_some(), "the live report lacks {key}");
    }
    assert_eq!(report["seed"], sim["seed"]);
    for file in [
        "chain.jsonl",
        "metrics.csv",
        "timings.json",
        "comparison.md",
    ] {
        assert!(out.join(file).exists(), "{file} missing");
    }
    let blocks = std::fs::read_to_string(out.join("chain.jsonl")).unwrap();
    assert_eq!(
        blocks.lines().count() as u64,
        report["blocks"].as_u64().unwrap()
    );
    let comparison = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    for row in ["| blocks (empty) |", "| Assist |", "| navigation |"] {
        assert!(
            comparison.contains(row),
            "comparison.md lacks {row}:\n{comparison}"
        );
    }
}

#[test]
fn scenario_mode_refuses_load_flags_and_a_used_out() {
    // Proves the argument checks come before any work: load-test flags with --scenario, and an
    // --out that is not empty, are refused with exit code 2 and one line.
    let dir = tempfile::tempdir().unwrap();
    let output = navchain()
        .args(["testnet", "--scenario", "paper", "--rate", "5", "--out"])
        .arg(dir.path().join("x"))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    std::fs::write(dir.path().join("used"), "").unwrap();
    let output = navchain()
        .args(["testnet", "--scenario", "paper", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("not empty") && stderr.lines().count() == 1,
        "{stderr}"
    );
}
