//! The team as Foxglove draws it, shared by the simulator and the node.
//!
//! - [`scene`]: `foxglove.SceneUpdate`, `foxglove.FrameTransforms` and `foxglove.Log` messages
//!   and the plot-friendly `navchain.*` channels, built from what a run or a node sees;
//! - [`ws`]: a Foxglove WebSocket server (ws-protocol v1) that serves them live.
//!
//! `navchain sim` writes the scene into run.mcap and, with `--live`, serves it; `navchain node`
//! with a `[foxglove]` table serves its team's scene (docs/VIEWING.md).

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod scene;
pub mod ws;

pub use scene::{FinalBlock, Message, Scene, SceneSetup, Topic};
pub use ws::Server;

/// What the Foxglove side can fail at.
#[derive(Debug, thiserror::Error)]
pub enum FoxgloveError {
    /// The WebSocket server cannot listen where it was told.
    #[error("cannot listen on {addr}: {reason}")]
    Listen { addr: String, reason: String },
}
