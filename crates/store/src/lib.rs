//! navchain-store: the embedded database of a node (DESIGN.md section 4).
//!
//! It keeps finalized blocks, their commit certificates and state snapshots in one redb file. The
//! store holds our own bytes (the ledger's canonical encoding) and never a redb-serialized Rust
//! struct, so the file stays readable whatever this crate's types become.
//!
//! Guarantees:
//! - One atomic write transaction per finalized block: block, certificate, state snapshot and the
//!   tip move together or not at all, and are durable when `put_finalized` returns.
//! - Every record carries a blake3 checksum bound to its table and key (see `record`), checked on
//!   every read.
//! - `open` verifies the whole file: every checksum, contiguous heights, every parent link, the
//!   tip. A fault is an error naming the table, the key and what mismatched; the file is never
//!   re-initialised or rewritten by the store.
//! - A failed write poisons the handle (STYLE.md): no more writes until the store is reopened.

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod error;
pub mod guard;
mod migrate;
pub mod record;
mod store;

pub use error::StoreError;
pub use migrate::{Migration, migrate_from_redb2};
pub use store::{
    Finalized, HASH_BYTES, Link, RECORD_PAYLOAD_BYTES_MAX, SNAPSHOTS_RETAINED,
    STORE_FORMAT_VERSION, Store, StoredBlock, VerifyReport,
};
