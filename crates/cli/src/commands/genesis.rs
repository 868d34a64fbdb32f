//! `navchain genesis`: writes a team's genesis file from robot keys and stakes.
//!
//! ```text
//! navchain genesis --team alpha --robot r0.key=100 --robot <64 hex>=50 --landmarks 40 --out genesis.json
//! ```
//! A robot is a key file or a public key in hex, optionally followed by `=STAKE` in whole stake
//! units (default 1). Robot ids are the order of the `--robot` arguments.

use std::path::{Path, PathBuf};

use navchain_core::Stake;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::PublicKey;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_node::TeamGenesis;
use navchain_node::files;

use crate::CliError;

#[derive(clap::Args)]
pub struct GenesisArgs {
    /// Team id, used in network keys (`navchain/<team>/...`).
    #[arg(long)]
    pub team: String,
    /// A robot: `KEYFILE[=STAKE]` or `PUBKEYHEX[=STAKE]`, repeated; ids follow this order.
    #[arg(long = "robot", required = true)]
    pub robots: Vec<String>,
    /// Number of landmarks in the world.
    #[arg(long, default_value_t = 0)]
    pub landmarks: u32,
    /// B: most transactions per block.
    #[arg(long)]
    pub block_txs_max: Option<u32>,
    /// T: ticks after which a block is proposed even when fewer than B transactions wait.
    #[arg(long)]
    pub block_interval_ticks: Option<u64>,
    /// Mempool capacity, transactions.
    #[arg(long)]
    pub mempool_capacity: Option<u32>,
    /// Where to write the genesis file; it must not exist yet.
    #[arg(long)]
    pub out: PathBuf,
}

/// Parses one `--robot` argument.
fn parse_robot(arg: &str) -> Result<GenesisRobot, CliError> {
    let (who, stake) = match arg.rsplit_once('=') {
        Some((who, stake)) => {
            let units: u64 = stake.parse().map_err(|_| {
                CliError::input(format!(
                    "--robot {arg}: stake {stake:?} is not a whole number"
                ))
            })?;
            (who, units)
        }
        None => (arg, 1),
    };
    let key = match PublicKey::from_hex(who) {
        Some(key) => key,
        None => files::read_key_file(Path::new(who))
            .map_err(|e| CliError::input(format!("--robot {arg}: {e}")))?
            .public(),
    };
    let stake = units_to_stake(arg, stake)?;
    Ok(GenesisRobot { key, stake })
}

fn units_to_stake(arg: &str, units: u64) -> Result<Stake, CliError> {
    units
        .checked_mul(navchain_core::STAKE_UNIT)
        .map(Stake)
        .ok_or_else(|| CliError::input(format!("--robot {arg}: stake {units} is too large")))
}

pub fn run(args: GenesisArgs) -> Result<(), CliError> {
    let robots = args
        .robots
        .iter()
        .map(|arg| parse_robot(arg))
        .collect::<Result<Vec<_>, _>>()?;
    let mut ledger = LedgerConfig::default();
    if let Some(v) = args.block_txs_max {
        ledger.block_txs_max = v;
    }
    if let Some(v) = args.block_interval_ticks {
        ledger.block_interval_ticks = v;
    }
    if let Some(v) = args.mempool_capacity {
        ledger.mempool_capacity = v;
    }
    let team = TeamGenesis {
        team: args.team,
        genesis: Genesis {
            robots,
            landmark_count: args.landmarks,
            distinctiveness_bps: Vec::new(),
        },
        ledger,
    };
    team.validate(&args.out).map_err(CliError::input)?;
    files::write_new(&args.out, team.to_json().as_bytes(), 0o644).map_err(CliError::input)?;
    println!("{}", team.hash());
    Ok(())
}
