//! The Assist agreement: how two robots' nodes come to sign one `Assist` over the network
//! (docs/NETWORK.md section 6, bytes in docs/FORMAT.md section 10).
//!
//! An `Assist` needs two signatures: the helper's, as its author, and the helped robot's, so
//! that no robot can inflate the alpha it is given. Each node signs only for its own robot:
//!
//! 1. The helped robot's node asks ([`AssistAsk`], signed by the helped robot under
//!    `_NAVCHAIN_ASSIST_ASK`): "you, `helper`, and I both see these landmarks; offer me an
//!    Assist".
//! 2. The helper's node checks the landmarks against what its own robot recognizes now, and
//!    either offers the `Assist` transaction, signed as its author ([`AssistOffer`]: the
//!    transaction and the helper's `_NAVCHAIN_TX` signature), or refuses ([`AssistRefusal`]).
//! 3. The asker co-signs an offer it still agrees with (`_NAVCHAIN_ASSIST`) and submits the
//!    whole transaction.
//!
//! This module defines the values and their encodings; what a node agrees to is decided by the
//! consensus crate's robot agent, and signatures are checked in [`crate::verify`].

use navchain_core::{Hash, LandmarkId, RobotId};

use crate::codec::{Decode, Encode, Reader, put_list, put_u8, put_u64, put_version};
use crate::crypto::{Keypair, Namespace, Signature, sign};
use crate::error::DecodeError;
use crate::tx::{ASSIST_LANDMARKS_MAX, Assist, SignedTx, Transaction, TxBody};

/// "Offer me an `Assist`": sent by the `helped` robot's node to the `helper`'s.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AssistAsk {
    /// The team's genesis hash, so an ask is never taken for another team.
    pub team: Hash,
    pub helper: RobotId,
    pub helped: RobotId,
    /// The asker's logical time when it asked.
    pub tick: u64,
    /// The landmarks both robots claim, as the asker sees them: sorted, no repeats, at least one.
    pub landmarks: Vec<LandmarkId>,
    /// The helped robot's signature over [`AssistAsk::signed_bytes`].
    pub signature: Signature,
}

impl AssistAsk {
    /// The asker signs `version | team | helper | helped | tick | landmarks`.
    pub fn signed_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(53 + 4 * self.landmarks.len());
        put_version(&mut out);
        self.team.encode(&mut out);
        self.helper.encode(&mut out);
        self.helped.encode(&mut out);
        put_u64(&mut out, self.tick);
        put_list(&mut out, &self.landmarks);
        out
    }

    /// An ask signed with the helped robot's key.
    pub fn sign(
        team: Hash,
        helper: RobotId,
        helped: RobotId,
        tick: u64,
        landmarks: Vec<LandmarkId>,
        keypair: &Keypair,
    ) -> AssistAsk {
        let mut ask = AssistAsk {
            team,
            helper,
            helped,
            tick,
            landmarks,
            signature: Signature([0; 64]),
        };
        ask.signature = sign(keypair, Namespace::AssistAsk, &ask.signed_bytes());
        ask
    }
}

impl Encode for AssistAsk {
    fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.signed_bytes());
        self.signature.encode(out);
    }
}

impl Decode for AssistAsk {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("assist ask")?;
        Ok(AssistAsk {
            team: Hash::decode(r)?,
            helper: RobotId(r.u32("assist ask helper")?),
            helped: RobotId(r.u32("assist ask helped")?),
            tick: r.u64("assist ask tick")?,
            landmarks: r.list(ASSIST_LANDMARKS_MAX, "assist ask landmarks")?,
            signature: Signature::decode(r)?,
        })
    }
}

/// An `Assist` transaction signed by its author, the helper, waiting for the helped robot's
/// co-signature.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AssistOffer {
    /// The team's genesis hash.
    pub team: Hash,
    /// Always an `Assist` (decoding refuses any other kind).
    pub tx: Transaction,
    /// The helper's `_NAVCHAIN_TX` signature over the transaction bytes (the first signature of
    /// the finished `SignedTx`).
    pub signature: Signature,
}

impl AssistOffer {
    /// The offer of `assist` at the helper's `nonce`, signed with the helper's key.
    pub fn sign(team: Hash, nonce: u64, assist: Assist, helper_key: &Keypair) -> AssistOffer {
        let tx = Transaction {
            nonce,
            body: TxBody::Assist(assist),
        };
        let signature = sign(helper_key, Namespace::Tx, &tx.to_bytes());
        AssistOffer {
            team,
            tx,
            signature,
        }
    }

    /// The `Assist` offered.
    pub fn assist(&self) -> Option<&Assist> {
        match &self.tx.body {
            TxBody::Assist(assist) => Some(assist),
            _ => None,
        }
    }

    /// The finished transaction: the helper's signature, then the helped robot's co-signature.
    pub fn cosign(self, helped_key: &Keypair) -> SignedTx {
        let cosignature = sign(helped_key, Namespace::Assist, &self.tx.to_bytes());
        SignedTx {
            tx: self.tx,
            signatures: vec![self.signature, cosignature],
        }
    }
}

impl Encode for AssistOffer {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        self.team.encode(out);
        self.tx.encode(out);
        self.signature.encode(out);
    }
}

impl Decode for AssistOffer {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("assist offer")?;
        let team = Hash::decode(r)?;
        let tx = Transaction::decode(r)?;
        if !matches!(tx.body, TxBody::Assist(_)) {
            return Err(DecodeError::NonCanonical {
                what: "assist offer",
                reason: "the offered transaction is not an Assist",
            });
        }
        Ok(AssistOffer {
            team,
            tx,
            signature: Signature::decode(r)?,
        })
    }
}

