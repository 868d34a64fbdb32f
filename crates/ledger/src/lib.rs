//! navchain-ledger: the data and the state of a team's chain.
//!
//! - [`codec`]: the canonical encoding of everything hashed, signed or sent;
//! - [`crypto`]: keys and namespaced signatures;
//! - [`verify`]: [`verify::Verified`], the one way a signature is checked, and the proof that
//!   it was;
//! - [`tx`]: the transactions (`Observe`, `Assist`, `NavOutcome`, `Evidence`); [`assist`]: how
//!   two robots' nodes agree on an `Assist` over the network;
//! - [`block`], [`merkle`]: headers, blocks, certified blocks and the transaction root;
//! - [`votes`]: votes, proposal ids, certificates and equivocation proofs (what makes a block
//!   final, and what proves misbehaviour); [`committee`]: who votes, and what a quorum is;
//! - [`state`]: the state transition and the stake rules, a pure function of the chain;
//! - [`scoring`]: the one conversion from the state to the paper's scoring inputs (stake
//!   weight, consensus score, navigability) that leader draws and planners read;
//! - [`mempool`], [`genesis`], [`config`], [`export`].
//!
//! This crate never touches a clock, a socket, a thread, a random source or a file, and it
//! knows nothing of consensus: the engine (navchain-consensus) orders blocks on top of it.
//! Byte layouts are in docs/FORMAT.md, the rules in docs/PROTOCOL.md.

pub mod assist;
pub mod block;
pub mod codec;
pub mod committee;
pub mod config;
pub mod crypto;
pub mod error;
pub mod export;
pub mod genesis;
pub mod id_hash;
pub mod mempool;
pub mod merkle;
pub mod scoring;
pub mod state;
pub mod tx;
pub mod verify;
pub mod votes;
