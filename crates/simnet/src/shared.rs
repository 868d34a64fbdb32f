//! Verdicts shared by the engines of one simulated network.
//!
//! Every engine here runs the same deterministic state machine, so a verdict that is a pure
//! function of (state, value) is computed once and reused by every engine on an equal state:
//! - the state after a block, by block hash (a block hash commits to its parent hash, hence to
//!   the parent state), for the last [`SHARED_STATES_MAX`] blocks;
//! - the leader weights of a state, by its last block hash (every engine draws the leader from
//!   them at each height, and computing them scores every robot);
//! - a transaction's admission to a mempool, for the last (state, transaction) pair (a
//!   follower's transaction reaches every member in one event).
//!
//! This exists only in the simulated network: a real node computes its own verdicts (the
//! consensus crate's `OwnVerdicts`). A poisoned lock only loses the sharing.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use navchain_consensus::{Verdicts, admission};
use navchain_core::{Hash, RobotId};
use navchain_ledger::block::Block;
use navchain_ledger::error::{LedgerError, Result};
use navchain_ledger::state::State;
use navchain_ledger::tx::SignedTx;
use navchain_ledger::verify::Verified;

/// States (after a block) and leader weights kept.
pub const SHARED_STATES_MAX: usize = 16;

/// The last admission verdict: (state's last hash, transaction id, verdict).
type Admission = (Hash, Hash, std::result::Result<(), LedgerError>);

/// The shared caches (cheap to clone: every clone shares them).
#[derive(Debug, Clone, Default)]
pub struct SharedVerdicts {
    states: ByHash<State>,
    weights: ByHash<Vec<(RobotId, u64)>>,
    last_admission: Arc<Mutex<Option<Admission>>>,
}

impl Verdicts for SharedVerdicts {
    fn state_after(&mut self, parent: &State, block: &Verified<Block>) -> Result<State> {
        let hash = block.hash();
        if let Some(next) = self.states.get(&hash)
            && next.height() == parent.height() + 1
            && block.header.parent == parent.last_hash()
        {
            return Ok(next);
        }
        let next = parent.after_block(block)?;
        self.states.put(hash, || next.clone());
        Ok(next)
    }

    fn leader_weights(&mut self, state: &State) -> Vec<(RobotId, u64)> {
        self.weights
            .get_or_insert_with(state.last_hash(), || state.leader_weights())
    }

    fn admission(&mut self, state: &State, id: &Hash, tx: &Verified<SignedTx>) -> Result<()> {
        let key = (state.last_hash(), *id);
        if let Ok(last) = self.last_admission.lock()
            && let Some((at, of, verdict)) = last.as_ref()
            && (*at, *of) == key
        {
            return verdict.clone();
        }
        let verdict = admission(state, tx);
        if let Ok(mut last) = self.last_admission.lock() {
            *last = Some((key.0, key.1, verdict.clone()));
        }
        verdict
    }
}

/// The last [`SHARED_STATES_MAX`] values by block hash, oldest dropped first.
#[derive(Debug, Clone)]
struct ByHash<V>(Arc<Mutex<VecDeque<(Hash, V)>>>);

impl<V> Default for ByHash<V> {
    fn default() -> Self {
        ByHash(Arc::default())
    }
}

impl<V: Clone> ByHash<V> {
    fn get(&self, hash: &Hash) -> Option<V> {
        let entries = self.0.lock().ok()?;
        entries
            .iter()
            .find(|(h, _)| h == hash)
            .map(|(_, v)| v.clone())
    }

    /// The value kept for `hash`, or `make()` kept (and returned) when there is none.
    fn get_or_insert_with(&self, hash: Hash, make: impl FnOnce() -> V) -> V {
        let Ok(mut entries) = self.0.lock() else {
            return make();
        };
        if let Some((_, v)) = entries.iter().find(|(h, _)| *h == hash) {
            return v.clone();
        }
        let made = make();
        Self::push(&mut entries, hash, made.clone());
        made
    }

    /// Keeps `make()` for `hash` unless a value is kept already.
    fn put(&self, hash: Hash, make: impl FnOnce() -> V) {
        if let Ok(mut entries) = self.0.lock()
            && !entries.iter().any(|(h, _)| *h == hash)
        {
            Self::push(&mut entries, hash, make());
        }
    }

    fn push(entries: &mut VecDeque<(Hash, V)>, hash: Hash, value: V) {
        if entries.len() >= SHARED_STATES_MAX {
            entries.pop_front();
        }
        entries.push_back((hash, value));
    }
}
