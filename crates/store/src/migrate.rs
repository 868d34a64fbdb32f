//! Migrating a store written by redb 2 (navchain before 2026-12-15) to redb 5.
//!
//! redb 3 dropped redb 2's file format (v2); redb 2.6 can upgrade a file to the v3 format that
//! redb 3 and later read. The migration works on a copy, so the original is never at risk:
//!
//! 1. copy `<store>` to `<store>.migrating` (a stale one from an interrupted migration is
//!    replaced);
//! 2. upgrade the copy in place with redb 2.6 (`Database::upgrade`);
//! 3. open the copy with this build (redb 5) and verify all of it as [`Store::open`] does;
//! 4. rename `<store>` to `<store>.redb2` (the original, kept) and the copy to `<store>`.
//!
//! Our records are our own bytes in tables of `u64`/`&str` keys and `&[u8]` values, whose
//! encoding redb did not change, so the records and their checksums carry over as they are.

use std::path::{Path, PathBuf};

use crate::error::StoreError;
use crate::store::Store;

/// What a migration did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Migration {
    /// Where the original redb 2 file is kept.
    pub original: PathBuf,
    /// The tip of the migrated store.
    pub tip_height: u64,
}

fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    PathBuf::from(name)
}

/// Migrates the redb 2 store at `path` to redb 5 (see the module docs). Fails, leaving the
/// original where it was, when `<store>.redb2` already exists or any step fails.
pub fn migrate_from_redb2(path: &Path) -> Result<Migration, StoreError> {
    let fail = |action: &'static str| {
        let path = path.to_path_buf();
        move |message: String| StoreError::Migration {
            path: path.clone(),
            action,
            message,
        }
    };
    let original = with_suffix(path, ".redb2");
    if original.exists() {
        return Err(fail("keeping the original")(format!(
            "{} already exists; move it away first",
            original.display()
        )));
    }
    let copy = with_suffix(path, ".migrating");
    let _ = std::fs::remove_file(&copy);
    std::fs::copy(path, &copy).map_err(|e| fail("copying the store")(e.to_string()))?;
    {
        let mut db = redb2::Database::open(&copy)
            .map_err(|e| fail("opening the copy with redb 2")(e.to_string()))?;
        db.upgrade()
            .map_err(|e| fail("upgrading the copy to file format v3")(e.to_string()))?;
    }
    let tip_height = match Store::open(&copy) {
        Ok(store) => store.tip().height,
        Err(e) => {
            let _ = std::fs::remove_file(&copy);
            return Err(fail("verifying the migrated copy")(e.to_string()));
        }
    };
    std::fs::rename(path, &original).map_err(|e| fail("keeping the original")(e.to_string()))?;
    if let Err(e) = std::fs::rename(&copy, path) {
        // Put the original back so that the store is where it was.
        let _ = std::fs::rename(&original, path);
        return Err(fail("moving the migrated copy in place")(e.to_string()));
    }
    if let Some(dir) = path.parent()
        && let Ok(dir) = std::fs::File::open(if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        })
    {
        let _ = dir.sync_all();
    }
    Ok(Migration {
        original,
        tip_height,
    })
}
