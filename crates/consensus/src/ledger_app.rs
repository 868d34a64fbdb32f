//! The engine's [`App`] over the ledger's `State` and `Mempool`.
//!
//! Verdicts (the state after a block, the leader weights of a state, a transaction's admission)
//! are pure functions of the state and the value. A real node computes its own
//! ([`OwnVerdicts`]); the simulated network, which runs many engines of the same state machine
//! in one process, hands in a [`Verdicts`] that shares them, so a block is executed once for the
//! whole network and not once per engine.

use navchain_core::{Hash, RobotId};
use navchain_ledger::block::Block;
use navchain_ledger::committee::Committee;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::error::{LedgerError, Result};
use navchain_ledger::mempool::{Mempool, Pooled, TxPool};
use navchain_ledger::state::State;
use navchain_ledger::tx::{EVIDENCE_NONCE, Evidence, SignedTx, Transaction, TxBody};
use navchain_ledger::verify::{KeyBook, Verified};
use navchain_ledger::votes::Equivocation;

use crate::app::App;

/// How far ahead of the state's next nonce a transaction may be and still wait in the mempool
/// (a robot may submit several transactions per block; the block builder orders them).
pub const NONCE_AHEAD_MAX: u64 = 64;

/// Where an engine's verdicts come from. Each method must return exactly what the default
/// computation returns: a sharing implementation may only answer from a verdict that was
/// computed on an equal state.
pub trait Verdicts {
    /// The state after `block` on top of `parent` (the block's validation).
    fn state_after(&mut self, parent: &State, block: &Verified<Block>) -> Result<State> {
        parent.after_block(block)
    }

    /// The leader weights of `state` (`State::leader_weights`).
    fn leader_weights(&mut self, state: &State) -> Vec<(RobotId, u64)> {
        state.leader_weights()
    }

    /// Whether `tx` (with id `id`) may wait in a mempool on top of `state`: the state's checks,
    /// with a nonce up to [`NONCE_AHEAD_MAX`] ahead allowed.
    fn admission(&mut self, state: &State, id: &Hash, tx: &Verified<SignedTx>) -> Result<()> {
        let _ = id;
        admission(state, tx)
    }
}

/// The default: every verdict computed by this engine alone.
#[derive(Debug, Clone, Copy, Default)]
pub struct OwnVerdicts;

impl Verdicts for OwnVerdicts {}

/// A transaction's admission to a mempool on top of `state` (see [`Verdicts::admission`]).
pub fn admission(state: &State, tx: &Verified<SignedTx>) -> Result<()> {
    match state.check_tx(tx) {
        Err(LedgerError::FutureNonce {
            nonce, expected, ..
        }) if nonce.saturating_sub(expected) <= NONCE_AHEAD_MAX => Ok(()),
        other => other,
    }
}

/// What code around an engine may read of it, whatever its verdicts: a host's view, and the
/// view a test facility that rewrites an engine's effects (a Byzantine robot) works from.
pub trait EngineView {
    fn id(&self) -> RobotId;
    fn keypair(&self) -> &Keypair;
    /// The state of the last finalized block.
    fn state(&self) -> &State;
    /// The committee of the height being decided.
    fn committee(&self) -> &Committee;
}

impl<V: Verdicts, P: TxPool> EngineView for crate::engine::Engine<LedgerApp<V, P>> {
    fn id(&self) -> RobotId {
        crate::engine::Engine::id(self)
    }

    fn keypair(&self) -> &Keypair {
        crate::engine::Engine::keypair(self)
    }

    fn state(&self) -> &State {
        self.app().state()
    }

    fn committee(&self) -> &Committee {
        crate::engine::Engine::committee(self)
    }
}

/// Rewrites the effects of an engine before its host carries them out: how a testnet makes
/// a robot Byzantine (an equivocating leader, a double voter) with the same code the
/// simulated network's mocks use. A node that runs one is not honest.
pub trait EffectRewrite: Send {
    /// The behaviour's name (in logs and reports).
    fn name(&self) -> &'static str;
    /// The effects that actually go out, given what the honest engine asked for.
    fn rewrite(
        &mut self,
        engine: &dyn EngineView,
        effects: Vec<crate::Effect>,
    ) -> Vec<crate::Effect>;
}

