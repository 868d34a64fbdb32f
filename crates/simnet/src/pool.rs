//! One pool of waiting transactions for the whole simulated committee, and each engine's view
//! of it.
//!
//! Every honest member of a simulated committee receives every follower transaction, each at its
//! own tick. With a `Mempool` per engine, each of the 100 engines of the `large` scenario
//! hashed, inserted, indexed and removed each of its 480,040 transactions in its own two B-trees
//! and hash maps: 48 million pool operations, most of the run (docs/benchmarks/sim.md).
//!
//! Here the transactions live once, in the [`SharedPool`]'s store, each in a numbered slot with
//! its id, author and how many views hold it; the store indexes them by id and by author. A
//! [`PoolView`] is what one engine's mempool holds: which slots arrived at it, in its own
//! arrival order (a list of slot and arrival number, read through a per-slot stamp, so a slot
//! removed is a stamp cleared and its list entry is skipped until the list is compacted).
//! Per engine, a transaction costs a few integer writes; the store's hash look-ups happen once
//! per transaction (the last id looked up is kept: one event hands a transaction to many
//! members in a row) and once per block (its ids resolved to slots once, for every view).
//!
//! Each view answers exactly as a `Mempool` of its own would (`TxPool`): the same capacity,
//! `DuplicateTx` and `MempoolFull` refusals, arrival order, and removal of the included and the
//! stale; `a_view_answers_as_a_mempool` (crates/simnet/tests/pool.rs) drives both with the same
//! operations. A slot leaves the store when no view holds it any more, and is reused.
//!
//! Only the simulated network shares a pool: a real node keeps its own `Mempool`. The store is
//! behind a mutex, as the shared verdicts are, so that an app holding a view stays `Send`; the
//! simnet calls it from one thread, so the lock is never contended.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use navchain_core::{Hash, RobotId};
use navchain_ledger::block::Block;
use navchain_ledger::error::{LedgerError, Result};
use navchain_ledger::mempool::{IdMap, Pooled, TxPool, nonce_authors};
use navchain_ledger::state::State;
use navchain_ledger::tx::{SignedTx, TxBody};
use navchain_ledger::verify::Verified;

/// A slot of the store.
type Slot = u32;

#[derive(Debug)]
struct Entry {
    id: Hash,
    tx: Arc<Verified<SignedTx>>,
    /// `None` for an `Evidence` (made stale by a slashing, not by its author's nonce).
    author: Option<RobotId>,
}

/// What every view touches of a slot, kept apart from the entries in one dense list.
#[derive(Debug, Clone, Copy, Default)]
struct Meta {
    /// Bumped each time the slot takes or loses an entry (see [`Resolved::slots`]).
    generation: u32,
    /// Views that hold the slot's entry; the entry leaves the store at 0.
    holders: u32,
}

/// A block's ids resolved to slots, once for every view that clears it.
#[derive(Debug)]
struct Resolved {
    header: Hash,
    /// Per transaction of the block: its id, and its slot and the slot's generation when it was
    /// in the store at resolution (a slot freed and reused since has another generation).
    slots: Vec<(Hash, Option<(Slot, u32)>)>,
    /// The block's non-`Evidence` authors, sorted, each once.
    authors: Vec<RobotId>,
}

#[derive(Debug, Default)]
struct Store {
    entries: Vec<Option<Entry>>,
    /// Per slot.
    meta: Vec<Meta>,
    /// Free slots, lowest first: new transactions take neighbouring slots, so the per-view
    /// stamps of consecutive arrivals share cache lines (a last-freed-first list scattered them).
    free: BinaryHeap<Reverse<Slot>>,
    by_id: IdMap<Hash, Slot>,
    /// Slots of each author's entries (`Evidence` excepted), in no particular order.
    by_author: IdMap<RobotId, Vec<Slot>>,
    /// Slots of the `Evidence` entries.
    evidence: Vec<Slot>,
    /// The last id looked up, and its slot.
    last: Option<(Hash, Option<Slot>)>,
    /// The last block resolved.
    block: Option<Arc<Resolved>>,
    /// The store's stale entries after the last block cleared, found once for every view.
    stale: Option<Stale>,
    /// Slots (with their generations) that took an entry since `stale` was found.
    recent: Vec<(Slot, u32)>,
}

