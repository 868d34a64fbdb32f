//! `navchain experiment`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct ExperimentArgs {}

pub fn run(_args: ExperimentArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain experiment' is not built yet"))
}
