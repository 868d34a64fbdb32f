//! `navchain bench`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct BenchArgs {}

pub fn run(_args: BenchArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain bench' is not built yet"))
}
