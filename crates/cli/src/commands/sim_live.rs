//! `navchain sim --live [ADDR]`: the run streamed to Foxglove over its WebSocket protocol
//! (crates/sim/src/foxglove_live.rs), at `--live-tick-ms` of wall time per tick.

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Duration;

use navchain_foxglove::Server;
use navchain_sim::foxglove_live::{LiveView, Tap};
use navchain_sim::ledger_host::LedgerHost;
use navchain_sim::run::{Progress, RunResult, run_with};
use navchain_sim::scenario::{Scenario, ScenarioSource};

use crate::CliError;
use crate::commands::sim::cli_error;

pub fn run_live(
    scenario: &Scenario,
    source: &ScenarioSource,
    seed: u64,
    addr: &str,
    tick_ms: u64,
    quiet: bool,
    progress: &mut dyn FnMut(Progress),
) -> Result<RunResult, CliError> {
    let server = Server::start(addr, &format!("navchain sim {}", scenario.name)).map_err(
        |navchain_foxglove::FoxgloveError::Listen { addr, reason }| {
            cli_error(navchain_sim::SimError::Listen { addr, reason })
        },
    )?;
    let local = server.addr();
    // The line a test or a user waits for: where to point Foxglove.
    eprintln!(
        "navchain sim: Foxglove WebSocket on ws://{local} (Open connection > Foxglove WebSocket)"
    );
    if !local.ip().is_loopback() && !quiet {
        eprintln!(
            "navchain sim: warning: --live {addr} is not loopback: anyone who reaches it sees the run"
        );
    }
    let tapped = Rc::new(RefCell::new(Vec::new()));
    let mut view = LiveView::new(server, tapped.clone(), Duration::from_millis(tick_ms));
    let result = run_with(
        scenario,
        source,
        seed,
        &mut |team, world| {
            Ok(Box::new(Tap::new(
                Box::new(LedgerHost::new(scenario, team, world, seed)?),
                tapped.clone(),
            )))
        },
        &mut [&mut view],
        progress,
    )
    .map_err(cli_error)?;
    Ok(result)
}
