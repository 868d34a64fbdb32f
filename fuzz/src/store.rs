//! `Store::open` and `Store::open_read_only` on arbitrary file bytes.
//!
//! Asserted: opening returns `Ok` or `Err` and never panics, and neither does reading every
//! record of a store that opened; a store that opens read-only has the tip a writer then
//! finds; and the verdict holds on a second open: a store a writer opened (and perhaps
//! repaired) opens again at the same tip, and one that was refused is refused again (an open
//! that changes the file in passing must not change what the next open says).

use std::path::PathBuf;

use navchain_store::{Link, Store};

/// The file this process fuzzes (one per process, so parallel jobs do not share it).
fn scratch() -> PathBuf {
    std::env::temp_dir().join(format!("navchain-fuzz-store-{}.redb", std::process::id()))
}

/// Reads everything a tool reads from an open store: every block, certificate and snapshot
/// from the anchor to the tip (bounded), the consensus record, and the full verification.
fn read_all(store: &Store) -> Link {
    let (anchor, tip) = (store.anchor(), store.tip());
    let last = tip.height.min(anchor.height.saturating_add(64));
    for height in anchor.height..=last {
        let _ = store.block(height);
        let _ = store.certificate(height);
        let _ = store.snapshot(height);
    }
    let _ = store.consensus();
    let _ = store.verify();
    tip
}

fn open(path: &std::path::Path) -> Result<Link, String> {
    Store::open(path)
        .map(|store| read_all(&store))
        .map_err(|e| e.to_string())
}

fn open_read_only(path: &std::path::Path) -> Option<Link> {
    Store::open_read_only(path)
        .ok()
        .map(|store| read_all(&store))
}

pub fn run(data: &[u8]) {
    let path = scratch();
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let read_only = open_read_only(&path);
    let first = open(&path);
    if let (Some(read_only), Ok(first)) = (read_only, &first) {
        assert_eq!(
            read_only, *first,
            "read-only and writer opens found different tips"
        );
    }
    let second = open(&path);
    assert_eq!(
        first.as_ref().ok(),
        second.as_ref().ok(),
        "two opens of one file disagree: {first:?} then {second:?}"
    );
    let _ = std::fs::remove_file(&path);
}
