//! The one error enum of the node. Input errors (a config, a key file, a genesis file that is
//! wrong) are told apart from failures while running, so the CLI can exit 2 or 1.

use std::path::PathBuf;

use navchain_ledger::error::LedgerError;
use navchain_net::NetError;
use navchain_store::StoreError;

/// What went wrong in the node.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A config file is wrong: an unknown key, a bad value, a missing field.
    #[error("config {path}{}: {key}: {reason}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Config {
        path: PathBuf,
        line: Option<usize>,
        key: String,
        reason: String,
    },
    /// A key file is unreadable or malformed.
    #[error("key file {path}: {reason}")]
    KeyFile { path: PathBuf, reason: String },
    /// A genesis file is unreadable, malformed or invalid.
    #[error("genesis file {path}{}: {reason}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    GenesisFile {
        path: PathBuf,
        line: Option<usize>,
        reason: String,
    },
    /// This node's key is not one of the genesis robots, nor a robot that joined in the chain
    /// its store holds.
    #[error(
        "key {public_key} (from {key_path}) is not a robot of genesis {genesis_path}, nor of the chain in store {store_path} (height {height}); a robot that joined starts from a store holding its join block (docs/NODE.md, \"A robot that joined\")"
    )]
    NotInGenesis {
        public_key: String,
        key_path: PathBuf,
        genesis_path: PathBuf,
        store_path: PathBuf,
        height: u64,
    },
    /// An input file (config, key, genesis) is missing or cannot be read.
    #[error("{path}: {action}: {reason}")]
    Unreadable {
        path: PathBuf,
        action: &'static str,
        reason: String,
    },
    /// A file that must be new already exists (it is never overwritten).
    #[error("{path}: a file already exists there; refusing to overwrite it")]
    Exists { path: PathBuf },
    /// Writing a file failed.
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    /// The store refused to open, or a write failed (fatal).
    #[error("{0}")]
    Store(#[from] StoreError),
    /// The transport failed.
    #[error("network: {0}")]
    Net(#[from] NetError),
    /// A stored or synced block does not fit the chain.
    #[error("ledger at height {height}: {source}")]
    Ledger { height: u64, source: LedgerError },
    /// The async runtime could not be built.
    #[error("runtime: {0}")]
    Runtime(String),
    /// The live Foxglove view cannot listen where `[foxglove] listen` or `--live` says.
    #[error("foxglove.listen {listen}: cannot listen: {reason}")]
    Foxglove { listen: String, reason: String },
}

impl NodeError {
    /// True when the fault is in what the user handed in (exit code 2).
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            NodeError::Config { .. }
                | NodeError::Unreadable { .. }
                | NodeError::Exists { .. }
                | NodeError::KeyFile { .. }
                | NodeError::GenesisFile { .. }
                | NodeError::NotInGenesis { .. }
                | NodeError::Foxglove { .. }
        ) || matches!(self, NodeError::Store(e) if e.is_input())
    }
}
