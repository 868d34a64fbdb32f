//! The `byzantine` scenario (a liar, an equivocator, a silent robot, 5% loss, navigation)
//! finalizes every transaction the robots submit, and slashes the equivocator.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_sim::report::Report;
use navchain_sim::run;
use navchain_sim::scenario;

// No robot is left behind a nonce hole: nothing is pending at the end, and nothing is stale
// (an engine's `Evidence` is outside its reporter's nonce sequence, so it takes no robot's
// nonce: before, an Evidence and the robot's own transaction raced for one).
#[test]
fn byzantine_run_leaves_no_transaction_behind() {
    let (mut scenario, source) = scenario::load("byzantine").expect("byzantine scenario");
    scenario.output.plots = false;
    scenario.output.mcap = false;
    let result = run::run(&scenario, &source, 1, &mut [], &mut |_| {}).expect("run");
    let report = Report::from_run(&result);
    assert_eq!(report.safety_violations, 0);
    assert!(report.honest_chains_agree);
    assert!(report.slashes > 0, "the equivocator was never slashed");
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
}
