//! What makes a block final and what proves misbehaviour: votes, signed proposal ids,
//! certificates and equivocation proofs. They live with the ledger because the ledger stores
//! and checks them: a finalized block is kept with its [`Certificate`], and an `Evidence`
//! transaction carries an [`Equivocation`]. The consensus engine (navchain-consensus) makes
//! them; the byte layouts are in docs/FORMAT.md, section "Consensus messages". What is signed:
//! - a proposal: the encoding of its [`ProposalId`] (which commits to the block hash, not to the
//!   block bytes, so that an equivocation proof stays small), under [`Namespace::Proposal`];
//! - a prevote: the encoding of its [`Vote`], under [`Namespace::Prevote`];
//! - a precommit: the encoding of its [`Vote`], under [`Namespace::Vote`]. Precommits are the
//!   votes that go into a [`Certificate`].

use navchain_core::{Hash, RobotId};

use crate::codec::{
    Decode, Encode, Reader, put_list, put_option, put_u8, put_u32, put_u64, put_version,
};
use crate::committee::{COMMITTEE_SIZE_MAX, Committee, is_quorum};
use crate::crypto::{self, Keypair, Namespace, Signature};
use crate::error::{DecodeError, LedgerError, Result};

/// The most votes a certificate may hold: one per member of the largest committee.
pub const CERTIFICATE_VOTES_MAX: u32 = COMMITTEE_SIZE_MAX;

/// The two kinds of vote of a Tendermint round.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum VoteKind {
    Prevote,
    Precommit,
}

impl VoteKind {
    /// Prevotes and precommits are signed under different namespaces, so that a prevote can never
    /// be passed off as a precommit in a certificate.
    pub fn namespace(self) -> Namespace {
        match self {
            VoteKind::Prevote => Namespace::Prevote,
            VoteKind::Precommit => Namespace::Vote,
        }
    }

    fn tag(self) -> u8 {
        match self {
            VoteKind::Prevote => 0,
            VoteKind::Precommit => 1,
        }
    }
}

impl Encode for VoteKind {
    fn encode(&self, out: &mut Vec<u8>) {
        put_u8(out, self.tag());
    }
}

impl Decode for VoteKind {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        match r.u8("vote kind")? {
            0 => Ok(VoteKind::Prevote),
            1 => Ok(VoteKind::Precommit),
            tag => Err(DecodeError::BadTag {
                what: "vote kind",
                tag,
            }),
        }
    }
}

/// A vote: for a block hash, or for nil (`block: None`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Vote {
    pub kind: VoteKind,
    pub height: u64,
    pub round: u32,
    pub block: Option<Hash>,
    pub voter: RobotId,
}

impl Encode for Vote {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        self.kind.encode(out);
        put_u64(out, self.height);
        put_u32(out, self.round);
        put_option(out, &self.block);
        self.voter.encode(out);
    }
}

impl Decode for Vote {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("vote")?;
        Ok(Vote {
            kind: VoteKind::decode(r)?,
            height: r.u64("vote height")?,
            round: r.u32("vote round")?,
            block: r.option("vote block")?,
            voter: RobotId(r.u32("vote voter")?),
        })
    }
}

impl Vote {
    /// Signs the vote with the voter's key.
    pub fn sign(self, keypair: &Keypair) -> SignedVote {
        let signature = crypto::sign(keypair, self.kind.namespace(), &self.to_bytes());
        SignedVote {
            vote: self,
            signature,
        }
    }
}

/// A vote with its author's signature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SignedVote {
    pub vote: Vote,
    pub signature: Signature,
}

impl SignedVote {
    /// The exact byte string that was signed (namespace tag then vote encoding), for export.
    pub fn signed_message(&self) -> Vec<u8> {
        crypto::signed_message(self.vote.kind.namespace(), &self.vote.to_bytes())
    }
}

impl Encode for SignedVote {
    fn encode(&self, out: &mut Vec<u8>) {
        self.vote.encode(out);
        self.signature.encode(out);
    }
}

impl Decode for SignedVote {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(SignedVote {
            vote: Vote::decode(r)?,
            signature: Signature::decode(r)?,
        })
    }
}