/// The ledger state of the last finalized block, the mempool, and the one block validated last
/// (so that finalizing it does not execute it a second time).
///
/// The pool is a [`Mempool`] of the app's own; the simulated network hands its engines views
/// of one pool shared by the committee instead (any [`TxPool`] answers as a `Mempool` would).
#[derive(Debug, Clone)]
pub struct LedgerApp<V: Verdicts = OwnVerdicts, P: TxPool = Mempool> {
    state: State,
    mempool: P,
    validated: Option<(Hash, State)>,
    verdicts: V,
}

impl LedgerApp<OwnVerdicts> {
    pub fn new(state: State) -> LedgerApp<OwnVerdicts> {
        LedgerApp::with_verdicts(state, OwnVerdicts)
    }
}

impl<V: Verdicts> LedgerApp<V> {
    /// An app whose verdicts come from `verdicts` (see [`Verdicts`]), with a mempool of its own
    /// of the state's `mempool_capacity`.
    pub fn with_verdicts(state: State, verdicts: V) -> LedgerApp<V> {
        let capacity = state.config().mempool_capacity as usize;
        LedgerApp::with_pool(state, verdicts, Mempool::new(capacity))
    }
}

impl<V: Verdicts, P: TxPool> LedgerApp<V, P> {
    /// An app whose verdicts come from `verdicts` and whose waiting transactions are `pool`'s
    /// (which must be empty, with the state's `mempool_capacity`).
    pub fn with_pool(state: State, verdicts: V, pool: P) -> LedgerApp<V, P> {
        LedgerApp {
            state,
            mempool: pool,
            validated: None,
            verdicts,
        }
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn mempool(&self) -> &P {
        &self.mempool
    }
}

impl<V: Verdicts, P: TxPool> App for LedgerApp<V, P> {
    fn height(&self) -> u64 {
        self.state.height()
    }

    fn last_hash(&self) -> Hash {
        self.state.last_hash()
    }

    fn committee(&self) -> Committee {
        self.state.committee().clone()
    }

    fn keys(&self) -> &KeyBook {
        self.state.keys()
    }

    fn leader_weights(&mut self) -> Vec<(RobotId, u64)> {
        self.verdicts.leader_weights(&self.state)
    }

    fn propose(
        &mut self,
        round: u32,
        proposer: RobotId,
        timestamp: u64,
    ) -> Result<Verified<Block>> {
        let candidates = self.mempool.take(self.mempool.len());
        Ok(self
            .state
            .propose_block(round, proposer, timestamp, candidates))
    }

    fn validate(&mut self, block: &Verified<Block>) -> Result<()> {
        let hash = block.hash();
        if self.validated.as_ref().is_some_and(|(h, _)| *h == hash) {
            return Ok(());
        }
        let next = self.verdicts.state_after(&self.state, block)?;
        self.validated = Some((hash, next));
        Ok(())
    }

    fn commit(&mut self, block: &Verified<Block>) -> Result<()> {
        let hash = block.hash();
        match self.validated.take() {
            Some((h, next)) if h == hash => self.state = next,
            _ => self.state = self.verdicts.state_after(&self.state, block)?,
        }
        self.mempool.remove_included(block);
        self.mempool.remove_stale_after(block, &self.state);
        Ok(())
    }

    fn submit_tx(&mut self, pooled: Pooled) -> Result<()> {
        let (state, verdicts) = (&self.state, &mut self.verdicts);
        self.mempool
            .insert_admitted(pooled, &mut |p| verdicts.admission(state, &p.id, &p.tx))
            .map(|_| ())
    }

    fn pending_txs(&self) -> usize {
        self.mempool.len()
    }

    fn evidence_tx(
        &mut self,
        evidence: &Equivocation,
        reporter: RobotId,
        keypair: &Keypair,
    ) -> Option<Verified<SignedTx>> {
        self.state.public_key(reporter)?;
        let nonce = EVIDENCE_NONCE;
        let body = TxBody::Evidence(Evidence {
            reporter,
            equivocation: *evidence,
        });
        let signed = Transaction { nonce, body }.sign(keypair, None);
        // Our own signature and the proof's two, checked like anyone's.
        self.state.keys().verify(signed).ok()
    }
}
