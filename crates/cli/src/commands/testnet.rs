//! `navchain testnet`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct TestnetArgs {}

pub fn run(_args: TestnetArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain testnet' is not built yet"))
}
