//! `navchain testnet`: real `navchain node` processes on loopback.
//!
//! Two modes:
//! - **a scenario over real nodes** (`--scenario paper|walls|byzantine|FILE`): one node per
//!   robot, driven by the simulator's world through each node's robot API; writes the same
//!   report.json, chain.jsonl, metrics.csv and plots as `navchain sim`, and compares the run
//!   with the in-process run of the same scenario and seed (comparison.md);
//! - **a load test** (`--nodes N`): N nodes fed signed transactions from a small world at a set
//!   rate, optionally killed and restarted; writes testnet.json.
//!
//! ```text
//! navchain testnet --scenario paper --out /tmp/paper-live
//! navchain testnet --nodes 4 --duration 20 --out /tmp/tn --rate 2000 [--kill-every 5]
//! ```

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use navchain_ledger::config::LedgerConfig;
use navchain_node::testnet::{self, RunOptions, Setup};
use navchain_sim::live::{LiveOptions, comparison_table, nodes_dir, run_live};
use navchain_sim::report::Report;
use navchain_sim::run::Progress;
use navchain_sim::{SimError, output, run, scenario};

use crate::CliError;
use crate::commands::sim::{run_bar, show_progress};

/// Tick length of a scenario run when `--tick-ms` is not given: one simulator tick is this much
/// wall time on the nodes.
pub const SCENARIO_TICK_MS: u64 = 100;
/// Tick length of a load test when `--tick-ms` is not given.
pub const LOAD_TICK_MS: u64 = 10;

#[derive(clap::Args)]
pub struct TestnetArgs {
    /// Run a scenario over real nodes: a built-in (paper, walls, byzantine) or a scenario TOML
    /// file. Without it, a load test of --nodes nodes.
    #[arg(long, value_name = "NAME|FILE", conflicts_with_all = ["nodes", "rate", "duration", "kill_every", "kill_node", "robots", "landmarks", "block_txs_max", "block_interval_ticks"])]
    pub scenario: Option<String>,
    /// Load test: the number of node processes (robots with stake).
    #[arg(long, required_unless_present = "scenario")]
    pub nodes: Option<usize>,
    /// Load test: how long to feed transactions, seconds [default: 10].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Output directory (created; must be empty or absent).
    #[arg(long)]
    pub out: PathBuf,
    /// Load test: transactions fed per second [default: 1000].
    #[arg(long)]
    pub rate: Option<u64>,
    /// Load test: SIGKILL and restart a random node every this many seconds (jittered by up to
    /// half).
    #[arg(long)]
    pub kill_every: Option<f64>,
    /// Load test: kill this node (index) every time instead of a random one.
    #[arg(long)]
    pub kill_node: Option<usize>,
    /// Load test: robots in the world; those beyond --nodes only submit (zero stake)
    /// [default: 64].
    #[arg(long)]
    pub robots: Option<usize>,
    /// Load test: landmarks in the world [default: 64].
    #[arg(long)]
    pub landmarks: Option<u32>,
    /// Load test: B, most transactions per block [default: 4096].
    #[arg(long)]
    pub block_txs_max: Option<u32>,
    /// Load test: T, a block is proposed after this many ticks even when fewer than B wait
    /// [default: 5].
    #[arg(long)]
    pub block_interval_ticks: Option<u64>,
    /// Length of one logical tick, milliseconds [default: 100 for a scenario, 10 for a load
    /// test].
    #[arg(long)]
    pub tick_ms: Option<u64>,
    /// Seed of the scenario (default: its `seed`) or of the load test's world and kill schedule
    /// (default: 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Only write keys, genesis and configs; start nothing (load test layout).
    #[arg(long)]
    pub setup_only: bool,
    /// Scenario: no progress bar and no closing table; errors only.
    #[arg(long)]
    pub quiet: bool,
}

fn sim_error(error: SimError) -> CliError {
    if error.is_input() {
        CliError::input(error)
    } else {
        CliError::run(error)
    }
}

