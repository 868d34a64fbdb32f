//! Block headers and blocks.
//!
//! `Header { version, height, parent, round, proposer, tx_root, state_root, timestamp }`; its
//! hash is blake3 of exactly its canonical bytes ([`Header::hash`], which is what `chain.jsonl`
//! calls `header_bytes`). A [`Block`] is a header and its transactions. Certificates, votes and
//! proposals are the consensus layer's (`messages`).
//!
//! - `height` counts from 1 (height 0 is the genesis, whose "hash" is `genesis::genesis_hash`);
//! - `parent` is the previous header's hash (the genesis hash for height 1);
//! - `tx_root` is the merkle root of the transaction ids ([`crate::merkle`]);
//! - `state_root` commits to the state after applying this block ([`crate::state`]);
//! - `timestamp` is a logical time given by the host (ticks), never before the parent's.

use std::fmt;
use std::ops::{Deref, DerefMut};
use std::sync::{Arc, OnceLock};

use crate::codec::{Decode, Encode, Reader, put_list, put_u8, put_u32, put_u64, put_version};
use crate::error::DecodeError;
use crate::merkle::merkle_root;
use navchain_core::Hash;
use navchain_core::RobotId;

use crate::error::{LedgerError, Result};
use crate::tx::SignedTx;
use crate::votes::Certificate;

/// A block height (the genesis is 0, the first block 1).
pub type Height = u64;
/// A consensus round within a height (from 0).
pub type Round = u32;

/// Most transactions a block encoding may hold (the config's `block_txs_max` is at most this).
pub const BLOCK_TXS_MAX: u32 = 65_536;
/// Most bytes the transactions of one block may take (encoded, signatures included). Kept
/// below the consensus layer's proposal message bound (`messages::PROPOSAL_BYTES_MAX`).
pub const BLOCK_TX_BYTES_MAX: usize = 16 << 20;

/// A block header.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Header {
    pub version: u8,
    pub height: Height,
    pub parent: Hash,
    pub round: Round,
    pub proposer: RobotId,
    pub tx_root: Hash,
    pub state_root: Hash,
    pub timestamp: u64,
}

impl Header {
    /// blake3 of the canonical header bytes.
    pub fn hash(&self) -> Hash {
        Hash::of(&self.to_bytes())
    }
}

/// A header and its transactions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Block {
    pub header: Header,
    pub txs: Txs,
}

/// The transactions of a block, shared: a clone is a reference count, not a copy, and the
/// transaction ids are computed at most once for all the clones ([`Txs::ids`]).
///
/// One block travels to every engine of a simulated network (its proposal, its certificate,
/// every engine's chain and sync cache): before, each of those was a deep copy of every
/// transaction, and each engine hashed every transaction again to clear its mempool. Reading
/// goes through `Deref` to the `Vec`; writing (`DerefMut`, tests that tamper with a block)
/// copies the list if it is shared and forgets the ids. The encoding is the list's; this type
/// changes nothing on the wire.
#[derive(Clone, Default)]
pub struct Txs(Arc<TxList>);

#[derive(Clone, Default)]
struct TxList {
    txs: Vec<SignedTx>,
    ids: OnceLock<Vec<Hash>>,
}

impl Txs {
    pub fn new(txs: Vec<SignedTx>) -> Txs {
        Txs(Arc::new(TxList {
            txs,
            ids: OnceLock::new(),
        }))
    }

    /// The id ([`SignedTx::id`]) of every transaction, in block order; computed on first use.
    pub fn ids(&self) -> &[Hash] {
        self.0
            .ids
            .get_or_init(|| self.0.txs.iter().map(SignedTx::id).collect())
    }

    /// Takes ids computed elsewhere from exactly these transactions (block validation hashes
    /// each one while checking it). Ignored when the ids are known already or the count differs.
    pub fn set_ids(&self, ids: Vec<Hash>) {
        if ids.len() == self.0.txs.len() {
            let _ = self.0.ids.set(ids);
        }
    }

