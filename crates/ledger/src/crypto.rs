//! Hashes, keys and namespaced signatures.
//!
//! - [`Hash`]: a blake3-256 digest.
//! - [`Keypair`] wraps an ed25519 signing key; [`PublicKey`] and [`Signature`] are plain byte
//!   arrays so they encode canonically and compare cheaply.
//! - Every signature is made over `namespace tag || message` (see [`signed_message`]), where the
//!   tag is a fixed ASCII string ending in a NUL byte, one per purpose ([`Namespace`]). Because
//!   no tag is a prefix of another (a unit test checks this), a signature made for one purpose
//!   never verifies for another.
//!
//! Contract with the consensus layer (L2): `Keypair::from_seed`, `Keypair::public`, `sign`,
//! `verify`, `verify_batch`, `Namespace`. Adding a namespace is one line in [`Namespace::tag`]
//! plus the enum variant.
//!
//! Verification rules (docs/FORMAT.md section "Signatures"): a public key must decode to a
//! curve point that does not have small order, and a signature is checked with ed25519-dalek's
//! `verify_strict`. Batch verification uses ed25519-dalek's deterministic batch equation (its
//! random coefficients are derived from a transcript of the batch, not from a random source), so
//! every node reaches the same verdict on the same batch.

use std::fmt;

use ed25519_dalek::{Signer, SigningKey, VerifyingKey};

use crate::error::{LedgerError, Result};

/// Length of a blake3 digest, an ed25519 public key, and a seed.
pub const HASH_LEN: usize = 32;
/// Length of an ed25519 signature.
pub const SIGNATURE_LEN: usize = 64;

/// A blake3-256 digest.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Hash(pub [u8; HASH_LEN]);

impl Hash {
    /// All zeroes: the root of an empty merkle tree.
    pub const ZERO: Hash = Hash([0; HASH_LEN]);

    /// blake3 of `bytes`.
    pub fn of(bytes: &[u8]) -> Hash {
        Hash(*blake3::hash(bytes).as_bytes())
    }

    /// Lower-case hex, 64 characters.
    pub fn to_hex(&self) -> String {
        hex::encode(self.0)
    }

    /// Parses 64 hex characters.
    pub fn from_hex(text: &str) -> Option<Hash> {
        let mut out = [0u8; HASH_LEN];
        hex::decode_to_slice(text, &mut out).ok()?;
        Some(Hash(out))
    }
}

impl fmt::Display for Hash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_hex())
    }
}

impl fmt::Debug for Hash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Hash({})", &self.to_hex()[..16])
    }
}

/// An ed25519 public key (32 bytes, compressed Edwards y with the sign bit).
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PublicKey(pub [u8; HASH_LEN]);

impl PublicKey {
    pub fn to_hex(&self) -> String {
        hex::encode(self.0)
    }

    pub fn from_hex(text: &str) -> Option<PublicKey> {
        let mut out = [0u8; HASH_LEN];
        hex::decode_to_slice(text, &mut out).ok()?;
        Some(PublicKey(out))
    }

    /// The key as a curve point, rejecting bytes that are not a point and points of small order
    /// (a small-order key could "sign" many messages at once).
    pub fn to_verifying_key(&self) -> Result<VerifyingKey> {
        let key = VerifyingKey::from_bytes(&self.0)
            .map_err(|_| LedgerError::InvalidPublicKey { key: self.to_hex() })?;
        if key.is_weak() {
            return Err(LedgerError::InvalidPublicKey { key: self.to_hex() });
        }
        Ok(key)
    }
}

impl fmt::Display for PublicKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_hex())
    }
}

impl fmt::Debug for PublicKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PublicKey({})", &self.to_hex()[..16])
    }
}

/// An ed25519 signature (R || s, 64 bytes).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Signature(pub [u8; SIGNATURE_LEN]);

impl Signature {
    pub fn to_hex(&self) -> String {
        hex::encode(self.0)
    }

    pub fn from_hex(text: &str) -> Option<Signature> {
        let mut out = [0u8; SIGNATURE_LEN];
        hex::decode_to_slice(text, &mut out).ok()?;
        Some(Signature(out))
    }
}

impl fmt::Debug for Signature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Signature({})", &self.to_hex()[..16])
    }
}

