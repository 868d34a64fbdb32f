//! A bounded, deduplicating pool of transactions waiting for a block.
//!
//! Transactions are kept in arrival order (a sequence number, so the order is the same on
//! every replay of the same inputs; no hash-map order). `take(max)` copies the oldest `max`
//! without removing them: a proposed block may fail to finalize, so transactions leave only
//! when a finalized block includes them ([`Mempool::remove_included`]) or when the state makes
//! them stale ([`Mempool::remove_stale`]). The pool holds only verified transactions
//! (`crypto::Verified`); hosts call `State::check_tx` before `insert`, and the pool itself
//! checks only capacity and duplicates.
//!
//! Each transaction is held with its id and behind an `Arc`: a host that hands one transaction
//! to many pools (the simulated network's committee of engines) computes the id once and shares
//! one copy ([`Mempool::insert_shared`]); a finalized block's ids are computed once for all its
//! clones (`Txs::ids`), so clearing it from a pool hashes nothing.

use std::collections::BTreeMap;
use std::sync::Arc;

use navchain_core::Hash;

use crate::block::Block;
use crate::error::{LedgerError, Result};
use crate::state::State;
use crate::tx::SignedTx;
use crate::verify::Verified;

/// A verified transaction with its id, shared: every pool and message that holds it holds one
/// copy (the simulated network hands one transaction to a whole committee).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pooled {
    pub id: Hash,
    pub tx: Arc<Verified<SignedTx>>,
}

impl Pooled {
    /// Computes the id once.
    pub fn new(tx: Verified<SignedTx>) -> Pooled {
        Pooled {
            id: tx.id(),
            tx: Arc::new(tx),
        }
    }
}

/// A bounded transaction pool.
#[derive(Clone, Debug, Default)]
pub struct Mempool {
    capacity: usize,
    next_seq: u64,
    by_seq: BTreeMap<u64, (Hash, Arc<Verified<SignedTx>>)>,
    by_id: BTreeMap<Hash, u64>,
}

impl Mempool {
    /// An empty pool holding at most `capacity` transactions (config `mempool_capacity`).
    pub fn new(capacity: usize) -> Mempool {
        Mempool {
            capacity,
            ..Mempool::default()
        }
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    pub fn len(&self) -> usize {
        self.by_seq.len()
    }

    pub fn is_empty(&self) -> bool {
        self.by_seq.is_empty()
    }

    pub fn contains(&self, id: &Hash) -> bool {
        self.by_id.contains_key(id)
    }

    /// Adds a transaction; refuses a duplicate (same id) and a full pool.
    pub fn insert(&mut self, pooled: Pooled) -> Result<Hash> {
        let Pooled { id, tx } = pooled;
        debug_assert_eq!(id, tx.id(), "the id handed in is the transaction's");
        if self.by_id.contains_key(&id) {
            return Err(LedgerError::DuplicateTx { id });
        }
        if self.by_seq.len() >= self.capacity {
            return Err(LedgerError::MempoolFull {
                capacity: self.capacity,
            });
        }
        let seq = self.next_seq;
        self.next_seq = self.next_seq.saturating_add(1);
        self.by_seq.insert(seq, (id, tx));
        self.by_id.insert(id, seq);
        Ok(id)
    }

    /// Copies of the oldest `max` transactions, oldest first; the pool keeps them.
    pub fn take(&self, max: usize) -> Vec<Verified<SignedTx>> {
        self.by_seq
            .values()
            .take(max)
            .map(|(_, tx)| Verified::clone(tx))
            .collect()
    }

    /// Every waiting transaction, oldest first, without copying.
    pub fn iter(&self) -> impl Iterator<Item = &SignedTx> {
        self.by_seq.values().map(|(_, tx)| tx.get())
    }

    /// Removes one transaction by id; true when it was there.
    pub fn remove(&mut self, id: &Hash) -> bool {
        match self.by_id.remove(id) {
            Some(seq) => self.by_seq.remove(&seq).is_some(),
            None => false,
        }
    }

    /// Removes every transaction the (finalized) block includes.
    pub fn remove_included(&mut self, block: &Block) {
        for id in block.txs.ids() {
            self.remove(id);
        }
    }

    /// Removes transactions that can never apply any more (`State::is_spent`: their nonce is
    /// used, or their offence slashed).
    pub fn remove_stale(&mut self, state: &State) {
        let stale: Vec<Hash> = self
            .by_seq
            .values()
            .filter(|(_, tx)| state.is_spent(tx))
            .map(|(id, _)| *id)
            .collect();
        for id in stale {
            self.remove(&id);
        }
    }
}
