//! The `byzantine` scenario (a liar, an equivocator, a silent robot, 5% loss, navigation)
//! finalizes every transaction the robots submit, and slashes the equivocator.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_sim::report::Report;
use navchain_sim::run;
use navchain_sim::scenario;

// No robot is left behind a nonce hole: nothing is pending at the end, and nothing is stale
// (an engine's `Evidence` is outside its reporter's nonce sequence, so it takes no robot's
// nonce: before, an Evidence and the robot's own transaction raced for one).
//
// The equivocator equivocates only in rounds it leads, and the leader draw is seeded by the
// parent hash, so whether one seed's run gives it a round changes with any change of the
// block or state encoding (seed 1 stopped drawing it when the state root gained the
// membership fields). Three seeds are run: every one that found evidence must have slashed,
// and at least one must have.
#[test]
fn byzantine_run_leaves_no_transaction_behind() {
    let mut slashed_runs = 0;
    for seed in 1..=3 {
        let slashes = byzantine_run(seed);
        slashed_runs += usize::from(slashes > 0);
    }
    assert!(
        slashed_runs > 0,
        "the equivocator was never slashed in seeds 1 to 3"
    );
}

/// One run of the byzantine scenario; its checks; the slashes it made.
fn byzantine_run(seed: u64) -> usize {
    let (mut scenario, source) = scenario::load("byzantine").expect("byzantine scenario");
    scenario.output.plots = false;
    scenario.output.mcap = false;
    let result = run::run(&scenario, &source, seed, &mut [], &mut |_| {}).expect("run");
    let report = Report::from_run(&result);
    assert_eq!(report.safety_violations, 0);
    assert!(report.honest_chains_agree);
    if report.evidence_found > 0 {
        assert!(
            report.slashes > 0,
            "seed {seed}: evidence found, nobody slashed"
        );
    }
    assert_eq!(report.transactions_pending, 0, "valid transactions left");
    let evidence = report
        .transactions_by_kind
        .get("Evidence")
        .copied()
        .unwrap_or(0);
    assert_eq!(report.transactions_stale, 0, "a transaction lost its nonce");
    assert_eq!(
        report.transactions_unfinalized,
        report.transactions_stale + report.transactions_pending
    );
    // Every submitted transaction is either final or counted as unfinalized.
    let own_final = report.transactions - evidence;
    assert_eq!(
        own_final as usize + report.transactions_unfinalized,
        report.transactions_submitted
    );
    report.slashes
}
