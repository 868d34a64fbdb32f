//! `navchain testnet`: real `navchain node` processes on loopback.
//!
//! Two modes:
//! - **a scenario over real nodes** (`--scenario paper|walls|byzantine|FILE`): one node per
//!   robot, driven by the simulator's world through each node's robot API; writes the same
//!   report.json, chain.jsonl, metrics.csv and plots as `navchain sim`, and compares the run
//!   with the in-process run of the same scenario and seed (comparison.md);
//! - **a load test** (`--nodes N`): N nodes fed signed transactions from a small world at a set
//!   rate, optionally killed and restarted (one at a time, or all at once), optionally through a
//!   fault layer that partitions, delays, resets and reorders their links; writes testnet.json
//!   and fails (exit 1) when a chain differs, a transaction is lost or final twice, or the team
//!   does not finalize again in time after a heal.
//!
//! Every argument is checked, with a one-line error naming the flag and its range, before
//! anything is written. SIGTERM or Ctrl-C stops every node the testnet started (SIGTERM, then
//! SIGKILL for those still running after `STOP_WAIT_MS`), and the testnet exits 128 + the
//! signal's number.
//!
//! ```text
//! navchain testnet --scenario paper --out /tmp/paper-live
//! navchain testnet --nodes 4 --duration 20 --out /tmp/tn --rate 2000 [--kill-every 5]
//! navchain testnet --nodes 4 --duration 60 --out /tmp/tf --faults partition,delay,loss
//! ```

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use navchain_ledger::config::LedgerConfig;
use navchain_node::files::TICK_MS_RANGE;
use navchain_node::testnet::faultnet::FAULT_WINDOW_MS_MIN;
use navchain_node::testnet::{self, FaultKind, Links, RunOptions, Setup};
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
/// Largest T a load test takes (the ledger only asks for at least 1; past this a block waits
/// for B transactions in practice).
pub const BLOCK_INTERVAL_TICKS_MAX: u64 = 1_000_000;

#[derive(clap::Args)]
pub struct TestnetArgs {
    /// Run a scenario over real nodes: a built-in (paper, walls, byzantine) or a scenario TOML
    /// file. Without it, a load test of --nodes nodes.
    #[arg(long, value_name = "NAME|FILE", conflicts_with_all = ["nodes", "rate", "duration", "kill_every", "kill_node", "kill_all_every", "faults", "robots", "landmarks", "block_txs_max", "block_interval_ticks", "mempool_capacity", "tx_batch"])]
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
    /// Load test: SIGKILL every node at once, and restart them all, every this many seconds.
    #[arg(long)]
    pub kill_all_every: Option<f64>,
    /// Load test: network faults between the nodes, a comma-separated list of partition, delay,
    /// loss, reorder (each node reaches the others through a proxy of the testnet).
    #[arg(long, value_name = "LIST")]
    pub faults: Option<String>,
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
    /// Load test: the most transactions each node's mempool holds; past it a node refuses
    /// with `mempool_full` [default: 8 x B, within 10000..=1000000].
    #[arg(long)]
    pub mempool_capacity: Option<u32>,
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
    /// Load test: every node proposes as soon as transactions wait, instead of waiting out T
    /// (`[timing] propose_eagerly`, docs/NODE.md).
    #[arg(long)]
    pub propose_eagerly: bool,
    /// Load test: most transactions the feeder puts in one message on the transaction
    /// channel (1..=256); 1 sends each alone [default: 256].
    #[arg(long, value_name = "N")]
    pub tx_batch: Option<usize>,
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
    if !TICK_MS_RANGE.contains(&tick_ms) {
        return Err(CliError::input(format!(
            "--tick-ms {tick_ms}: must be within {}..={} milliseconds",
            TICK_MS_RANGE.start(),
            TICK_MS_RANGE.end()
        )));
    }
    let plan = match &args.scenario {
        Some(_) => None,
        None => Some(load_plan(&args, tick_ms)?),
    };
    check_out(&args.out)?;
    let result = match (&args.scenario, plan) {
        (Some(name), _) => {
            testnet::install_stop_handler().map_err(CliError::run)?;
            run_scenario(name, &args, tick_ms)
        }
        (None, Some(plan)) => run_load(&args, plan),
        (None, None) => Err(CliError::input("--nodes: required without --scenario")),
    };
    // A stop signal came: its handler is stopping the nodes and ends the process.
    testnet::park_if_stopping();
    result
}