/// Why a helper's node refused an ask. Refusing is normal: the helper's robot may no longer see
/// the landmarks, or not yet have observed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum AssistRefusal {
    /// The helper's robot does not recognize enough of the asked landmarks now.
    NotSeen = 1,
    /// The helper's robot has no current observation (none yet, or too old).
    NoObservation = 2,
    /// The asker asked too often.
    RateLimited = 3,
    /// The helper's node has too many of its own transactions waiting for a block.
    Busy = 4,
    /// The ask is not for this robot, or names robots that cannot assist each other.
    Invalid = 5,
}

impl AssistRefusal {
    pub const ALL: [AssistRefusal; 5] = [
        AssistRefusal::NotSeen,
        AssistRefusal::NoObservation,
        AssistRefusal::RateLimited,
        AssistRefusal::Busy,
        AssistRefusal::Invalid,
    ];

    /// The name used in telemetry and docs.
    pub fn name(self) -> &'static str {
        match self {
            AssistRefusal::NotSeen => "not_seen",
            AssistRefusal::NoObservation => "no_observation",
            AssistRefusal::RateLimited => "rate_limited",
            AssistRefusal::Busy => "busy",
            AssistRefusal::Invalid => "invalid",
        }
    }
}

impl Encode for AssistRefusal {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u8(out, *self as u8);
    }
}

impl Decode for AssistRefusal {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("assist refusal")?;
        let tag = r.u8("assist refusal reason")?;
        AssistRefusal::ALL
            .into_iter()
            .find(|reason| *reason as u8 == tag)
            .ok_or(DecodeError::BadTag {
                what: "assist refusal reason",
                tag,
            })
    }
}

/// Largest encoded [`AssistAsk`]: version, team, two robots, tick, the longest landmark list,
/// signature.
pub const ASSIST_ASK_BYTES_MAX: usize =
    1 + 32 + 4 + 4 + 8 + 4 + 4 * ASSIST_LANDMARKS_MAX as usize + 64;
/// Largest encoded [`AssistOffer`]: version, team, the largest `Assist` transaction, signature.
pub const ASSIST_OFFER_BYTES_MAX: usize =
    1 + 32 + (1 + 1 + 8 + 4 + 4 + 4 + 4 * ASSIST_LANDMARKS_MAX as usize + 8) + 64;

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::codec::from_bytes;

    fn key(n: u8) -> Keypair {
        Keypair::from_seed([n; 32])
    }

    fn assist() -> Assist {
        Assist {
            helper: RobotId(1),
            helped: RobotId(2),
            landmarks: vec![LandmarkId(3), LandmarkId(9)],
            tick: 40,
        }
    }

    #[test]
    fn ask_offer_and_refusal_round_trip() {
        // Proves each value decodes to itself and that the bound constants cover the largest.
        let ask = AssistAsk::sign(
            Hash([4; 32]),
            RobotId(1),
            RobotId(2),
            39,
            vec![LandmarkId(3), LandmarkId(9)],
            &key(2),
        );
        assert_eq!(from_bytes::<AssistAsk>(&ask.to_bytes()).unwrap(), ask);
        let offer = AssistOffer::sign(Hash([4; 32]), 7, assist(), &key(1));
        assert_eq!(from_bytes::<AssistOffer>(&offer.to_bytes()).unwrap(), offer);
        for reason in AssistRefusal::ALL {
            assert_eq!(
                from_bytes::<AssistRefusal>(&reason.to_bytes()).unwrap(),
                reason
            );
        }
        let widest: Vec<LandmarkId> = (0..ASSIST_LANDMARKS_MAX).map(LandmarkId).collect();
        let big = AssistAsk::sign(
            Hash([0; 32]),
            RobotId(0),
            RobotId(1),
            0,
            widest.clone(),
            &key(1),
        );
        assert_eq!(big.to_bytes().len(), ASSIST_ASK_BYTES_MAX);
        let big = AssistOffer::sign(
            Hash([0; 32]),
            0,
            Assist {
                landmarks: widest,
                ..assist()
            },
            &key(1),
        );
        assert_eq!(big.to_bytes().len(), ASSIST_OFFER_BYTES_MAX);
    }

    #[test]
    fn an_offer_of_another_kind_is_refused() {
        // Proves an "offer" that carries an Observe never decodes, so no node co-signs one.
        let tx = Transaction {
            nonce: 0,
            body: TxBody::Observe(crate::tx::Observe {
                robot: RobotId(1),
                tick: 0,
                recognitions: Vec::new(),
            }),
        };
        let mut bytes = Vec::new();
        put_version(&mut bytes);
        Hash([0; 32]).encode(&mut bytes);
        tx.encode(&mut bytes);
        Signature([0; 64]).encode(&mut bytes);
        assert!(matches!(
            from_bytes::<AssistOffer>(&bytes),
            Err(DecodeError::NonCanonical { .. })
        ));
    }

    #[test]
    fn a_cosigned_offer_is_the_transaction_both_sign() {
        // Proves the finished transaction carries the helper's signature then the helped
        // robot's, exactly as `Transaction::sign` with both keys makes it.
        let offer = AssistOffer::sign(Hash([4; 32]), 7, assist(), &key(1));
        let tx = offer.tx.clone();
        assert_eq!(offer.cosign(&key(2)), tx.sign(&key(1), Some(&key(2))));
    }
}
