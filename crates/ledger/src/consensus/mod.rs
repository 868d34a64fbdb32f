//! Proof-of-Navigation consensus: a Tendermint-style BFT engine as a pure state machine.
//!
//! - [`engine`]: `Engine::handle(Input) -> Vec<Effect>`, the rounds, locking, timeouts,
//!   catch-up and equivocation detection;
//! - [`votes`]: the per-height vote tally;
//! - [`app`]: what the engine needs from the ledger (the [`App`] trait);
//! - [`ledger_app`]: that trait over the ledger's `State` and `Mempool`.
//!
//! The protocol, its safety argument and where it departs from the paper and from WBFT are
//! written out in docs/PROTOCOL.md.

pub mod app;
pub mod campaign;
pub mod engine;
pub mod ledger_app;
pub mod votes;

pub use app::{App, VoterTable};
pub use engine::{
    ConsensusConfig, Effect, Engine, Input, Step, Timer, TimerKind, draw_leader,
    leader_weights_in_committee,
};
pub use ledger_app::LedgerApp;
