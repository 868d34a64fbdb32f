//! Store behaviour on real files: roundtrip, reopen, corruption and truncation.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use navchain_core::Hash;
use navchain_store::{Finalized, Link, SNAPSHOTS_RETAINED, Store, StoreError};

fn hash_of(height: u64) -> Hash {
    Hash::of(&height.to_le_bytes())
}

fn anchor() -> Link {
    Link {
        height: 0,
        hash: hash_of(0),
    }
}

fn block_bytes(height: u64) -> Vec<u8> {
    format!("NAVCHAIN-TEST-BLOCK-{height:06}-")
        .repeat(8)
        .into_bytes()
}

fn put(store: &mut Store, height: u64) {
    let block = block_bytes(height);
    let certificate = format!("cert-{height}").into_bytes();
    let state = format!("state-{height}").into_bytes();
    store
        .put_finalized(&Finalized {
            height,
            hash: hash_of(height),
            parent: hash_of(height - 1),
            block: &block,
            certificate: &certificate,
            state: &state,
        })
        .unwrap();
}

fn store_with(path: &Path, blocks: u64) {
    let mut store = Store::create(path, anchor()).unwrap();
    for height in 1..=blocks {
        put(&mut store, height);
    }
}

// Every block, certificate and retained snapshot written comes back byte for byte.
#[test]
fn roundtrip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    let mut store = Store::create(&path, anchor()).unwrap();
    for height in 1..=20 {
        put(&mut store, height);
    }
    assert_eq!(
        store.tip(),
        Link {
            height: 20,
            hash: hash_of(20)
        }
    );
    for height in 1..=20 {
        let block = store.block(height).unwrap().unwrap();
        assert_eq!(block.bytes, block_bytes(height));
        assert_eq!(block.hash, hash_of(height));
        assert_eq!(block.parent, hash_of(height - 1));
        assert_eq!(
            store.certificate(height).unwrap().unwrap(),
            format!("cert-{height}").into_bytes()
        );
    }
    assert_eq!(store.block(21).unwrap(), None);
    // Only the newest snapshots are retained.
    assert_eq!(store.snapshot(20).unwrap().unwrap(), b"state-20".to_vec());
    assert_eq!(store.snapshot(20 - SNAPSHOTS_RETAINED).unwrap(), None);
    let report = store.verify().unwrap();
    assert_eq!(
        (report.blocks, report.certificates, report.snapshots),
        (20, 20, SNAPSHOTS_RETAINED)
    );
}

// A reopened store has the same tip and accepts the next block.
#[test]
fn reopen_resumes_at_tip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    store_with(&path, 5);
    let mut store = Store::open(&path).unwrap();
    assert_eq!(
        store.tip(),
        Link {
            height: 5,
            hash: hash_of(5)
        }
    );
    assert_eq!(store.anchor(), anchor());
    put(&mut store, 6);
    drop(store);
    let store = Store::open_or_create(&path, anchor()).unwrap();
    assert_eq!(store.tip().height, 6);
}

// A block that does not extend the tip, or names the wrong parent, is refused and nothing moves.
#[test]
fn non_extending_blocks_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    let mut store = Store::create(&path, anchor()).unwrap();
    put(&mut store, 1);
    let gap = store.put_finalized(&Finalized {
        height: 3,
        hash: hash_of(3),
        parent: hash_of(2),
        block: b"b",
        certificate: b"c",
        state: b"s",
    });
    assert!(matches!(
        gap,
        Err(StoreError::HeightNotNext {
            height: 3,
            tip_height: 1,
            ..
        })
    ));
    let fork = store.put_finalized(&Finalized {
        height: 2,
        hash: hash_of(2),
        parent: Hash([9; 32]),
        block: b"b",
        certificate: b"c",
        state: b"s",
    });
    assert!(matches!(
        fork,
        Err(StoreError::ParentMismatch { height: 2, .. })
    ));
    // Refusals are input errors, not write failures: the handle still works.
    put(&mut store, 2);
    assert_eq!(store.tip().height, 2);
}

// create never initialises over an existing file, and open_or_create refuses another chain.
#[test]
fn never_overwrites_existing_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    store_with(&path, 2);
    assert!(matches!(
        Store::create(&path, anchor()),
        Err(StoreError::AlreadyExists { .. })
    ));
    let other = Link {
        height: 0,
        hash: Hash([1; 32]),
    };
    let error = Store::open_or_create(&path, other).unwrap_err();
    assert!(
        matches!(error, StoreError::AnchorMismatch { .. }),
        "{error}"
    );
    assert_eq!(Store::open(&path).unwrap().tip().height, 2);
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack
        .windows(needle.len())
        .position(|window| window == needle)
}

// One flipped byte inside a stored block makes open fail with the table and key, every time.
#[test]
fn corrupt_byte_is_reported_and_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    store_with(&path, 10);
    // redb copies pages on write, so stale copies of the record may exist: flip every copy.
    let mut bytes = std::fs::read(&path).unwrap();
    let at = find(&bytes, b"NAVCHAIN-TEST-BLOCK-000007-").expect("block 7 is in the file");
    let needle = b"NAVCHAIN-TEST-BLOCK-000007-";
    let hits: Vec<usize> = (0..bytes.len() - needle.len())
        .filter(|&i| &bytes[i..i + needle.len()] == needle)
        .collect();
    for i in hits {
        bytes[i + 3] ^= 0x20;
    }
    std::fs::write(&path, &bytes).unwrap();
    for _ in 0..2 {
        // Twice, and read-only too: the failed open left the corruption in place rather than
        // "fixing" it. redb's page checksums catch the flip before our record checksum does.
        for error in [
            Store::open(&path).unwrap_err(),
            Store::open_read_only(&path).unwrap_err(),
        ] {
            let message = error.to_string();
            assert!(
                matches!(
                    &error,
                    StoreError::Corrupt {
                        table: "redb" | "blocks",
                        ..
                    }
                ),
                "expected a corruption error, got {message}"
            );
            assert!(message.contains(path.to_str().unwrap()), "{message}");
        }
    }
    let after = std::fs::read(&path).unwrap();
    assert_eq!(
        after[at + 3],
        bytes[at + 3],
        "the corrupt byte was rewritten"
    );
}

