//! The one error enum of the store. Every variant names the file and, for corruption, the table,
//! the key and what did not match, so that an operator knows exactly what is broken.

use std::path::PathBuf;

/// What went wrong in the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The file system refused an operation on the store file.
    #[error("store {path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    /// redb reported an error (a damaged page, a lock held by another process, ...).
    #[error("store {path}: database error while {action}: {message}")]
    Database {
        path: PathBuf,
        action: &'static str,
        message: String,
    },
    /// A record failed verification. The store refuses to be used and is never rewritten.
    #[error("store {path}: corrupt record in table '{table}' at key {key}: {detail}")]
    Corrupt {
        path: PathBuf,
        table: &'static str,
        key: String,
        detail: String,
    },
    /// `create` was asked to make a store where a file already exists (it never overwrites).
    #[error("store {path}: a file already exists there; refusing to overwrite it")]
    AlreadyExists { path: PathBuf },
    /// `open` found no store file.
    #[error("store {path}: no store file there")]
    NotFound { path: PathBuf },
    /// The path is a directory, not a store file.
    #[error("store {path}: is a directory, not a store file")]
    NotAFile { path: PathBuf },
    /// The store was written by redb 2 (file format v{version}); this build reads redb 5.
    #[error(
        "store {path}: written by an earlier navchain (redb file format v{version}); `navchain node` migrates it on its next start, keeping the original beside it"
    )]
    OldFormat { path: PathBuf, version: u8 },
    /// Another process has the store open for writing.
    #[error("store {path}: another process has it open for writing (is its node still running?)")]
    InUse { path: PathBuf },
    /// A read-only open found a file that needs a repair only a writer may make.
    #[error(
        "store {path}: needs a repair (it was not closed cleanly); opening it for writing (`navchain node`, or `navchain inspect --repair`) repairs it"
    )]
    NeedsRepair { path: PathBuf },
    /// A write on a store opened read-only.
    #[error("store {path}: opened read-only; no write is allowed")]
    ReadOnly { path: PathBuf },
    /// Migrating a redb 2 store failed; the original file is untouched.
    #[error(
        "store {path}: migrating from redb 2: {action}: {message} (the original file is untouched)"
    )]
    Migration {
        path: PathBuf,
        action: &'static str,
        message: String,
    },
    /// The file exists but is empty, for example after a truncation. It is not re-initialised.
    #[error("store {path}: the file is empty (truncated?); refusing to initialise over it")]
    EmptyFile { path: PathBuf },
    /// The store belongs to another chain (another genesis).
    #[error(
        "store {path}: belongs to another chain: anchor stored {stored_height}:{stored_hash}, expected {expected_height}:{expected_hash}"
    )]
    AnchorMismatch {
        path: PathBuf,
        stored_height: u64,
        stored_hash: String,
        expected_height: u64,
        expected_hash: String,
    },
    /// A finalized block must extend the tip by exactly one height.
    #[error("store {path}: block height {height} does not extend tip height {tip_height}")]
    HeightNotNext {
        path: PathBuf,
        height: u64,
        tip_height: u64,
    },
    /// A finalized block must name the tip as its parent.
    #[error("store {path}: block {height} has parent {parent}, but the tip hash is {tip_hash}")]
    ParentMismatch {
        path: PathBuf,
        height: u64,
        parent: String,
        tip_hash: String,
    },
    /// A record is larger than the store accepts.
    #[error("store {path}: {what} of {len_bytes} bytes exceeds the bound of {max_bytes} bytes")]
    TooLarge {
        path: PathBuf,
        what: &'static str,
        len_bytes: usize,
        max_bytes: usize,
    },
    /// A typed payload could not be encoded or decoded by the ledger codec.
    #[error("store {path}: {what} at height {height}: {message}")]
    Codec {
        path: PathBuf,
        what: &'static str,
        height: u64,
        message: String,
    },
    /// An earlier write on this handle failed. The handle is dead: reopen the store (which
    /// verifies it) rather than retrying blind.
    #[error("store {path}: an earlier write failed ({cause}); this handle accepts no more writes")]
    Poisoned { path: PathBuf, cause: String },
}

impl StoreError {
    /// True when the fault is in what the user pointed at, not in running: no store there, a
    /// directory, a store of another chain, or one this build must migrate first. A caller
    /// exits 2 on these and 1 on the rest.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            StoreError::NotFound { .. }
                | StoreError::NotAFile { .. }
                | StoreError::AnchorMismatch { .. }
                | StoreError::OldFormat { .. }
        )
    }
}
