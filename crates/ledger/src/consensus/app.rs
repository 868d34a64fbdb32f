//! What the consensus engine needs from the ledger: the state of the last finalized block and
//! the mempool, behind one small trait.
//!
//! The engine only orders blocks; what a block may contain and what it does to the state is the
//! application's. [`crate::consensus::LedgerApp`] implements this trait for the ledger's
//! `State` and `Mempool`; tests may implement it for a toy chain.

use std::collections::BTreeMap;

use crate::block::Block;
use crate::crypto::{Hash, Keypair, PublicKey};
use crate::error::Result;
use crate::messages::{Equivocation, RobotId, VoterSet};
use crate::tx::SignedTx;

/// The ledger as the engine sees it.
pub trait App {
    /// Height of the last finalized block (0 at genesis).
    fn height(&self) -> u64;
    /// Hash of the last finalized block (the genesis hash at height 0).
    fn last_hash(&self) -> Hash;
    /// Who votes on the next block, with their power: the top K robots by stake.
    fn committee(&self) -> Vec<(RobotId, PublicKey, u64)>;
    /// The Proof-of-Navigation leader weights for the next block:
    /// `weight_i = (1-beta) W(r_i) + beta N(r_i)/sum N` as integers.
    fn leader_weights(&self) -> Vec<(RobotId, u64)>;
    /// The key of any robot (committee member or not), to check evidence against.
    fn robot_key(&self, robot: RobotId) -> Option<PublicKey>;
    /// Builds the next block from waiting transactions.
    fn propose(&mut self, round: u32, proposer: RobotId, timestamp: u64) -> Result<Block>;
    /// Checks a proposed next block against the state, without applying it (an implementation
    /// may keep the resulting state for `commit`).
    fn validate(&mut self, block: &Block) -> Result<()>;
    /// Applies a finalized block and drops its transactions from the mempool.
    fn commit(&mut self, block: &Block) -> Result<()>;
    /// Checks a transaction against the state and queues it.
    fn submit_tx(&mut self, tx: SignedTx) -> Result<()>;
    /// [`App::submit_tx`] for a transaction whose signatures the host already verified
    /// (`Input::Verified`): an implementation may skip the signature check, never the others.
    fn submit_verified_tx(&mut self, tx: SignedTx) -> Result<()> {
        self.submit_tx(tx)
    }
    /// Transactions waiting in the mempool.
    fn pending_txs(&self) -> usize;
    /// Wraps an equivocation proof into an `Evidence` transaction signed by `reporter`, with its
    /// next nonce. `None` when the ledger cannot take it (for example, already slashed).
    fn evidence_tx(
        &mut self,
        evidence: &Equivocation,
        reporter: RobotId,
        keypair: &Keypair,
    ) -> Option<SignedTx>;
}

/// The committee of one height, as a lookup table.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct VoterTable {
    members: BTreeMap<RobotId, (PublicKey, u64)>,
    total_power: u64,
}

impl VoterTable {
    pub fn new(members: Vec<(RobotId, PublicKey, u64)>) -> VoterTable {
        let mut table = VoterTable::default();
        for (id, key, power) in members {
            if power == 0 {
                continue;
            }
            if table.members.insert(id, (key, power)).is_none() {
                table.total_power = table.total_power.saturating_add(power);
            }
        }
        table
    }

    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    pub fn contains(&self, id: RobotId) -> bool {
        self.members.contains_key(&id)
    }

    pub fn power(&self, id: RobotId) -> u64 {
        self.members.get(&id).map_or(0, |(_, p)| *p)
    }

    /// Member ids in increasing order.
    pub fn ids(&self) -> impl Iterator<Item = RobotId> + '_ {
        self.members.keys().copied()
    }
}

impl VoterSet for VoterTable {
    fn member(&self, voter: RobotId) -> Option<(PublicKey, u64)> {
        self.members.get(&voter).copied()
    }

    fn total_power(&self) -> u64 {
        self.total_power
    }
}
