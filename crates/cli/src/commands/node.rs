//! `navchain node`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct NodeArgs {}

pub fn run(_args: NodeArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain node' is not built yet"))
}