/// The entries a block made stale, as found in the store when the first view cleared it. The
/// state after a block is the same for every view (the verdicts are shared by block hash, and
/// execution is deterministic), so whether an entry is stale depends only on the entry and the
/// block; an entry that arrived later is in [`Store::recent`] and is looked at by itself.
#[derive(Debug)]
struct Stale {
    header: Hash,
    slots: Vec<(Slot, u32)>,
}

impl Store {
    fn slot_of(&mut self, id: &Hash) -> Option<Slot> {
        if let Some((last, slot)) = &self.last
            && last == id
        {
            return *slot;
        }
        let slot = self.by_id.get(id).copied();
        self.last = Some((*id, slot));
        slot
    }

    fn entry(&self, slot: Slot) -> Option<&Entry> {
        self.entries.get(slot as usize).and_then(Option::as_ref)
    }

    /// The slot of `pooled` with one more holder: its existing one (`held`, from
    /// [`Store::slot_of`]), or a new entry.
    fn hold(&mut self, pooled: Pooled, held: Option<Slot>) -> Slot {
        if let Some(slot) = held
            && let Some(meta) = self.meta.get_mut(slot as usize)
        {
            meta.holders = meta.holders.saturating_add(1);
            return slot;
        }
        let Pooled { id, tx } = pooled;
        let author = match &tx.tx.body {
            TxBody::Evidence(_) => None,
            _ => Some(tx.tx.author()),
        };
        let entry = Entry { id, tx, author };
        let slot = match self.free.pop() {
            Some(Reverse(slot)) => slot,
            None => {
                let slot = Slot::try_from(self.entries.len()).unwrap_or(Slot::MAX);
                self.entries.push(None);
                self.meta.push(Meta::default());
                slot
            }
        };
        if let Some(place) = self.entries.get_mut(slot as usize) {
            *place = Some(entry);
        }
        if let Some(meta) = self.meta.get_mut(slot as usize) {
            meta.generation = meta.generation.wrapping_add(1);
            meta.holders = 1;
        }
        match author {
            Some(author) => self.by_author.entry(author).or_default().push(slot),
            None => self.evidence.push(slot),
        }
        if self.stale.is_some() {
            self.recent.push((slot, self.generation(slot)));
        }
        self.by_id.insert(id, slot);
        self.last = Some((id, Some(slot)));
        slot
    }

    /// One holder fewer for `slot`; the entry leaves the store at none.
    fn release(&mut self, slot: Slot) {
        let Some(meta) = self.meta.get_mut(slot as usize) else {
            return;
        };
        if meta.holders > 1 {
            meta.holders -= 1;
            return;
        }
        meta.holders = 0;
        // A resolution made before no longer points here (the id may come back in another slot).
        meta.generation = meta.generation.wrapping_add(1);
        let Some(entry) = self.entries.get_mut(slot as usize).and_then(Option::take) else {
            return;
        };
        self.by_id.remove(&entry.id);
        if self.last.as_ref().is_some_and(|(id, _)| *id == entry.id) {
            self.last = None;
        }
        let list = match entry.author {
            Some(author) => self.by_author.get_mut(&author),
            None => Some(&mut self.evidence),
        };
        if let Some(list) = list
            && let Some(at) = list.iter().position(|s| *s == slot)
        {
            list.swap_remove(at);
        }
        if let Some(author) = entry.author
            && self.by_author.get(&author).is_some_and(Vec::is_empty)
        {
            self.by_author.remove(&author);
        }
        self.free.push(Reverse(slot));
    }

    /// `block`'s ids resolved to slots (kept for the next view that clears the same block).
    fn resolve(&mut self, block: &Block) -> Arc<Resolved> {
        let header = block.header.hash();
        if let Some(resolved) = &self.block
            && resolved.header == header
        {
            return Arc::clone(resolved);
        }
        let slots = block
            .txs
            .ids()
            .iter()
            .map(|id| {
                let slot = self.by_id.get(id).copied();
                (*id, slot.map(|s| (s, self.generation(s))))
            })
            .collect();
        let authors = nonce_authors(block);
        let resolved = Arc::new(Resolved {
            header,
            slots,
            authors,
        });
        self.block = Some(Arc::clone(&resolved));
        resolved
    }