/// What a proposer signs: which block it proposes at (height, round), and the round of the
/// polka that justifies re-proposing a block (`pol_round`, Tendermint's `validRound`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ProposalId {
    pub height: u64,
    pub round: u32,
    pub pol_round: Option<u32>,
    pub proposer: RobotId,
    pub block_hash: Hash,
}

impl Encode for ProposalId {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u64(out, self.height);
        put_u32(out, self.round);
        put_option(out, &self.pol_round);
        self.proposer.encode(out);
        self.block_hash.encode(out);
    }
}

impl Decode for ProposalId {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("proposal")?;
        Ok(ProposalId {
            height: r.u64("proposal height")?,
            round: r.u32("proposal round")?,
            pol_round: r.option("proposal pol_round")?,
            proposer: RobotId(r.u32("proposal proposer")?),
            block_hash: Hash::decode(r)?,
        })
    }
}

impl ProposalId {
    pub fn sign(self, keypair: &Keypair) -> SignedProposalId {
        let signature = crypto::sign(keypair, Namespace::Proposal, &self.to_bytes());
        SignedProposalId {
            id: self,
            signature,
        }
    }
}

/// A proposal id with the proposer's signature: the small, block-free form of a proposal that
/// gossip and equivocation proofs carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SignedProposalId {
    pub id: ProposalId,
    pub signature: Signature,
}

impl Encode for SignedProposalId {
    fn encode(&self, out: &mut Vec<u8>) {
        self.id.encode(out);
        self.signature.encode(out);
    }
}

impl Decode for SignedProposalId {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(SignedProposalId {
            id: ProposalId::decode(r)?,
            signature: Signature::decode(r)?,
        })
    }
}

/// A certificate: precommits of more than 2/3 of the committee's power for one block at one
/// (height, round). Its block is final.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Certificate {
    pub height: u64,
    pub round: u32,
    pub block_hash: Hash,
    /// Sorted by voter, one per voter.
    pub votes: Vec<SignedVote>,
}

impl Encode for Certificate {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u64(out, self.height);
        put_u32(out, self.round);
        self.block_hash.encode(out);
        put_list(out, &self.votes);
    }
}

impl Decode for Certificate {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("certificate")?;
        Ok(Certificate {
            height: r.u64("certificate height")?,
            round: r.u32("certificate round")?,
            block_hash: Hash::decode(r)?,
            votes: r.list(CERTIFICATE_VOTES_MAX, "certificate votes")?,
        })
    }
}

impl Certificate {
    /// Checks that the certificate finalizes its block under `committee`: every vote is a
    /// precommit for this block at this (height, round), by a distinct member, and their power
    /// is more than 2/3. Signatures are not looked at: they were checked where the votes entered
    /// (a `Verified` certificate, see `crypto`).
    pub fn check_quorum(&self, committee: &Committee) -> Result<()> {
        let mut power: u64 = 0;
        let mut seen = std::collections::BTreeSet::new();
        for signed in &self.votes {
            let vote = &signed.vote;
            if vote.height != self.height || vote.round != self.round {
                return Err(LedgerError::VoteOutOfPlace {
                    what: "certificate",
                    vote_height: vote.height,
                    vote_round: vote.round,
                    expected_height: self.height,
                    expected_round: self.round,
                });
            }
            if vote.kind != VoteKind::Precommit || vote.block != Some(self.block_hash) {
                return Err(LedgerError::VoteNotForBlock {
                    what: "certificate",
                    voter: vote.voter,
                    expected: self.block_hash,
                });
            }
            if !seen.insert(vote.voter) {
                return Err(LedgerError::DuplicateVoter {
                    what: "certificate",
                    voter: vote.voter,
                });
            }
            let member = committee
                .member(vote.voter)
                .ok_or(LedgerError::UnknownVoter {
                    what: "certificate",
                    voter: vote.voter,
                })?;
            power = power.saturating_add(member.power);
        }
        let total_power = committee.total_power;
        if !is_quorum(power, total_power) {
            return Err(LedgerError::InsufficientPower {
                what: "certificate",
                power,
                total_power,
            });
        }
        Ok(())
    }