/// A signing key. Hosts create it from 32 seed bytes they obtained (the ledger has no random
/// source); `Debug` never prints the secret.
#[derive(Clone)]
pub struct Keypair {
    signing: SigningKey,
}

impl Keypair {
    pub fn from_seed(seed: [u8; HASH_LEN]) -> Keypair {
        Keypair {
            signing: SigningKey::from_bytes(&seed),
        }
    }

    /// The 32 seed bytes, for hosts that store the key.
    pub fn seed(&self) -> [u8; HASH_LEN] {
        self.signing.to_bytes()
    }

    pub fn public(&self) -> PublicKey {
        PublicKey(self.signing.verifying_key().to_bytes())
    }
}

impl fmt::Debug for Keypair {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Keypair(public {})", self.public())
    }
}

/// The purpose of a signature. Each purpose has its own tag, prepended to the message before
/// signing, so that a signature made for one purpose never verifies for another.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Namespace {
    /// The author's signature on a transaction body.
    Tx,
    /// The helped robot's co-signature on an `Assist` transaction body.
    Assist,
    /// A leader's signature on a block proposal (consensus).
    Proposal,
    /// A committee member's prevote (consensus).
    Prevote,
    /// A committee member's vote / precommit that goes into a certificate (consensus).
    Vote,
    /// A round-change / timeout message (consensus).
    Timeout,
}

impl Namespace {
    /// Every namespace, for tests and documentation.
    pub const ALL: [Namespace; 6] = [
        Namespace::Tx,
        Namespace::Assist,
        Namespace::Proposal,
        Namespace::Prevote,
        Namespace::Vote,
        Namespace::Timeout,
    ];

    /// The exact tag bytes (ASCII, ending in NUL so that no tag is a prefix of another).
    pub const fn tag(self) -> &'static [u8] {
        match self {
            Namespace::Tx => b"_NAVCHAIN_TX\0",
            Namespace::Assist => b"_NAVCHAIN_ASSIST\0",
            Namespace::Proposal => b"_NAVCHAIN_PROPOSAL\0",
            Namespace::Prevote => b"_NAVCHAIN_PREVOTE\0",
            Namespace::Vote => b"_NAVCHAIN_VOTE\0",
            Namespace::Timeout => b"_NAVCHAIN_TIMEOUT\0",
        }
    }

    /// The tag without its NUL, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Namespace::Tx => "_NAVCHAIN_TX",
            Namespace::Assist => "_NAVCHAIN_ASSIST",
            Namespace::Proposal => "_NAVCHAIN_PROPOSAL",
            Namespace::Prevote => "_NAVCHAIN_PREVOTE",
            Namespace::Vote => "_NAVCHAIN_VOTE",
            Namespace::Timeout => "_NAVCHAIN_TIMEOUT",
        }
    }
}

/// The exact byte string that is signed: `namespace.tag() || message`.
pub fn signed_message(namespace: Namespace, message: &[u8]) -> Vec<u8> {
    let tag = namespace.tag();
    let mut out = Vec::with_capacity(tag.len() + message.len());
    out.extend_from_slice(tag);
    out.extend_from_slice(message);
    out
}

/// Signs `namespace.tag() || message`.
pub fn sign(keypair: &Keypair, namespace: Namespace, message: &[u8]) -> Signature {
    let bytes = signed_message(namespace, message);
    Signature(keypair.signing.sign(&bytes).to_bytes())
}

/// Checks one signature over `namespace.tag() || message` (strict ed25519 rules).
pub fn verify(
    public_key: &PublicKey,
    namespace: Namespace,
    message: &[u8],
    signature: &Signature,
) -> Result<()> {
    let key = public_key.to_verifying_key()?;
    verify_prepared(&key, namespace, message, signature)
}

/// [`verify`] with a key already decoded and checked by [`PublicKey::to_verifying_key`]. Decoding
/// a key (a square root in the field) costs about a third of a verification, and keys never
/// change after genesis: `State::verifying_key` hands out each robot's key decoded once.
pub fn verify_prepared(
    key: &VerifyingKey,
    namespace: Namespace,
    message: &[u8],
    signature: &Signature,
) -> Result<()> {
    let bytes = signed_message(namespace, message);
    let sig = ed25519_dalek::Signature::from_bytes(&signature.0);
    key.verify_strict(&bytes, &sig)
        .map_err(|_| LedgerError::BadSignature {
            signer: hex::encode(key.as_bytes()),
            namespace: namespace.name(),
        })
}

