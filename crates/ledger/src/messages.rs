//! Consensus messages: proposals, votes, certificates, equivocation proofs, sync, and the wire
//! envelope [`NetMessage`].
//!
//! Everything here uses the canonical codec ([`crate::codec`]); the byte layouts are written out
//! in docs/FORMAT.md, section "Consensus messages". What is signed:
//! - a proposal: the encoding of its [`ProposalId`] (which commits to the block hash, not to the
//!   block bytes, so that an equivocation proof stays small), under [`Namespace::Proposal`];
//! - a prevote: the encoding of its [`Vote`], under [`Namespace::Prevote`];
//! - a precommit: the encoding of its [`Vote`], under [`Namespace::Vote`]. Precommits are the
//!   votes that go into a [`Certificate`].

use crate::block::Block;
use crate::codec::{
    Decode, Encode, Reader, from_bytes, put_bytes, put_list, put_option, put_u8, put_u32, put_u64,
    put_version,
};
use crate::config::MAX_COMMITTEE_SIZE;
use crate::consensus::votes::is_quorum;
use crate::crypto::{self, Hash, Keypair, Namespace, PublicKey, SigCache, Signature};
use crate::error::{DecodeError, LedgerError, Result};
use crate::tx::SignedTx;

pub use crate::tx::RobotId;

/// The most votes a certificate may hold: one per member of the largest committee.
pub const MAX_CERTIFICATE_VOTES: u32 = MAX_COMMITTEE_SIZE;

/// Who may vote at a height, and with how much power. The state's committee implements it; the
/// trait keeps messages independent of how the committee is chosen.
pub trait VoterSet {
    /// The key and voting power of `voter`, or `None` when it is not a member.
    fn member(&self, voter: RobotId) -> Option<(PublicKey, u64)>;
    /// The sum of all members' power.
    fn total_power(&self) -> u64;
}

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
        put_u32(out, self.voter);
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
            voter: r.u32("vote voter")?,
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
    /// Checks the signature against `key`.
    pub fn verify(&self, key: &PublicKey) -> Result<()> {
        crypto::verify(
            key,
            self.vote.kind.namespace(),
            &self.vote.to_bytes(),
            &self.signature,
        )
    }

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
        put_u32(out, self.proposer);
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
            proposer: r.u32("proposal proposer")?,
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

impl SignedProposalId {
    pub fn verify(&self, key: &PublicKey) -> Result<()> {
        crypto::verify(
            key,
            Namespace::Proposal,
            &self.id.to_bytes(),
            &self.signature,
        )
    }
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
            votes: r.list(MAX_CERTIFICATE_VOTES, "certificate votes")?,
        })
    }
}

