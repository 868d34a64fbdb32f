//! A store written by redb 2 (navchain before the move to redb 5) is refused with a clear
//! message, and migrated on request with the original kept.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use navchain_core::Hash;
use navchain_store::{Link, Store, StoreError, migrate_from_redb2, record};

const BLOCKS: redb2::TableDefinition<u64, &[u8]> = redb2::TableDefinition::new("blocks");
const CERTIFICATES: redb2::TableDefinition<u64, &[u8]> =
    redb2::TableDefinition::new("certificates");
const SNAPSHOTS: redb2::TableDefinition<u64, &[u8]> = redb2::TableDefinition::new("snapshots");
const META: redb2::TableDefinition<&str, &[u8]> = redb2::TableDefinition::new("meta");

fn hash_of(height: u64) -> Hash {
    Hash::of(&height.to_le_bytes())
}

fn link(height: u64) -> Vec<u8> {
    let mut out = height.to_le_bytes().to_vec();
    out.extend_from_slice(&hash_of(height).0);
    out
}

/// What navchain wrote with redb 2 (store format 1): the same tables and records as today.
fn write_redb2_store(path: &Path, blocks: u64) {
    let db = redb2::Database::create(path).unwrap();
    let txn = db.begin_write().unwrap();
    {
        let mut meta = txn.open_table(META).unwrap();
        let mut put_meta = |key: &str, payload: &[u8]| {
            meta.insert(
                key,
                record::seal("meta", key.as_bytes(), payload).as_slice(),
            )
            .unwrap();
        };
        put_meta("format", &1u32.to_le_bytes());
        put_meta("anchor", &link(0));
        put_meta("tip", &link(blocks));
        put_meta("consensus", b"record");
        let mut block_table = txn.open_table(BLOCKS).unwrap();
        let mut certificate_table = txn.open_table(CERTIFICATES).unwrap();
        let mut snapshot_table = txn.open_table(SNAPSHOTS).unwrap();
        for height in 1..=blocks {
            let key = height.to_be_bytes();
            let mut payload = hash_of(height).0.to_vec();
            payload.extend_from_slice(&hash_of(height - 1).0);
            payload.extend_from_slice(format!("block {height}").as_bytes());
            block_table
                .insert(height, record::seal("blocks", &key, &payload).as_slice())
                .unwrap();
            certificate_table
                .insert(
                    height,
                    record::seal("certificates", &key, b"certificate").as_slice(),
                )
                .unwrap();
            snapshot_table
                .insert(height, record::seal("snapshots", &key, b"state").as_slice())
                .unwrap();
        }
    }
    txn.commit().unwrap();
}

#[test]
fn a_redb2_store_is_refused_then_migrated_with_the_original_kept() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r0.redb");
    write_redb2_store(&path, 6);
    let original_bytes = std::fs::read(&path).unwrap();
    for opened in [Store::open(&path), Store::open_read_only(&path)] {
        let error = opened.unwrap_err();
        assert!(
            matches!(error, StoreError::OldFormat { version: 2, .. }),
            "{error}"
        );
        assert!(error.to_string().contains("migrates it"), "{error}");
    }
    assert_eq!(
        std::fs::read(&path).unwrap(),
        original_bytes,
        "refusing changed it"
    );

    let migration = migrate_from_redb2(&path).unwrap();
    assert_eq!(migration.tip_height, 6);
    assert_eq!(migration.original, dir.path().join("r0.redb.redb2"));
    assert_eq!(std::fs::read(&migration.original).unwrap(), original_bytes);
    let store = Store::open(&path).unwrap();
    assert_eq!(
        store.tip(),
        Link {
            height: 6,
            hash: hash_of(6)
        }
    );
    assert_eq!(store.block(4).unwrap().unwrap().bytes, b"block 4");
    assert_eq!(store.consensus().unwrap().unwrap(), b"record");
    assert!(!dir.path().join("r0.redb.migrating").exists());
    drop(store);
    // A second migration would overwrite the kept original: refused, nothing moved.
    let again = migrate_from_redb2(&path).unwrap_err();
    assert!(again.to_string().contains("already exists"), "{again}");
    assert_eq!(Store::open(&path).unwrap().tip().height, 6);
}

#[test]
fn a_migration_that_fails_leaves_the_original_in_place() {
    // Proves that a redb 2 file whose records do not verify is not migrated: the original stays
    // where it was, no copy is left, and the error names the step.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r0.redb");
    write_redb2_store(&path, 3);
    {
        let db = redb2::Database::open(&path).unwrap();
        let txn = db.begin_write().unwrap();
        txn.open_table(BLOCKS)
            .unwrap()
            .insert(2u64, b"not a record".as_slice())
            .unwrap();
        txn.commit().unwrap();
    }
    let before = std::fs::read(&path).unwrap();
    let error = migrate_from_redb2(&path).unwrap_err();
    assert!(
        error.to_string().contains("verifying the migrated copy"),
        "{error}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert!(!dir.path().join("r0.redb.migrating").exists());
    assert!(!dir.path().join("r0.redb.redb2").exists());
}
