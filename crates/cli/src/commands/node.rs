//! `navchain node --config FILE.toml`: runs one robot's ledger node until Ctrl-C or SIGTERM.
//! The config format is in docs/NODE.md.

use std::path::PathBuf;

use navchain_node::host;
use navchain_simnet::mocks::{NODE_BEHAVIOURS, rewriter_by_name};

use crate::CliError;

#[derive(clap::Args)]
pub struct NodeArgs {
    /// The node config (TOML): key file, genesis file, store path, endpoints, timing, robot API.
    #[arg(long)]
    pub config: PathBuf,
    /// Testnets only: run this robot as a Byzantine one (equivocator, double-voter, withholder,
    /// bad-signature). The node is then not honest.
    #[arg(long, value_name = "BEHAVIOUR")]
    pub byzantine: Option<String>,
    /// Serve a live Foxglove view of the team over the Foxglove WebSocket protocol (overrides
    /// the config's `[foxglove] listen`) [default address: 127.0.0.1:8765].
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<String>,
}

pub fn run(args: NodeArgs) -> Result<(), CliError> {
    let rewrite = match &args.byzantine {
        None => None,
        Some(name) => Some(rewriter_by_name(name).ok_or_else(|| {
            CliError::input(format!(
                "--byzantine {name}: expected one of {}",
                NODE_BEHAVIOURS.join(", ")
            ))
        })?),
    };
    host::run(&args.config, rewrite, args.live).map_err(CliError::node)
}