    /// The entries of the store that `resolved`'s block made stale under `state` (the state after
    /// it), each with its slot's generation: those found when the first view cleared the block,
    /// then those that arrived since. Only the block's authors' entries and the `Evidence`
    /// can be stale (a nonce moves only when its robot's transaction applies; only a slashing
    /// makes an `Evidence` stale).
    fn stale_after(&mut self, resolved: &Resolved, state: &State) -> Vec<(Slot, u32)> {
        let is_stale =
            |store: &Store, slot: Slot| store.entry(slot).is_some_and(|e| state.is_spent(&e.tx));
        if self
            .stale
            .as_ref()
            .is_none_or(|stale| stale.header != resolved.header)
        {
            let slots = resolved
                .authors
                .iter()
                .filter_map(|author| self.by_author.get(author))
                .flatten()
                .chain(&self.evidence)
                .copied()
                .filter(|slot| is_stale(self, *slot))
                .map(|slot| (slot, self.generation(slot)))
                .collect();
            self.stale = Some(Stale {
                header: resolved.header,
                slots,
            });
            self.recent.clear();
        }
        let mut found: Vec<(Slot, u32)> = self
            .stale
            .as_ref()
            .map(|stale| stale.slots.clone())
            .unwrap_or_default();
        for &(slot, generation) in &self.recent {
            let Some(entry) = self.entry(slot) else {
                continue;
            };
            let candidate = match entry.author {
                Some(author) => resolved.authors.binary_search(&author).is_ok(),
                None => true,
            };
            if candidate && self.generation(slot) == generation && is_stale(self, slot) {
                found.push((slot, generation));
            }
        }
        found
    }

    fn generation(&self, slot: Slot) -> u32 {
        self.meta.get(slot as usize).map_or(0, |m| m.generation)
    }

    /// The slot that holds `id` now, from a resolution made earlier (a slot freed or reused
    /// since has another generation, and is looked up again).
    fn current_slot(&self, id: &Hash, resolved: Option<(Slot, u32)>) -> Option<Slot> {
        match resolved {
            Some((slot, generation)) if self.generation(slot) == generation => Some(slot),
            _ => self.by_id.get(id).copied(),
        }
    }
}

/// The store shared by the views of one simulated network (cheap to clone: every clone shares
/// it).
#[derive(Debug, Clone, Default)]
pub struct SharedPool(Arc<Mutex<Store>>);

impl SharedPool {
    /// A new, empty view of capacity `capacity` (config `mempool_capacity`).
    pub fn view(&self, capacity: usize) -> PoolView {
        PoolView {
            store: self.clone(),
            capacity,
            len: 0,
            next_arrival: 0,
            order: VecDeque::new(),
            stamps: Vec::new(),
        }
    }

