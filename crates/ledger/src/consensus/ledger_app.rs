//! The engine's [`App`] over the ledger's [`State`] and [`Mempool`].

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use crate::block::Block;
use crate::consensus::app::App;
use crate::crypto::{self, Hash, Keypair, PublicKey};
use crate::error::{LedgerError, Result};
use crate::mempool::Mempool;
use crate::messages::{Equivocation, RobotId};
use crate::state::State;
use crate::tx::{Evidence, SignedTx, Transaction, TxBody};

/// How far ahead of the state's next nonce a transaction may be and still wait in the mempool
/// (a robot may submit several transactions per block; the block builder orders them).
pub const MAX_NONCE_AHEAD: u64 = 64;

/// The leader weights of one state, as `App::leader_weights` returns them.
type LeaderWeights = Vec<(RobotId, u64)>;

/// Blocks kept in a [`SharedVerdicts`] cache.
pub const SHARED_VERDICTS_MAX: usize = 16;

/// The states after blocks that some node validated, shared by the nodes of one process (the
/// simulated network): a block hash commits to its parent hash, hence to the parent state, and
/// validation is a pure function of (parent state, block), so one validation serves every node
/// on the same parent. A real node never shares this with anyone.
///
/// It also shares the leader weights of a state (by its last block hash): every engine draws
/// the leader from them at each height, and computing them scores every robot.
#[derive(Debug, Clone, Default)]
pub struct SharedVerdicts {
    states: SharedCache<State>,
    weights: SharedCache<LeaderWeights>,
}

impl SharedVerdicts {
    fn get(&self, hash: &Hash) -> Option<State> {
        self.states.get(hash)
    }

    /// The leader weights of `state`, computed by the first node that asks at this block.
    fn leader_weights(&self, state: &State) -> LeaderWeights {
        self.weights
            .get_or_insert_with(state.last_hash(), || state.leader_weights())
    }

    fn put(&self, hash: Hash, state: &State) {
        self.states.put(hash, || state.clone());
    }
}

/// The last [`SHARED_VERDICTS_MAX`] values by block hash, oldest dropped first, shared by the
/// nodes of one process. A poisoned lock only loses the sharing: values are computed anew.
#[derive(Debug, Clone)]
struct SharedCache<V>(Arc<Mutex<VecDeque<(Hash, V)>>>);

impl<V> Default for SharedCache<V> {
    fn default() -> Self {
        SharedCache(Arc::default())
    }
}

impl<V: Clone> SharedCache<V> {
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
        if entries.len() >= SHARED_VERDICTS_MAX {
            entries.pop_front();
        }
        entries.push_back((hash, value));
    }
}

/// The ledger state of the last finalized block, the mempool, and the one block validated last
/// (so that finalizing it does not execute it a second time).
#[derive(Debug, Clone)]
pub struct LedgerApp {
    state: State,
    mempool: Mempool,
    validated: Option<(Hash, State)>,
    shared: Option<SharedVerdicts>,
}

impl LedgerApp {
    pub fn new(state: State) -> LedgerApp {
        let capacity = state.config().mempool_capacity as usize;
        LedgerApp {
            state,
            mempool: Mempool::new(capacity),
            validated: None,
            shared: None,
        }
    }

    /// Shares block verdicts with the other nodes of this process (see [`SharedVerdicts`]).
    pub fn with_shared_verdicts(mut self, shared: SharedVerdicts) -> LedgerApp {
        self.shared = Some(shared);
        self
    }

    /// The checks `submit_tx` makes (state rules and signatures; a nonce up to
    /// [`MAX_NONCE_AHEAD`] ahead is allowed), without queueing.
    pub fn check(&self, tx: &SignedTx) -> Result<()> {
        match self.state.check_tx(tx) {
            Ok(()) => Ok(()),
            Err(LedgerError::FutureNonce {
                nonce, expected, ..
            }) if nonce.saturating_sub(expected) <= MAX_NONCE_AHEAD => self.check_signatures(tx),
            Err(e) => Err(e),
        }
    }

