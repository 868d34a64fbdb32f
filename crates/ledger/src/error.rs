//! The ledger's errors: one `thiserror` enum for the crate ([`LedgerError`]), plus the
//! structural decode failures ([`DecodeError`]) it wraps.
//!
//! Every variant carries the context a reader needs to find the fault: the robot, both sides of
//! a mismatch, the field. The consensus crate wraps this enum in its own `ConsensusError`; the
//! variants for votes, certificates and equivocations live here because those types do.

use navchain_core::{Hash, RobotId};

/// Why a byte string is not a valid canonical encoding. Decoders return this and never panic.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("input ends early reading {what}: needed {needed} bytes, {remaining} left")]
    UnexpectedEnd {
        what: &'static str,
        needed: usize,
        remaining: usize,
    },
    #[error("{remaining} trailing bytes after a complete {what}")]
    TrailingBytes {
        what: &'static str,
        remaining: usize,
    },
    #[error("unsupported {what} version {found} (this build reads version {expected})")]
    BadVersion {
        what: &'static str,
        found: u8,
        expected: u8,
    },
    #[error("unknown {what} tag {tag}")]
    BadTag { what: &'static str, tag: u8 },
    #[error("{what} length {len} exceeds its maximum {max}")]
    TooLong {
        what: &'static str,
        len: u64,
        max: u64,
    },
    #[error("{what} length {len} exceeds the {remaining} bytes left in the input")]
    LengthBeyondInput {
        what: &'static str,
        len: u64,
        remaining: usize,
    },
    #[error("{what} is not canonical: {reason}")]
    NonCanonical {
        what: &'static str,
        reason: &'static str,
    },
}

/// The one error type of navchain-ledger.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LedgerError {
    #[error("decode error: {0}")]
    Decode(#[from] DecodeError),
    #[error("state snapshot does not belong to this team: its {field} differs from the genesis")]
    SnapshotMismatch { field: &'static str },

    // ---- crypto ----
    #[error("public key {key} is not a valid ed25519 point (or has small order)")]
    InvalidPublicKey { key: String },
    #[error("bad signature by {signer} on a {namespace} message")]
    BadSignature {
        signer: String,
        namespace: &'static str,
    },
    #[error("batch signature verification failed for {count} signatures")]
    BatchVerifyFailed { count: usize },

    // ---- transactions ----
    #[error("unknown robot {robot} (the genesis has {robot_count} robots)")]
    UnknownRobot { robot: RobotId, robot_count: u32 },
    #[error("replayed transaction from robot {robot}: nonce {nonce}, next expected {expected}")]
    Replay {
        robot: RobotId,
        nonce: u64,
        expected: u64,
    },
    #[error("transaction from robot {robot} skips ahead: nonce {nonce}, next expected {expected}")]
    FutureNonce {
        robot: RobotId,
        nonce: u64,
        expected: u64,
    },
    #[error("{field} = {value} is out of range (allowed {min}..={max})")]
    OutOfRange {
        field: &'static str,
        value: u64,
        min: u64,
        max: u64,
    },
    #[error("{field} must be strictly increasing, but {value} follows {previous}")]
    NotStrictlyIncreasing {
        field: &'static str,
        previous: u64,
        value: u64,
    },
    #[error("invalid transaction from robot {robot}: {reason}")]
    InvalidTx {
        robot: RobotId,
        reason: &'static str,
    },
    #[error("robot {robot} is both {first} and {second} of one transaction")]
    SameRobotTwice {
        robot: RobotId,
        first: &'static str,
        second: &'static str,
    },
    #[error("evidence against robot {offender} at height {height} round {round} was already used")]
    DuplicateEvidence {
        offender: RobotId,
        height: u64,
        round: u32,
    },
    #[error("invalid evidence against robot {offender}: {reason}")]
    InvalidEvidence {
        offender: RobotId,
        reason: &'static str,
    },

    // ---- blocks ----
    #[error("block height {block_height} does not follow state height {state_height}")]
    InvalidBlockHeight {
        block_height: u64,
        state_height: u64,
    },
    #[error("block parent {block_parent} is not the last block hash {state_last_hash}")]
    InvalidParent {
        block_parent: Hash,
        state_last_hash: Hash,
    },
    #[error("block version {found} is not {expected}")]
    InvalidBlockVersion { found: u8, expected: u8 },
    #[error("block proposer {proposer} is not a committee member")]
    ProposerNotInCommittee { proposer: RobotId },
    #[error("block timestamp {block_timestamp} is before the parent's {parent_timestamp}")]
    TimestampBeforeParent {
        block_timestamp: u64,
        parent_timestamp: u64,
    },
    #[error("block transactions take {bytes} bytes, more than the maximum {max}")]
    BlockTooLarge { bytes: usize, max: usize },
    #[error("block holds {count} transactions, more than the maximum {max}")]
    TooManyTxs { count: usize, max: usize },
    #[error("header tx_root {header} does not match the transactions' merkle root {computed}")]
    TxRootMismatch { header: Hash, computed: Hash },
    #[error("header state_root {header} does not match the computed state root {computed}")]
    StateRootMismatch { header: Hash, computed: Hash },
    #[error("transaction {index} of block {height} is invalid: {source}")]
    InvalidBlockTx {
        height: u64,
        index: usize,
        source: Box<LedgerError>,
    },

    // ---- genesis and config ----
    #[error("invalid genesis: {reason}")]
    InvalidGenesis { reason: String },
    #[error("invalid ledger config: {field} {reason}")]
    InvalidConfig {
        field: &'static str,
        reason: &'static str,
    },

    // ---- mempool ----
    #[error("mempool is full ({capacity} transactions)")]
    MempoolFull { capacity: usize },
    #[error("transaction {id} is already in the mempool")]
    DuplicateTx { id: Hash },

    // ---- export ----
    #[error("export: {reason}")]
    Export { reason: String },
    // ---- votes, certificates and equivocations ----
    #[error(
        "{what}: vote is for height {vote_height} round {vote_round}, expected height {expected_height} round {expected_round}"
    )]
    VoteOutOfPlace {
        what: &'static str,
        vote_height: u64,
        vote_round: u32,
        expected_height: u64,
        expected_round: u32,
    },
    #[error("{what}: voter {voter} is not a member of the committee")]
    UnknownVoter { what: &'static str, voter: RobotId },
    #[error("{what}: voter {voter} appears twice")]
    DuplicateVoter { what: &'static str, voter: RobotId },
    #[error("{what}: vote of {voter} is not a precommit for block {expected}")]
    VoteNotForBlock {
        what: &'static str,
        voter: RobotId,
        expected: Hash,
    },
    #[error("{what}: votes carry power {power} of {total_power}, not more than 2/3")]
    InsufficientPower {
        what: &'static str,
        power: u64,
        total_power: u64,
    },
    #[error(
        "certificate for block {certified} at height {certified_height} does not certify block {block} at height {height}"
    )]
    CertificateMismatch {
        block: Hash,
        height: u64,
        certified: Hash,
        certified_height: u64,
    },
    #[error("not an equivocation: {reason}")]
    NotEquivocation { reason: &'static str },
}