/// A load test's arguments, checked.
struct LoadPlan {
    setup: Setup,
    options: Option<RunOptions>,
}

fn within<T: PartialOrd + std::fmt::Display>(
    flag: &str,
    value: T,
    low: T,
    high: T,
    unit: &str,
) -> Result<T, CliError> {
    if value >= low && value <= high {
        Ok(value)
    } else {
        Err(CliError::input(format!(
            "{flag} {value}: must be within {low}..={high}{unit}"
        )))
    }
}

/// Checks every argument of a load test, before anything is written.
fn load_plan(args: &TestnetArgs, tick_ms: u64) -> Result<LoadPlan, CliError> {
    let nodes = args
        .nodes
        .ok_or_else(|| CliError::input("--nodes: required without --scenario"))?;
    let nodes = within("--nodes", nodes, 1, testnet::NODES_MAX, "")?;
    let robots = args.robots.unwrap_or(64.max(nodes));
    let robots = within(
        "--robots",
        robots,
        nodes,
        testnet::ROBOTS_MAX,
        " (at least --nodes)",
    )?;
    let landmarks = within(
        "--landmarks",
        args.landmarks.unwrap_or(64),
        1,
        testnet::LANDMARKS_MAX,
        "",
    )?;
    let block_txs_max = within(
        "--block-txs-max",
        args.block_txs_max.unwrap_or(4_096),
        1,
        navchain_ledger::block::BLOCK_TXS_MAX,
        "",
    )?;
    let block_interval_ticks = within(
        "--block-interval-ticks",
        args.block_interval_ticks.unwrap_or(5),
        1,
        BLOCK_INTERVAL_TICKS_MAX,
        "",
    )?;
    let mempool_capacity = within(
        "--mempool-capacity",
        args.mempool_capacity
            .unwrap_or((block_txs_max.saturating_mul(8)).clamp(10_000, 1_000_000)),
        1,
        1_000_000,
        "",
    )?;
    let duration = args.duration.unwrap_or(10.0);
    if !(duration.is_finite() && duration > 0.0 && duration <= testnet::DURATION_S_MAX) {
        return Err(CliError::input(format!(
            "--duration {duration}: must be within (0, {}] seconds",
            testnet::DURATION_S_MAX
        )));
    }
    let rate = within(
        "--rate",
        args.rate.unwrap_or(1_000),
        0,
        testnet::RATE_MAX,
        " tx/s",
    )?;
    let total = rate as f64 * duration;
    if total > testnet::FEED_TXS_MAX as f64 {
        return Err(CliError::input(format!(
            "--rate {rate} x --duration {duration}: {total:.0} transactions; a run feeds at most {}",
            testnet::FEED_TXS_MAX
        )));
    }
    let seconds =
        |flag: &str, value: Option<f64>, low: f64| -> Result<Option<Duration>, CliError> {
            match value {
                None => Ok(None),
                Some(v) if v.is_finite() && v >= low && v <= testnet::DURATION_S_MAX => {
                    Ok(Some(Duration::from_secs_f64(v)))
                }
                Some(v) => Err(CliError::input(format!(
                    "{flag} {v}: must be within {low}..={} seconds",
                    testnet::DURATION_S_MAX
                ))),
            }
        };
    let kill_every = seconds("--kill-every", args.kill_every, 0.1)?;
    let batch_max = navchain_consensus::messages::TX_BATCH_TXS_MAX as usize;
    let tx_batch_max = match args.tx_batch {
        None => testnet::TX_BATCH_DEFAULT,
        Some(n) if (1..=batch_max).contains(&n) => n,
        Some(n) => {
            return Err(CliError::input(format!(
                "--tx-batch {n}: must be within 1..={batch_max} transactions a message"
            )));
        }
    };
    let kill_all_every = seconds("--kill-all-every", args.kill_all_every, 1.0)?;
    if let Some(node) = args.kill_node {
        if node >= nodes {
            return Err(CliError::input(format!(
                "--kill-node {node}: must be within 0..={} (below --nodes)",
                nodes - 1
            )));
        }
        if kill_every.is_none() {
            return Err(CliError::input(format!(
                "--kill-node {node}: only with --kill-every (it picks whom that kills)"
            )));
        }
    }
    let faults = match &args.faults {
        None => Vec::new(),
        Some(list) => {
            FaultKind::parse_list(list).map_err(|e| CliError::input(format!("--faults: {e}")))?
        }
    };
    if !faults.is_empty() {
        if nodes < 2 {
            return Err(CliError::input(format!(
                "--faults {}: needs at least 2 --nodes (faults are between nodes)",
                args.faults.as_deref().unwrap_or_default()
            )));
        }
        let window_s = FAULT_WINDOW_MS_MIN as f64 / 1000.0;
        if duration < window_s {
            return Err(CliError::input(format!(
                "--duration {duration}: at least {window_s} seconds with --faults (a warm-up, one fault and its heal)"
            )));
        }
        if args.setup_only {
            return Err(CliError::input(
                "--setup-only: not with --faults (the fault proxies run inside the testnet)",
            ));
        }
    }
    let ledger = LedgerConfig {
        block_txs_max,
        block_interval_ticks,
        mempool_capacity,
        ..LedgerConfig::default()
    };
    let setup = Setup {
        nodes,
        robots,
        landmarks,
        ledger,
        tick_ms,
        propose_eagerly: args.propose_eagerly,
        assist_common_min: 1,
        links: if faults.is_empty() {
            Links::Direct
        } else {
            Links::Proxied
        },
    };
    if args.setup_only {
        return Ok(LoadPlan {
            setup,
            options: None,
        });
    }
    let exe = std::env::current_exe()
        .map_err(|e| CliError::run(format!("cannot find the navchain binary: {e}")))?;
    let options = RunOptions {
        exe,
        duration: Duration::from_secs_f64(duration),
        rate_tx_per_s: rate,
        kill_every,
        kill_node: args.kill_node,
        kill_all_every,
        faults,
        seed: args.seed.unwrap_or(1),
        tx_batch_max,
    };
    Ok(LoadPlan {
        setup,
        options: Some(options),
    })
}