    /// The power behind the certificate, counted against `committee` (0 for non-members).
    pub fn power(&self, committee: &Committee) -> u64 {
        self.votes
            .iter()
            .map(|v| committee.power_of(v.vote.voter))
            .fold(0u64, u64::saturating_add)
    }
}

/// Proof that one author signed two conflicting messages for one (height, round): two proposals
/// of different blocks (or different `pol_round`), or two votes of one kind for different
/// values. Either is impossible for an honest node, so the proof slashes its author.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Equivocation {
    Proposals(SignedProposalId, SignedProposalId),
    Votes(SignedVote, SignedVote),
}

impl Equivocation {
    /// Builds a canonical proof (the two messages in byte order), so that every node that finds
    /// the same equivocation builds the same proof.
    pub fn proposals(a: SignedProposalId, b: SignedProposalId) -> Equivocation {
        if a.to_bytes() <= b.to_bytes() {
            Equivocation::Proposals(a, b)
        } else {
            Equivocation::Proposals(b, a)
        }
    }

    /// See [`Equivocation::proposals`].
    pub fn votes(a: SignedVote, b: SignedVote) -> Equivocation {
        if a.to_bytes() <= b.to_bytes() {
            Equivocation::Votes(a, b)
        } else {
            Equivocation::Votes(b, a)
        }
    }

    /// The robot that signed both messages.
    pub fn offender(&self) -> RobotId {
        match self {
            Equivocation::Proposals(a, _) => a.id.proposer,
            Equivocation::Votes(a, _) => a.vote.voter,
        }
    }

    pub fn height(&self) -> u64 {
        match self {
            Equivocation::Proposals(a, _) => a.id.height,
            Equivocation::Votes(a, _) => a.vote.height,
        }
    }

    pub fn round(&self) -> u32 {
        match self {
            Equivocation::Proposals(a, _) => a.id.round,
            Equivocation::Votes(a, _) => a.vote.round,
        }
    }

    /// Checks that the two messages conflict: same author, height, round and kind, different
    /// content. Both signatures are the offender's by construction of a `Verified` proof (the
    /// `Evidence` transaction that carries it lists them among its signatures, see `crypto`).
    pub fn check_conflict(&self) -> Result<()> {
        match self {
            Equivocation::Proposals(a, b) => {
                let (x, y) = (&a.id, &b.id);
                if x.proposer != y.proposer {
                    return Err(LedgerError::NotEquivocation {
                        reason: "two proposers",
                    });
                }
                if x.height != y.height || x.round != y.round {
                    return Err(LedgerError::NotEquivocation {
                        reason: "different height or round",
                    });
                }
                if x == y {
                    return Err(LedgerError::NotEquivocation {
                        reason: "the same proposal twice",
                    });
                }
                Ok(())
            }
            Equivocation::Votes(a, b) => {
                let (x, y) = (&a.vote, &b.vote);
                if x.voter != y.voter {
                    return Err(LedgerError::NotEquivocation {
                        reason: "two voters",
                    });
                }
                if x.height != y.height || x.round != y.round || x.kind != y.kind {
                    return Err(LedgerError::NotEquivocation {
                        reason: "different height, round or vote kind",
                    });
                }
                if x.block == y.block {
                    return Err(LedgerError::NotEquivocation {
                        reason: "the same vote twice",
                    });
                }
                Ok(())
            }
        }
    }

    /// A digest that names this proof, for deduplication.
    pub fn id(&self) -> Hash {
        Hash::of(&self.to_bytes())
    }
}

impl Encode for Equivocation {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        match self {
            Equivocation::Proposals(a, b) => {
                put_u8(out, 0);
                a.encode(out);
                b.encode(out);
            }
            Equivocation::Votes(a, b) => {
                put_u8(out, 1);
                a.encode(out);
                b.encode(out);
            }
        }
    }
}

impl Decode for Equivocation {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("equivocation")?;
        match r.u8("equivocation kind")? {
            0 => Ok(Equivocation::Proposals(
                SignedProposalId::decode(r)?,
                SignedProposalId::decode(r)?,
            )),
            1 => Ok(Equivocation::Votes(
                SignedVote::decode(r)?,
                SignedVote::decode(r)?,
            )),
            tag => Err(DecodeError::BadTag {
                what: "equivocation kind",
                tag,
            }),
        }
    }
}