    /// The checks of [`LedgerApp::check`] but the signatures, for a transaction whose
    /// signatures the host verified.
    pub fn check_unsigned(&self, tx: &SignedTx) -> Result<()> {
        match self.state.check_tx_unsigned(tx) {
            Ok(()) => Ok(()),
            Err(LedgerError::FutureNonce {
                nonce, expected, ..
            }) if nonce.saturating_sub(expected) <= MAX_NONCE_AHEAD => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// Queues a transaction that the host already checked (with [`LedgerApp::check`]) against
    /// an equal state: the simulated network checks a follower's transaction once and hands it
    /// to every committee member. Block building re-checks it against the state anyway.
    pub fn insert_checked(&mut self, tx: SignedTx) -> Result<()> {
        self.mempool.insert(tx).map(|_| ())
    }

    /// [`LedgerApp::insert_checked`] for a transaction shared with other nodes, with its id
    /// (`tx.id()`) computed once by the host.
    pub fn insert_checked_shared(&mut self, id: Hash, tx: Arc<SignedTx>) -> Result<()> {
        self.mempool.insert_shared(id, tx).map(|_| ())
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn mempool(&self) -> &Mempool {
        &self.mempool
    }

    /// The next nonce `robot` should use, counting its transactions already in the mempool.
    fn next_free_nonce(&self, robot: RobotId) -> u64 {
        let pending = self
            .mempool
            .iter()
            .filter(|tx| tx.tx.author() == robot)
            .map(|tx| tx.tx.nonce.saturating_add(1))
            .max()
            .unwrap_or(0);
        self.state.next_nonce(robot).max(pending)
    }

    /// Signature check for a transaction whose nonce is ahead of the state (which `check_tx`
    /// refuses before looking at signatures).
    fn check_signatures(&self, tx: &SignedTx) -> Result<()> {
        let messages = tx.signed_messages();
        if messages.len() != tx.tx.signers().as_slice().len() {
            return Err(LedgerError::InvalidTx {
                robot: tx.tx.author(),
                reason: "wrong number of signatures for this kind",
            });
        }
        for (robot, _, bytes, signature) in messages {
            let key = self
                .state
                .public_key(robot)
                .ok_or(LedgerError::UnknownRobot {
                    robot,
                    robot_count: self.state.robot_count(),
                })?;
            // `bytes` already carry the namespace tag: verify them with an empty-tag check.
            verify_tagged(&key, &bytes, &signature)?;
        }
        Ok(())
    }
}

/// Verifies a signature over bytes that already start with their namespace tag.
fn verify_tagged(key: &PublicKey, tagged: &[u8], signature: &crypto::Signature) -> Result<()> {
    for namespace in crypto::Namespace::ALL {
        if let Some(message) = tagged.strip_prefix(namespace.tag()) {
            return crypto::verify(key, namespace, message, signature);
        }
    }
    Err(LedgerError::BadSignature {
        signer: key.to_hex(),
        namespace: "unknown",
    })
}

impl App for LedgerApp {
    fn height(&self) -> u64 {
        self.state.height()
    }

    fn last_hash(&self) -> Hash {
        self.state.last_hash()
    }

    fn committee(&self) -> Vec<(RobotId, PublicKey, u64)> {
        self.state
            .committee()
            .members
            .iter()
            .map(|m| (m.id, m.key, m.power))
            .collect()
    }

    fn leader_weights(&self) -> Vec<(RobotId, u64)> {
        match &self.shared {
            Some(shared) => shared.leader_weights(&self.state),
            None => self.state.leader_weights(),
        }
    }

    fn robot_key(&self, robot: RobotId) -> Option<PublicKey> {
        self.state.public_key(robot)
    }

    fn propose(&mut self, round: u32, proposer: RobotId, timestamp: u64) -> Result<Block> {
        // Everything in the mempool had its signatures checked on admission.
        let candidates = self.mempool.take(self.mempool.len());
        let block = self
            .state
            .propose_block_checked(round, proposer, timestamp, candidates);
        Ok(block)
    }

    fn validate(&mut self, block: &Block) -> Result<()> {
        let hash = block.hash();
        if self.validated.as_ref().is_some_and(|(h, _)| *h == hash) {
            return Ok(());
        }
        if let Some(next) = self.shared.as_ref().and_then(|shared| shared.get(&hash))
            && next.height() == self.state.height() + 1
            && block.header.parent == self.state.last_hash()
        {
            self.validated = Some((hash, next));
            return Ok(());
        }
        // A transaction of our mempool had its signatures checked on admission (its id covers
        // the signatures): only the others are verified (one batch).
        let mut next = self.state.clone();
        let mempool = &self.mempool;
        next.apply_block_verified(block, &|id| mempool.contains(id))?;
        if let Some(shared) = &self.shared {
            shared.put(hash, &next);
        }
        self.validated = Some((hash, next));
        Ok(())
    }

    fn commit(&mut self, block: &Block) -> Result<()> {
        let hash = block.hash();
        match self.validated.take() {
            Some((h, next)) if h == hash => self.state = next,
            _ => {
                let mempool = &self.mempool;
                self.state
                    .apply_block_verified(block, &|id| mempool.contains(id))?
            }
        }
        self.mempool.remove_included(block);
        self.mempool.remove_stale(&self.state);
        Ok(())
    }

    fn submit_tx(&mut self, tx: SignedTx) -> Result<()> {
        self.check(&tx)?;
        self.mempool.insert(tx).map(|_| ())
    }

    fn submit_verified_tx(&mut self, tx: SignedTx) -> Result<()> {
        if self.mempool.contains(&tx.id()) {
            return Err(LedgerError::DuplicateTx { id: tx.id() });
        }
        self.check_unsigned(&tx)?;
        self.mempool.insert(tx).map(|_| ())
    }

    fn pending_txs(&self) -> usize {
        self.mempool.len()
    }

    fn evidence_tx(
        &mut self,
        evidence: &Equivocation,
        reporter: RobotId,
        keypair: &Keypair,
    ) -> Option<SignedTx> {
        self.state.public_key(reporter)?;
        let nonce = self.next_free_nonce(reporter);
        let body = TxBody::Evidence(Evidence {
            reporter,
            equivocation: *evidence,
        });
        Some(Transaction { nonce, body }.sign(keypair, None))
    }
}
