//! `navchain explorer --connect ENDPOINT [--listen ADDR] [--team NAME]`: the web explorer of a
//! running team (crates/explorer, docs/VIEWING.md), served until SIGINT or SIGTERM.

use navchain_explorer::{Explorer, ExplorerError};

use crate::CliError;

/// Where the page is served unless told otherwise: loopback, so only this machine sees it.
pub const LISTEN_DEFAULT: &str = "127.0.0.1:8090";

#[derive(clap::Args)]
pub struct ExplorerArgs {
    /// A Zenoh endpoint of the team network, e.g. a robot's listen endpoint
    /// `tcp/127.0.0.1:7447` (repeat for more).
    #[arg(long, required = true)]
    pub connect: Vec<String>,
    /// Where to serve the page (IP:PORT); loopback by default.
    #[arg(long, default_value = LISTEN_DEFAULT)]
    pub listen: String,
    /// The team's name, the `<team>` of its keys (`navchain testnet` names it `testnet`).
    #[arg(long, default_value = "testnet")]
    pub team: String,
}

fn explorer_error(error: ExplorerError) -> CliError {
    if error.is_input() {
        CliError::input(error)
    } else {
        CliError::run(error)
    }
}

pub fn run(args: ExplorerArgs) -> Result<(), CliError> {
    let explorer =
        Explorer::start(&args.team, &args.connect, &args.listen).map_err(explorer_error)?;
    let addr = explorer.addr();
    // The line a test or a user waits for: where to point the browser.
    eprintln!(
        "navchain explorer: http://{addr}/ (team {}, via {})",
        args.team,
        args.connect.join(", ")
    );
    if !addr.ip().is_loopback() {
        eprintln!(
            "navchain explorer: warning: --listen {} is not loopback: anyone who reaches it sees the team",
            args.listen
        );
    }
    let signal = explorer.run_until_signal();
    eprintln!("navchain explorer: {signal}: stopped");
    Ok(())
}