fn run_scenario(name: &str, args: &TestnetArgs, tick_ms: u64) -> Result<(), CliError> {
    if args.setup_only {
        return Err(CliError::input(
            "--setup-only: only for a load test (a scenario run sets up and runs its team)",
        ));
    }
    if args.propose_eagerly {
        return Err(CliError::input(
            "--propose-eagerly: only for a load test (a scenario keeps the ledger's cadence)",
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

fn run_load(args: &TestnetArgs, plan: LoadPlan) -> Result<(), CliError> {
    let nodes = plan.setup.nodes;
    let Some(options) = plan.options else {
        testnet::setup(&args.out, &plan.setup).map_err(CliError::node)?;
        println!("testnet set up in {} ({nodes} nodes)", args.out.display());
        return Ok(());
    };
    testnet::install_stop_handler().map_err(CliError::run)?;
    let layout = testnet::setup(&args.out, &plan.setup).map_err(CliError::node)?;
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
    if let Some(b) = &report.finality_breakdown {
        println!(
            "finality breakdown: publish to proposal p50 {} ms (p99 {}), proposal to final p50 {} ms (p99 {}), store write p50 {} us (p99 {})",
            ms(b.until_proposal_ms_p50),
            ms(b.until_proposal_ms_p99),
            ms(b.proposal_to_final_ms_p50),
            ms(b.proposal_to_final_ms_p99),
            ms(b.persist_us_p50),
            ms(b.persist_us_p99),
        );
    }
    println!(
        "transactions: {} accepted, {} final, {} final twice, {} lost, {} sent again; {} heals, every node final again within {} ms (bound {} ms), kills of all {}",
        report.txs_accepted,
        report.txs_final,
        report.txs_final_twice,
        report.txs_lost,
        report.txs_resubmitted,
        report.heals.len(),
        ms(report.heal_finalize_ms_max),
        report.heal_finalize_ms_bound,
        report.kills_all
    );
    println!("wrote {}", path.display());
    if !report.failures.is_empty() {
        return Err(CliError::run(format!(
            "testnet failed: {} (see {})",
            report.failures.join("; "),
            path.display()
        )));
    }
    Ok(())
}
