//! The one place where a signature is checked, and the proof that it was.
//!
//! A value is checked once, where it enters a node, and travels from there as a
//! [`Verified<T>`]. Only this module can make a `Verified<T>`:
//! - [`Verifier::verify`] and [`Verifier::verify_all`] check every signature a value carries
//!   (the [`Signed`] trait lists them) against the robots' keys ([`KeyBook`]), in one ed25519
//!   batch, and remember each statement they found valid (a bounded cache), so a vote seen again
//!   in gossip, or a transaction seen again inside a proposed block, is not checked twice;
//! - [`KeyBook::verify_all`] is the same check without a cache, for hosts that check in parallel
//!   (the simulator signs and checks its robots' transactions on all cores);
//! - the assembly functions ([`Verified::<Block>::assemble`], [`Verified::<Certificate>::assemble`],
//!   [`Verified::<CertifiedBlock>::new`]) build a value from parts that are verified already: a
//!   block made of verified transactions, a certificate made of verified votes; and an engine's
//!   own vote or proposal id is verified as it signs it ([`Verified::<SignedVote>::sign`]).
//!
//! The state (`State::apply_block`, the mempool) and the consensus engine take `Verified`
//! values and check no signature themselves. docs/PROTOCOL.md, section "Where signatures are
//! checked", lists every entry point.
//!
//! Batch verification uses ed25519-dalek's deterministic batch equation (its random coefficients
//! are derived from a transcript of the batch, not from a random source), so every node reaches
//! the same verdict on the same batch; a batch that fails is checked value by value, so one bad
//! signature costs only its own value.

use std::collections::VecDeque;
use std::fmt;
use std::sync::Arc;

use ed25519_dalek::VerifyingKey;
use navchain_core::{Hash, RobotId};

use crate::assist::{AssistAsk, AssistOffer};
use crate::block::{Block, CertifiedBlock, Header, Txs};
use crate::codec::Encode;
use crate::crypto::{Keypair, Namespace, PublicKey, Signature, signed_message, verify_tagged};
use crate::error::{LedgerError, Result};
use crate::id_hash::IdSet;
use crate::tx::{SignedTx, TxBody};
use crate::votes::{Certificate, Equivocation, ProposalId, SignedProposalId, SignedVote, Vote};

// ---------------------------------------------------------------- what a value signs

/// One signature a value carries: who signed, under which namespace, the exact signed bytes
/// (the namespace tag, then the message), and the signature.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SignedItem {
    pub signer: RobotId,
    pub namespace: Namespace,
    pub tagged: Vec<u8>,
    pub signature: Signature,
}

/// `namespace.tag() || value`, encoded straight into one buffer.
fn tagged<E: Encode + ?Sized>(namespace: Namespace, value: &E) -> Vec<u8> {
    let mut out = namespace.tag().to_vec();
    value.encode(&mut out);
    out
}

/// A value that carries signatures. `signed_items` lists every one of them, in a fixed order;
/// it fails when the value lacks a signature its kind requires (a transaction with too few), so
/// that a value missing one can never be called verified.
pub trait Signed {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()>;
}

/// A value whose every signature ([`Signed::signed_items`]) holds against its signer's key.
/// Only this module makes one (see the module docs); everything else reads it.
#[derive(Clone, PartialEq, Eq)]
pub struct Verified<T>(T);

impl<T> Verified<T> {
    pub fn get(&self) -> &T {
        &self.0
    }

    pub fn into_inner(self) -> T {
        self.0
    }
}

impl<T> std::ops::Deref for Verified<T> {
    type Target = T;

    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T: fmt::Debug> fmt::Debug for Verified<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Verified({:?})", self.0)
    }
}

impl Verified<Block> {
    /// A block of transactions that are verified already (a leader's proposal from its
    /// mempool): the block carries no signature of its own.
    pub fn assemble(header: Header, txs: Vec<Verified<SignedTx>>) -> Verified<Block> {
        let txs: Txs = txs.into_iter().map(Verified::into_inner).collect();
        Verified(Block { header, txs })
    }

