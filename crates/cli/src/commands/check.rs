//! `navchain check`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct CheckArgs {}

pub fn run(_args: CheckArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain check' is not built yet"))
}
