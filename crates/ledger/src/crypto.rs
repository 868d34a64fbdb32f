//! Keys and namespaced signatures.
//!
//! - [`Keypair`] wraps an ed25519 signing key; [`PublicKey`] and [`Signature`] are plain byte
//!   arrays so they encode canonically and compare cheaply. Hashes are navchain-core's `Hash`.
//! - Every signature is made over `namespace tag || message` (see [`signed_message`]), where the
//!   tag is a fixed ASCII string ending in a NUL byte, one per purpose ([`Namespace`]). Because
//!   no tag is a prefix of another (a unit test checks this), a signature made for one purpose
//!   never verifies for another.
//!
//! Signatures are checked in one place, [`crate::verify`]: this module only signs, and checks
//! one raw signature for readers of exported data ([`verify_signature`]).
//!
//! Verification rules (docs/FORMAT.md section "Signatures"): a public key must decode to a
//! curve point that does not have small order, and a signature is checked with ed25519-dalek's
//! `verify_strict`.

use std::fmt;

use ed25519_dalek::{Signer, SigningKey, VerifyingKey};
use navchain_core::HASH_LEN;

use crate::codec::{Decode, Encode, Reader};
use crate::error::{DecodeError, LedgerError, Result};

/// Length of an ed25519 signature.
pub const SIGNATURE_LEN: usize = 64;

/// An ed25519 public key (32 bytes, compressed Edwards y with the sign bit).
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PublicKey(pub [u8; HASH_LEN]);

impl PublicKey {
    pub fn to_hex(&self) -> String {
        navchain_core::ids::to_hex(&self.0)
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
        let hex = self.to_hex();
        write!(f, "PublicKey({})", hex.get(..16).unwrap_or(&hex))
    }
}

/// An ed25519 signature (R || s, 64 bytes).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Signature(pub [u8; SIGNATURE_LEN]);

impl Signature {
    pub fn to_hex(&self) -> String {
        navchain_core::ids::to_hex(&self.0)
    }

    pub fn from_hex(text: &str) -> Option<Signature> {
        let mut out = [0u8; SIGNATURE_LEN];
        hex::decode_to_slice(text, &mut out).ok()?;
        Some(Signature(out))
    }
}

impl fmt::Debug for Signature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let hex = self.to_hex();
        write!(f, "Signature({})", hex.get(..16).unwrap_or(&hex))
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
    /// A robot's request for finalized blocks (consensus catch-up).
    Sync,
    /// A robot's request that a teammate offer it an `Assist` (the Assist agreement).
    AssistAsk,
}

impl Namespace {
    /// Every namespace, for tests and documentation.
    pub const ALL: [Namespace; 7] = [
        Namespace::Tx,
        Namespace::Assist,
        Namespace::Proposal,
        Namespace::Prevote,
        Namespace::Vote,
        Namespace::Sync,
        Namespace::AssistAsk,
    ];

    /// The exact tag bytes (ASCII, ending in NUL so that no tag is a prefix of another).
    pub const fn tag(self) -> &'static [u8] {
        match self {
            Namespace::Tx => b"_NAVCHAIN_TX\0",
            Namespace::Assist => b"_NAVCHAIN_ASSIST\0",
            Namespace::Proposal => b"_NAVCHAIN_PROPOSAL\0",
            Namespace::Prevote => b"_NAVCHAIN_PREVOTE\0",
            Namespace::Vote => b"_NAVCHAIN_VOTE\0",
            Namespace::Sync => b"_NAVCHAIN_SYNC\0",
            Namespace::AssistAsk => b"_NAVCHAIN_ASSIST_ASK\0",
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
            Namespace::Sync => "_NAVCHAIN_SYNC",
            Namespace::AssistAsk => "_NAVCHAIN_ASSIST_ASK",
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

/// Checks one raw signature over `namespace.tag() || message` (strict ed25519 rules). For
/// readers of exported data (`export::check_line` checks a chain.jsonl line from its hex
/// fields); a node admits values only through a [`Verifier`].
pub fn verify_signature(
    public_key: &PublicKey,
    namespace: Namespace,
    message: &[u8],
    signature: &Signature,
) -> Result<()> {
    let key = public_key.to_verifying_key()?;
    verify_tagged(
        &key,
        &signed_message(namespace, message),
        signature,
        namespace,
    )
}

pub(crate) fn verify_tagged(
    key: &VerifyingKey,
    tagged: &[u8],
    signature: &Signature,
    namespace: Namespace,
) -> Result<()> {
    let sig = ed25519_dalek::Signature::from_bytes(&signature.0);
    key.verify_strict(tagged, &sig)
        .map_err(|_| LedgerError::BadSignature {
            signer: navchain_core::ids::to_hex(key.as_bytes()),
            namespace: namespace.name(),
        })
}

impl Encode for PublicKey {
    fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.0);
    }
}

impl Decode for PublicKey {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(PublicKey(r.array::<HASH_LEN>("public key")?))
    }
}

impl Encode for Signature {
    fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.0);
    }
}

impl Decode for Signature {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Signature(r.array::<SIGNATURE_LEN>("signature")?))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    fn key(n: u8) -> Keypair {
        Keypair::from_seed([n; 32])
    }

    // Proves a signature verifies under its own namespace and key and under no other namespace.
    #[test]
    fn namespaces_separate_signatures() {
        let kp = key(1);
        let sig = sign(&kp, Namespace::Vote, b"block");
        verify_signature(&kp.public(), Namespace::Vote, b"block", &sig).unwrap();
        for ns in Namespace::ALL {
            if ns != Namespace::Vote {
                assert!(
                    verify_signature(&kp.public(), ns, b"block", &sig).is_err(),
                    "{ns:?}"
                );
            }
        }
        assert!(verify_signature(&key(2).public(), Namespace::Vote, b"block", &sig).is_err());
        assert!(verify_signature(&kp.public(), Namespace::Vote, b"blocK", &sig).is_err());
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

    // Proves the identity point (small order) is refused instead of verifying anything.
    #[test]
    fn weak_key_rejected() {
        let mut bytes = [0u8; 32];
        bytes[0] = 1;
        assert!(PublicKey(bytes).to_verifying_key().is_err());
    }
}
