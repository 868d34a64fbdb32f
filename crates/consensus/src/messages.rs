//! Consensus messages and the wire envelope [`NetMessage`]: proposals (with their block),
//! votes, gossip bundles, sync requests and responses, and transactions.
//!
//! Everything here uses the ledger's canonical codec; the byte layouts are written out in
//! docs/FORMAT.md, section "Consensus messages". Votes, proposal ids, certificates and
//! equivocation proofs are the ledger's (`navchain_ledger::votes`): the ledger stores and checks
//! them.
//!
//! A message off the wire is a [`Message`]; it reaches the engine only as a
//! [`VerifiedMessage`], made by [`VerifiedMessage::verify`] through the host's
//! `crypto::Verifier` (every signature in it checked once, where it entered).
//!
//! Size bounds: every consensus message kind has its own bound, and all of them are within one
//! bound per channel ([`CONSENSUS_PAYLOAD_BYTES_MAX`] for the consensus channel,
//! [`TX_BYTES_MAX`] for the transaction channel), which the transport admits.

use navchain_core::{Hash, RobotId};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::block::{BLOCK_TX_BYTES_MAX, Block};
use navchain_ledger::codec::{
    Decode, Encode, Reader, from_bytes, put_bytes, put_len, put_list, put_option, put_u8, put_u32,
    put_u64, put_version,
};
use navchain_ledger::crypto::{Keypair, Namespace, Signature, sign, signed_message};
use navchain_ledger::error::{DecodeError, LedgerError};
use navchain_ledger::mempool::Pooled;
use navchain_ledger::tx::SignedTx;
use navchain_ledger::verify::{Signed, SignedItem, Verified, Verifier};
use navchain_ledger::votes::{CERTIFICATE_VOTES_MAX, ProposalId, SignedProposalId, SignedVote};

use crate::error::{ConsensusError, Result};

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
        let signature = sign(keypair, Namespace::Proposal, &self.id().to_bytes());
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
}

impl Encode for SignedProposal {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u64(out, self.proposal.height);
        put_u32(out, self.proposal.round);
        put_option(out, &self.proposal.pol_round);
        self.proposal.proposer.encode(out);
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
        let proposer = RobotId(r.u32("proposal proposer")?);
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
pub const GOSSIP_PROPOSALS_MAX: u32 = 64;
/// Most votes one gossip bundle may carry (prevotes and precommits of one round).
pub const GOSSIP_VOTES_MAX: u32 = 2 * CERTIFICATE_VOTES_MAX;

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
            proposals: r.list(GOSSIP_PROPOSALS_MAX, "gossip proposals")?,
            votes: r.list(GOSSIP_VOTES_MAX, "gossip votes")?,
        })
    }
}

/// Most blocks one sync response carries (fewer when their bytes reach
/// [`SYNC_RESPONSE_BYTES_MAX`]).
pub const SYNC_BLOCKS_MAX: u32 = 32;

/// "Send me finalized blocks from `from_height` on, with their certificates", signed by the
/// robot that asks (namespace `_NAVCHAIN_SYNC`): an answer costs a node real work, so it goes
/// only to a robot of the team that proves who it is, at most once per retry period each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncRequest {
    pub from_height: u64,
    pub requester: RobotId,
    pub signature: Signature,
}

impl SyncRequest {
    /// What the requester signs: version, `from_height`, `requester`.
    fn signed_bytes(from_height: u64, requester: RobotId) -> Vec<u8> {
        let mut out = Vec::with_capacity(13);
        put_version(&mut out);
        put_u64(&mut out, from_height);
        requester.encode(&mut out);
        out
    }

    pub fn sign(from_height: u64, requester: RobotId, keypair: &Keypair) -> SyncRequest {
        let bytes = SyncRequest::signed_bytes(from_height, requester);
        SyncRequest {
            from_height,
            requester,
            signature: sign(keypair, Namespace::Sync, &bytes),
        }
    }
}

impl Signed for SyncRequest {
    fn signed_items(&self, out: &mut Vec<SignedItem>) -> std::result::Result<(), LedgerError> {
        out.push(SignedItem {
            signer: self.requester,
            namespace: Namespace::Sync,
            tagged: signed_message(
                Namespace::Sync,
                &SyncRequest::signed_bytes(self.from_height, self.requester),
            ),
            signature: self.signature,
        });
        Ok(())
    }
}

impl Encode for SyncRequest {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u64(out, self.from_height);
        self.requester.encode(out);
        self.signature.encode(out);
    }
}

