//! navchain-ledger: signed transactions, blocks, the state transition, and Proof-of-Navigation
//! BFT consensus, as a pure state machine.
//!
//! This crate never touches a clock, a socket, a thread, a random source or a file. Hosts (the
//! simulator and the node) hand those in as inputs and carry out the effects.
//!
//! The data layer (encoding, crypto, transactions, blocks, state, mempool, export) and the
//! consensus layer (engine, simulated network, Byzantine mocks) are documented in
//! docs/FORMAT.md and docs/PROTOCOL.md.

pub mod block;
pub mod codec;
pub mod config;
pub mod consensus;
pub mod crypto;
pub mod error;
pub mod export;
pub mod fixed;
pub mod genesis;
pub mod mempool;
pub mod merkle;
pub mod messages;
pub mod mocks;
pub mod simnet;
pub mod state;
pub mod tx;
