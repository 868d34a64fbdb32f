//! navchain-consensus: Proof-of-Navigation BFT, a Tendermint-style engine as a pure state
//! machine.
//!
//! - [`engine`]: `Engine::handle(Input) -> Vec<Effect>`, the rounds, locking, timeouts,
//!   restart (the [`SignedRecord`]), catch-up and equivocation detection;
//! - [`tally`]: the per-height vote tally;
//! - [`app`]: what the engine needs from the ledger (the [`App`] trait);
//! - [`ledger_app`]: that trait over the ledger's `State` and `Mempool`, with the [`Verdicts`]
//!   hook through which a many-engine host shares pure verdicts;
//! - [`messages`]: the consensus messages, their wire envelope and size bounds, and
//!   [`VerifiedMessage`], the only form in which a message reaches the engine;
//! - [`robot`]: the robot agent, what a node signs for its own robot (observations, outcomes,
//!   the Assist agreement with teammates) and how its nonces stay gap-free.
//!
//! Nothing here reads a clock, a socket, a random source or a file, starts a thread or shares
//! a lock: hosts (navchain-simnet, navchain-node) carry inputs in and effects out. The protocol,
//! its safety argument and where it departs from the paper and from WBFT are in
//! docs/PROTOCOL.md.

pub mod app;
pub mod engine;
pub mod error;
pub mod ledger_app;
pub mod messages;
pub mod robot;
pub mod tally;

pub use app::App;
pub use engine::{
    ConsensusConfig, Effect, Engine, Input, SignedRecord, Step, Timer, TimerKind, VerifiedRecord,
    draw_leader, leader_weights_in_committee,
};
pub use error::{ConsensusError, Result};
pub use ledger_app::{
    EffectRewrite, EngineView, LedgerApp, NONCE_AHEAD_MAX, OwnVerdicts, Verdicts, admission,
};
pub use messages::{Message, NetMessage, TxBatch, VerifiedMessage, VerifiedProposal};