    /// The block's transactions, each verified (it was checked as a whole).
    pub fn verified_txs(&self) -> impl Iterator<Item = Verified<&SignedTx>> {
        self.0.txs.iter().map(Verified)
    }
}

impl Verified<Certificate> {
    /// A certificate of votes that are verified already (the precommits a node counted).
    pub fn assemble(
        height: u64,
        round: u32,
        block_hash: Hash,
        votes: Vec<Verified<SignedVote>>,
    ) -> Verified<Certificate> {
        Verified(Certificate {
            height,
            round,
            block_hash,
            votes: votes.into_iter().map(Verified::into_inner).collect(),
        })
    }
}

impl Verified<CertifiedBlock> {
    /// A verified block with its verified certificate.
    pub fn new(block: Verified<Block>, certificate: Verified<Certificate>) -> Self {
        Verified(CertifiedBlock {
            block: block.0,
            certificate: certificate.0,
        })
    }

    /// The block alone (a cheap clone: transactions are shared).
    pub fn block(&self) -> Verified<Block> {
        Verified(self.0.block.clone())
    }

    pub fn into_parts(self) -> (Verified<Block>, Verified<Certificate>) {
        (Verified(self.0.block), Verified(self.0.certificate))
    }
}

impl Verified<SignedVote> {
    /// Our own vote, signed with `keypair`: verified by construction once the key book confirms
    /// that `keypair` is the voter's key (a node configured with another robot's id gets an
    /// error, not a vote it cannot stand behind).
    pub fn sign(vote: Vote, keypair: &Keypair, keys: &KeyBook) -> Result<Verified<SignedVote>> {
        check_own_key(vote.voter, keypair, keys)?;
        Ok(Verified(vote.sign(keypair)))
    }
}

impl Verified<SignedProposalId> {
    /// Our own proposal id, signed with `keypair` (see [`Verified::<SignedVote>::sign`]).
    pub fn sign(
        id: ProposalId,
        keypair: &Keypair,
        keys: &KeyBook,
    ) -> Result<Verified<SignedProposalId>> {
        check_own_key(id.proposer, keypair, keys)?;
        Ok(Verified(id.sign(keypair)))
    }
}

fn check_own_key(robot: RobotId, keypair: &Keypair, keys: &KeyBook) -> Result<()> {
    match keys.public_key(robot) {
        Some(key) if key == keypair.public() => Ok(()),
        _ => Err(LedgerError::InvalidTx {
            robot,
            reason: "the signing key is not this robot's key in the genesis",
        }),
    }
}

impl<T: Clone> Verified<&T> {
    pub fn cloned(&self) -> Verified<T> {
        Verified(self.0.clone())
    }
}

impl<T> Verified<Vec<T>> {
    /// The verified elements of a verified list.
    pub fn into_each(self) -> impl Iterator<Item = Verified<T>> {
        self.0.into_iter().map(Verified)
    }
}

// ---------------------------------------------------------------- keys

/// The robots' public keys by robot id, each decoded and checked once (decoding a point costs
/// about a third of a verification). Keys never change; the book is shared by every copy of the
/// state.
#[derive(Clone, Debug, Default)]
pub struct KeyBook {
    keys: Arc<Vec<(PublicKey, VerifyingKey)>>,
}

/// Two books are equal when they hold the same public keys (the decoded points follow).
impl PartialEq for KeyBook {
    fn eq(&self, other: &KeyBook) -> bool {
        Arc::ptr_eq(&self.keys, &other.keys)
            || self
                .keys
                .iter()
                .map(|(k, _)| k)
                .eq(other.keys.iter().map(|(k, _)| k))
    }
}

impl Eq for KeyBook {}

impl KeyBook {
    /// The book of `keys`, robot id = position; refuses a key that is not a valid point.
    pub fn new(keys: &[PublicKey]) -> Result<KeyBook> {
        let keys = keys
            .iter()
            .map(|key| Ok((*key, key.to_verifying_key()?)))
            .collect::<Result<Vec<_>>>()?;
        Ok(KeyBook {
            keys: Arc::new(keys),
        })
    }