impl Decode for SyncRequest {
    fn decode(r: &mut Reader<'_>) -> std::result::Result<Self, DecodeError> {
        r.version("sync request")?;
        Ok(SyncRequest {
            from_height: r.u64("sync from_height")?,
            requester: RobotId(r.u32("sync requester")?),
            signature: Signature::decode(r)?,
        })
    }
}

/// Consecutive finalized blocks, in height order, each with its certificate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyncResponse {
    pub blocks: Vec<CertifiedBlock>,
}

impl SyncResponse {
    /// As many of `blocks` (in order) as fit one response: at most [`SYNC_BLOCKS_MAX`], and
    /// encoded within [`SYNC_RESPONSE_BYTES_MAX`]. The first block always fits (a block is
    /// bounded well below a response, see the const checks below), so an answer is never empty
    /// while there is a block to send; the asker asks again from the next height.
    pub fn fill(blocks: impl IntoIterator<Item = CertifiedBlock>) -> SyncResponse {
        // Version byte and list count.
        let mut bytes = 1 + 4;
        let mut out = Vec::new();
        for certified in blocks.into_iter().take(SYNC_BLOCKS_MAX as usize) {
            let size = certified.block.encoded_len() + certified.certificate.to_bytes().len();
            if !out.is_empty() && bytes + size > SYNC_RESPONSE_BYTES_MAX {
                break;
            }
            bytes += size;
            out.push(certified);
        }
        SyncResponse { blocks: out }
    }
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
            blocks: r.list(SYNC_BLOCKS_MAX, "sync blocks")?,
        })
    }
}

/// Most transactions one batch carries.
pub const TX_BATCH_TXS_MAX: u32 = 256;
/// Upper bound of an encoded transaction batch, in bytes; the transaction channel's bound.
pub const TX_BATCH_BYTES_MAX: usize = 1 << 20;

/// Signed transactions sent in one message of the transaction channel (kind 7): a client that
/// has many to send at once (a load feeder, a base station relaying its robots) pays the
/// network's per-message cost once for all of them. Each element is the transaction's canonical
/// bytes behind a length, so a receiver that cannot take the message can still name every
/// transaction in it by its id without decoding ([`NetMessage::tx_ids`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TxBatch {
    pub txs: Vec<SignedTx>,
}

impl TxBatch {
    /// Envelopes for `txs`, each the canonical bytes of one signed transaction, in order: runs of
    /// at most `per_message` transactions (clamped to 1..=[`TX_BATCH_TXS_MAX`]) and at most
    /// [`TX_BATCH_BYTES_MAX`] bytes of payload each. A run of one goes as a plain transaction
    /// message (kind 6). The bytes are not checked: they are the sender's own encodings.
    pub fn envelopes(team: &Hash, txs: &[&[u8]], per_message: usize) -> Vec<Vec<u8>> {
        let per_message = per_message.clamp(1, TX_BATCH_TXS_MAX as usize);
        let mut out = Vec::new();
        let mut start = 0;
        while start < txs.len() {
            // Version byte and count, then a length per transaction.
            let mut bytes = 1 + 4 + 4 + txs[start].len();
            let mut end = start + 1;
            while end < txs.len()
                && end - start < per_message
                && bytes + 4 + txs[end].len() <= TX_BATCH_BYTES_MAX
            {
                bytes += 4 + txs[end].len();
                end += 1;
            }
            out.push(envelope_of(team, &txs[start..end]));
            start = end;
        }
        out
    }
}

/// One envelope around `txs` (at least one): kind 6 for one, kind 7 for more.
fn envelope_of(team: &Hash, txs: &[&[u8]]) -> Vec<u8> {
    let mut payload = Vec::new();
    let kind = match txs {
        [one] => {
            payload.extend_from_slice(one);
            MessageKind::Tx
        }
        _ => {
            put_version(&mut payload);
            put_len(&mut payload, txs.len());
            for tx in txs {
                put_bytes(&mut payload, tx);
            }
            MessageKind::TxBatch
        }
    };
    wrap(team, kind, &payload)
}

/// The envelope's bytes around `payload` (its bound is the caller's to check).
fn wrap(team: &Hash, kind: MessageKind, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(ENVELOPE_BYTES + payload.len());
    put_version(&mut out);
    team.encode(&mut out);
    put_u8(&mut out, kind as u8);
    put_bytes(&mut out, payload);
    out
}

impl Encode for TxBatch {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_len(out, self.txs.len());
        for tx in &self.txs {
            put_bytes(out, &tx.to_bytes());
        }
    }
}

impl Decode for TxBatch {
    fn decode(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let txs = batch_elements(r)?
            .into_iter()
            .map(from_bytes)
            .collect::<Result<_, _>>()?;
        Ok(TxBatch { txs })
    }
}

