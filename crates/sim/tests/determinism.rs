//! The same scenario and seed give byte-identical report.json and chain.jsonl.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_sim::output;
use navchain_sim::report::Report;
use navchain_sim::run;
use navchain_sim::scenario;

fn run_into(dir: &std::path::Path, seed: u64) -> (String, String) {
    let (mut scenario, source) = scenario::load("paper").expect("paper scenario");
    // Plots and MCAP are not part of the determinism claim; skip them to keep the test short.
    scenario.output.plots = false;
    scenario.output.mcap = false;
    let result = run::run(&scenario, &source, seed, &mut [], &mut |_| {}).expect("run");
    let report = Report::from_run(&result);
    output::write_all(&result, &report, dir).expect("write");
    (
        std::fs::read_to_string(dir.join("report.json")).expect("report.json"),
        std::fs::read_to_string(dir.join("chain.jsonl")).unwrap_or_default(),
    )
}

// Two runs of the paper scenario with one seed write the same bytes; another seed differs.
#[test]
fn same_seed_same_bytes() {
    let a = tempfile::tempdir().expect("tempdir");
    let b = tempfile::tempdir().expect("tempdir");
    let c = tempfile::tempdir().expect("tempdir");
    let (report_a, chain_a) = run_into(a.path(), 7);
    let (report_b, chain_b) = run_into(b.path(), 7);
    let (report_c, _) = run_into(c.path(), 8);
    assert_eq!(report_a, report_b);
    assert_eq!(chain_a, chain_b);
    assert_ne!(report_a, report_c);
    let value: serde_json::Value = serde_json::from_str(&report_a).expect("json");
    assert!(value["blocks"].as_u64().expect("blocks") > 0);
    assert_eq!(value["safety_violations"], 0);
    assert_eq!(value["honest_chains_agree"], true);
    let proposers: u64 = value["proposer_counts"]
        .as_array()
        .expect("proposer_counts")
        .iter()
        .map(|c| c.as_u64().expect("count"))
        .sum();
    assert_eq!(proposers, value["blocks"].as_u64().expect("blocks"));
}
