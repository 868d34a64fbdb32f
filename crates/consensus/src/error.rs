//! The one error type of navchain-consensus.

use navchain_core::Hash;
use navchain_ledger::error::{DecodeError, LedgerError};

/// What can go wrong with a consensus message or a block the engine is handed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConsensusError {
    #[error("{0}")]
    Ledger(#[from] LedgerError),
    #[error("decode error: {0}")]
    Decode(#[from] DecodeError),
    #[error("{kind} message of {len} bytes exceeds its maximum {max}")]
    MessageTooLarge {
        kind: &'static str,
        len: usize,
        max: usize,
    },
    #[error("message for team {found} but this node is in team {expected}")]
    WrongTeam { found: Hash, expected: Hash },
    #[error("sync: block at height {block_height} does not follow height {expected_height}")]
    SyncOutOfOrder {
        block_height: u64,
        expected_height: u64,
    },
    #[error(
        "a transaction batch is split by its host; the engine takes its transactions one by one"
    )]
    Batch,
}

/// Shorthand used across the crate.
pub type Result<T, E = ConsensusError> = std::result::Result<T, E>;
