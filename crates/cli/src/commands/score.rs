//! `navchain score`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct ScoreArgs {}

pub fn run(_args: ScoreArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain score' is not built yet"))
}
