//! The text parsers: node config, key and genesis files, the node's log line, world files,
//! scenarios, and the robot API's JSON (requests through the node's handler on a real state,
//! replies and telemetry as a client reads them).
//!
//! Asserted: every parser returns `Ok` or `Err` (or `None`) and never panics; a world that
//! parses writes out to text that parses to the same world; a parsed scenario's derived counts
//! answer; every transaction the robot API's handler signs passes the state's own check (the
//! agent checks before it signs).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use navchain_consensus::robot::{AgentConfig, RobotAgent};
use navchain_core::{LandmarkId, Quality, Recognition, RobotId};
use navchain_ledger::state::State;
use navchain_ledger::tx::{Observe, Transaction, TxBody};
use navchain_ledger::verify::Verified;
use navchain_net::api::ApiOp;
use navchain_net::api::json::{
    ErrorReply, FinalizedEvent, PlanReply, StatusReply, Submitted, TxReply,
};
use navchain_net::telemetry::Telemetry;
use navchain_node::NodeConfig;
use navchain_node::robot::RobotSide;

use crate::team;

/// A file this process writes for the parsers that read a path.
fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("navchain-fuzz-{}-{name}", std::process::id()))
}

fn with_file(name: &str, data: &[u8], read: impl FnOnce(&Path)) {
    let path = scratch(name);
    if std::fs::write(&path, data).is_ok() {
        read(&path);
    }
    let _ = std::fs::remove_file(&path);
}

/// Node config (TOML), key file (JSON), genesis file (JSON), the finalized log line: the first
/// byte picks which.
pub fn config_files(data: &[u8]) {
    let Some((&selector, rest)) = data.split_first() else {
        return;
    };
    match selector % 4 {
        0 => {
            if let Ok(text) = std::str::from_utf8(rest) {
                let _ = NodeConfig::parse(Path::new("/nonexistent/fuzz/node.toml"), text);
            }
        }
        1 => with_file("key.json", rest, |path| {
            let _ = navchain_node::files::read_key_file(path);
        }),
        2 => with_file("genesis.json", rest, |path| {
            if let Ok(team) = navchain_node::TeamGenesis::read(path) {
                let _ = team.hash();
                let _ = State::genesis(&team.genesis, &team.ledger);
            }
        }),
        _ => {
            if let Ok(text) = std::str::from_utf8(rest) {
                let _ = navchain_node::log::parse_finalized_line(text);
            }
        }
    }
}

/// A world file: parsed, written out and parsed again to the same world.
pub fn world(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(world) = navchain_core::worldfile::parse_world(text, "fuzz.json") else {
        return;
    };
    let written = navchain_core::worldfile::write_world(&world);
    match navchain_core::worldfile::parse_world(&written, "written.json") {
        Ok(again) => assert_eq!(again, world, "a world changed through write_world"),
        Err(e) => panic!("write_world wrote a world that does not parse: {e}\n{written}"),
    }
}

/// A scenario file: parsed and validated, and its derived counts read.
pub fn scenario(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(scenario) = navchain_sim::scenario::parse(text, "fuzz.toml") {
        let _ = scenario.robot_count();
        let _ = scenario.ticks();
    }
}

/// The fuzz team after one block in which every robot observed a few landmarks, so that plan
/// and outcome requests find routes to reason about.
fn observed_state() -> &'static State {
    static STATE: OnceLock<State> = OnceLock::new();
    STATE.get_or_init(|| {
        let state = team::genesis_state();
        let txs: Vec<Verified<_>> = (0..team::ROBOTS)
            .filter_map(|robot| {
                let recognitions = (robot..robot + 3)
                    .map(|k| Recognition::new(LandmarkId(k % team::LANDMARKS), Quality(8_000)))
                    .collect::<std::collections::BTreeSet<_>>()
                    .into_iter()
                    .collect();
                let tx = Transaction {
                    nonce: 0,
                    body: TxBody::Observe(Observe {
                        robot: RobotId(robot),
                        tick: 1,
                        recognitions,
                    }),
                }
                .sign(&team::keys()[robot as usize], None);
                state.keys().verify(tx).ok()
            })
            .collect();
        let proposer = state.committee().members[0].id;
        let block = state.propose_block(0, proposer, 1, txs);
        match state.after_block(&block) {
            Ok(after) => after,
            Err(e) => unreachable!("the observation block is valid: {e}"),
        }
    })
}

/// A robot API request (the first byte picks the operation) handled by robot 0's node on a
/// state where every robot has observed; or, for higher selectors, a reply or a telemetry
/// document decoded as a client decodes it.
pub fn robot_api(data: &[u8]) {
    let Some((&selector, payload)) = data.split_first() else {
        return;
    };
    let ops = ApiOp::ALL;
    let selector = usize::from(selector) % (ops.len() + 7);
    let Some(&op) = ops.get(selector) else {
        client_side(selector - ops.len(), payload);
        return;
    };
    let state = observed_state();
    let me = RobotId(0);
    let agent = RobotAgent::new(
        me,
        team::keys()[0].clone(),
        state.genesis_hash(),
        AgentConfig::default(),
        state,
    );
    let mut side = RobotSide::new(agent, "fuzz".to_string(), state);
    let handled = side.handle(op, payload, state, 5, |height| {
        Ok((height == 1).then(|| vec![1, 2, 3]))
    });
    for pooled in &handled.submit {
        if let Err(e) = state.check_tx(&pooled.tx) {
            panic!("the robot API signed a transaction its state refuses ({e}): {pooled:?}");
        }
    }
}

fn client_side(which: usize, payload: &[u8]) {
    match which {
        0 => drop(serde_json::from_slice::<Submitted>(payload)),
        1 => drop(serde_json::from_slice::<PlanReply>(payload)),
        2 => drop(serde_json::from_slice::<TxReply>(payload)),
        3 => drop(serde_json::from_slice::<StatusReply>(payload)),
        4 => drop(serde_json::from_slice::<FinalizedEvent>(payload)),
        5 => drop(serde_json::from_slice::<ErrorReply>(payload)),
        _ => drop(Telemetry::from_json("r1", payload)),
    }
}
