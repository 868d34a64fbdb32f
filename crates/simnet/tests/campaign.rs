//! Seeded fault campaigns over the simulated network (see `navchain_simnet::campaign`): 1000
//! seeds by default (`NAVCHAIN_SEEDS` overrides), split over two threads.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_simnet::campaign::{CampaignConfig, CampaignSummary, SeedReport, run_seed};

const SEEDS_DEFAULT: u64 = 1000;
const THREADS: u64 = 2;

fn campaign(seeds: u64, config: &CampaignConfig) -> (CampaignSummary, Vec<SeedReport>) {
    campaign_from(0, seeds, config)
}

/// `seeds` seeds from `start` on.
fn campaign_from(
    start: u64,
    seeds: u64,
    config: &CampaignConfig,
) -> (CampaignSummary, Vec<SeedReport>) {
    let reports: Vec<SeedReport> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..THREADS)
            .map(|worker| {
                scope.spawn(move || {
                    (start..start + seeds)
                        .filter(|seed| seed % THREADS == worker)
                        .map(|seed| run_seed(seed, config).unwrap())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    let mut summary = CampaignSummary::default();
    for report in &reports {
        if !report.ok() {
            println!("{report:#?}");
        }
        summary.add(report);
    }
    println!("{summary:?}");
    (summary, reports)
}

fn seeds() -> u64 {
    std::env::var("NAVCHAIN_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(SEEDS_DEFAULT)
}

/// The small teams most seeds draw (fast: most of CI's seeds).
fn small_teams() -> CampaignConfig {
    CampaignConfig {
        nodes_max: 10,
        ..CampaignConfig::default()
    }
}

// Over 1000 seeds (4 to 10 nodes, Byzantine stake below 1/3, up to 30% loss, partitions that
// heal, honest nodes crash-restarted from their disk, several at once), honest nodes never
// finalize different blocks at one height, finality resumes within the bounded rounds after
// the heal and the restarts, and every detected equivocation ends slashed on chain.
#[test]
fn seeded_faults_keep_safety_liveness_and_accountability() {
    let (summary, reports) = campaign(seeds(), &small_teams());
    assert_eq!(summary.safety_violations, 0);
    assert!(
        summary.failed.is_empty(),
        "failed seeds: {:?}",
        summary.failed
    );
    // The campaign must exercise what it claims: faults, partitions, and slashing.
    assert!(summary.byzantine_nodes > 0 && summary.offenders_slashed > 0);
    assert!(reports.iter().any(|r| r.healed_at > 0));
    assert!(reports.iter().any(|r| r.loss_ppm > 250_000));
    // Restarts ran, and some crashed more than a third of the team at once (the chain must
    // stop, then go on: no node may abstain for good after a restart).
    assert!(summary.restarts > 0, "{summary:?}");
    assert!(
        reports
            .iter()
            .any(|r| r.crashes.iter().any(|c| 3 * c.nodes.len() > r.nodes)),
        "no seed crashed more than a third of its team at once"
    );
}

// Teams of 11 to 40 nodes, as `navchain check` draws by default: larger teams failed on
// accountability before evidence stopped taking a nonce (issue 15: 0.4% of seeds at 11..40,
// 2.7% at 41..60). A seed takes ten times a small team's, so CI runs 100 of them (starting
// where the failures were found: 600150 is one).
#[test]
fn large_teams_keep_safety_liveness_and_accountability() {
    let config = CampaignConfig {
        nodes_min: 11,
        nodes_max: 40,
        ..CampaignConfig::default()
    };
    let (summary, reports) = campaign_from(600_100, seeds() / 10, &config);
    assert_eq!(summary.safety_violations, 0);
    assert!(
        summary.failed.is_empty(),
        "failed seeds: {:?}",
        summary.failed
    );
    assert!(reports.iter().all(|r| (11..=40).contains(&r.nodes)));
    assert!(
        reports.iter().any(|r| r.nodes > 30),
        "no team above 30 nodes"
    );
    assert!(reports.iter().any(|r| !r.offenders_slashed.is_empty()));
}

// The seeds issue 15 found an equivocation detected but never slashed in (before evidence took
// no nonce), each with the team sizes it was drawn with.
#[test]
fn the_seeds_that_failed_accountability_pass() {
    for (seed, nodes_min, nodes_max) in [
        (135_434, 4, 10),
        (600_150, 11, 40),
        (604_072, 11, 40),
        (900_059, 41, 60),
    ] {
        let config = CampaignConfig {
            nodes_min,
            nodes_max,
            ..CampaignConfig::default()
        };
        let report = run_seed(seed, &config).unwrap();
        assert!(report.ok(), "seed {seed}: {report:#?}");
        assert!(
            report
                .offenders_detected
                .iter()
                .all(|o| report.offenders_slashed.contains(o))
        );
    }
}

// The seeds the 100,000-seed campaign of issue 15 found a liveness fault in (4 to 10 nodes):
// a node crashed in a round whose polka it missed, came back without the block, and then led
// every round it was drawn for with a fresh block that the nodes locked on the polka's block
// prevoted nil (when only such leaders are drawn, for good: 24837, 29684, 91338, 94737; or a
// round past the bound: 45838, 37917, 47492). A locked node now hands such a leader the
// proposal and polka of its valid round, and a late polka becomes the leader's valid block.
#[test]
fn the_seeds_that_stalled_after_a_restart_finalize() {
    for seed in [24_837, 29_684, 91_338, 94_737, 45_838, 37_917, 47_492] {
        let report = run_seed(seed, &small_teams()).unwrap();
        assert!(report.ok(), "seed {seed}: {report:#?}");
        assert!(report.restarts > 0, "seed {seed} no longer restarts a node");
    }
}

// On a network without loss or partitions every mock equivocator that sent conflicting
// messages is detected by an honest node and slashed: what the lossy campaign cannot promise
// (loss can hide one half of an equivocation from every honest node) holds here for all.
#[test]
fn lossless_campaign_detects_and_slashes_every_equivocation() {
    let config = CampaignConfig {
        loss_ppm_max: 0,
        partitions: false,
        ..small_teams()
    };
    let (summary, reports) = campaign(seeds() / 5, &config);
    assert!(
        summary.failed.is_empty(),
        "failed seeds: {:?}",
        summary.failed
    );
    assert!(summary.offenders_equivocated > 0, "{summary:?}");
    for report in &reports {
        for offender in &report.offenders_equivocated {
            assert!(
                report.offenders_detected.contains(offender)
                    && report.offenders_slashed.contains(offender),
                "seed {}: equivocator {offender} detected {} slashed {}",
                report.seed,
                report.offenders_detected.contains(offender),
                report.offenders_slashed.contains(offender)
            );
        }
    }
    assert_eq!(summary.offenders_undetected, 0, "{summary:?}");
}
