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
