//! `navchain plan`. Owned by the issue that builds it; replace this placeholder.

use crate::CliError;

#[derive(clap::Args)]
pub struct PlanArgs {}

pub fn run(_args: PlanArgs) -> Result<(), CliError> {
    Err(CliError::run("'navchain plan' is not built yet"))
}