impl Certificate {
    /// Checks the structure without signatures: every vote is a precommit for this block at this
    /// (height, round), by a distinct committee member, and their power is more than 2/3.
    /// Returns the voters' keys in vote order, for signature checking.
    pub fn check_structure(&self, committee: &impl VoterSet) -> Result<Vec<PublicKey>> {
        let mut keys = Vec::with_capacity(self.votes.len());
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
            let (key, member_power) =
                committee
                    .member(vote.voter)
                    .ok_or(LedgerError::UnknownVoter {
                        what: "certificate",
                        voter: vote.voter,
                    })?;
            power = power.saturating_add(member_power);
            keys.push(key);
        }
        let total_power = committee.total_power();
        if !is_quorum(power, total_power) {
            return Err(LedgerError::InsufficientPower {
                what: "certificate",
                power,
                total_power,
            });
        }
        Ok(keys)
    }

    /// Full check: structure (see [`Certificate::check_structure`]) and every signature, with one
    /// ed25519 batch verification.
    pub fn verify(&self, committee: &impl VoterSet) -> Result<()> {
        let keys = self.check_structure(committee)?;
        let items: Vec<(PublicKey, Namespace, Vec<u8>, Signature)> = self
            .votes
            .iter()
            .zip(keys)
            .map(|(signed, key)| {
                (
                    key,
                    signed.vote.kind.namespace(),
                    signed.vote.to_bytes(),
                    signed.signature,
                )
            })
            .collect();
        crypto::verify_batch(&items)
    }

    /// [`Certificate::verify`] through a signature cache: votes the cache holds are not
    /// verified again, the others are verified (one by one) and remembered.
    pub fn verify_cached(&self, committee: &impl VoterSet, cache: &mut SigCache) -> Result<()> {
        let keys = self.check_structure(committee)?;
        for (signed, key) in self.votes.iter().zip(keys) {
            cache.verify(
                &key,
                signed.vote.kind.namespace(),
                &signed.vote.to_bytes(),
                &signed.signature,
            )?;
        }
        Ok(())
    }

    /// The power behind the certificate, counted against `committee` (0 for non-members).
    pub fn power(&self, committee: &impl VoterSet) -> u64 {
        self.votes
            .iter()
            .filter_map(|v| committee.member(v.vote.voter).map(|(_, p)| p))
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

    /// Checks that the two messages conflict (same author, height, round and kind, different
    /// content) and that both signatures are the offender's, under `key`.
    pub fn verify(&self, key: &PublicKey) -> Result<()> {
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
                a.verify(key)?;
                b.verify(key)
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
                a.verify(key)?;
                b.verify(key)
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

/// A leader's proposal of a block at (height, round). `pol_round` is the round of the polka that
/// justifies re-proposing a block that an earlier round locked on (`None` for a fresh block).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Proposal {
    pub height: u64,
    pub round: u32,
    pub block: Block,
    pub pol_round: Option<u32>,
    pub proposer: RobotId,
}

impl Proposal {
    /// What the proposer signs: the proposal with the block replaced by its hash.
    pub fn id(&self) -> ProposalId {
        ProposalId {
            height: self.height,
            round: self.round,
            pol_round: self.pol_round,
            proposer: self.proposer,
            block_hash: self.block.hash(),
        }
    }

    pub fn sign(self, keypair: &Keypair) -> SignedProposal {
        let signature = crypto::sign(keypair, Namespace::Proposal, &self.id().to_bytes());
        SignedProposal {
            proposal: self,
            signature,
        }
    }
}

/// A proposal with the proposer's signature over its [`ProposalId`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SignedProposal {
    pub proposal: Proposal,
    pub signature: Signature,
}

impl SignedProposal {
    /// The block-free signed form (the signature covers exactly this id).
    pub fn signed_id(&self) -> SignedProposalId {
        SignedProposalId {
            id: self.proposal.id(),
            signature: self.signature,
        }
    }

    pub fn verify(&self, key: &PublicKey) -> Result<()> {
        self.signed_id().verify(key)
    }
}

impl Encode for SignedProposal {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u64(out, self.proposal.height);
        put_u32(out, self.proposal.round);
        put_option(out, &self.proposal.pol_round);
        put_u32(out, self.proposal.proposer);
        self.proposal.block.encode(out);
        self.signature.encode(out);
    }
}

impl Decode for SignedProposal {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("signed proposal")?;
        let height = r.u64("proposal height")?;
        let round = r.u32("proposal round")?;
        let pol_round = r.option("proposal pol_round")?;
        let proposer = r.u32("proposal proposer")?;
        let block = Block::decode(r)?;
        let signature = Signature::decode(r)?;
        Ok(SignedProposal {
            proposal: Proposal {
                height,
                round,
                block,
                pol_round,
                proposer,
            },
            signature,
        })
    }
}

/// Most proposal ids one gossip bundle may carry.
pub const MAX_GOSSIP_PROPOSALS: u32 = 64;
/// Most votes one gossip bundle may carry (prevotes and precommits of one round).
pub const MAX_GOSSIP_VOTES: u32 = 2 * MAX_CERTIFICATE_VOTES;

/// A bundle of the signed messages a node holds for one height: it spreads votes past lost
/// messages, and lets two conflicting messages of one author meet at some honest node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Gossip {
    pub height: u64,
    pub proposals: Vec<SignedProposalId>,
    pub votes: Vec<SignedVote>,
}

impl Encode for Gossip {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u64(out, self.height);
        put_list(out, &self.proposals);
        put_list(out, &self.votes);
    }
}

impl Decode for Gossip {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("gossip")?;
        Ok(Gossip {
            height: r.u64("gossip height")?,
            proposals: r.list(MAX_GOSSIP_PROPOSALS, "gossip proposals")?,
            votes: r.list(MAX_GOSSIP_VOTES, "gossip votes")?,
        })
    }
}

/// Most blocks one sync response carries.
pub const MAX_SYNC_BLOCKS: u32 = 32;

/// "Send me finalized blocks from `from_height` on, with their certificates."
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncRequest {
    pub from_height: u64,
}