/// The canonical bytes of every transaction of a batch, read from its framing alone (version,
/// count, each element's length within its bound).
fn batch_elements<'a>(r: &mut Reader<'a>) -> Result<Vec<&'a [u8]>, DecodeError> {
    r.version("tx batch")?;
    let count = r.len(TX_BATCH_TXS_MAX, "tx batch count")?;
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let len = r.len(TX_BYTES_MAX as u32, "tx batch element length")?;
        out.push(r.take(len, "tx batch element")?);
    }
    Ok(out)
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
    /// Several transactions in one message; a host takes them one by one (the engine never
    /// sees a batch).
    TxBatch(TxBatch),
}

/// The bound on every consensus-channel payload (proposals, votes, gossip, sync): the largest
/// message kind, a proposal or a sync response, each up to 32 MiB.
pub const CONSENSUS_PAYLOAD_BYTES_MAX: usize = 32 << 20;
/// Upper bound of an encoded proposal message, in bytes.
pub const PROPOSAL_BYTES_MAX: usize = CONSENSUS_PAYLOAD_BYTES_MAX;
/// Upper bound of an encoded vote message, in bytes.
pub const VOTE_BYTES_MAX: usize = 256;
/// Upper bound of an encoded gossip message, in bytes.
pub const GOSSIP_BYTES_MAX: usize = 4 << 20;
/// Upper bound of an encoded sync request, in bytes.
pub const SYNC_REQUEST_BYTES_MAX: usize = 128;
/// Upper bound of an encoded sync response, in bytes: the consensus channel's bound, which
/// [`SyncResponse::fill`] keeps.
pub const SYNC_RESPONSE_BYTES_MAX: usize = CONSENSUS_PAYLOAD_BYTES_MAX;
/// Upper bound of an encoded transaction message (one transaction), in bytes.
pub const TX_BYTES_MAX: usize = 1 << 16;

/// Largest encoded block header (version, height, parent, round, proposer, two roots, time).
const HEADER_BYTES_MAX: usize = 1 + 8 + 32 + 4 + 4 + 32 + 32 + 8;
/// Largest encoded certificate: version, height, round, block hash, count, and per vote its
/// largest encoding (vote: version, kind, height, round, option + hash, voter; signature).
const CERTIFICATE_BYTES_MAX: usize =
    1 + 8 + 4 + 32 + 4 + CERTIFICATE_VOTES_MAX as usize * (1 + 1 + 8 + 4 + 1 + 32 + 4 + 64);
/// Largest certified block: block (version, header, tx count, tx bytes) and certificate.
pub const CERTIFIED_BLOCK_BYTES_MAX: usize =
    1 + HEADER_BYTES_MAX + 4 + BLOCK_TX_BYTES_MAX + CERTIFICATE_BYTES_MAX;

// One certified block always fits a sync response, and a proposal's block a proposal: so a
// response is never empty and every honest block can be sent.
const _: () = assert!(CERTIFIED_BLOCK_BYTES_MAX + 1 + 4 <= SYNC_RESPONSE_BYTES_MAX);
const _: () = assert!(1 + 8 + 4 + 5 + 4 + CERTIFIED_BLOCK_BYTES_MAX + 64 <= PROPOSAL_BYTES_MAX);
const _: () = assert!(PROPOSAL_BYTES_MAX <= CONSENSUS_PAYLOAD_BYTES_MAX);
const _: () = assert!(GOSSIP_BYTES_MAX <= CONSENSUS_PAYLOAD_BYTES_MAX);
// The largest transaction fits a batch by itself, so a batch's bound is the channel's.
const _: () = assert!(1 + 4 + 4 + TX_BYTES_MAX <= TX_BATCH_BYTES_MAX);

/// Message kinds on the wire, with their tag byte and size bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum MessageKind {
    Proposal = 1,
    Vote = 2,
    Gossip = 3,
    SyncRequest = 4,
    SyncResponse = 5,
    Tx = 6,
    TxBatch = 7,
}

impl MessageKind {
    /// Every kind, for tests and documentation.
    pub const ALL: [MessageKind; 7] = [
        MessageKind::Proposal,
        MessageKind::Vote,
        MessageKind::Gossip,
        MessageKind::SyncRequest,
        MessageKind::SyncResponse,
        MessageKind::Tx,
        MessageKind::TxBatch,
    ];

