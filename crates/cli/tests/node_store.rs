//! A node's store as an operator meets it (issue 15): `inspect` never changes a store whose node
//! was killed, a repair is asked for and reported, and a store written by the navchain of redb 2
//! is migrated by its node, which goes on finalizing.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

use node_support::{Team, navchain};
use redb::{ReadableDatabase, ReadableTable};

fn inspect(args: &[&str]) -> Output {
    Command::new(navchain())
        .arg("inspect")
        .args(args)
        .output()
        .unwrap()
}

fn text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

const U64_TABLES: [&str; 3] = ["blocks", "certificates", "snapshots"];

/// Rewrites the redb 5 store at `from` as navchain wrote it with redb 2 at `to`: the same tables
/// and the same record bytes, in redb's file format v2.
fn downgrade_to_redb2(from: &Path, to: &Path) {
    let new = redb::Database::open(from).unwrap();
    let read = new.begin_read().unwrap();
    let old = redb2::Database::create(to).unwrap();
    let write = old.begin_write().unwrap();
    for name in U64_TABLES {
        let source = read
            .open_table(redb::TableDefinition::<u64, &[u8]>::new(name))
            .unwrap();
        let mut target = write
            .open_table(redb2::TableDefinition::<u64, &[u8]>::new(name))
            .unwrap();
        for entry in source.iter().unwrap() {
            let (key, value) = entry.unwrap();
            target.insert(key.value(), value.value()).unwrap();
        }
    }
    let source = read
        .open_table(redb::TableDefinition::<&str, &[u8]>::new("meta"))
        .unwrap();
    let mut target = write
        .open_table(redb2::TableDefinition::<&str, &[u8]>::new("meta"))
        .unwrap();
    for entry in source.iter().unwrap() {
        let (key, value) = entry.unwrap();
        target.insert(key.value(), value.value()).unwrap();
    }
    drop(target);
    write.commit().unwrap();
}

#[test]
fn inspect_leaves_a_killed_store_and_a_redb2_store_is_migrated_by_its_node() {
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 6, Duration::from_secs(60));

    // Node 0 killed mid-run: a read-only inspect refuses to repair and changes nothing.
    team.kill(0);
    let store = team.store(0);
    let before = std::fs::read(&store).unwrap();
    let output = inspect(&["--store", store.to_str().unwrap(), "--quiet"]);
    assert_eq!(output.status.code(), Some(1), "{}", text(&output));
    assert!(text(&output).contains("--repair"), "{}", text(&output));
    assert_eq!(
        std::fs::read(&store).unwrap(),
        before,
        "inspect changed the store"
    );
    // Asked for, the repair is made and reported; the store then verifies read-only.
    let output = inspect(&["--store", store.to_str().unwrap(), "--quiet", "--repair"]);
    assert!(output.status.success(), "{}", text(&output));
    assert!(
        text(&output).contains("was not closed cleanly; repaired"),
        "{}",
        text(&output)
    );
    let output = inspect(&["--store", store.to_str().unwrap(), "--quiet"]);
    assert!(output.status.success(), "{}", text(&output));
    team.start(0);

    // Node 1 stopped cleanly, its store rewritten as the navchain of redb 2 wrote it.
    assert!(team.stop(1));
    let store = team.store(1);
    let height = navchain_store::Store::open_read_only(&store)
        .unwrap()
        .tip()
        .height;
    let old = dir.path().join("old.redb");
    downgrade_to_redb2(&store, &old);
    std::fs::rename(&old, &store).unwrap();
    let output = inspect(&["--store", store.to_str().unwrap(), "--quiet"]);
    assert_eq!(output.status.code(), Some(2), "{}", text(&output));
    assert!(
        text(&output).contains("earlier navchain"),
        "{}",
        text(&output)
    );
    team.start(1);
    team.wait_height(1, height + 3, Duration::from_secs(60));
    let log = std::fs::read_to_string(team.log(1)).unwrap();
    assert!(log.contains("migrating"), "{log}");
    assert!(
        log.contains(&format!("migrated to redb 5 at height {height}")),
        "{log}"
    );
    assert!(store.with_extension("redb.redb2").exists());
    team.stop_all_cleanly();
}

// Issue 15, item 4: four bytes of the store header set to FF (24..28 overflowed a layout check
// and inspect exited 101 with a trace). Every 4-byte window of the first 1 KiB set to FF, in
// turn, makes inspect exit 1 or 2 with one line, or verify the store (bytes redb does not use).
#[test]
fn a_damaged_header_is_one_line_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let clean = dir.path().join("clean.redb");
    let anchor = navchain_store::Link {
        height: 0,
        hash: navchain_core::Hash::of(b"genesis"),
    };
    drop(navchain_store::Store::create(&clean, anchor).unwrap());
    let bytes = std::fs::read(&clean).unwrap();
    let path = dir.path().join("damaged.redb");
    for at in (0..1024.min(bytes.len() - 4)).step_by(4) {
        let mut damaged = bytes.clone();
        damaged[at..at + 4].copy_from_slice(&[0xFF; 4]);
        std::fs::write(&path, &damaged).unwrap();
        let output = inspect(&["--store", path.to_str().unwrap(), "--quiet"]);
        let stderr = String::from_utf8_lossy(&output.stderr).to_string();
        match output.status.code() {
            Some(0) => assert!(stderr.is_empty(), "bytes {at}..: {stderr}"),
            Some(1 | 2) => {
                assert_eq!(stderr.lines().count(), 1, "bytes {at}..: {stderr}");
                assert!(
                    stderr.starts_with("navchain: store "),
                    "bytes {at}..: {stderr}"
                );
                assert!(!stderr.contains("internal error"), "bytes {at}..: {stderr}");
            }
            other => panic!("bytes {at}..{}: exit {other:?}: {stderr}", at + 4),
        }
    }
}

// Issue 15, item 6: a store zero-extended past its length was reported corrupt (exit 1) on the
// first open, which repaired it in passing, so an operator could delete a good store. Now
// inspect verifies it every time, and leaves it as it is.
#[test]
fn a_zero_extended_store_verifies_every_time() {
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 4, Duration::from_secs(60));
    team.stop_all_cleanly();
    let store = team.store(0);
    let len = std::fs::metadata(&store).unwrap().len();
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(&store)
        .unwrap();
    file.set_len(len * 2).unwrap();
    drop(file);
    let before = std::fs::read(&store).unwrap();
    for _ in 0..2 {
        let output = inspect(&["--store", store.to_str().unwrap(), "--quiet"]);
        assert!(output.status.success(), "{}", text(&output));
        assert!(
            text(&output).contains("checksums and links verified"),
            "{}",
            text(&output)
        );
    }
    assert_eq!(
        std::fs::read(&store).unwrap(),
        before,
        "inspect changed the store"
    );
}
