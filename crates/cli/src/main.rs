//! `navchain`: the command-line front end of the simulator, the node and the tools.
//!
//! Each subcommand lives in its own module under `commands/`, owns its `clap::Args`, and returns
//! `Result<(), CliError>`. `main` turns an error into one line on stderr and an exit code:
//! 2 for bad input (config, world file, arguments), 1 for a failure while running.

mod commands;
mod error;

use clap::{Parser, Subcommand};

pub use error::CliError;

/// Proof-of-Stake ledger and navigation for teams of mobile robots (WAVN).
#[derive(Parser)]
#[command(name = "navchain", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compute stake weight, consensus score and navigability for a world file.
    Score(commands::score::ScoreArgs),
    /// Plan a route to a landmark through a chain of teammates.
    Plan(commands::plan::PlanArgs),
    /// Run a simulated robot team on the ledger (default: the paper's scenario).
    Sim(commands::sim::SimArgs),
    /// Run a navigation experiment sweep (for example `liars`).
    Experiment(commands::experiment::ExperimentArgs),
    /// Run seeded consensus fault simulations over many seeds.
    Check(commands::check::CheckArgs),
    /// Generate an ed25519 key pair for a robot.
    Keygen(commands::keygen::KeygenArgs),
    /// Write a genesis file for a team.
    Genesis(commands::genesis::GenesisArgs),
    /// Run the ledger node of one robot.
    Node(commands::node::NodeArgs),
    /// Spawn a local multi-process testnet on loopback.
    Testnet(commands::testnet::TestnetArgs),
    /// Inspect a node store or an exported chain.
    Inspect(commands::inspect::InspectArgs),
    /// Serve a web page that shows a running team live (read as a plain Zenoh session).
    Explorer(commands::explorer::ExplorerArgs),
    /// Measure how cost grows with the work (`bench scale`: writes SCALING.md, CSVs, plots).
    Bench(commands::bench::BenchArgs),
}

/// Help and version go to stdout as clap renders them. A usage error becomes one line on stderr,
/// the same shape as every other error, with exit code 2.
fn exit_on_usage(error: clap::Error) -> ! {
    use clap::error::ErrorKind;
    match error.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => error.exit(),
        _ => {
            // clap puts what is wrong before its "Usage:" lines, sometimes over several lines
            // ("the following required arguments were not provided:" then the flags): keep it
            // all, on one line.
            let rendered = error.render().to_string();
            let what: Vec<&str> = rendered
                .lines()
                .map(str::trim)
                .take_while(|line| !line.starts_with("Usage:") && !line.starts_with("For more"))
                .filter(|line| !line.is_empty())
                .collect();
            let message = what.join(" ");
            let message = message.strip_prefix("error: ").unwrap_or(&message);
            let message = if message.is_empty() {
                "invalid arguments"
            } else {
                message
            };
            eprintln!("navchain: {message} (try --help)");
            std::process::exit(2);
        }
    }
}

/// A panic is a bug: one line that says so, never a page of trace. A panic the store turns into
/// an error (redb on a damaged file, `navchain_store::guard`) prints nothing here; its error
/// line comes later.
fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        if navchain_store::guard::is_guarded() {
            return;
        }
        let what = info.to_string().replace('\n', " ");
        // `navchain inspect ... | head`: the reader went away. As a Unix tool does, stop
        // quietly (Rust ignores SIGPIPE, so println! panics instead).
        if what.contains("failed printing to stdout") && what.contains("Broken pipe") {
            std::process::exit(0);
        }
        eprintln!("navchain: internal error (a bug, please report it): {what}");
    }));
}

fn main() {
    install_panic_hook();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => exit_on_usage(error),
    };
    let result = match cli.command {
        Command::Score(args) => commands::score::run(args),
        Command::Plan(args) => commands::plan::run(args),
        Command::Sim(args) => commands::sim::run(args),
        Command::Experiment(args) => commands::experiment::run(args),
        Command::Check(args) => commands::check::run(args),
        Command::Keygen(args) => commands::keygen::run(args),
        Command::Genesis(args) => commands::genesis::run(args),
        Command::Node(args) => commands::node::run(args),
        Command::Testnet(args) => commands::testnet::run(args),
        Command::Inspect(args) => commands::inspect::run(args),
        Command::Explorer(args) => commands::explorer::run(args),
        Command::Bench(args) => commands::bench::run(args),
    };
    if let Err(error) = result {
        eprintln!("navchain: {error}");
        std::process::exit(error.exit_code());
    }
}