/// Refuses an output directory that exists and is not empty, before any work.
fn check_out(out: &Path) -> Result<(), CliError> {
    match std::fs::read_dir(out) {
        Ok(mut entries) => {
            if entries.next().is_some() {
                return Err(CliError::input(format!(
                    "--out {}: not empty; a testnet never reuses old files",
                    out.display()
                )));
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotADirectory => Err(CliError::input(format!(
            "--out {}: is a file, not a directory",
            out.display()
        ))),
        Err(e) => Err(CliError::input(format!("--out {}: {e}", out.display()))),
    }
}

pub fn run(args: TestnetArgs) -> Result<(), CliError> {
    let tick_ms = args.tick_ms.unwrap_or(if args.scenario.is_some() {
        SCENARIO_TICK_MS
    } else {
        LOAD_TICK_MS
    });
    if !(1..=60_000).contains(&tick_ms) {
        return Err(CliError::input(format!(
            "--tick-ms {tick_ms}: must be within 1..=60000"
        )));
    }
    check_out(&args.out)?;
    match &args.scenario {
        Some(name) => run_scenario(name, &args, tick_ms),
        None => run_load(&args, tick_ms),
    }
}

fn run_scenario(name: &str, args: &TestnetArgs, tick_ms: u64) -> Result<(), CliError> {
    if args.setup_only {
        return Err(CliError::input(
            "--setup-only: only for a load test (a scenario run sets up and runs its team)",
        ));
    }
    let started = Instant::now();
    let (scenario, source) = scenario::load(name).map_err(sim_error)?;
    let seed = args.seed.unwrap_or(scenario.seed);
    let exe = std::env::current_exe()
        .map_err(|e| CliError::run(format!("cannot find the navchain binary: {e}")))?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| CliError::run(format!("--out {}: {e}", args.out.display())))?;
    let options = LiveOptions {
        exe,
        dir: nodes_dir(&args.out),
        tick_ms,
    };
    let bar = run_bar(
        args.quiet,
        scenario.ticks(),
        format!("{} seed {seed} on real nodes", scenario.name),
    );
    bar.set_message("starting the nodes");
    let mut on_progress = |p: Progress| show_progress(&bar, p);
    let result =
        run_live(&scenario, &source, seed, &options, &mut on_progress).map_err(sim_error)?;
    bar.set_message("the in-process run, for the comparison");
    let report = Report::from_run(&result);
    let written = output::write_all(&result, &report, &args.out).map_err(sim_error)?;
    let mut quiet_scenario = scenario.clone();
    quiet_scenario.output.plots = false;
    quiet_scenario.output.mcap = false;
    let in_process =
        run::run(&quiet_scenario, &source, seed, &mut [], &mut |_| {}).map_err(sim_error)?;
    let in_process = Report::from_run(&in_process);
    bar.finish_and_clear();
    let table = comparison_table(&report, &in_process);
    let comparison = format!(
        "# {} seed {seed}: real nodes against the in-process run\n\n{table}",
        scenario.name
    );
    let path = args.out.join("comparison.md");
    std::fs::write(&path, &comparison)
        .map_err(|e| CliError::run(format!("{}: {e}", path.display())))?;
    let chains_agree = report.chains_agree.unwrap_or(false);
    if !args.quiet {
        println!(
            "navchain testnet: scenario {} seed {} on {} node processes (tick {} ms): {} blocks, {} transactions, chains agree: {}",
            report.scenario,
            report.seed,
            result
                .ledger
                .live
                .as_ref()
                .and_then(|l| l.get("nodes"))
                .and_then(serde_json::Value::as_array)
                .map_or(0, Vec::len),
            tick_ms,
            report.blocks,
            report.transactions,
            chains_agree
        );
        println!(
            "wrote {} files to {} in {:.1} s (nodes' files in {})",
            written.files.len() + 1,
            args.out.display(),
            started.elapsed().as_secs_f64(),
            options.dir.display()
        );
        println!();
        print!("{table}");
    }
    if !chains_agree {
        return Err(CliError::run("the nodes' finalized chains differ"));
    }
    Ok(())
}

fn run_load(args: &TestnetArgs, tick_ms: u64) -> Result<(), CliError> {
    let nodes = args.nodes.unwrap_or(0);
    let duration = args.duration.unwrap_or(10.0);
    let rate = args.rate.unwrap_or(1_000);
    let robots = args.robots.unwrap_or(64);
    let landmarks = args.landmarks.unwrap_or(64);
    let block_txs_max = args.block_txs_max.unwrap_or(4_096);
    let block_interval_ticks = args.block_interval_ticks.unwrap_or(5);
    if nodes == 0 {
        return Err(CliError::input("--nodes: must be at least 1"));
    }
    if !(duration.is_finite() && duration > 0.0 && duration <= 86_400.0) {
        return Err(CliError::input(format!(
            "--duration: {duration} must be within (0, 86400] seconds"
        )));
    }
    if let Some(every) = args.kill_every
        && !(every.is_finite() && every >= 0.1)
    {
        return Err(CliError::input(format!(
            "--kill-every: {every} must be at least 0.1 seconds"
        )));
    }
    if args.kill_node.is_some_and(|n| n >= nodes) {
        return Err(CliError::input("--kill-node: must be below --nodes"));
    }
    let ledger = LedgerConfig {
        block_txs_max,
        block_interval_ticks,
        mempool_capacity: (block_txs_max.saturating_mul(8)).clamp(10_000, 1_000_000),
        ..LedgerConfig::default()
    };
    let setup = Setup {
        nodes,
        robots,
        landmarks,
        ledger,
        tick_ms,
        assist_common_min: 1,
    };
    let layout = testnet::setup(&args.out, &setup).map_err(CliError::input)?;
    if args.setup_only {
        println!("testnet set up in {} ({nodes} nodes)", args.out.display());
        return Ok(());
    }
    let exe = std::env::current_exe()
        .map_err(|e| CliError::run(format!("cannot find the navchain binary: {e}")))?;
    let options = RunOptions {
        exe,
        duration: Duration::from_secs_f64(duration),
        rate_tx_per_s: rate,
        kill_every: args.kill_every.map(Duration::from_secs_f64),
        kill_node: args.kill_node,
        seed: args.seed.unwrap_or(1),
    };
    let report = testnet::run(&layout, &options).map_err(CliError::run)?;
    let json = serde_json::to_string_pretty(&report).map_err(CliError::run)?;
    let path = args.out.join("testnet.json");
    std::fs::write(&path, json + "\n")
        .map_err(|e| CliError::run(format!("{}: {e}", path.display())))?;
    let ms = |v: Option<u64>| v.map_or("-".to_string(), |v| v.to_string());
    println!(
        "testnet: {} nodes, {:.1} s, finalized heights {:?}, chains agree: {}, {:.0} tx/s (offered {}), finality p50 {} ms p99 {} ms, kills {}",
        report.nodes,
        report.duration_s,
        report.finalized_height,
        report.chains_agree,
        report.tx_per_s,
        report.rate_tx_per_s,
        ms(report.finality_ms_p50),
        ms(report.finality_ms_p99),
        report.kills
    );
    println!("wrote {}", path.display());
    if !report.chains_agree {
        return Err(CliError::run("the nodes' finalized chains differ"));
    }
    Ok(())
}