    /// Transactions in the store (held by at least one view).
    pub fn len(&self) -> usize {
        self.lock().by_id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn lock(&self) -> MutexGuard<'_, Store> {
        // The store's invariants hold between calls; a panic inside one leaves it usable.
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// One engine's mempool: the transactions of the shared store that arrived at it and have not
/// left it, in its arrival order. Answers as a `Mempool` of its own would.
#[derive(Debug)]
pub struct PoolView {
    store: SharedPool,
    capacity: usize,
    len: usize,
    next_arrival: u64,
    /// (slot, arrival number) in arrival order; an entry whose stamp no longer matches was
    /// removed.
    order: VecDeque<(Slot, u64)>,
    /// Per slot: 0 when this view does not hold it, else its arrival number + 1.
    stamps: Vec<u64>,
}

/// Whether a view with these stamps holds `slot`.
fn stamped(stamps: &[u64], slot: Slot) -> bool {
    stamps.get(slot as usize).is_some_and(|s| *s != 0)
}

impl PoolView {
    fn holds(&self, slot: Slot) -> bool {
        stamped(&self.stamps, slot)
    }

    fn live(&self, (slot, arrival): (Slot, u64)) -> bool {
        self.stamps
            .get(slot as usize)
            .is_some_and(|s| *s == arrival + 1)
    }

    /// Drops `slot` from this view (the caller holds the store's lock).
    fn drop_slot(&mut self, store: &mut Store, slot: Slot) {
        if let Some(stamp) = self.stamps.get_mut(slot as usize)
            && *stamp != 0
        {
            *stamp = 0;
            self.len = self.len.saturating_sub(1);
            store.release(slot);
        }
    }

    /// Drops removed entries from the front of the order, and compacts it when most of it is
    /// removed entries.
    fn tidy(&mut self) {
        while let Some(front) = self.order.front() {
            if self.live(*front) {
                break;
            }
            self.order.pop_front();
        }
        if self.order.len() > 2 * self.len + 1024 {
            let order = std::mem::take(&mut self.order);
            self.order = order.into_iter().filter(|e| self.live(*e)).collect();
        }
    }
}

impl Clone for PoolView {
    /// Another view holding the same transactions in the same order.
    fn clone(&self) -> PoolView {
        let mut store = self.store.lock();
        for (slot, _) in self.order.iter().filter(|e| self.live(**e)) {
            if let Some(meta) = store.meta.get_mut(*slot as usize) {
                meta.holders = meta.holders.saturating_add(1);
            }
        }
        PoolView {
            store: self.store.clone(),
            capacity: self.capacity,
            len: self.len,
            next_arrival: self.next_arrival,
            order: self.order.clone(),
            stamps: self.stamps.clone(),
        }
    }
}

impl Drop for PoolView {
    /// A dropped view (a crashed engine) holds nothing any more.
    fn drop(&mut self) {
        let store = self.store.clone();
        let mut store = store.lock();
        for slot in 0..self.stamps.len() {
            let slot = Slot::try_from(slot).unwrap_or(Slot::MAX);
            self.drop_slot(&mut store, slot);
        }
    }
}

impl TxPool for PoolView {
    fn len(&self) -> usize {
        self.len
    }

    fn contains(&self, id: &Hash) -> bool {
        let slot = self.store.lock().slot_of(id);
        slot.is_some_and(|slot| self.holds(slot))
    }

    fn insert(&mut self, pooled: Pooled) -> Result<Hash> {
        self.insert_admitted(pooled, &mut |_| Ok(()))
    }

    fn insert_admitted(
        &mut self,
        pooled: Pooled,
        admit: &mut dyn FnMut(&Pooled) -> Result<()>,
    ) -> Result<Hash> {
        debug_assert_eq!(
            pooled.id,
            pooled.tx.id(),
            "the id handed in is the transaction's"
        );
        let id = pooled.id;
        // The lock borrows only the `store` field, so the view's own fields stay writable (no
        // reference count moves per arrival). One lock for the whole arrival: `admit` reads
        // the engine's state and verdicts, never the pool.
        let mut store = self.store.lock();
        let held = store.slot_of(&id);
        if held.is_some_and(|slot| stamped(&self.stamps, slot)) {
            return Err(LedgerError::DuplicateTx { id });
        }
        admit(&pooled)?;
        if self.len >= self.capacity {
            return Err(LedgerError::MempoolFull {
                capacity: self.capacity,
            });
        }
        let slot = store.hold(pooled, held);
        let index = slot as usize;
        if self.stamps.len() <= index {
            self.stamps.resize(index + 1, 0);
        }
        let arrival = self.next_arrival;
        self.next_arrival = self.next_arrival.saturating_add(1);
        if let Some(stamp) = self.stamps.get_mut(index) {
            *stamp = arrival + 1;
        }
        self.order.push_back((slot, arrival));
        self.len += 1;
        Ok(id)
    }

    fn take(&self, max: usize) -> Vec<Verified<SignedTx>> {
        let store = self.store.lock();
        self.order
            .iter()
            .filter(|e| self.live(**e))
            .take(max)
            .filter_map(|(slot, _)| store.entry(*slot).map(|e| Verified::clone(&e.tx)))
            .collect()
    }

    fn remove_included(&mut self, block: &Block) {
        let store = self.store.clone();
        let mut store = store.lock();
        let resolved = store.resolve(block);
        for (id, at) in &resolved.slots {
            if let Some(slot) = store.current_slot(id, *at) {
                self.drop_slot(&mut store, slot);
            }
        }
        drop(store);
        self.tidy();
    }

    fn remove_stale_after(&mut self, block: &Block, state: &State) {
        let store = self.store.clone();
        let mut store = store.lock();
        let resolved = store.resolve(block);
        for (slot, generation) in store.stale_after(&resolved, state) {
            // A slot freed and taken again since holds another entry, judged by itself.
            if store.generation(slot) == generation {
                self.drop_slot(&mut store, slot);
            }
        }
        drop(store);
        self.tidy();
    }
}