/// Checks many signatures at once with ed25519 batch verification (about twice as fast per
/// signature as one by one). On failure it checks them one by one to name the first bad signer;
/// if every one passes alone (a crafted batch), it still fails with `BatchVerifyFailed`, so the
/// verdict depends only on the batch.
pub fn verify_batch<M: AsRef<[u8]>>(items: &[(PublicKey, Namespace, M, Signature)]) -> Result<()> {
    if items.is_empty() {
        return Ok(());
    }
    let mut keys = Vec::with_capacity(items.len());
    for (public_key, _, _, _) in items {
        keys.push(public_key.to_verifying_key()?);
    }
    let messages: Vec<Vec<u8>> = items
        .iter()
        .map(|(_, namespace, message, _)| signed_message(*namespace, message.as_ref()))
        .collect();
    verify_batch_prepared(&keys, &messages, items.iter().map(|item| &item.3), || {
        for (public_key, namespace, message, signature) in items {
            verify(public_key, *namespace, message.as_ref(), signature)?;
        }
        Ok(())
    })
}

/// Batch-verifies messages that already carry their namespace tag (see [`signed_message`]);
/// used by the state transition, which builds the signed bytes once per block.
pub(crate) fn verify_batch_prepared<'a>(
    keys: &[VerifyingKey],
    signed_messages: &[Vec<u8>],
    signatures: impl Iterator<Item = &'a Signature>,
    name_culprit: impl FnOnce() -> Result<()>,
) -> Result<()> {
    let sigs: Vec<ed25519_dalek::Signature> = signatures
        .map(|s| ed25519_dalek::Signature::from_bytes(&s.0))
        .collect();
    let refs: Vec<&[u8]> = signed_messages.iter().map(Vec::as_slice).collect();
    if ed25519_dalek::verify_batch(&refs, &sigs, keys).is_ok() {
        return Ok(());
    }
    name_culprit()?;
    Err(LedgerError::BatchVerifyFailed { count: sigs.len() })
}

/// Most verified signatures a [`SigCache`] remembers; the oldest is forgotten first. A round of
/// a 100-member committee holds about 200 signatures, so this spans many heights.
pub const SIG_CACHE_CAPACITY: usize = 65_536;

/// Signatures already found valid, so that a host that hands one message to many engines (the
/// simulated network) or sees one vote many times checks each signature once.
///
/// An entry is blake3(public key || signature || namespace tag || message): the whole statement
/// "this key signed these bytes with this signature". A hit is as good as a verification because
/// verification is a pure function of those bytes. Bounded by a capacity (FIFO eviction); it is
/// plain data (no lock, no clock), so a host owns it and decides who shares it.
#[derive(Debug, Clone)]
pub struct SigCache {
    capacity: usize,
    known: std::collections::BTreeSet<Hash>,
    order: std::collections::VecDeque<Hash>,
    checks: u64,
    hits: u64,
}

impl Default for SigCache {
    fn default() -> Self {
        SigCache::new(SIG_CACHE_CAPACITY)
    }
}

impl SigCache {
    /// An empty cache of at most `capacity` entries (at least one).
    pub fn new(capacity: usize) -> SigCache {
        SigCache {
            capacity: capacity.max(1),
            known: std::collections::BTreeSet::new(),
            order: std::collections::VecDeque::new(),
            checks: 0,
            hits: 0,
        }
    }

    /// The cache key of one signed statement.
    pub fn key(
        public_key: &PublicKey,
        namespace: Namespace,
        message: &[u8],
        signature: &Signature,
    ) -> Hash {
        let mut hasher = blake3::Hasher::new();
        hasher.update(&public_key.0);
        hasher.update(&signature.0);
        hasher.update(namespace.tag());
        hasher.update(message);
        Hash(*hasher.finalize().as_bytes())
    }

    /// [`verify`], answered from the cache when this exact statement was verified before; a
    /// signature that verifies is remembered, one that fails is not (it fails again next time).
    pub fn verify(
        &mut self,
        public_key: &PublicKey,
        namespace: Namespace,
        message: &[u8],
        signature: &Signature,
    ) -> Result<()> {
        let key = SigCache::key(public_key, namespace, message, signature);
        if self.known.contains(&key) {
            self.hits += 1;
            return Ok(());
        }
        self.checks += 1;
        verify(public_key, namespace, message, signature)?;
        self.insert(key);
        Ok(())
    }

