//! `navchain sim`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct SimArgs {}

pub fn run(_args: SimArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain sim' is not built yet"))
}