    pub fn from_tag(tag: u8) -> Option<MessageKind> {
        Some(match tag {
            1 => MessageKind::Proposal,
            2 => MessageKind::Vote,
            3 => MessageKind::Gossip,
            4 => MessageKind::SyncRequest,
            5 => MessageKind::SyncResponse,
            6 => MessageKind::Tx,
            7 => MessageKind::TxBatch,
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
            MessageKind::TxBatch => "tx batch",
        }
    }

    /// The largest payload this kind may have.
    pub fn bytes_max(self) -> usize {
        match self {
            MessageKind::Proposal => PROPOSAL_BYTES_MAX,
            MessageKind::Vote => VOTE_BYTES_MAX,
            MessageKind::Gossip => GOSSIP_BYTES_MAX,
            MessageKind::SyncRequest => SYNC_REQUEST_BYTES_MAX,
            MessageKind::SyncResponse => SYNC_RESPONSE_BYTES_MAX,
            MessageKind::Tx => TX_BYTES_MAX,
            MessageKind::TxBatch => TX_BATCH_BYTES_MAX,
        }
    }

    /// The channel this kind travels on.
    pub fn channel(self) -> Channel {
        match self {
            MessageKind::Tx | MessageKind::TxBatch => Channel::Tx,
            _ => Channel::Consensus,
        }
    }
}

/// The two channels between robots, each with one size bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Consensus,
    Tx,
}

impl Channel {
    /// The largest envelope (payload and [`ENVELOPE_BYTES`]) this channel carries.
    pub fn envelope_bytes_max(self) -> usize {
        ENVELOPE_BYTES
            + match self {
                Channel::Consensus => CONSENSUS_PAYLOAD_BYTES_MAX,
                Channel::Tx => TX_BATCH_BYTES_MAX,
            }
    }
}

impl Message {
    pub fn kind(&self) -> MessageKind {
        match self {
            Message::Proposal(_) => MessageKind::Proposal,
            Message::Vote(_) => MessageKind::Vote,
            Message::Gossip(_) => MessageKind::Gossip,
            Message::SyncRequest(_) => MessageKind::SyncRequest,
            Message::SyncResponse(_) => MessageKind::SyncResponse,
            Message::Tx(_) => MessageKind::Tx,
            Message::TxBatch(_) => MessageKind::TxBatch,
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
            Message::TxBatch(m) => m.to_bytes(),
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

/// A leader's proposal whose signature and block were checked: the signed id and the block.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VerifiedProposal {
    pub id: Verified<SignedProposalId>,
    pub block: Verified<Block>,
}

impl VerifiedProposal {
    /// The wire form: the id's fields around the block, with the id's signature (the block is
    /// shared, not copied).
    pub fn signed(&self) -> SignedProposal {
        let id = &self.id.id;
        SignedProposal {
            proposal: Proposal {
                height: id.height,
                round: id.round,
                block: Block::clone(&self.block),
                pol_round: id.pol_round,
                proposer: id.proposer,
            },
            signature: self.id.signature,
        }
    }
}

/// A message whose every signature was checked where it entered the node (the only form in
/// which the engine takes a message).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VerifiedMessage {
    Proposal(Box<VerifiedProposal>),
    Vote(Verified<SignedVote>),
    Gossip {
        height: u64,
        proposals: Vec<Verified<SignedProposalId>>,
        votes: Vec<Verified<SignedVote>>,
    },
    SyncRequest(Verified<SyncRequest>),
    SyncResponse(Vec<Verified<CertifiedBlock>>),
    /// A transaction, shared (one copy for every mempool it reaches).
    Tx(Pooled),
}

impl VerifiedMessage {
    /// Checks every signature of `message` through `verifier`: a proposal's own and those of its
    /// block's transactions, a vote's, every entry of a gossip bundle, every block and
    /// certificate of a sync response, a transaction's. Any bad signature refuses the whole
    /// message (an honest node only sends what it verified).
    pub fn verify(verifier: &mut Verifier, message: Message) -> Result<VerifiedMessage> {
        Ok(match message {
            Message::Proposal(signed) => {
                let id = verifier.verify(signed.signed_id())?;
                let block = verifier.verify(signed.proposal.block)?;
                VerifiedMessage::Proposal(Box::new(VerifiedProposal { id, block }))
            }
            Message::Vote(vote) => VerifiedMessage::Vote(verifier.verify(vote)?),
            Message::Gossip(gossip) => VerifiedMessage::Gossip {
                height: gossip.height,
                proposals: all_or_nothing(verifier.verify_all(gossip.proposals))?,
                votes: all_or_nothing(verifier.verify_all(gossip.votes))?,
            },
            Message::SyncRequest(request) => {
                VerifiedMessage::SyncRequest(verifier.verify(request)?)
            }
            Message::SyncResponse(response) => {
                VerifiedMessage::SyncResponse(all_or_nothing(verifier.verify_all(response.blocks))?)
            }
            Message::Tx(tx) => VerifiedMessage::Tx(Pooled::new(verifier.verify(tx)?)),
            // A host splits a batch into its transactions before its engine sees any.
            Message::TxBatch(_) => return Err(ConsensusError::Batch),
        })
    }

