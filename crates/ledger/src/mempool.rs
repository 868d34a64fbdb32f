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
//!
//! The pool is also indexed by author: after a block, only the authors of its transactions can
//! have stale ones (a nonce moves only when its robot's transaction applies) and only an
//! `Evidence` can be made stale by another's (a slashing), so [`Mempool::remove_stale_after`]
//! looks at those and not at the whole pool.
//!
//! The id and author indexes are hash maps with a fixed, keyless hasher ([`IdHasher`]): no
//! random source, and no order is ever read from them (the order is `by_seq`'s). An id is a
//! blake3 hash, so entries spread evenly unless someone grinds transactions for colliding ids,
//! at the price of a signature per try; each such entry costs its look-ups a probe, and the
//! pool's capacity bounds them.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use navchain_core::{Hash, RobotId};

use crate::block::Block;
use crate::error::{LedgerError, Result};
pub use crate::id_hash::{IdHasher, IdMap, IdSet};
use crate::state::State;
use crate::tx::{SignedTx, TxBody};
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

/// What a ledger app needs of its pool of waiting transactions: the operations of
/// [`Mempool`], with its meaning (arrival order, capacity, duplicates, removal of the included
/// and the stale). A real node's pool is a [`Mempool`]; the simulated network gives each of its
/// engines a view of one pool shared by the committee (navchain-simnet's `SharedPool`), which
/// must answer exactly as a [`Mempool`] of its own would.
pub trait TxPool {
    /// Transactions waiting.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Whether the transaction of id `id` waits here.
    fn contains(&self, id: &Hash) -> bool;
    /// Adds a transaction at the end of the arrival order; refuses a duplicate (same id,
    /// `DuplicateTx`) and a full pool (`MempoolFull`), checked in that order.
    fn insert(&mut self, pooled: Pooled) -> Result<Hash>;
    /// [`TxPool::insert`] of a transaction `admit` accepts: a duplicate is refused first,
    /// before `admit` runs, then `admit`'s refusal, then a full pool. What `contains`, `admit`
    /// and `insert` in a row do; a shared pool answers it under one lock.
    fn insert_admitted(
        &mut self,
        pooled: Pooled,
        admit: &mut dyn FnMut(&Pooled) -> Result<()>,
    ) -> Result<Hash> {
        if self.contains(&pooled.id) {
            return Err(LedgerError::DuplicateTx { id: pooled.id });
        }
        admit(&pooled)?;
        self.insert(pooled)
    }
    /// Copies of the oldest `max` transactions, oldest first; the pool keeps them.
    fn take(&self, max: usize) -> Vec<Verified<SignedTx>>;
    /// Removes every transaction the (finalized) block includes.
    fn remove_included(&mut self, block: &Block);
    /// Removes the transactions that `block`, applied to give `state`, made stale (see
    /// [`Mempool::remove_stale_after`]).
    fn remove_stale_after(&mut self, block: &Block, state: &State);
}

impl TxPool for Mempool {
    fn len(&self) -> usize {
        Mempool::len(self)
    }

    fn contains(&self, id: &Hash) -> bool {
        Mempool::contains(self, id)
    }

    fn insert(&mut self, pooled: Pooled) -> Result<Hash> {
        Mempool::insert(self, pooled)
    }

    fn take(&self, max: usize) -> Vec<Verified<SignedTx>> {
        Mempool::take(self, max)
    }

    fn remove_included(&mut self, block: &Block) {
        Mempool::remove_included(self, block)
    }

    fn remove_stale_after(&mut self, block: &Block, state: &State) {
        Mempool::remove_stale_after(self, block, state)
    }
}

/// The authors whose nonce `block` moves (every transaction's but an `Evidence`'s), sorted,
/// each once: after the block, only their waiting transactions (and waiting `Evidence`) can
/// have turned stale.
pub fn nonce_authors(block: &Block) -> Vec<RobotId> {
    let mut authors: Vec<RobotId> = block
        .txs
        .iter()
        .filter(|stx| !matches!(stx.tx.body, TxBody::Evidence(_)))
        .map(|stx| stx.tx.author())
        .collect();
    authors.sort_unstable();
    authors.dedup();
    authors
}

/// A bounded transaction pool.
#[derive(Clone, Debug, Default)]
pub struct Mempool {
    capacity: usize,
    next_seq: u64,
    by_seq: BTreeMap<u64, (Hash, Arc<Verified<SignedTx>>)>,
    by_id: IdMap<Hash, u64>,
    /// Each author's waiting transactions (`Evidence` excepted) as (nonce, sequence number),
    /// so those a block made stale are a prefix: the nonces below the author's next.
    by_author: IdMap<RobotId, BTreeSet<(u64, u64)>>,
    /// Sequence numbers of the waiting `Evidence` transactions.
    evidence: BTreeSet<u64>,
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
        match &tx.tx.body {
            TxBody::Evidence(_) => {
                self.evidence.insert(seq);
            }
            _ => {
                self.by_author
                    .entry(tx.tx.author())
                    .or_default()
                    .insert((tx.tx.nonce, seq));
            }
        }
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
            Some(seq) => self.remove_seq(seq),
            None => false,
        }
    }

    /// Removes the entry of sequence number `seq` from the list and the author index (the
    /// caller removes it from `by_id`).
    fn remove_seq(&mut self, seq: u64) -> bool {
        let Some((_, tx)) = self.by_seq.remove(&seq) else {
            return false;
        };
        match &tx.tx.body {
            TxBody::Evidence(_) => {
                self.evidence.remove(&seq);
            }
            _ => {
                let author = tx.tx.author();
                if let Some(seqs) = self.by_author.get_mut(&author) {
                    seqs.remove(&(tx.tx.nonce, seq));
                    if seqs.is_empty() {
                        self.by_author.remove(&author);
                    }
                }
            }
        }
        true
    }

    /// Removes every transaction the (finalized) block includes.
    pub fn remove_included(&mut self, block: &Block) {
        for id in block.txs.ids() {
            self.remove(id);
        }
    }

    /// Removes transactions that can never apply any more (`State::is_spent`: their nonce is
    /// used, or their offence slashed), looking at every one.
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

    /// [`Mempool::remove_stale`] after `block` was applied to give `state`, for a pool that held
    /// no stale transaction before the block (every insert was admitted against the state of
    /// its time): only the block's authors and the waiting `Evidence` can have turned stale, so
    /// only those are looked at. Work: the stale transactions of the block's authors (a prefix
    /// of each one's by nonce: `State::is_spent` is "nonce below the author's next") and the
    /// waiting `Evidence`, not the whole pool nor every waiting transaction of those authors.
    pub fn remove_stale_after(&mut self, block: &Block, state: &State) {
        let mut stale: Vec<u64> = Vec::new();
        for author in nonce_authors(block) {
            let next = state.next_nonce(author);
            if let Some(waiting) = self.by_author.get(&author) {
                stale.extend(waiting.range(..(next, 0)).map(|&(_, seq)| seq));
            }
        }
        for seq in &self.evidence {
            if let Some((_, tx)) = self.by_seq.get(seq)
                && state.is_spent(tx)
            {
                stale.push(*seq);
            }
        }
        for seq in stale {
            if let Some((id, _)) = self.by_seq.get(&seq) {
                let id = *id;
                self.by_id.remove(&id);
            }
            self.remove_seq(seq);
        }
    }
}
