//! navchain-node: the daemon one robot runs (DESIGN.md section 4): the ledger's consensus engine
//! with a real clock and timers, the redb store, and the Zenoh transport.
//!
//! - [`files`]: key file, team genesis file, node config (TOML);
//! - [`chain`]: the typed chain on the store (persist, restore by verified replay);
//! - [`host`]: the node's event loop around the pure engine;
//! - [`log`]: its log lines (`started`, `finalized`, `net`, `stopped`), printed and parsed;
//! - [`testnet`]: a local multi-process testnet on loopback;
//! - [`faults`]: malformed and hostile messages, to check that a node drops them;
//! - [`ros2`]: the optional ROS 2 face (`[ros2]`, docs/ROS2.md);
//! - [`foxglove`]: the optional live Foxglove view of the team (`[foxglove]`, docs/VIEWING.md).

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod chain;
pub mod error;
pub mod faults;
pub mod files;
pub mod foxglove;
pub mod host;
pub mod log;
pub mod robot;
pub mod ros2;
pub mod testnet;

pub use error::NodeError;
pub use files::{NodeConfig, TeamGenesis};