    /// This book and `key` as the next robot's (a `Member` join); refuses a key that is not
    /// a valid point. The keys are copied: joins are rare next to verifications.
    pub fn with(&self, key: PublicKey) -> Result<KeyBook> {
        let mut keys = Vec::with_capacity(self.keys.len() + 1);
        keys.extend(self.keys.iter().cloned());
        keys.push((key, key.to_verifying_key()?));
        Ok(KeyBook {
            keys: Arc::new(keys),
        })
    }

    pub fn len(&self) -> usize {
        self.keys.len()
    }

    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    pub fn public_key(&self, robot: RobotId) -> Option<PublicKey> {
        self.keys.get(robot.index()).map(|(public, _)| *public)
    }

    fn verifying_key(&self, robot: RobotId) -> Result<&VerifyingKey> {
        self.keys
            .get(robot.index())
            .map(|(_, key)| key)
            .ok_or(LedgerError::UnknownRobot {
                robot,
                robot_count: self.keys.len() as u32,
            })
    }

    /// [`Verifier::verify_all`] without a cache: every value's signatures in one batch.
    pub fn verify_all<T: Signed>(&self, values: Vec<T>) -> Vec<Result<Verified<T>>> {
        let mut unused = SigCache::new(1);
        check_values(self, &mut unused, false, values)
    }

    /// [`Verifier::verify`] without a cache.
    pub fn verify<T: Signed>(&self, value: T) -> Result<Verified<T>> {
        self.verify_all(vec![value])
            .pop()
            .unwrap_or(Err(LedgerError::BatchVerifyFailed { count: 0 }))
    }
}

// ---------------------------------------------------------------- the verifier

/// Most verified statements a [`Verifier`] remembers by default; the oldest is forgotten first.
/// A round of a 100-member committee holds about 200 signatures and a mempool 10,000
/// transactions, so this spans many heights.
pub const SIG_CACHE_CAPACITY: usize = 65_536;

/// Checks signatures for one host (see the module docs), remembering the statements it found
/// valid: plain data, no lock and no clock, so the host decides who shares it.
#[derive(Debug, Clone)]
pub struct Verifier {
    keys: KeyBook,
    cache: SigCache,
}

impl Verifier {
    /// A verifier over `keys` that remembers at most `cache_capacity` statements (at least 1).
    pub fn new(keys: KeyBook, cache_capacity: usize) -> Verifier {
        Verifier {
            keys,
            cache: SigCache::new(cache_capacity),
        }
    }

    pub fn keys(&self) -> &KeyBook {
        &self.keys
    }

    /// Follows the chain's key book after a block: a `Member` join adds a robot's key, and a
    /// verifier still on the old book would refuse every transaction of the newcomer. Joins
    /// only append, so what the cache remembers stays true.
    pub fn set_keys(&mut self, keys: KeyBook) {
        self.keys = keys;
    }

    /// Checks every signature of `value` (one batch, statements seen before skipped).
    pub fn verify<T: Signed>(&mut self, value: T) -> Result<Verified<T>> {
        self.verify_all(vec![value])
            .pop()
            .unwrap_or(Err(LedgerError::BatchVerifyFailed { count: 0 }))
    }

    /// Checks many values with one batch; a value with a bad signature fails alone.
    pub fn verify_all<T: Signed>(&mut self, values: Vec<T>) -> Vec<Result<Verified<T>>> {
        check_values(&self.keys, &mut self.cache, true, values)
    }

    /// Remembers the statements of a value verified elsewhere (by [`KeyBook::verify_all`] on
    /// another thread), so that meeting them again costs a look-up.
    pub fn remember<T: Signed>(&mut self, value: &Verified<T>) {
        let mut items = Vec::new();
        if value.0.signed_items(&mut items).is_ok() {
            for item in &items {
                if let Ok(key) = self.keys.public_key_of(item) {
                    self.cache.insert(SigCache::key(&key, item));
                }
            }
        }
    }

    /// (signatures actually verified, statements answered from the cache).
    pub fn counts(&self) -> (u64, u64) {
        (self.cache.checks, self.cache.hits)
    }
}