// A truncated file is refused with an error, and an emptied one is never re-initialised.
#[test]
fn truncated_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    store_with(&path, 10);
    let len = std::fs::metadata(&path).unwrap().len();
    let file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    file.set_len(len / 2).unwrap();
    drop(file);
    for error in [
        Store::open(&path).unwrap_err(),
        Store::open_read_only(&path).unwrap_err(),
    ] {
        assert!(
            matches!(&error, StoreError::Corrupt { table: "redb", .. }),
            "{error}"
        );
        assert!(error.to_string().contains("truncated"), "{error}");
        assert!(
            error.to_string().contains(path.to_str().unwrap()),
            "{error}"
        );
    }
    // Truncation inside the header itself is reported too.
    let file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    file.set_len(20).unwrap();
    drop(file);
    for opened in [Store::open(&path), Store::open_read_only(&path)] {
        let error = opened.unwrap_err();
        assert!(
            matches!(&error, StoreError::Corrupt { table: "redb", .. })
                && error.to_string().contains("truncated"),
            "{error}"
        );
    }

    let file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    file.set_len(0).unwrap();
    drop(file);
    assert!(matches!(
        Store::open(&path),
        Err(StoreError::EmptyFile { .. })
    ));
    assert!(matches!(
        Store::open_or_create(&path, anchor()),
        Err(StoreError::EmptyFile { .. })
    ));
    assert_eq!(std::fs::metadata(&path).unwrap().len(), 0);
}

// A missing file is reported as missing by open.
#[test]
fn open_missing_file_is_not_found() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.redb");
    assert!(matches!(
        Store::open(&path),
        Err(StoreError::NotFound { .. })
    ));
}

// The consensus record survives a reopen and is checksummed like every other record.
#[test]
fn consensus_record_roundtrips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    let mut store = Store::create(&path, anchor()).unwrap();
    assert_eq!(store.consensus().unwrap(), None);
    store.put_consensus(b"last vote: height 1 round 0").unwrap();
    drop(store);
    let store = Store::open(&path).unwrap();
    assert_eq!(
        store.consensus().unwrap().unwrap(),
        b"last vote: height 1 round 0".to_vec()
    );
}

// A path that is a directory is named as such (not "shorter than a redb header").
#[test]
fn a_directory_is_not_a_store() {
    let dir = tempfile::tempdir().unwrap();
    for opened in [Store::open(dir.path()), Store::open_read_only(dir.path())] {
        let error = opened.unwrap_err();
        assert!(matches!(error, StoreError::NotAFile { .. }), "{error}");
        assert!(error.to_string().contains("is a directory"), "{error}");
    }
}

// A read-only open changes no byte: a store whose writer was killed is refused as needing a
// repair (left as it is), one that a writer has open is read, and a write through it is
// refused. Opening for writing after the crash repairs the file and says so.
#[test]
fn read_only_opens_change_nothing_and_repairs_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    store_with(&path, 6);
    assert!(!Store::open(&path).unwrap().repaired(), "a clean store");
    // A writer "killed": the file as it is on disk while a writer has it open (what a kill -9
    // leaves), copied aside so that no lock is held on it.
    let writer = Store::open(&path).unwrap();
    let crashed = dir.path().join("crashed.redb");
    std::fs::copy(&path, &crashed).unwrap();
    drop(writer);
    let path = crashed;
    let before = std::fs::read(&path).unwrap();
    let refused = Store::open_read_only(&path).unwrap_err();
    assert!(
        matches!(refused, StoreError::NeedsRepair { .. }),
        "{refused}"
    );
    assert!(refused.to_string().contains("--repair"), "{refused}");
    assert_eq!(
        std::fs::read(&path).unwrap(),
        before,
        "read-only changed the file"
    );
    // Opening for writing repairs it, and says so; then readers follow the writer.
    let mut writer = Store::open(&path).unwrap();
    assert!(writer.repaired(), "the killed writer's file was repaired");
    put(&mut writer, 7);
    let mut reader = Store::open_read_only(&path).unwrap();
    assert_eq!(reader.tip().height, 7);
    assert_eq!(reader.block(3).unwrap().unwrap().bytes, block_bytes(3));
    let refused = reader.put_consensus(b"x").unwrap_err();
    assert!(matches!(refused, StoreError::ReadOnly { .. }), "{refused}");
    // And a second writer is refused while the first one runs.
    let second = Store::open(&path).unwrap_err();
    assert!(matches!(second, StoreError::InUse { .. }), "{second}");
}

// A store zero-extended past its end opens as it was, every time, and is not reported
// corrupt.
#[test]
fn a_zero_extended_store_opens_whole() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chain.redb");
    store_with(&path, 5);
    let len = std::fs::metadata(&path).unwrap().len();
    let file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    file.set_len(len * 3).unwrap();
    drop(file);
    assert_eq!(Store::open_read_only(&path).unwrap().tip().height, 5);
    for _ in 0..2 {
        let store = Store::open(&path).unwrap();
        assert_eq!(store.tip().height, 5);
        assert_eq!(store.block(5).unwrap().unwrap().bytes, block_bytes(5));
    }
}
