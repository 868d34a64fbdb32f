//! `navchain experiment liars`: the sweep that shows what Proof of Stake buys a navigating team
//! (liar fraction x planner x robust, over seeds). The sweep itself is
//! `navchain_sim::experiment`; this command parses arguments, shows progress and writes the
//! CSVs, the markdown table and the plots.

use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use navchain_sim::experiment::{self, SEEDS_MAX};

use crate::CliError;

#[derive(clap::Args)]
pub struct ExperimentArgs {
    /// The experiment to run: `liars` (the fraction of lying robots, 0..40%, against the
    /// planners bfs, rsc and pos, with robust on and off) or `attacks` (slander, reward
    /// farming, a Sybil wave and 30% liars against the ledger's outcome rules).
    #[arg(value_parser = ["liars", "attacks"])]
    pub name: String,
    /// Seeds per cell of the sweep (seeds 1..=N).
    #[arg(long, default_value_t = 5)]
    pub seeds: u32,
    /// Folder for the outputs: liars.csv, liars_stake.csv, liars.md and the plots, or
    /// attacks.json, attacks.md and attacks_stake.{svg,png}.
    #[arg(long, default_value = "navchain-out/experiment", value_name = "DIR")]
    pub out: PathBuf,
    /// No progress bar and no table; errors only.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: ExperimentArgs) -> Result<(), CliError> {
    if args.seeds == 0 || args.seeds > SEEDS_MAX {
        return Err(CliError::input(format!(
            "--seeds {}: must be from 1 to {SEEDS_MAX}",
            args.seeds
        )));
    }
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{spinner}} {} [{{bar:40}}] {} {{pos}}/{{len}} ({{elapsed}})",
                args.name,
                if args.name == "attacks" {
                    "seed"
                } else {
                    "run"
                }
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar
    };
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    if args.name == "attacks" {
        let results = navchain_sim::attacks::sweep(args.seeds, &progress).map_err(CliError::run)?;
        bar.finish_and_clear();
        let written = results.write(&args.out).map_err(CliError::run)?;
        if !args.quiet {
            print!("{}", results.markdown());
            println!("wrote {} files to {}", written.len(), args.out.display());
        }
        return Ok(());
    }
    let results = experiment::sweep(args.seeds, &progress).map_err(CliError::run)?;
    bar.finish_and_clear();
    let written = experiment::write_outputs(&results, &args.out).map_err(CliError::run)?;
    if !args.quiet {
        print!("{}", experiment::results_markdown(&results));
        println!("wrote {} files to {}", written.len(), args.out.display());
    }
    Ok(())
}
