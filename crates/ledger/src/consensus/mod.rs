//! Proof-of-Navigation consensus: a Tendermint-style BFT engine as a pure state machine.
//!
//! The protocol is written out in docs/PROTOCOL.md.

pub mod votes;