impl KeyBook {
    fn public_key_of(&self, item: &SignedItem) -> Result<PublicKey> {
        self.public_key(item.signer)
            .ok_or(LedgerError::UnknownRobot {
                robot: item.signer,
                robot_count: self.keys.len() as u32,
            })
    }
}

/// The check behind every verifier: lists each value's statements, drops those the cache holds,
/// batch-verifies the rest, and on a failed batch checks each value alone.
fn check_values<T: Signed>(
    keys: &KeyBook,
    cache: &mut SigCache,
    use_cache: bool,
    values: Vec<T>,
) -> Vec<Result<Verified<T>>> {
    let mut pending: Vec<Pending> = Vec::with_capacity(values.len());
    for value in &values {
        pending.push(Pending::of(keys, cache, use_cache, value));
    }
    let batch_ok = {
        let mut batch = Batch::default();
        for p in pending.iter().filter_map(|p| p.items.as_ref().ok()) {
            for item in p {
                batch.push(item);
            }
        }
        cache.checks += batch.len() as u64;
        batch.verify()
    };
    let mut out = Vec::with_capacity(values.len());
    for (value, p) in values.into_iter().zip(pending) {
        let verdict = match p.items {
            Err(error) => Err(error),
            Ok(items) if batch_ok => Ok(items),
            Ok(items) => {
                let mut batch = Batch::default();
                for item in &items {
                    batch.push(item);
                }
                if batch.verify() {
                    Ok(items)
                } else {
                    Err(name_culprit(&items))
                }
            }
        };
        out.push(verdict.map(|items| {
            for statement in items.into_iter().filter_map(|item| item.statement) {
                cache.insert(statement);
            }
            Verified(value)
        }));
    }
    out
}

/// One signed statement still to verify, with its cache key when a cache is in use.
struct Statement {
    key: VerifyingKey,
    namespace: Namespace,
    tagged: Vec<u8>,
    signature: Signature,
    statement: Option<Hash>,
}

/// One value's statements still to verify.
struct Pending {
    items: Result<Vec<Statement>>,
}

impl Pending {
    fn of<T: Signed>(keys: &KeyBook, cache: &mut SigCache, use_cache: bool, value: &T) -> Pending {
        let mut listed = Vec::new();
        let items = value.signed_items(&mut listed).and_then(|()| {
            let mut items = Vec::with_capacity(listed.len());
            for item in listed {
                let key = *keys.verifying_key(item.signer)?;
                // The statement's cache key costs a hash of the message: only a cache needs it.
                let statement = if use_cache {
                    let statement = SigCache::key(&keys.public_key_of(&item)?, &item);
                    if cache.contains(&statement) {
                        cache.hits += 1;
                        continue;
                    }
                    Some(statement)
                } else {
                    None
                };
                items.push(Statement {
                    key,
                    namespace: item.namespace,
                    tagged: item.tagged,
                    signature: item.signature,
                    statement,
                });
            }
            Ok(items)
        });
        Pending { items }
    }
}

/// The first bad signature of a value whose batch failed (or `BatchVerifyFailed` when every
/// one passes alone: a crafted batch, refused all the same).
fn name_culprit(items: &[Statement]) -> LedgerError {
    for item in items {
        if let Err(error) = verify_tagged(&item.key, &item.tagged, &item.signature, item.namespace)
        {
            return error;
        }
    }
    LedgerError::BatchVerifyFailed { count: items.len() }
}

/// An ed25519 batch under construction.
#[derive(Default)]
struct Batch<'a> {
    keys: Vec<VerifyingKey>,
    messages: Vec<&'a [u8]>,
    signatures: Vec<ed25519_dalek::Signature>,
}

impl<'a> Batch<'a> {
    fn push(&mut self, item: &'a Statement) {
        self.keys.push(item.key);
        self.messages.push(&item.tagged);
        self.signatures
            .push(ed25519_dalek::Signature::from_bytes(&item.signature.0));
    }

    fn len(&self) -> usize {
        self.keys.len()
    }

