//! Finality latency of the consensus engine on the simulated network, in simulated ticks and
//! rounds, under message loss; and the wall time the simulated network needs per block for a
//! large team (committee of 100, light followers).
//!
//! `cargo bench -p navchain-simnet --bench finality [-- latency|committee|large]` (no section
//! name: all three). `committee` prints the simulated network's wall time per block for a
//! committee of 4, 16 and 100 (every robot a member), the figure that shared signature
//! verification is measured by.

use std::time::Instant;

use navchain_simnet::{NetConfig, Simnet, team_setup};

/// Seeds per loss level.
const SEEDS: u64 = 20;
/// Heights per seed.
const HEIGHTS: u64 = 20;
/// Honest nodes per seed.
const NODES: usize = 7;
/// Ticks a seed may take.
const TICKS_MAX: u64 = 20_000;

fn percentile(sorted: &[u64], p: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let index = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[index.min(sorted.len() - 1)]
}

/// Heights per committee size in the `committee` section.
const COMMITTEE_HEIGHTS: u64 = 5;

/// Wall time per block of the simulated network when every robot is a committee member.
fn committee_section() {
    println!(
        "simulated network wall time per block, every robot a member, no loss, {COMMITTEE_HEIGHTS} heights"
    );
    println!(
        "{:>9} {:>9} {:>12} {:>14} {:>16} {:>14}",
        "committee", "heights", "ms/block", "msgs/block", "sig checks/blk", "cache hits/blk"
    );
    for committee in [4usize, 16, 100] {
        let mut setup = team_setup(&vec![10; committee], NetConfig::default());
        setup.ledger.committee_size = committee as u32;
        let mut simnet = match Simnet::new(setup) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("setup failed: {e}");
                return;
            }
        };
        let started = Instant::now();
        simnet.run_until_height(COMMITTEE_HEIGHTS, 1_000);
        let elapsed = started.elapsed();
        let heights = simnet.min_honest_height().max(1);
        let (sent, _) = simnet.message_counts();
        let (checks, hits) = simnet.signature_counts();
        println!(
            "{:>9} {:>9} {:>12.1} {:>14} {:>16} {:>14}",
            committee,
            heights,
            elapsed.as_secs_f64() * 1e3 / heights as f64,
            sent / heights,
            checks / heights,
            hits / heights
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let wants = |name: &str| args.is_empty() || args.iter().any(|a| a == name);
    if wants("latency") {
        latency_section();
    }
    if wants("committee") {
        committee_section();
    }
    if wants("large") {
        large_section();
    }
}

/// Finality latency in ticks and rounds under loss.
fn latency_section() {
    println!(
        "finality latency, {NODES} honest nodes, latency 1..2 ticks, {SEEDS} seeds x {HEIGHTS} heights"
    );
    println!(
        "(ticks: from the block's timestamp to its first / last honest finalization; block cadence T = 10 ticks)"
    );
    println!(
        "{:>6} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9}",
        "loss",
        "blocks",
        "first p50",
        "first p99",
        "all p50",
        "all p99",
        "round p50",
        "round p99",
        "wall ms"
    );
    for loss_pct in [0u32, 10, 20, 30] {
        let started = Instant::now();
        let mut first = Vec::new();
        let mut all = Vec::new();
        let mut rounds = Vec::new();
        for seed in 0..SEEDS {
            let net = NetConfig {
                seed,
                latency_ticks_min: 1,
                latency_ticks_max: 2,
                loss_ppm: loss_pct * 10_000,
                ..NetConfig::default()
            };
            let mut simnet = match Simnet::new(team_setup(&[10; NODES], net)) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("setup failed: {e}");
                    return;
                }
            };
            simnet.run_until_height(HEIGHTS, TICKS_MAX);
            for stat in simnet.block_stats() {
                first.push(stat.latency_ticks);
                all.push(stat.last_final_tick.saturating_sub(stat.timestamp));
                rounds.push(u64::from(stat.round));
            }
        }
        first.sort_unstable();
        all.sort_unstable();
        rounds.sort_unstable();
        println!(
            "{:>5}% {:>8} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9.0}",
            loss_pct,
            first.len(),
            percentile(&first, 0.5),
            percentile(&first, 0.99),
            percentile(&all, 0.5),
            percentile(&all, 0.99),
            percentile(&rounds, 0.5),
            percentile(&rounds, 0.99),
            started.elapsed().as_secs_f64() * 1e3
        );
    }
}

/// A large team: only the committee runs engines; everyone else follows one shared chain.
fn large_section() {
    for (robots, committee) in [(1_000usize, 100u32), (10_000, 100)] {
        let mut setup = team_setup(&vec![10; robots], NetConfig::default());
        setup.ledger.committee_size = committee;
        let started = Instant::now();
        let mut simnet = match Simnet::new(setup) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("setup failed: {e}");
                return;
            }
        };
        let built = started.elapsed();
        let heights = 5;
        let reached = simnet.run_until_height(heights, 1_000);
        let elapsed = started.elapsed() - built;
        let (sent, dropped) = simnet.message_counts();
        println!(
            "large team: {robots} robots, committee {committee}: {} heights {} in {:.2} s ({:.0} ms per block, setup {:.2} s), {sent} messages ({dropped} dropped), follower height {}",
            simnet.min_honest_height(),
            if reached {
                "finalized"
            } else {
                "NOT all finalized"
            },
            elapsed.as_secs_f64(),
            elapsed.as_secs_f64() * 1e3 / heights as f64,
            built.as_secs_f64(),
            simnet.follower_chain().len()
        );
    }
}
