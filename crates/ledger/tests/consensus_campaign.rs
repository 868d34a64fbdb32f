//! Seeded fault campaigns over the simulated network (see `consensus::campaign`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_ledger::consensus::campaign::{CampaignConfig, CampaignSummary, run_seed};

fn campaign(seeds: std::ops::Range<u64>, config: &CampaignConfig) -> CampaignSummary {
    let mut summary = CampaignSummary::default();
    for seed in seeds {
        let report = run_seed(seed, config).unwrap();
        if !report.ok() {
            println!("{report:#?}");
        }
        summary.add(&report);
    }
    println!("{summary:?}");
    summary
}

// Over many seeds with up to 1/3 Byzantine stake, 30% loss and healing partitions, honest
// nodes never disagree, finality resumes after the heal, and detected equivocations are slashed.
#[test]
fn seeded_faults_keep_safety_liveness_and_accountability() {
    let seeds: u64 = std::env::var("NAVCHAIN_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let summary = campaign(0..seeds, &CampaignConfig::default());
    assert_eq!(summary.safety_violations, 0);
    assert!(
        summary.failed.is_empty(),
        "failed seeds: {:?}",
        summary.failed
    );
}
