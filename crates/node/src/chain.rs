//! The node's chain on disk: the typed layer over `navchain-store`.
//!
//! - [`persist`] writes a finalized block, its certificate and the state digest after it in one
//!   store transaction.
//! - [`restore`] opens (or creates) the store, loads the newest full state snapshot it holds
//!   and replays the blocks after it (from the genesis when there is none, or when the snapshot
//!   is refused). Each replayed block is checked on the way: its hash against the stored hash,
//!   its signatures and its certificate's (the disk is a boundary too: what was written is
//!   checked again when it is read), its certificate's quorum against the committee of its
//!   height, and the block itself by the ledger's `apply_block` (`tx_root`, `state_root`). The
//!   state root reached is compared with the snapshot digest stored with the tip, so the state
//!   is checked on two paths.
//!
//! Snapshot records: version 1 is the state's digest (height, state root, timestamp); version 2
//! is the digest followed by the whole state (`State::snapshot_bytes`), written every
//! [`FULL_SNAPSHOT_EVERY`] heights (the store keeps the newest `SNAPSHOTS_RETAINED` records, so
//! one full snapshot is always among them). A full snapshot is loaded only when it decodes for
//! this team and its height, last hash and state root are those of the stored block at its
//! height; otherwise the node logs why and replays from the genesis. A record whose checksum
//! fails is store corruption, and the node refuses to start.

use std::path::Path;

use navchain_ledger::block::Block;
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::codec::{Encode, from_bytes};
use navchain_ledger::state::State;
use navchain_ledger::verify::Verifier;
use navchain_ledger::votes::Certificate;
use navchain_store::{Finalized, Link, Store, StoreError};

use crate::error::NodeError;
use crate::files::TeamGenesis;

/// Signed statements the replay's verifier remembers (a block's votes repeat little).
const VERIFIER_CACHE: usize = 1024;

/// Version byte of the state digest record.
pub const STATE_DIGEST_VERSION: u8 = 1;
/// Bytes of a state digest record: version, height, state root, timestamp.
pub const STATE_DIGEST_BYTES: usize = 1 + 8 + 32 + 8;