impl Encode for SyncRequest {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u64(out, self.from_height);
    }
}

impl Decode for SyncRequest {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("sync request")?;
        Ok(SyncRequest {
            from_height: r.u64("sync from_height")?,
        })
    }
}

/// A finalized block and the certificate that makes it final.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CertifiedBlock {
    pub block: Block,
    pub certificate: Certificate,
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

/// Consecutive finalized blocks, in height order, each with its certificate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyncResponse {
    pub blocks: Vec<CertifiedBlock>,
}

impl Encode for SyncResponse {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_list(out, &self.blocks);
    }
}

impl Decode for SyncResponse {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        r.version("sync response")?;
        Ok(SyncResponse {
            blocks: r.list(MAX_SYNC_BLOCKS, "sync blocks")?,
        })
    }
}

/// Everything one node sends another.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Message {
    Proposal(SignedProposal),
    Vote(SignedVote),
    Gossip(Gossip),
    SyncRequest(SyncRequest),
    SyncResponse(SyncResponse),
    Tx(SignedTx),
}

/// Upper bound of an encoded proposal message, in bytes.
pub const MAX_PROPOSAL_BYTES: usize = 32 << 20;
/// Upper bound of an encoded vote message, in bytes.
pub const MAX_VOTE_BYTES: usize = 256;
/// Upper bound of an encoded gossip message, in bytes.
pub const MAX_GOSSIP_BYTES: usize = 4 << 20;
/// Upper bound of an encoded sync request, in bytes.
pub const MAX_SYNC_REQUEST_BYTES: usize = 64;
/// Upper bound of an encoded sync response, in bytes.
pub const MAX_SYNC_RESPONSE_BYTES: usize = 64 << 20;
/// Upper bound of an encoded transaction message, in bytes.
pub const MAX_TX_BYTES: usize = 1 << 16;

/// Message kinds on the wire, with their tag byte and size bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum MessageKind {
    Proposal = 1,
    Vote = 2,
    Gossip = 3,
    SyncRequest = 4,
    SyncResponse = 5,
    Tx = 6,
}

impl MessageKind {
    pub fn from_tag(tag: u8) -> Option<MessageKind> {
        Some(match tag {
            1 => MessageKind::Proposal,
            2 => MessageKind::Vote,
            3 => MessageKind::Gossip,
            4 => MessageKind::SyncRequest,
            5 => MessageKind::SyncResponse,
            6 => MessageKind::Tx,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            MessageKind::Proposal => "proposal",
            MessageKind::Vote => "vote",
            MessageKind::Gossip => "gossip",
            MessageKind::SyncRequest => "sync request",
            MessageKind::SyncResponse => "sync response",
            MessageKind::Tx => "tx",
        }
    }

    /// The largest payload this kind may have.
    pub fn max_bytes(self) -> usize {
        match self {
            MessageKind::Proposal => MAX_PROPOSAL_BYTES,
            MessageKind::Vote => MAX_VOTE_BYTES,
            MessageKind::Gossip => MAX_GOSSIP_BYTES,
            MessageKind::SyncRequest => MAX_SYNC_REQUEST_BYTES,
            MessageKind::SyncResponse => MAX_SYNC_RESPONSE_BYTES,
            MessageKind::Tx => MAX_TX_BYTES,
        }
    }
}

/// One consensus signature a message carries: who signed, under which namespace, which bytes
/// (without the tag), and the signature.
pub type SignedItem = (RobotId, Namespace, Vec<u8>, Signature);

impl Message {
    /// The signatures of this message that `Input::Verified` vouches for: a proposal's, a
    /// vote's, every proposal id and vote in a gossip bundle, and a transaction's signatures
    /// (its signature count is checked by the state rules, not here). Sync answers carry their
    /// own checks (certificates) and are not listed.
    pub fn signed_items(&self) -> Vec<SignedItem> {
        let vote = |v: &SignedVote| {
            (
                v.vote.voter,
                v.vote.kind.namespace(),
                v.vote.to_bytes(),
                v.signature,
            )
        };
        let proposal = |p: &SignedProposalId| {
            (
                p.id.proposer,
                Namespace::Proposal,
                p.id.to_bytes(),
                p.signature,
            )
        };
        match self {
            Message::Proposal(p) => vec![proposal(&p.signed_id())],
            Message::Vote(v) => vec![vote(v)],
            Message::Gossip(g) => g
                .proposals
                .iter()
                .map(proposal)
                .chain(g.votes.iter().map(vote))
                .collect(),
            Message::Tx(stx) => {
                let bytes = stx.tx.to_bytes();
                stx.tx
                    .signers()
                    .as_slice()
                    .iter()
                    .zip(&stx.signatures)
                    .map(|((robot, ns), sig)| (*robot, *ns, bytes.clone(), *sig))
                    .collect()
            }
            Message::SyncRequest(_) | Message::SyncResponse(_) => Vec::new(),
        }
    }

