//! navchain-net: the real transport between robots, over Zenoh (DESIGN.md section 4).
//!
//! This crate moves bytes; it does not know what they mean. The ledger owns the message
//! encoding (the envelope with its version byte and team id, docs/FORMAT.md) and hands this
//! crate a decoder; this crate owns the key expressions ([`keys`]), the bound on every inbound
//! message and queue ([`Limits`]), the drop counters ([`NetStats`]) and the JSON telemetry
//! ([`Telemetry`]). docs/NETWORK.md documents the keys and the telemetry schema for clients in
//! any language. [`api`] is the robot API's separate, local-only session (docs/ROBOT_API.md);
//! [`ros2`] the node's optional ROS 2 face, in rmw_zenoh's conventions (docs/ROS2.md).
//!
//! ```no_run
//! # async fn demo() -> Result<(), navchain_net::NetError> {
//! use navchain_net::{NetConfig, Reject, Transport};
//! let config = NetConfig::new("team1", "r0")
//!     .listen(["tcp/127.0.0.1:7447"])
//!     .connect(["tcp/127.0.0.1:7448"]);
//! let transport = Transport::open(config).await?;
//! let mut inbound = transport
//!     .subscribe_consensus(|bytes: &[u8]| if bytes.is_empty() { Err(Reject::Malformed) } else { Ok(bytes.to_vec()) })
//!     .await?;
//! transport.declare_alive().await?;
//! transport.publish_consensus(vec![1, 2, 3]).await?;
//! if let Some(message) = inbound.recv().await {
//!     println!("{} sent {} bytes", message.from, message.size_bytes);
//! }
//! # Ok(()) }
//! ```

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod api;
pub mod config;
pub mod error;
pub mod keys;
pub mod refusal;
pub mod ros2;
pub mod stats;
pub mod telemetry;
pub mod transport;

pub use config::{Limits, Mode, NetConfig};
pub use error::NetError;
pub use refusal::{REFUSAL_SCHEMA_VERSION, RefusalBook, Refusals, Refused};
pub use stats::{NetStats, Reject};
pub use telemetry::{LandmarkSeen, Position, TELEMETRY_SCHEMA_VERSION, Telemetry};
pub use transport::{
    AliveEvent, AliveWatch, AssistInbound, AssistQuery, Channel, Inbound, QueryReply, Received,
    Transport,
};
