//! `navchain testnet`: spawns N `navchain node` processes on loopback with generated keys and
//! genesis, feeds them transactions from a small simulated world, and writes DIR/testnet.json.
//!
//! ```text
//! navchain testnet --nodes 4 --duration 20 --out /tmp/tn --rate 2000 [--kill-every 5]
//! ```

use std::path::PathBuf;
use std::time::Duration;

use navchain_ledger::config::LedgerConfig;
use navchain_node::testnet::{self, RunOptions, Setup};

use crate::CliError;

#[derive(clap::Args)]
pub struct TestnetArgs {
    /// Number of node processes (robots with stake).
    #[arg(long)]
    pub nodes: usize,
    /// How long to feed transactions, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Output directory (created; must be empty): keys, genesis, configs, stores, logs, testnet.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Transactions fed per second.
    #[arg(long, default_value_t = 1_000)]
    pub rate: u64,
    /// SIGKILL and restart a random node every this many seconds (jittered by up to half).
    #[arg(long)]
    pub kill_every: Option<f64>,
    /// Kill this node (index) every time instead of a random one.
    #[arg(long)]
    pub kill_node: Option<usize>,
    /// Robots in the world; those beyond --nodes only submit transactions (zero stake).
    #[arg(long, default_value_t = 64)]
    pub robots: usize,
    /// Landmarks in the world.
    #[arg(long, default_value_t = 64)]
    pub landmarks: u32,
    /// B: most transactions per block.
    #[arg(long, default_value_t = 4_096)]
    pub block_txs_max: u32,
    /// T: a block is proposed after this many ticks even when fewer than B wait.
    #[arg(long, default_value_t = 5)]
    pub block_interval_ticks: u64,
    /// Length of one logical tick, milliseconds.
    #[arg(long, default_value_t = 10)]
    pub tick_ms: u64,
    /// Seed of the simulated world and of the kill schedule.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Only write keys, genesis and configs; start nothing.
    #[arg(long)]
    pub setup_only: bool,
}

pub fn run(args: TestnetArgs) -> Result<(), CliError> {
    if args.nodes == 0 {
        return Err(CliError::input("--nodes: must be at least 1"));
    }
    if !(args.duration.is_finite() && args.duration > 0.0 && args.duration <= 86_400.0) {
        return Err(CliError::input(format!(
            "--duration: {} must be within (0, 86400] seconds",
            args.duration
        )));
    }
    if let Some(every) = args.kill_every
        && !(every.is_finite() && every >= 0.1)
    {
        return Err(CliError::input(format!(
            "--kill-every: {every} must be at least 0.1 seconds"
        )));
    }
    if args.kill_node.is_some_and(|n| n >= args.nodes) {
        return Err(CliError::input("--kill-node: must be below --nodes"));
    }
    let ledger = LedgerConfig {
        block_txs_max: args.block_txs_max,
        block_interval_ticks: args.block_interval_ticks,
        mempool_capacity: (args.block_txs_max.saturating_mul(8)).clamp(10_000, 1_000_000),
        ..LedgerConfig::default()
    };
    let setup = Setup {
        nodes: args.nodes,
        robots: args.robots,
        landmarks: args.landmarks,
        ledger,
        tick_ms: args.tick_ms,
        assist_common_min: 1,
    };
    let layout = testnet::setup(&args.out, &setup).map_err(CliError::input)?;
    if args.setup_only {
        println!(
            "testnet set up in {} ({} nodes)",
            args.out.display(),
            args.nodes
        );
        return Ok(());
    }
    let exe = std::env::current_exe()
        .map_err(|e| CliError::run(format!("cannot find the navchain binary: {e}")))?;
    let options = RunOptions {
        exe,
        duration: Duration::from_secs_f64(args.duration),
        rate_tx_per_s: args.rate,
        kill_every: args.kill_every.map(Duration::from_secs_f64),
        kill_node: args.kill_node,
        seed: args.seed,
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
