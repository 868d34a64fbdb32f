//! `navchain check`: seeded consensus fault campaigns over the simulated network.
//!
//! Each seed draws a team (4 to 10 nodes by default), Byzantine behaviours below 1/3 of the
//! stake, message loss, duplication, a partition that heals and crash-restarts of honest nodes
//! (restarted from their disk, as `navchain node` restarts), then checks safety, liveness after
//! the heal, and that every detected equivocation is slashed (`navchain_simnet::campaign`).
//! Exits 1 when any seed fails, naming the seeds so each can be replayed with `--start S
//! --seeds 1`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use navchain_simnet::campaign::{CampaignConfig, CampaignSummary, SeedReport, run_seed};

use crate::CliError;

/// Most seed failures printed in full.
const FAILURES_SHOWN_MAX: usize = 10;
/// Most worker threads (each runs whole seeds; more than the cores buys nothing).
const THREADS_MAX: usize = 256;

#[derive(clap::Args)]
pub struct CheckArgs {
    /// Number of seeds to run.
    #[arg(long, default_value_t = 1000)]
    pub seeds: u64,
    /// First seed.
    #[arg(long, default_value_t = 0)]
    pub start: u64,
    /// Team size: `N` or `MIN..MAX` (inclusive).
    #[arg(long, default_value = "4..40")]
    pub nodes: String,
    /// Highest message loss drawn, in percent (0 to 100).
    #[arg(long, default_value_t = 30.0)]
    pub loss: f64,
    /// Heights every honest node must finalize in each seed.
    #[arg(long, default_value_t = 3)]
    pub heights: u64,
    /// Run without Byzantine nodes.
    #[arg(long)]
    pub no_byzantine: bool,
    /// Run without partitions.
    #[arg(long)]
    pub no_partitions: bool,
    /// Run without crash-restarts.
    #[arg(long)]
    pub no_restarts: bool,
    /// Send every message through its wire encoding.
    #[arg(long)]
    pub wire: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print only the summary.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_nodes(text: &str) -> Result<(usize, usize), CliError> {
    let bad = || {
        CliError::input(format!(
            "--nodes '{text}': expected N or MIN..MAX with 1 <= MIN <= MAX <= 64"
        ))
    };
    let (min, max) = match text.split_once("..") {
        Some((a, b)) => (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        ),
        None => {
            let n: usize = text.trim().parse().map_err(|_| bad())?;
            (n, n)
        }
    };
    if min == 0 || min > max || max > 64 {
        return Err(bad());
    }
    Ok((min, max))
}

pub fn run(args: CheckArgs) -> Result<(), CliError> {
    let (nodes_min, nodes_max) = parse_nodes(&args.nodes)?;
    if !(0.0..=100.0).contains(&args.loss) || args.loss.is_nan() {
        return Err(CliError::input(format!(
            "--loss {}: must be within 0..=100 percent",
            args.loss
        )));
    }
    if args.heights == 0 || args.heights > 1_000 {
        return Err(CliError::input(format!(
            "--heights {}: must be within 1..=1000",
            args.heights
        )));
    }
    let config = CampaignConfig {
        nodes_min,
        nodes_max,
        loss_ppm_max: (args.loss * 10_000.0).round() as u32,
        heights: args.heights,
        byzantine: !args.no_byzantine,
        partitions: !args.no_partitions,
        encode_messages: args.wire,
        restarts: !args.no_restarts,
    };
    if let Some(threads) = args.threads
        && !(1..=THREADS_MAX).contains(&threads)
    {
        return Err(CliError::input(format!(
            "--threads {threads}: must be within 1..={THREADS_MAX}"
        )));
    }
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, THREADS_MAX) as u64;
    let started = Instant::now();
    let done = AtomicU64::new(0);
    let progress_every = (args.seeds / 100).max(1);
    let results: Vec<Result<SeedReport, String>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|worker| {
                let config = &config;
                let done = &done;
                let quiet = args.quiet;
                let (start, seeds) = (args.start, args.seeds);
                scope.spawn(move || {
                    let mut out = Vec::new();
                    for offset in (worker..seeds).step_by(threads as usize) {
                        let seed = start.saturating_add(offset);
                        out.push(run_seed(seed, config).map_err(|e| format!("seed {seed}: {e}")));
                        let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
                        if !quiet && (finished.is_multiple_of(progress_every) || finished == seeds)
                        {
                            eprintln!(
                                "check: {finished}/{seeds} seeds ({:.0} s)",
                                started.elapsed().as_secs_f64()
                            );
                        }
                    }
                    out
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_default())
            .collect()
    });

    let mut summary = CampaignSummary::default();
    let mut shown = 0;
    for result in &results {
        let report = result.as_ref().map_err(CliError::run)?;
        if !report.ok() && shown < FAILURES_SHOWN_MAX {
            shown += 1;
            eprintln!(
                "check: seed {} FAILED (nodes {}, byzantine {:?}, loss {:.1}%, restarts {}, healed at {}): {}",
                report.seed,
                report.nodes,
                report.byzantine,
                f64::from(report.loss_ppm) / 10_000.0,
                report.restarts,
                report.healed_at,
                report.failures.join("; ")
            );
        }
        summary.add(report);
    }
    println!("seeds                  {}", summary.seeds);
    println!("failed                 {}", summary.failed.len());
    println!("safety violations      {}", summary.safety_violations);
    println!("heights finalized      {}", summary.heights);
    println!("max certificate round  {}", summary.round_max);
    println!("max rounds after heal  {}", summary.rounds_after_heal_max);
    println!("byzantine nodes        {}", summary.byzantine_nodes);
    println!("equivocators           {}", summary.offenders_equivocated);
    println!("equivocations detected {}", summary.offenders_detected);
    println!("equivocators undetected {}", summary.offenders_undetected);
    println!("offenders slashed      {}", summary.offenders_slashed);
    println!("restarts               {}", summary.restarts);
    println!(
        "time                   {:.1} s",
        started.elapsed().as_secs_f64()
    );
    if summary.failed.is_empty() {
        Ok(())
    } else {
        let list: Vec<String> = summary.failed.iter().take(20).map(u64::to_string).collect();
        Err(CliError::run(format!(
            "{} of {} seeds failed (first: {}); replay one with --start SEED --seeds 1",
            summary.failed.len(),
            summary.seeds,
            list.join(", ")
        )))
    }
}