    /// True when every signature holds (an empty batch holds). One signature is checked with
    /// `verify_strict` (the batch equation is for two or more).
    fn verify(&self) -> bool {
        match (
            self.keys.as_slice(),
            self.messages.as_slice(),
            self.signatures.as_slice(),
        ) {
            ([], _, _) => true,
            ([key], [message], [signature]) => key.verify_strict(message, signature).is_ok(),
            _ => ed25519_dalek::verify_batch(&self.messages, &self.signatures, &self.keys).is_ok(),
        }
    }
}

/// Signed statements already found valid: blake3(public key || signature || namespace tag ||
/// message), the whole statement "this key signed these bytes with this signature". A hit is as
/// good as a verification because verification is a pure function of those bytes. Bounded
/// (FIFO eviction).
///
/// `known` is a hash set with the keyless [`crate::id_hash::IdHasher`]: its keys are blake3
/// outputs, so they spread evenly, only checked statements are inserted (a key that collides on
/// purpose costs its maker a valid signature), and no order is read from the set (`order` keeps
/// the eviction order). A B-tree of 32-byte keys cost a saturated node about 6 % of its CPU in
/// comparisons.
#[derive(Debug, Clone)]
struct SigCache {
    capacity: usize,
    known: IdSet<Hash>,
    order: VecDeque<Hash>,
    checks: u64,
    hits: u64,
}

impl SigCache {
    fn new(capacity: usize) -> SigCache {
        SigCache {
            capacity: capacity.max(1),
            known: IdSet::default(),
            order: VecDeque::new(),
            checks: 0,
            hits: 0,
        }
    }

    fn key(public_key: &PublicKey, item: &SignedItem) -> Hash {
        let mut hasher = blake3::Hasher::new();
        hasher.update(&public_key.0);
        hasher.update(&item.signature.0);
        hasher.update(&item.tagged);
        Hash(*hasher.finalize().as_bytes())
    }

    fn insert(&mut self, key: Hash) {
        if !self.known.insert(key) {
            return;
        }
        self.order.push_back(key);
        while self.order.len() > self.capacity {
            if let Some(old) = self.order.pop_front() {
                self.known.remove(&old);
            }
        }
    }

    fn contains(&self, key: &Hash) -> bool {
        self.known.contains(key)
    }
}

// ---------------------------------------------------------------- what each type signs

impl Signed for SignedVote {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        out.push(SignedItem {
            signer: self.vote.voter,
            namespace: self.vote.kind.namespace(),
            tagged: tagged(self.vote.kind.namespace(), &self.vote),
            signature: self.signature,
        });
        Ok(())
    }
}

impl Signed for SignedProposalId {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        out.push(SignedItem {
            signer: self.id.proposer,
            namespace: Namespace::Proposal,
            tagged: tagged(Namespace::Proposal, &self.id),
            signature: self.signature,
        });
        Ok(())
    }
}

impl Signed for Equivocation {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        match self {
            Equivocation::Proposals(a, b) => {
                a.signed_items(out)?;
                b.signed_items(out)
            }
            Equivocation::Votes(a, b) => {
                a.signed_items(out)?;
                b.signed_items(out)
            }
        }
    }
}

/// A transaction's signers in [`Transaction::signers`] order, then, for `Evidence`, the two
/// signatures of the equivocation it proves.
impl Signed for SignedTx {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        let signers = self.tx.signers();
        if self.signatures.len() != signers.as_slice().len() {
            return Err(LedgerError::InvalidTx {
                robot: self.tx.author(),
                reason: "wrong number of signatures for this kind",
            });
        }
        // The transaction is encoded once, straight after the first signer's tag; a co-signer's
        // message is the same bytes after its own tag.
        let first = out.len();
        for ((signer, namespace), signature) in signers.as_slice().iter().zip(&self.signatures) {
            let signed = match out.get(first) {
                None => tagged(*namespace, &self.tx),
                Some(item) => {
                    signed_message(*namespace, &item.tagged[item.namespace.tag().len()..])
                }
            };
            out.push(SignedItem {
                signer: *signer,
                namespace: *namespace,
                tagged: signed,
                signature: *signature,
            });
        }
        if let TxBody::Evidence(evidence) = &self.tx.body {
            evidence.equivocation.signed_items(out)?;
        }
        Ok(())
    }
}