impl LedgerError {
    /// A stable snake_case name of the error's kind, for machines: a refused transaction's
    /// `reason` on the network (docs/NETWORK.md, "Refusals") is this name. A new variant must
    /// name itself here (the match has no catch-all).
    pub fn code(&self) -> &'static str {
        match self {
            LedgerError::Decode(_) => "malformed",
            LedgerError::SnapshotMismatch { .. } => "snapshot_mismatch",
            LedgerError::InvalidPublicKey { .. } => "invalid_public_key",
            LedgerError::BadSignature { .. } | LedgerError::BatchVerifyFailed { .. } => {
                "bad_signature"
            }
            LedgerError::UnknownRobot { .. } => "unknown_robot",
            LedgerError::Replay { .. } => "replay",
            LedgerError::FutureNonce { .. } => "future_nonce",
            LedgerError::OutOfRange { .. } => "out_of_range",
            LedgerError::NotStrictlyIncreasing { .. } => "not_strictly_increasing",
            LedgerError::InvalidTx { .. } => "invalid_tx",
            LedgerError::SameRobotTwice { .. } => "same_robot_twice",
            LedgerError::DuplicateEvidence { .. } => "duplicate_evidence",
            LedgerError::InvalidEvidence { .. } => "invalid_evidence",
            LedgerError::InvalidBlockHeight { .. } => "invalid_block_height",
            LedgerError::InvalidParent { .. } => "invalid_parent",
            LedgerError::InvalidBlockVersion { .. } => "invalid_block_version",
            LedgerError::ProposerNotInCommittee { .. } => "proposer_not_in_committee",
            LedgerError::TimestampBeforeParent { .. } => "timestamp_before_parent",
            LedgerError::BlockTooLarge { .. } => "block_too_large",
            LedgerError::TooManyTxs { .. } => "too_many_txs",
            LedgerError::TxRootMismatch { .. } => "tx_root_mismatch",
            LedgerError::StateRootMismatch { .. } => "state_root_mismatch",
            LedgerError::InvalidBlockTx { .. } => "invalid_block_tx",
            LedgerError::InvalidGenesis { .. } => "invalid_genesis",
            LedgerError::InvalidConfig { .. } => "invalid_config",
            LedgerError::MempoolFull { .. } => "mempool_full",
            LedgerError::DuplicateTx { .. } => "duplicate",
            LedgerError::Export { .. } => "export",
            LedgerError::VoteOutOfPlace { .. } => "vote_out_of_place",
            LedgerError::UnknownVoter { .. } => "unknown_voter",
            LedgerError::DuplicateVoter { .. } => "duplicate_voter",
            LedgerError::VoteNotForBlock { .. } => "vote_not_for_block",
            LedgerError::InsufficientPower { .. } => "insufficient_power",
            LedgerError::CertificateMismatch { .. } => "certificate_mismatch",
            LedgerError::NotEquivocation { .. } => "not_equivocation",
        }
    }
}

/// Shorthand used across the crate.
pub type Result<T, E = LedgerError> = std::result::Result<T, E>;
