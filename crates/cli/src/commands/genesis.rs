//! `navchain genesis`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct GenesisArgs {}

pub fn run(_args: GenesisArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain genesis' is not built yet"))
}