    pub fn kind(&self) -> MessageKind {
        match self {
            Message::Proposal(_) => MessageKind::Proposal,
            Message::Vote(_) => MessageKind::Vote,
            Message::Gossip(_) => MessageKind::Gossip,
            Message::SyncRequest(_) => MessageKind::SyncRequest,
            Message::SyncResponse(_) => MessageKind::SyncResponse,
            Message::Tx(_) => MessageKind::Tx,
        }
    }

    fn payload(&self) -> Vec<u8> {
        match self {
            Message::Proposal(m) => m.to_bytes(),
            Message::Vote(m) => m.to_bytes(),
            Message::Gossip(m) => m.to_bytes(),
            Message::SyncRequest(m) => m.to_bytes(),
            Message::SyncResponse(m) => m.to_bytes(),
            Message::Tx(m) => m.to_bytes(),
        }
    }

    /// The height this message is about, when it is about one.
    pub fn height(&self) -> Option<u64> {
        match self {
            Message::Proposal(m) => Some(m.proposal.height),
            Message::Vote(m) => Some(m.vote.height),
            Message::Gossip(m) => Some(m.height),
            _ => None,
        }
    }
}

/// The wire envelope: `version | team id (32 bytes) | kind tag | u32 payload length | payload`.
/// The team id is the genesis hash, so nodes of two teams (or two rule sets) never mix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetMessage {
    pub team: Hash,
    pub message: Message,
}

/// Bytes of the envelope around the payload.
pub const ENVELOPE_BYTES: usize = 1 + 32 + 1 + 4;

impl NetMessage {
    /// The canonical bytes. Fails if the payload is over its kind's bound, so a node never sends
    /// what a peer must refuse.
    pub fn encode(&self) -> Result<Vec<u8>> {
        let kind = self.message.kind();
        let payload = self.message.payload();
        if payload.len() > kind.max_bytes() {
            return Err(LedgerError::MessageTooLarge {
                kind: kind.name(),
                len: payload.len(),
                max: kind.max_bytes(),
            });
        }
        let mut out = Vec::with_capacity(ENVELOPE_BYTES + payload.len());
        put_version(&mut out);
        self.team.encode(&mut out);
        put_u8(&mut out, kind as u8);
        put_bytes(&mut out, &payload);
        Ok(out)
    }

    /// Decodes and checks the envelope: version, team, kind, size bound, then the payload
    /// (refusing trailing bytes). Never panics, whatever the input.
    pub fn decode(bytes: &[u8], expected_team: &Hash) -> Result<NetMessage> {
        let mut r = Reader::new(bytes);
        r.version("net message")?;
        let team = Hash::decode(&mut r)?;
        if team != *expected_team {
            return Err(LedgerError::WrongTeam {
                found: team,
                expected: *expected_team,
            });
        }
        let tag = r.u8("net message kind")?;
        let kind = MessageKind::from_tag(tag).ok_or(DecodeError::BadTag {
            what: "net message kind",
            tag,
        })?;
        let len = r.u32("net message length")? as usize;
        if len > kind.max_bytes() {
            return Err(LedgerError::MessageTooLarge {
                kind: kind.name(),
                len,
                max: kind.max_bytes(),
            });
        }
        let payload = r.take(len, "net message payload")?;
        r.finish("net message")?;
        let message = match kind {
            MessageKind::Proposal => Message::Proposal(from_bytes(payload)?),
            MessageKind::Vote => Message::Vote(from_bytes(payload)?),
            MessageKind::Gossip => Message::Gossip(from_bytes(payload)?),
            MessageKind::SyncRequest => Message::SyncRequest(from_bytes(payload)?),
            MessageKind::SyncResponse => Message::SyncResponse(from_bytes(payload)?),
            MessageKind::Tx => Message::Tx(from_bytes(payload)?),
        };
        Ok(NetMessage { team, message })
    }
}
