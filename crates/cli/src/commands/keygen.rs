//! `navchain keygen`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct KeygenArgs {}

pub fn run(_args: KeygenArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain keygen' is not built yet"))
}
