//! A failed write poisons the store handle: nothing is retried blind.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use navchain_core::Hash;
use navchain_store::{Finalized, Link, Store, StoreError};
use redb::backends::InMemoryBackend;
use redb::{BackendError, StorageBackend};

/// An in-memory backend whose writes start failing when the switch is flipped.
#[derive(Debug)]
struct FailingBackend {
    inner: InMemoryBackend,
    fail: Arc<AtomicBool>,
}

impl StorageBackend for FailingBackend {
    fn len(&self) -> Result<u64, BackendError> {
        self.inner.len()
    }
    fn read(&self, offset: u64, out: &mut [u8]) -> Result<(), BackendError> {
        self.inner.read(offset, out)
    }
    fn set_len(&self, len: u64) -> Result<(), BackendError> {
        self.inner.set_len(len)
    }
    fn sync_data(&self) -> Result<(), BackendError> {
        if self.fail.load(Ordering::SeqCst) {
            return Err(io::Error::other("injected sync failure").into());
        }
        self.inner.sync_data()
    }
    fn write(&self, offset: u64, data: &[u8]) -> Result<(), BackendError> {
        if self.fail.load(Ordering::SeqCst) {
            return Err(io::Error::other("injected write failure").into());
        }
        self.inner.write(offset, data)
    }
}

fn finalized(height: u64) -> (Hash, Hash) {
    (
        Hash::of(&height.to_le_bytes()),
        Hash::of(&(height - 1).to_le_bytes()),
    )
}

// After one failed commit every later write is refused as Poisoned, even once the disk recovers.
#[test]
fn failed_write_poisons_the_handle() {
    let fail = Arc::new(AtomicBool::new(false));
    let backend = FailingBackend {
        inner: InMemoryBackend::new(),
        fail: fail.clone(),
    };
    let anchor = Link {
        height: 0,
        hash: Hash::of(&0u64.to_le_bytes()),
    };
    let mut store = Store::create_with_backend(backend, anchor).unwrap();
    let (hash, parent) = finalized(1);
    let one = Finalized {
        height: 1,
        hash,
        parent,
        block: b"block",
        certificate: b"cert",
        state: b"state",
    };
    store.put_finalized(&one).unwrap();
    fail.store(true, Ordering::SeqCst);
    let (hash, parent) = finalized(2);
    let two = Finalized {
        height: 2,
        hash,
        parent,
        ..one
    };
    let error = store.put_finalized(&two).unwrap_err();
    assert!(matches!(error, StoreError::Database { .. }), "{error}");
    assert_eq!(
        store.tip().height,
        1,
        "a failed write must not move the tip"
    );
    fail.store(false, Ordering::SeqCst);
    let again = store.put_finalized(&two).unwrap_err();
    assert!(matches!(again, StoreError::Poisoned { .. }), "{again}");
    assert!(matches!(
        store.put_consensus(b"x"),
        Err(StoreError::Poisoned { .. })
    ));
}