/// Version byte of a full snapshot record (the digest, then the whole state).
pub const FULL_SNAPSHOT_VERSION: u8 = 2;
/// A full snapshot is written at every height that is a multiple of this (a digest otherwise).
/// Must stay below `SNAPSHOTS_RETAINED` so that the newest full snapshot is never pruned.
pub const FULL_SNAPSHOT_EVERY: u64 = 4;
const _: () = assert!(FULL_SNAPSHOT_EVERY <= navchain_store::SNAPSHOTS_RETAINED);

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
    let mut digest = state_digest(state);
    if header.height.is_multiple_of(FULL_SNAPSHOT_EVERY) {
        digest[0] = FULL_SNAPSHOT_VERSION;
        digest.extend_from_slice(&state.snapshot_bytes());
    }
    store.put_finalized(&Finalized {
        height: header.height,
        hash: certified.block.hash(),
        parent: header.parent,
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
    if block.hash() != stored.hash {
        return Err(corrupt(
            "blocks",
            format!(
                "block hashes to {} but is stored as {}",
                block.hash(),
                stored.hash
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
        hash: team.hash(),
    }
}

/// Opens or creates the store at `path` and rebuilds the state at its tip (see the module docs).
pub fn restore(path: &Path, team: &TeamGenesis) -> Result<(Store, State), NodeError> {
    restore_from_snapshot(path, team).map(|(store, state, _)| (store, state))
}

/// [`restore`], also telling the height of the full snapshot it started from (`None`: it
/// replayed from the genesis).
pub fn restore_from_snapshot(
    path: &Path,
    team: &TeamGenesis,
) -> Result<(Store, State, Option<u64>), NodeError> {
    let store = open_store(path, team)?;
    let (state, origin) = replay(&store, team)?;
    Ok((store, state, origin))
}

/// Opens (or creates) a node's store for writing. A store written with redb 2 (navchain before
/// redb 5) is migrated first, keeping the original beside it; a store whose node was killed is
/// repaired by redb from its last commit. Both are logged.
pub fn open_store(path: &Path, team: &TeamGenesis) -> Result<Store, NodeError> {
    let store = match Store::open_or_create(path, anchor(team)) {
        Err(StoreError::OldFormat { version, .. }) => {
            crate::log::log_line(&format!(
                "store {}: written with redb file format v{version} (navchain before redb 5); migrating",
                path.display()
            ));
            let migration = navchain_store::migrate_from_redb2(path)?;
            crate::log::log_line(&format!(
                "store {}: migrated to redb 5 at height {}; the original is kept at {}",
                path.display(),
                migration.tip_height,
                migration.original.display()
            ));
            Store::open_or_create(path, anchor(team))?
        }
        other => other?,
    };
    if store.repaired() {
        crate::log::log_line(&format!(
            "store {}: was not closed cleanly (the node was killed?); redb repaired it from its last commit",
            path.display()
        ));
    }
    Ok(store)
}

/// Rebuilds the state at the tip of an open store (see the module docs), without writing: also
/// what `navchain inspect --genesis` runs on a store opened read-only. Returns the state and the
/// height of the full snapshot it started from (`None`: it replayed from the genesis).
pub fn replay(store: &Store, team: &TeamGenesis) -> Result<(State, Option<u64>), NodeError> {
    let path = store.path();
    let tip = store.tip().height;
    let (mut state, origin) = match load_snapshot(store, team, tip)? {
        Some(state) => {
            let height = state.height();
            (state, Some(height))
        }
        None => (
            State::genesis(&team.genesis, &team.ledger)
                .map_err(|source| NodeError::Ledger { height: 0, source })?,
            None,
        ),
    };
    let mut verifier = Verifier::new(state.keys().clone(), VERIFIER_CACHE);
    for height in state.height() + 1..=tip {
        let certified = read_certified(store, height)?.ok_or_else(|| {
            NodeError::Store(StoreError::Corrupt {
                path: path.to_path_buf(),
                table: "blocks",
                key: height.to_string(),
                detail: "missing below the tip".into(),
            })
        })?;
        let certified = verifier
            .verify(certified)
            .map_err(|source| NodeError::Ledger { height, source })?;
        state
            .apply_certified(&certified)
            .map_err(|source| NodeError::Ledger { height, source })?;
    }
    if tip > 0 {
        let digest = store.snapshot(tip)?.unwrap_or_default();
        let expected = state_digest(&state);
        let same = digest.len() >= STATE_DIGEST_BYTES
            && matches!(digest[0], STATE_DIGEST_VERSION | FULL_SNAPSHOT_VERSION)
            && digest[1..STATE_DIGEST_BYTES] == expected[1..];
        if !same {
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
    Ok((state, origin))
}

/// The newest full snapshot among the retained records, checked against the stored block at
/// its height (see the module docs); `None` when there is none or it is refused (logged).
fn load_snapshot(store: &Store, team: &TeamGenesis, tip: u64) -> Result<Option<State>, NodeError> {
    let oldest = tip
        .saturating_sub(navchain_store::SNAPSHOTS_RETAINED)
        .max(1);
    for height in (oldest..=tip).rev() {
        let Some(record) = store.snapshot(height)? else {
            continue;
        };
        if record.first() != Some(&FULL_SNAPSHOT_VERSION) || record.len() < STATE_DIGEST_BYTES {
            continue;
        }
        let refuse = |why: String| {
            crate::log::log_line(&format!(
                "snapshot height={height} refused ({why}); replaying from the genesis"
            ));
            Ok(None)
        };
        let state = match State::from_snapshot(
            &team.genesis,
            &team.ledger,
            &record[STATE_DIGEST_BYTES..],
        ) {
            Ok(state) => state,
            Err(e) => return refuse(e.to_string()),
        };
        let Some(certified) = read_certified(store, height)? else {
            return refuse("no block at its height".into());
        };
        let header = &certified.block.header;
        if state.height() != height
            || state.last_hash() != certified.block.hash()
            || state.state_root() != header.state_root
            || record[1..STATE_DIGEST_BYTES] != state_digest(&state)[1..]
        {
            return refuse(format!(
                "its height, last hash or state root differ from block {height}"
            ));
        }
        return Ok(Some(state));
    }
    Ok(None)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use navchain_core::{RobotId, Stake};
    use navchain_ledger::crypto::Keypair;
    use navchain_ledger::genesis::{Genesis, GenesisRobot};
    use navchain_ledger::verify::Verified;
    use navchain_ledger::votes::{SignedVote, Vote, VoteKind};

    /// A one-robot team and `blocks` certified empty blocks on top of its genesis, persisted;
    /// at height `stale_snapshot_at` the snapshot written is the state before the block.
    fn chain(
        dir: &Path,
        blocks: u64,
        stale_snapshot_at: Option<u64>,
    ) -> (TeamGenesis, std::path::PathBuf, State) {
        let key = Keypair::from_seed([9; 32]);
        let team = TeamGenesis {
            team: "t".into(),
            genesis: Genesis {
                robots: vec![GenesisRobot {
                    key: key.public(),
                    stake: Stake::from_units(10),
                }],
                landmark_count: 4,
                distinctiveness_bps: Vec::new(),
            },
            ledger: navchain_ledger::config::LedgerConfig::default(),
        };
        let path = dir.join("s.redb");
        let (mut store, mut state) = restore(&path, &team).unwrap();
        for height in 1..=blocks {
            let block = state.propose_block(0, RobotId(0), height, Vec::new());
            let vote = Vote {
                kind: VoteKind::Precommit,
                height,
                round: 0,
                block: Some(block.hash()),
                voter: RobotId(0),
            };
            let vote = Verified::<SignedVote>::sign(vote, &key, state.keys()).unwrap();
            let certificate =
                Verified::<Certificate>::assemble(height, 0, block.hash(), vec![vote]);
            let before = state.clone();
            state.apply_block(&block).unwrap();
            let written = if stale_snapshot_at == Some(height) {
                &before
            } else {
                &state
            };
            let certified = Verified::<CertifiedBlock>::new(block, certificate);
            persist(&mut store, &certified, written).unwrap();
        }
        (team, path, state)
    }

    // A restart loads the newest full snapshot (height 8 of 10) and replays only the two blocks
    // after it, reaching exactly the state that wrote the store.
    #[test]
    fn restore_starts_from_the_newest_full_snapshot() {
        let dir = tempfile::tempdir().unwrap();
        let (team, path, state) = chain(dir.path(), 10, None);
        let (_, restored, origin) = restore_from_snapshot(&path, &team).unwrap();
        assert_eq!(origin, Some(8));
        assert_eq!(restored, state);
    }

    // A full snapshot that decodes but is not the state of its block (here: the state one
    // block earlier) is refused, and the node replays the chain from the genesis instead,
    // reaching the right state.
    #[test]
    fn restore_refuses_a_stale_snapshot_and_replays() {
        let dir = tempfile::tempdir().unwrap();
        let (team, path, state) = chain(dir.path(), 5, Some(4));
        let (_, restored, origin) = restore_from_snapshot(&path, &team).unwrap();
        assert_eq!(origin, None);
        assert_eq!(restored, state);
    }
}