    /// Remembers a statement known to be valid (for example one this host signed itself).
    pub fn insert(&mut self, key: Hash) {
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

    pub fn contains(&self, key: &Hash) -> bool {
        self.known.contains(key)
    }

    pub fn len(&self) -> usize {
        self.known.len()
    }

    pub fn is_empty(&self) -> bool {
        self.known.is_empty()
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// (signatures actually verified, lookups answered from the cache).
    pub fn counts(&self) -> (u64, u64) {
        (self.checks, self.hits)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    fn key(n: u8) -> Keypair {
        Keypair::from_seed([n; 32])
    }

    // A cached verification answers hits without verifying, never caches a bad signature, and
    // forgets the oldest entry past its capacity.
    #[test]
    fn sig_cache_hits_refuses_and_evicts() {
        let kp = key(3);
        let mut cache = SigCache::new(2);
        let sig = sign(&kp, Namespace::Vote, b"a");
        cache
            .verify(&kp.public(), Namespace::Vote, b"a", &sig)
            .unwrap();
        cache
            .verify(&kp.public(), Namespace::Vote, b"a", &sig)
            .unwrap();
        assert_eq!(cache.counts(), (1, 1));
        // The same signature under another namespace or message is a different statement.
        assert!(
            cache
                .verify(&kp.public(), Namespace::Prevote, b"a", &sig)
                .is_err()
        );
        assert!(
            cache
                .verify(&kp.public(), Namespace::Vote, b"b", &sig)
                .is_err()
        );
        assert_eq!(cache.len(), 1);
        for m in [b"x", b"y"] {
            let s = sign(&kp, Namespace::Vote, m);
            cache.verify(&kp.public(), Namespace::Vote, m, &s).unwrap();
        }
        assert_eq!(cache.len(), 2);
        assert!(!cache.contains(&SigCache::key(&kp.public(), Namespace::Vote, b"a", &sig)));
    }

    // Proves a signature verifies under its own namespace and key and under no other namespace.
    #[test]
    fn namespaces_separate_signatures() {
        let kp = key(1);
        let sig = sign(&kp, Namespace::Vote, b"block");
        verify(&kp.public(), Namespace::Vote, b"block", &sig).unwrap();
        for ns in Namespace::ALL {
            if ns != Namespace::Vote {
                assert!(verify(&kp.public(), ns, b"block", &sig).is_err(), "{ns:?}");
            }
        }
        assert!(verify(&key(2).public(), Namespace::Vote, b"block", &sig).is_err());
        assert!(verify(&kp.public(), Namespace::Vote, b"blocK", &sig).is_err());
    }

    // Proves no tag is a prefix of another, which is what makes tag || message unambiguous.
    #[test]
    fn tags_are_prefix_free() {
        for a in Namespace::ALL {
            assert_eq!(a.tag().last(), Some(&0u8));
            assert_eq!(&a.tag()[..a.tag().len() - 1], a.name().as_bytes());
            for b in Namespace::ALL {
                if a != b {
                    assert!(!b.tag().starts_with(a.tag()), "{a:?} prefixes {b:?}");
                }
            }
        }
    }

    // Proves batch verification accepts a good batch and rejects one with a single bad entry.
    #[test]
    fn batch_accepts_good_rejects_bad() {
        let mut items: Vec<(PublicKey, Namespace, Vec<u8>, Signature)> = (0..8u8)
            .map(|i| {
                let kp = key(i + 10);
                let msg = vec![i; 5];
                let sig = sign(&kp, Namespace::Tx, &msg);
                (kp.public(), Namespace::Tx, msg, sig)
            })
            .collect();
        verify_batch(&items).unwrap();
        items[3].2[0] ^= 1;
        let err = verify_batch(&items).unwrap_err();
        assert!(matches!(err, LedgerError::BadSignature { .. }), "{err}");
    }

    // Proves the all-zero key (small order) is refused instead of verifying anything.
    #[test]
    fn weak_key_rejected() {
        let mut bytes = [0u8; 32];
        bytes[0] = 1; // the identity point
        assert!(PublicKey(bytes).to_verifying_key().is_err());
    }
}
