//! navchain-sim: world, robots, motion, recognition, Byzantine behaviours, the team running the
//! ledger on the deterministic simulated network, metrics, plots and reports.
//!
//! The run of one scenario, loop by loop, is written out in docs/SIMULATION.md.

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod attack;
pub mod attacks;
pub mod chain_stream;
pub mod error;
pub mod events;
pub mod experiment;
pub mod figures;
pub mod foxglove;
pub mod foxglove_live;
pub mod hooks;
pub mod ledger_host;
pub mod live;
pub mod mcap_out;
pub mod mcap_ros2;
pub mod nav;
pub mod output;
pub mod plot;
pub mod recognition;
pub mod report;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod team;
pub mod team_ledger;
pub mod world;

pub use error::SimError;