    /// Whether two lists are the same allocation (a clone of one another).
    pub fn ptr_eq(a: &Txs, b: &Txs) -> bool {
        Arc::ptr_eq(&a.0, &b.0)
    }
}

impl Deref for Txs {
    type Target = Vec<SignedTx>;

    fn deref(&self) -> &Vec<SignedTx> {
        &self.0.txs
    }
}

impl DerefMut for Txs {
    fn deref_mut(&mut self) -> &mut Vec<SignedTx> {
        let list = Arc::make_mut(&mut self.0);
        // The caller may change any transaction: ids computed before no longer hold.
        list.ids = OnceLock::new();
        &mut list.txs
    }
}

impl From<Vec<SignedTx>> for Txs {
    fn from(txs: Vec<SignedTx>) -> Txs {
        Txs::new(txs)
    }
}

impl FromIterator<SignedTx> for Txs {
    fn from_iter<I: IntoIterator<Item = SignedTx>>(iter: I) -> Txs {
        Txs::new(iter.into_iter().collect())
    }
}

impl<'a> IntoIterator for &'a Txs {
    type Item = &'a SignedTx;
    type IntoIter = std::slice::Iter<'a, SignedTx>;

    fn into_iter(self) -> Self::IntoIter {
        self.0.txs.iter()
    }
}

impl PartialEq for Txs {
    fn eq(&self, other: &Txs) -> bool {
        Txs::ptr_eq(self, other) || self.0.txs == other.0.txs
    }
}

impl Eq for Txs {}

impl fmt::Debug for Txs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.txs.fmt(f)
    }
}

impl Block {
    /// The block's hash: its header's hash.
    pub fn hash(&self) -> Hash {
        self.header.hash()
    }

    pub fn height(&self) -> Height {
        self.header.height
    }

    /// The length of the block's canonical encoding, in bytes.
    pub fn encoded_len(&self) -> usize {
        self.to_bytes().len()
    }

    /// The merkle root of this block's transaction ids (what `tx_root` must equal).
    pub fn compute_tx_root(&self) -> Hash {
        merkle_root(self.txs.ids())
    }
}

impl Encode for Header {
    fn encode(&self, out: &mut Vec<u8>) {
        // The version field is the structure's version byte.
        put_u8(out, self.version);
        put_u64(out, self.height);
        self.parent.encode(out);
        put_u32(out, self.round);
        self.proposer.encode(out);
        self.tx_root.encode(out);
        self.state_root.encode(out);
        put_u64(out, self.timestamp);
    }
}

impl Decode for Header {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Header {
            version: r.version("header")?,
            height: r.u64("header height")?,
            parent: Hash::decode(r)?,
            round: r.u32("header round")?,
            proposer: RobotId(r.u32("header proposer")?),
            tx_root: Hash::decode(r)?,
            state_root: Hash::decode(r)?,
            timestamp: r.u64("header timestamp")?,
        })
    }
}

impl Encode for Block {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        self.header.encode(out);
        put_list(out, &self.txs);
    }
}

impl Decode for Block {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("block")?;
        Ok(Block {
            header: Header::decode(r)?,
            txs: Txs::new(r.list(BLOCK_TXS_MAX, "block transactions")?),
        })
    }
}

/// A finalized block and the certificate that makes it final.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CertifiedBlock {
    pub block: Block,
    pub certificate: Certificate,
}

impl CertifiedBlock {
    /// Checks that the certificate is for this block: its hash and height.
    pub fn check_matches(&self) -> Result<()> {
        let hash = self.block.hash();
        if self.certificate.block_hash != hash || self.certificate.height != self.block.height() {
            return Err(LedgerError::CertificateMismatch {
                block: hash,
                height: self.block.height(),
                certified: self.certificate.block_hash,
                certified_height: self.certificate.height,
            });
        }
        Ok(())
    }
}

impl Encode for CertifiedBlock {
    fn encode(&self, out: &mut Vec<u8>) {
        self.block.encode(out);
        self.certificate.encode(out);
    }
}

impl Decode for CertifiedBlock {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(CertifiedBlock {
            block: Block::decode(r)?,
            certificate: Certificate::decode(r)?,
        })
    }
}
