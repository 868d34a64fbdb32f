//! The `byzantine` scenario (a liar, an equivocator, a silent robot, 5% loss) finalizes every
//! transaction the robots submit, except those an applied `Evidence` took the nonce of.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_sim::report::Report;
use navchain_sim::run;
use navchain_sim::scenario;

// No robot is left behind a nonce hole: nothing is pending at the end, and each stale
// transaction is matched by an engine's `Evidence` that applied under the same author.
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
    assert!(
        report.transactions_stale as u64 <= evidence,
        "{} stale transactions but only {evidence} evidence applied",
        report.transactions_stale
    );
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