/// The asker, the helped robot.
impl Signed for AssistAsk {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        out.push(SignedItem {
            signer: self.helped,
            namespace: Namespace::AssistAsk,
            tagged: signed_message(Namespace::AssistAsk, &self.signed_bytes()),
            signature: self.signature,
        });
        Ok(())
    }
}

/// The offer's author, the helper, over the transaction bytes.
impl Signed for AssistOffer {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        out.push(SignedItem {
            signer: self.tx.author(),
            namespace: Namespace::Tx,
            tagged: tagged(Namespace::Tx, &self.tx),
            signature: self.signature,
        });
        Ok(())
    }
}

impl<T: Signed> Signed for Arc<T> {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        T::signed_items(self, out)
    }
}

impl Signed for Block {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        for tx in &self.txs {
            tx.signed_items(out)?;
        }
        Ok(())
    }
}

impl Signed for Certificate {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        for vote in &self.votes {
            vote.signed_items(out)?;
        }
        Ok(())
    }
}

impl Signed for CertifiedBlock {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> Result<()> {
        self.block.signed_items(out)?;
        self.certificate.signed_items(out)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::tx::{Observe, Transaction};
    use crate::votes::VoteKind;

    fn key(n: u8) -> Keypair {
        Keypair::from_seed([n; 32])
    }

    fn book(n: u8) -> KeyBook {
        let keys: Vec<PublicKey> = (0..n).map(|i| key(i).public()).collect();
        KeyBook::new(&keys).unwrap()
    }

    fn vote(voter: u32, round: u32) -> SignedVote {
        Vote {
            kind: VoteKind::Precommit,
            height: 1,
            round,
            block: None,
            voter: RobotId(voter),
        }
        .sign(&key(voter as u8))
    }

    // A statement verified once is answered from the cache the next time; a bad signature is
    // refused and never remembered; the cache forgets its oldest statement past its capacity.
    #[test]
    fn verifier_caches_good_statements_only() {
        let mut verifier = Verifier::new(book(4), 2);
        verifier.verify(vote(1, 0)).unwrap();
        verifier.verify(vote(1, 0)).unwrap();
        assert_eq!(verifier.counts(), (1, 1));
        let mut forged = vote(1, 1);
        forged.signature = vote(2, 1).signature;
        assert!(verifier.verify(forged).is_err());
        assert!(verifier.verify(forged).is_err());
        verifier.verify(vote(2, 0)).unwrap();
        verifier.verify(vote(3, 0)).unwrap();
        // vote(1, 0) was evicted: checking it again costs a verification.
        let (checks, _) = verifier.counts();
        verifier.verify(vote(1, 0)).unwrap();
        assert_eq!(verifier.counts().0, checks + 1);
    }

    // In one batch, a value with a bad signature fails alone and names its signer's key.
    #[test]
    fn a_bad_value_fails_alone() {
        let mut values: Vec<SignedVote> = (0..4).map(|v| vote(v, 0)).collect();
        values[2].signature = values[1].signature;
        let verdicts = book(4).verify_all(values);
        assert!(verdicts[0].is_ok() && verdicts[1].is_ok() && verdicts[3].is_ok());
        let err = verdicts[2].as_ref().unwrap_err();
        assert!(matches!(err, LedgerError::BadSignature { .. }), "{err}");
    }

    // A signer outside the key book and a transaction missing a signature are refused.
    #[test]
    fn unknown_signer_and_missing_signature_refused() {
        assert!(matches!(
            book(2).verify(vote(3, 0)),
            Err(LedgerError::UnknownRobot { .. })
        ));
        let tx = Transaction {
            nonce: 0,
            body: TxBody::Observe(Observe {
                robot: RobotId(0),
                tick: 0,
                recognitions: Vec::new(),
            }),
        };
        let mut signed = tx.sign(&key(0), None);
        assert!(book(2).verify(signed.clone()).is_ok());
        signed.signatures.clear();
        assert!(matches!(
            book(2).verify(signed),
            Err(LedgerError::InvalidTx { .. })
        ));
    }
}
