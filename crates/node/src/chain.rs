//! The node's chain on disk: the typed layer over `navchain-store`.
//!
//! - [`persist`] writes a finalized block, its certificate and the state digest after it in one
//!   store transaction.
//! - [`restore`] opens (or creates) the store and rebuilds the ledger state by replaying every
//!   stored block from the genesis. Each block is checked on the way: its hash against the
//!   stored hash, its certificate against the committee of its height, and the block itself by
//!   the ledger's `apply_block` (signatures, `tx_root`, `state_root`). The state root reached is
//!   compared with the snapshot digest stored with the tip, so the state is checked on two paths.
//!
//! The ledger's `State` has no byte encoding of its own, so the "snapshot" record holds the
//! state's digest (height, state root, timestamp); the full state is rebuilt by replay. When the
//! ledger grows a state encoding, the snapshot record can carry it and replay can start there.

use std::path::Path;

use navchain_ledger::block::Block;
use navchain_ledger::codec::{Encode, from_bytes};
use navchain_ledger::crypto::Hash;
use navchain_ledger::messages::{Certificate, CertifiedBlock};
use navchain_ledger::state::State;
use navchain_store::{Finalized, Link, Store, StoreError};

use crate::error::NodeError;
use crate::files::TeamGenesis;

/// Version byte of the state digest record.
pub const STATE_DIGEST_VERSION: u8 = 1;
/// Bytes of a state digest record: version, height, state root, timestamp.
pub const STATE_DIGEST_BYTES: usize = 1 + 8 + 32 + 8;

/// The digest of the state after a block, as stored in the snapshot table.
pub fn state_digest(state: &State) -> Vec<u8> {
    let mut out = Vec::with_capacity(STATE_DIGEST_BYTES);
    out.push(STATE_DIGEST_VERSION);
    out.extend_from_slice(&state.height().to_le_bytes());
    out.extend_from_slice(&state.state_root().0);
    out.extend_from_slice(&state.last_timestamp().to_le_bytes());
    out
}

/// Writes one finalized block with its certificate and the digest of `state` (the state after
/// the block) in one atomic store transaction.
pub fn persist(
    store: &mut Store,
    certified: &CertifiedBlock,
    state: &State,
) -> Result<(), StoreError> {
    let header = &certified.block.header;
    let block = certified.block.to_bytes();
    let certificate = certified.certificate.to_bytes();
    let digest = state_digest(state);
    store.put_finalized(&Finalized {
        height: header.height,
        hash: certified.block.hash().0,
        parent: header.parent.0,
        block: &block,
        certificate: &certificate,
        state: &digest,
    })
}

/// The certified block at `height`, decoded (the store has checked its checksums).
pub fn read_certified(store: &Store, height: u64) -> Result<Option<CertifiedBlock>, NodeError> {
    let Some(stored) = store.block(height)? else {
        return Ok(None);
    };
    let corrupt = |table: &'static str, detail: String| {
        NodeError::Store(StoreError::Corrupt {
            path: store.path().to_path_buf(),
            table,
            key: height.to_string(),
            detail,
        })
    };
    let block: Block = from_bytes(&stored.bytes)
        .map_err(|e| corrupt("blocks", format!("block does not decode: {e}")))?;
    if block.hash().0 != stored.hash {
        return Err(corrupt(
            "blocks",
            format!(
                "block hashes to {} but is stored as {}",
                block.hash(),
                Hash(stored.hash)
            ),
        ));
    }
    let certificate_bytes = store
        .certificate(height)?
        .ok_or_else(|| corrupt("certificates", "missing".into()))?;
    let certificate: Certificate = from_bytes(&certificate_bytes)
        .map_err(|e| corrupt("certificates", format!("certificate does not decode: {e}")))?;
    Ok(Some(CertifiedBlock { block, certificate }))
}

/// The genesis anchor of a team's store.
pub fn anchor(team: &TeamGenesis) -> Link {
    Link {
        height: 0,
        hash: team.hash().0,
    }
}

/// Opens or creates the store at `path` and rebuilds the state at its tip (see the module docs).
pub fn restore(path: &Path, team: &TeamGenesis) -> Result<(Store, State), NodeError> {
    let store = Store::open_or_create(path, anchor(team))?;
    let mut state = State::genesis(&team.genesis, &team.ledger)
        .map_err(|source| NodeError::Ledger { height: 0, source })?;
    let tip = store.tip().height;
    for height in 1..=tip {
        let certified = read_certified(&store, height)?.ok_or_else(|| {
            NodeError::Store(StoreError::Corrupt {
                path: path.to_path_buf(),
                table: "blocks",
                key: height.to_string(),
                detail: "missing below the tip".into(),
            })
        })?;
        replay_one(&mut state, &certified)
            .map_err(|source| NodeError::Ledger { height, source })?;
    }
    if tip > 0 {
        let digest = store.snapshot(tip)?.unwrap_or_default();
        if digest != state_digest(&state) {
            return Err(NodeError::Store(StoreError::Corrupt {
                path: path.to_path_buf(),
                table: "snapshots",
                key: tip.to_string(),
                detail: format!(
                    "stored state digest differs from the replayed state (root {})",
                    state.state_root()
                ),
            }));
        }
    }
    Ok((store, state))
}

/// Checks one certified block against `state` and applies it.
fn replay_one(
    state: &mut State,
    certified: &CertifiedBlock,
) -> Result<(), navchain_ledger::error::LedgerError> {
    let certificate = &certified.certificate;
    let hash = certified.block.hash();
    if certificate.block_hash != hash || certificate.height != certified.block.height() {
        return Err(navchain_ledger::error::LedgerError::ProposalBlockMismatch {
            block: hash,
            signed: certificate.block_hash,
        });
    }
    certificate.verify(state.committee())?;
    state.apply_block(&certified.block)
}
