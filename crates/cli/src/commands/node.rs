//! `navchain node --config FILE.toml`: runs one robot's ledger node until Ctrl-C or SIGTERM.
//! The config format is in docs/NODE.md.

use std::path::PathBuf;

use navchain_node::host;

use crate::CliError;

#[derive(clap::Args)]
pub struct NodeArgs {
    /// The node config (TOML): key file, genesis file, store path, endpoints, timing.
    #[arg(long)]
    pub config: PathBuf,
}

pub fn run(args: NodeArgs) -> Result<(), CliError> {
    host::run(&args.config).map_err(|e| {
        if e.is_input() {
            CliError::input(e)
        } else {
            CliError::run(e)
        }
    })
}
