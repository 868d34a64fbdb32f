//! `navchain sim`: run a robot team on the ledger (default: the paper's experiment) and write
//! report.json, genesis.json, metrics.csv, chain.jsonl, run.mcap and the plots into the out
//! folder.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use navchain_sim::chain_stream::ChainStream;
use navchain_sim::report::Report;
use navchain_sim::run::Progress;
use navchain_sim::scenario::{self, BUILTINS, DEFAULT_SCENARIO};
use navchain_sim::{SimError, output, run};

use crate::CliError;

#[derive(clap::Args)]
pub struct SimArgs {
    /// A built-in scenario (paper, large, byzantine, walls) or a scenario TOML file.
    #[arg(long, default_value = DEFAULT_SCENARIO, value_name = "NAME|FILE")]
    pub scenario: String,
    /// Seed of every random draw (default: the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Folder for report.json, genesis.json, metrics.csv, chain.jsonl, run.mcap and the plots.
    #[arg(long, default_value = "navchain-out", value_name = "DIR")]
    pub out: PathBuf,
    /// No progress bar and no closing table; errors only.
    #[arg(long)]
    pub quiet: bool,
    /// Print the built-in scenario names and exit.
    #[arg(long)]
    pub list: bool,
    /// Run at a watchable pace and serve the Foxglove WebSocket protocol on ADDR (default
    /// 127.0.0.1:8765) while the run goes (docs/VIEWING.md).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<String>,
    /// With --live: wall time of one tick, milliseconds (1..=10000).
    #[arg(long, default_value_t = 100, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub live_tick_ms: u64,
}

/// The progress bar of a run of `ticks` ticks (hidden when `quiet`), on stderr.
pub fn run_bar(quiet: bool, ticks: u64, prefix: String) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(ticks), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {prefix} [{bar:40}] tick {pos}/{len} {msg} ({elapsed})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix(prefix);
    bar
}

/// Shows a run's progress on its bar.
pub fn show_progress(bar: &ProgressBar, p: Progress) {
    bar.set_position(p.tick.min(p.ticks));
    bar.set_message(format!("loop {} blocks {}", p.loop_index, p.blocks));
}

pub(crate) fn cli_error(error: SimError) -> CliError {
    if error.is_input() {
        CliError::input(error)
    } else {
        CliError::run(error)
    }
}

pub fn run(args: SimArgs) -> Result<(), CliError> {
    if args.list {
        for (name, text) in BUILTINS {
            let description = scenario::parse(text, name)
                .map(|s| s.description)
                .unwrap_or_default();
            println!("{name:<10} {description}");
        }
        return Ok(());
    }
    let started = Instant::now();
    let (scenario, source) = scenario::load(&args.scenario).map_err(cli_error)?;
    // Checked before the run, not after it (issue 15): a run can take minutes.
    if args.out.exists() && !args.out.is_dir() {
        return Err(CliError::input(format!(
            "--out {}: exists and is not a directory",
            args.out.display()
        )));
    }
    let seed = args.seed.unwrap_or(scenario.seed);
    let bar = run_bar(
        args.quiet,
        scenario.ticks(),
        format!("{} seed {seed}", scenario.name),
    );
    let mut on_progress = |p: Progress| show_progress(&bar, p);
    let mut result = match &args.live {
        Some(addr) => crate::commands::sim_live::run_live(
            &scenario,
            &source,
            seed,
            addr,
            args.live_tick_ms,
            args.quiet,
            &mut on_progress,
        )?,
        None => {
            // chain.jsonl is written while the run goes, on the core the ledger leaves idle
            // (crates/sim/src/chain_stream.rs).
            let stream = ChainStream::create(&args.out).map_err(cli_error)?;
            run::run_streaming_chain(&scenario, &source, seed, &stream, &mut [], &mut on_progress)
                .map_err(cli_error)?
        }
    };
    if !scenario.events.is_empty() && scenario.output.plots {
        // The same seed without the scripted events, for the navigability plot only: a
        // valley an event makes shows against what the team would have had.
        bar.set_message("run without the scripted events");
        let mut baseline = scenario.clone();
        baseline.events.clear();
        baseline.output.plots = false;
        baseline.output.mcap = false;
        let without =
            run::run(&baseline, &source, seed, &mut [], &mut |_| {}).map_err(cli_error)?;
        result.baseline_navigability = without
            .blocks
            .iter()
            .map(|b| (b.height, b.navigability_mean))
            .collect();
        std::mem::forget(without);
    }
    bar.finish_and_clear();
    let report = Report::from_run(&result);
    let written = output::write_all(&result, &report, &args.out).map_err(cli_error)?;
    if !args.quiet {
        let t = &result.timings;
        println!(
            "navchain sim: scenario {} seed {}: {} robots, {} landmarks, {} loops, {} blocks, {} transactions",
            report.scenario,
            report.seed,
            report.robots,
            report.landmarks,
            report.loops,
            report.blocks,
            report.transactions
        );
        println!(
            "safety violations {}, honest chains agree: {}",
            report.safety_violations, report.honest_chains_agree
        );
        println!(
            "time: setup {:.2}s, recognition {:.2}s, scoring {:.2}s, signing {:.2}s, ledger {:.2}s, hooks {:.2}s, plots {:.2}s, other I/O {:.2}s, total {:.2}s",
            t.setup.as_secs_f64(),
            t.recognition.as_secs_f64(),
            t.scoring.as_secs_f64(),
            t.signing.as_secs_f64(),
            t.ledger.as_secs_f64(),
            t.hooks.as_secs_f64(),
            written.plots.as_secs_f64(),
            written.io.as_secs_f64(),
            started.elapsed().as_secs_f64()
        );
        let parts: Vec<String> = written
            .io_parts
            .iter()
            .map(|(name, d)| format!("{name} {:.2}s", d.as_secs_f64()))
            .collect();
        println!("I/O by file: {}", parts.join(", "));
        // The crypto floor: every transaction signed (an Assist twice) and each signature
        // checked once, measured in this run (the `signing` phase, on every core).
        let floor = t.signing.as_secs_f64();
        if floor > 0.0 {
            println!(
                "crypto floor (signing + one check per signature) {floor:.2}s; run / floor {:.2}",
                started.elapsed().as_secs_f64() / floor
            );
        }
        println!(
            "wrote {} files to {}",
            written.files.len(),
            args.out.display()
        );
        println!();
        print!("{}", report.comparison_table());
    }
    // The process ends here: freeing a large run (a mempool and a state per engine) one
    // allocation at a time took seconds at 10,000 robots, and the OS takes it back at once.
    std::mem::forget(result);
    Ok(())
}
