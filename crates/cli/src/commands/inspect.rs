//! `navchain inspect`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct InspectArgs {}

pub fn run(_args: InspectArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain inspect' is not built yet"))
}