    pub fn kind(&self) -> MessageKind {
        match self {
            VerifiedMessage::Proposal(_) => MessageKind::Proposal,
            VerifiedMessage::Vote(_) => MessageKind::Vote,
            VerifiedMessage::Gossip { .. } => MessageKind::Gossip,
            VerifiedMessage::SyncRequest(_) => MessageKind::SyncRequest,
            VerifiedMessage::SyncResponse(_) => MessageKind::SyncResponse,
            VerifiedMessage::Tx(_) => MessageKind::Tx,
        }
    }

    /// The height this message is about, when it is about one.
    pub fn height(&self) -> Option<u64> {
        match self {
            VerifiedMessage::Proposal(p) => Some(p.id.id.height),
            VerifiedMessage::Vote(v) => Some(v.vote.height),
            VerifiedMessage::Gossip { height, .. } => Some(*height),
            _ => None,
        }
    }
}

fn all_or_nothing<T>(verdicts: Vec<std::result::Result<T, LedgerError>>) -> Result<Vec<T>> {
    verdicts
        .into_iter()
        .collect::<std::result::Result<Vec<T>, LedgerError>>()
        .map_err(ConsensusError::from)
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
        if payload.len() > kind.bytes_max() {
            return Err(ConsensusError::MessageTooLarge {
                kind: kind.name(),
                len: payload.len(),
                max: kind.bytes_max(),
            });
        }
        Ok(wrap(&self.team, kind, &payload))
    }

    /// Decodes and checks the envelope: version, team, kind, size bound, then the payload
    /// (refusing trailing bytes). Never panics, whatever the input. Signatures are checked
    /// next, by [`VerifiedMessage::verify`].
    pub fn decode(bytes: &[u8], expected_team: &Hash) -> Result<NetMessage> {
        let mut r = Reader::new(bytes);
        r.version("net message")?;
        let team = Hash::decode(&mut r)?;
        if team != *expected_team {
            return Err(ConsensusError::WrongTeam {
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
        if len > kind.bytes_max() {
            return Err(ConsensusError::MessageTooLarge {
                kind: kind.name(),
                len,
                max: kind.bytes_max(),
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
            MessageKind::TxBatch => Message::TxBatch(from_bytes(payload)?),
        };
        Ok(NetMessage { team, message })
    }

    /// The ids of the transactions a transaction envelope carries (blake3 of each one's
    /// canonical bytes), read from the framing alone: no decode, no signature check. Empty unless
    /// `bytes` is a whole envelope for `team` of kind 6 (one id) or kind 7 (one per element, the
    /// batch's framing whole and exact). What a node uses to tell the sender of a message it
    /// dropped unread which transactions it held.
    pub fn tx_ids(bytes: &[u8], team: &Hash) -> Vec<Hash> {
        let Some((kind, payload)) = tx_payload(bytes, team) else {
            return Vec::new();
        };
        match kind {
            MessageKind::Tx => vec![Hash::of(payload)],
            _ => {
                let mut r = Reader::new(payload);
                match batch_elements(&mut r) {
                    Ok(elements) if r.finish("tx batch").is_ok() => {
                        elements.into_iter().map(Hash::of).collect()
                    }
                    _ => Vec::new(),
                }
            }
        }
    }
}

/// The kind and payload of a whole transaction-channel envelope for `team`, from its header.
fn tx_payload<'a>(bytes: &'a [u8], team: &Hash) -> Option<(MessageKind, &'a [u8])> {
    let header = bytes.get(..ENVELOPE_BYTES)?;
    let payload = bytes.get(ENVELOPE_BYTES..)?;
    let (version, rest) = header.split_first()?;
    let (hash, rest) = rest.split_at_checked(32)?;
    let (kind, length) = rest.split_first()?;
    let kind = MessageKind::from_tag(*kind).filter(|k| k.channel() == Channel::Tx)?;
    let length = u32::from_le_bytes(length.try_into().ok()?) as usize;
    (*version == navchain_ledger::codec::VERSION
        && hash == team.0.as_slice()
        && length == payload.len()
        && length <= kind.bytes_max())
    .then_some((kind, payload))
}
