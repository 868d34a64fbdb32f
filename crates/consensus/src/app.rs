//! What the consensus engine needs from the ledger: the state of the last finalized block and
//! the mempool, behind one small trait.
//!
//! The engine only orders blocks; what a block may contain and what it does to the state is the
//! application's. [`crate::LedgerApp`] implements this trait for the ledger's `State` and
//! `Mempool`; the simulated network wraps it to share verdicts between its engines, and tests
//! may implement it for a toy chain. Every value handed in is `Verified`: the app checks no
//! signature.

use navchain_core::{Hash, RobotId};
use navchain_ledger::block::Block;
use navchain_ledger::committee::Committee;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::error::Result;
use navchain_ledger::mempool::Pooled;
use navchain_ledger::tx::SignedTx;
use navchain_ledger::verify::{KeyBook, Verified};
use navchain_ledger::votes::Equivocation;

/// The ledger as the engine sees it.
pub trait App {
    /// Height of the last finalized block (0 at genesis).
    fn height(&self) -> u64;
    /// Hash of the last finalized block (the genesis hash at height 0).
    fn last_hash(&self) -> Hash;
    /// Who votes on the next block, with their power: the top K robots by stake.
    fn committee(&self) -> Committee;
    /// Every robot's key (never changes), for signing our own messages as `Verified`.
    fn keys(&self) -> &KeyBook;
    /// The Proof-of-Navigation leader weights for the next block:
    /// `weight_i = (1-beta) W(r_i) + beta N(r_i)/sum N` as integers.
    fn leader_weights(&mut self) -> Vec<(RobotId, u64)>;
    /// Builds the next block from waiting transactions.
    fn propose(&mut self, round: u32, proposer: RobotId, timestamp: u64)
    -> Result<Verified<Block>>;
    /// Checks a proposed next block against the state, without applying it (an implementation
    /// may keep the resulting state for `commit`).
    fn validate(&mut self, block: &Verified<Block>) -> Result<()>;
    /// Applies a finalized block and drops its transactions from the mempool.
    fn commit(&mut self, block: &Verified<Block>) -> Result<()>;
    /// Checks a transaction against the state and queues it.
    fn submit_tx(&mut self, tx: Pooled) -> Result<()>;
    /// Transactions waiting in the mempool.
    fn pending_txs(&self) -> usize;
    /// Wraps an equivocation proof into an `Evidence` transaction signed by `reporter`, with its
    /// next nonce. `None` when the ledger cannot take it (for example, already slashed).
    fn evidence_tx(
        &mut self,
        evidence: &Equivocation,
        reporter: RobotId,
        keypair: &Keypair,
    ) -> Option<Verified<SignedTx>>;
}
