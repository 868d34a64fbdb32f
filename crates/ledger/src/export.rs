//! `chain.jsonl` export: one finalized block per line, with everything an outsider needs to
//! re-check every hash and signature using only docs/FORMAT.md (issue #3, item 6).
//!
//! A line is one JSON object:
//! - `height`, `round`, `timestamp`, `proposer`; `hash`, `parent`, `tx_root`, `state_root` (hex);
//! - `header_bytes` (hex): `hash` = blake3(header_bytes);
//! - `transactions`: each with `id` (hex, = blake3(`bytes`)), `bytes` (hex, the canonical
//!   signed-transaction encoding; `tx_root` is the merkle root of the ids), `kind`, `nonce`,
//!   `author`, the decoded fields of its kind, and `signatures`: a list of
//!   `{"robot", "namespace", "public_key", "message", "signature"}` in hex, where `message` is
//!   the exact byte string that was signed (namespace tag then transaction bytes);
//! - `certificate`: `{"height", "round", "block_hash", "total_stake", "quorum", "votes": [{"voter",
//!   "public_key", "stake", "message", "signature"}]}` where each vote's `message` is the exact
//!   signed precommit (it holds the block hash) and `stake` the voter's committee power;
//!   `null` when the host has no certificate for the block.
//!
//! Pure: functions return JSON values and strings; the host writes the file. [`Exporter`]
//! replays the chain from genesis so that each line's certificate is priced against the
//! committee that actually voted on it (the committee before the block).

use serde::Serialize;
use serde_json::{Value, json};

use navchain_core::{Hash, RobotId};

use crate::block::Block;
use crate::block::CertifiedBlock;
use crate::codec::Encode;
use crate::committee::Committee;
use crate::crypto::PublicKey;
use crate::error::{LedgerError, Result};
use crate::state::State;
use crate::tx::{MemberOp, NavResult, SignedTx, TxBody};
use crate::verify::Verified;
use crate::votes::{Certificate, Equivocation, SignedProposalId, SignedVote};

/// The JSON of one block, given the committee that voted on it and a key lookup for signers.
pub fn block_json(
    block: &Block,
    certificate: Option<&Certificate>,
    committee: &Committee,
    key_of: impl Fn(RobotId) -> Option<PublicKey>,
) -> Result<Value> {
    let header = &block.header;
    let transactions = block
        .txs
        .iter()
        .enumerate()
        .map(|(index, stx)| tx_json(stx, &key_of, index))
        .collect::<Result<Vec<Value>>>()?;
    let certificate = match certificate {
        Some(c) => certificate_json(c, committee)?,
        None => Value::Null,
    };
    Ok(json!({
        "height": header.height,
        "hash": header.hash().to_hex(),
        "parent": header.parent.to_hex(),
        "header_bytes": navchain_core::ids::to_hex(&header.to_bytes()),
        "proposer": header.proposer,
        "round": header.round,
        "timestamp": header.timestamp,
        "tx_root": header.tx_root.to_hex(),
        "state_root": header.state_root.to_hex(),
        "transactions": transactions,
        "certificate": certificate,
    }))
}

/// One `chain.jsonl` line (no trailing newline): the text of [`block_json`].
pub fn block_line(
    block: &Block,
    certificate: Option<&Certificate>,
    committee: &Committee,
    key_of: impl Fn(RobotId) -> Option<PublicKey> + Sync,
) -> Result<String> {
    block_line_with(block, certificate, committee, key_of, &|count, text| {
        (0..count).map(text).collect()
    })
}

/// How a host renders a block's transaction texts: `render(count, text)` returns `text(i)` for
/// every `i` in `0..count`, in order, computed however the host likes (in parallel, say; the
/// ledger itself runs no thread).
pub type RenderTxs<'a> =
    dyn Fn(usize, &(dyn Fn(usize) -> Result<String> + Sync)) -> Vec<Result<String>> + 'a;

/// [`block_line`] with the transaction texts rendered by `render`. The text is exactly
/// `block_json(..).to_string()` (keys in sorted order, as serde_json's map writes them); the
/// common kinds are written from borrowed structs, without a JSON value tree.
pub fn block_line_with(
    block: &Block,
    certificate: Option<&Certificate>,
    committee: &Committee,
    key_of: impl Fn(RobotId) -> Option<PublicKey> + Sync,
    render: &RenderTxs<'_>,
) -> Result<String> {
    let header = &block.header;
    let ids = block.txs.ids();
    let text = |index: usize| -> Result<String> {
        let (Some(stx), Some(id)) = (block.txs.get(index), ids.get(index)) else {
            return Err(LedgerError::Export {
                reason: format!("transaction {index} is not in the block"),
            });
        };
        tx_text(stx, id, &key_of, index)
    };
    let texts = render(block.txs.len(), &text);
    let certificate = match certificate {
        Some(c) => certificate_json(c, committee)?,
        None => Value::Null,
    };
    let json_err = |e: serde_json::Error| LedgerError::Export {
        reason: format!("block {}: {e}", header.height),
    };
    let certificate = certificate.to_string();
    // Sized once: a block's line is tens of megabytes at 10,000 robots.
    let texts_len: usize = texts
        .iter()
        .map(|t| t.as_ref().map_or(0, |t| t.len() + 1))
        .sum();
    let mut out = String::with_capacity(certificate.len() + texts_len + 1024);
    out.push_str("{\"certificate\":");
    out.push_str(&certificate);
    let fields = HeaderFields {
        hash: header.hash().to_hex(),
        header_bytes: navchain_core::ids::to_hex(&header.to_bytes()),
        height: header.height,
        parent: header.parent.to_hex(),
        proposer: header.proposer,
        round: header.round,
        state_root: header.state_root.to_hex(),
        timestamp: header.timestamp,
    };
    let fields = serde_json::to_string(&fields).map_err(json_err)?;
    // `{"hash":...,"timestamp":N}` without its braces, between "certificate" and "transactions".
    out.push(',');
    out.push_str(fields.get(1..fields.len().saturating_sub(1)).unwrap_or(""));
    out.push_str(",\"transactions\":[");
    for (index, text) in texts.into_iter().enumerate() {
        if index > 0 {
            out.push(',');
        }
        out.push_str(&text?);
    }
    out.push_str("],\"tx_root\":");
    out.push_str(&serde_json::to_string(&header.tx_root.to_hex()).map_err(json_err)?);
    out.push('}');
    Ok(out)
}

/// The header fields of a line between `certificate` and `transactions`, in key order.
#[derive(Serialize)]
struct HeaderFields {
    hash: String,
    header_bytes: String,
    height: u64,
    parent: String,
    proposer: RobotId,
    round: u32,
    state_root: String,
    timestamp: u64,
}

/// The JSON text of one transaction, exactly `tx_json(..).to_string()`; `id` is its id. The
/// two kinds a chain is made of (`Observe`, `Assist`) are written field by field in key order,
/// their hex straight into the text (a chain line is mostly hex, which needs no escaping); the
/// others go through the JSON value.
fn tx_text(
    stx: &SignedTx,
    id: &Hash,
    key_of: &impl Fn(RobotId) -> Option<PublicKey>,
    index: usize,
) -> Result<String> {
    let tx = &stx.tx;
    let mut out = Text::default();
    match &tx.body {
        TxBody::Observe(o) => {
            out.field_first("author", tx.author().0);
            out.hex_field("bytes", &stx.to_bytes());
            out.hex_field("id", &id.0);
            out.str_field("kind", tx.kind().name());
            out.field("nonce", tx.nonce);
            out.raw(",\"recognitions\":[");
            for (i, r) in o.recognitions.iter().enumerate() {
                if i > 0 {
                    out.raw(",");
                }
                out.field_first("landmark", r.landmark.0);
                out.field("quality_bps", r.quality.0);
                out.raw("}");
            }
            out.raw("]");
            out.field("robot", o.robot.0);
            out.signatures(stx, key_of, index)?;
            out.field("tick", o.tick);
        }
        TxBody::Assist(a) => {
            out.field_first("author", tx.author().0);
            out.hex_field("bytes", &stx.to_bytes());
            out.field("helped", a.helped.0);
            out.field("helper", a.helper.0);
            out.hex_field("id", &id.0);
            out.str_field("kind", tx.kind().name());
            out.raw(",\"landmarks\":[");
            for (i, landmark) in a.landmarks.iter().enumerate() {
                if i > 0 {
                    out.raw(",");
                }
                out.uint(landmark.0);
            }
            out.raw("]");
            out.field("nonce", tx.nonce);
            out.signatures(stx, key_of, index)?;
            out.field("tick", a.tick);
        }
        TxBody::NavOutcome(_) | TxBody::Evidence(_) | TxBody::Member(_) => {
            return Ok(tx_json(stx, key_of, index)?.to_string());
        }
    }
    out.raw("}");
    out.finish(index)
}

/// JSON text written piece by piece, as serde_json writes it: no spaces, keys as given (the
/// callers give them in sorted order), integers in decimal.
#[derive(Default)]
struct Text(Vec<u8>);

impl Text {
    fn raw(&mut self, text: &str) {
        self.0.extend_from_slice(text.as_bytes());
    }

    fn uint(&mut self, n: impl Into<u64>) {
        let mut n: u64 = n.into();
        let mut digits = [0u8; 20];
        let mut at = digits.len();
        loop {
            at -= 1;
            digits[at] = b'0' + (n % 10) as u8;
            n /= 10;
            if n == 0 {
                break;
            }
        }
        self.0.extend_from_slice(&digits[at..]);
    }

    /// `{"key":n`: the object's first field.
    fn field_first(&mut self, key: &str, n: impl Into<u64>) {
        self.raw("{\"");
        self.raw(key);
        self.raw("\":");
        self.uint(n);
    }

    /// `,"key":n`.
    fn field(&mut self, key: &str, n: impl Into<u64>) {
        self.key(key);
        self.uint(n);
    }

    fn key(&mut self, key: &str) {
        self.raw(",\"");
        self.raw(key);
        self.raw("\":");
    }

    /// `,"key":"hex"`.
    fn hex_field(&mut self, key: &str, bytes: &[u8]) {
        self.key(key);
        self.0.push(b'"');
        navchain_core::ids::push_hex(&mut self.0, bytes);
        self.0.push(b'"');
    }

    /// `,"key":"text"`, escaped as serde_json escapes it.
    fn str_field(&mut self, key: &str, text: &str) {
        self.key(key);
        // Writing a string into a byte vector cannot fail.
        let _ = serde_json::to_writer(&mut self.0, text);
    }

    /// `,"signatures":[...]`: each signer's message, namespace, key, robot and signature.
    fn signatures(
        &mut self,
        stx: &SignedTx,
        key_of: &impl Fn(RobotId) -> Option<PublicKey>,
        index: usize,
    ) -> Result<()> {
        self.raw(",\"signatures\":[");
        for (i, (robot, namespace, message, signature)) in
            stx.signed_messages().into_iter().enumerate()
        {
            let key = key_of(robot).ok_or_else(|| LedgerError::Export {
                reason: format!("transaction {index}: no public key for signer robot {robot}"),
            })?;
            if i > 0 {
                self.raw(",");
            }
            self.raw("{\"message\":\"");
            navchain_core::ids::push_hex(&mut self.0, &message);
            self.raw("\"");
            self.str_field("namespace", namespace.name());
            self.hex_field("public_key", &key.0);
            self.field("robot", robot.0);
            self.hex_field("signature", &signature.0);
            self.raw("}");
        }
        self.raw("]");
        Ok(())
    }

    fn finish(self, index: usize) -> Result<String> {
        String::from_utf8(self.0).map_err(|_| LedgerError::Export {
            reason: format!("transaction {index}: its text is not UTF-8"),
        })
    }
}

fn tx_json(
    stx: &SignedTx,
    key_of: &impl Fn(RobotId) -> Option<PublicKey>,
    index: usize,
) -> Result<Value> {
    let tx = &stx.tx;
    let signatures = stx
        .signed_messages()
        .into_iter()
        .map(|(robot, namespace, message, signature)| {
            let key = key_of(robot).ok_or_else(|| LedgerError::Export {
                reason: format!("transaction {index}: no public key for signer robot {robot}"),
            })?;
            Ok(json!({
                "robot": robot,
                "namespace": namespace.name(),
                "public_key": key.to_hex(),
                "message": navchain_core::ids::to_hex(&message),
                "signature": signature.to_hex(),
            }))
        })
        .collect::<Result<Vec<Value>>>()?;
    let mut object = json!({
        "id": stx.id().to_hex(),
        "bytes": navchain_core::ids::to_hex(&stx.to_bytes()),
        "kind": tx.kind().name(),
        "nonce": tx.nonce,
        "author": tx.author(),
    });
    if let (Value::Object(map), Value::Object(fields)) = (&mut object, body_json(&tx.body)) {
        map.extend(fields);
        map.insert("signatures".to_string(), Value::Array(signatures));
    }
    Ok(object)
}

/// The decoded fields of a transaction body, as `chain.jsonl` writes them (docs/FORMAT.md
/// section 8); the explorer shows the same.
pub fn body_json(body: &TxBody) -> Value {
    match body {
        TxBody::Observe(o) => json!({
            "robot": o.robot,
            "tick": o.tick,
            "recognitions": o.recognitions.iter()
                .map(|r| json!({"landmark": r.landmark, "quality_bps": r.quality.0}))
                .collect::<Vec<_>>(),
        }),
        TxBody::Assist(a) => json!({
            "helper": a.helper,
            "helped": a.helped,
            "landmarks": a.landmarks,
            "tick": a.tick,
        }),
        TxBody::NavOutcome(n) => {
            let (success, failed_hop, contradicted) = match n.result {
                NavResult::Reached => (true, Value::Null, Value::Null),
                NavResult::Failed { hop, contradicted } => (
                    false,
                    json!(hop),
                    contradicted.map_or(
                        Value::Null,
                        |c| json!({"claimant": c.claimant, "landmark": c.landmark}),
                    ),
                ),
            };
            json!({
                "robot": n.robot,
                "goal": n.goal,
                "chain": n.chain,
                "landmarks": n.landmarks,
                "success": success,
                "failed_hop": failed_hop,
                "contradicted": contradicted,
                "tick": n.tick,
                "recovered": n.recovered.iter()
                    .map(|c| json!({"claimant": c.claimant, "landmark": c.landmark}))
                    .collect::<Vec<_>>(),
            })
        }
        TxBody::Evidence(e) => json!({
            "reporter": e.reporter,
            "offender": e.equivocation.offender(),
            "equivocation_height": e.equivocation.height(),
            "equivocation_round": e.equivocation.round(),
            "equivocation": equivocation_json(&e.equivocation),
        }),
        TxBody::Member(m) => match m.op {
            MemberOp::Join { key, bond } => json!({
                "robot": m.robot,
                "op": m.op.name(),
                "key": key.to_hex(),
                "bond": bond.0,
            }),
            MemberOp::Leave | MemberOp::Unbond => json!({
                "robot": m.robot,
                "op": m.op.name(),
            }),
        },
    }
}

fn equivocation_json(e: &Equivocation) -> Value {
    let proposal = |p: &SignedProposalId| {
        json!({
            "proposer": p.id.proposer,
            "height": p.id.height,
            "round": p.id.round,
            "block_hash": p.id.block_hash.to_hex(),
            "message_bytes": navchain_core::ids::to_hex(&p.id.to_bytes()),
            "signature": p.signature.to_hex(),
        })
    };
    let vote = |v: &SignedVote| {
        json!({
            "voter": v.vote.voter,
            "height": v.vote.height,
            "round": v.vote.round,
            "block_hash": v.vote.block.map(|h| h.to_hex()),
            "message": navchain_core::ids::to_hex(&v.signed_message()),
            "signature": v.signature.to_hex(),
        })
    };
    match e {
        Equivocation::Proposals(a, b) => {
            json!({"type": "proposals", "first": proposal(a), "second": proposal(b)})
        }
        Equivocation::Votes(a, b) => json!({"type": "votes", "first": vote(a), "second": vote(b)}),
    }
}

fn certificate_json(certificate: &Certificate, committee: &Committee) -> Result<Value> {
    let votes = certificate
        .votes
        .iter()
        .map(|v| {
            let member = committee
                .member(v.vote.voter)
                .ok_or_else(|| LedgerError::Export {
                    reason: format!(
                        "certificate of height {}: voter {} is not in the committee",
                        certificate.height, v.vote.voter
                    ),
                })?;
            Ok(json!({
                "voter": v.vote.voter,
                "public_key": member.key.to_hex(),
                "stake": member.power,
                "message": navchain_core::ids::to_hex(&v.signed_message()),
                "signature": v.signature.to_hex(),
            }))
        })
        .collect::<Result<Vec<Value>>>()?;
    Ok(json!({
        "height": certificate.height,
        "round": certificate.round,
        "block_hash": certificate.block_hash.to_hex(),
        "total_stake": committee.total_power,
        "quorum": committee.quorum(),
        "votes": votes,
    }))
}

/// Replays a chain from genesis and emits one line per block, each priced against the
/// committee before that block. Every block is validated on the way, so an exported file is
/// always a valid chain.
#[derive(Clone, Debug)]
pub struct Exporter {
    state: State,
}

impl Exporter {
    /// Starts from the genesis state (height 0).
    pub fn new(genesis_state: State) -> Exporter {
        Exporter {
            state: genesis_state,
        }
    }

    /// The state after the blocks exported so far.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Validates and applies `block`, checks that the certificate (when given) is a quorum of
    /// the committee that voted, and returns the block's line. Signatures were checked where
    /// the values were made `Verified` (by the host that read or received them).
    pub fn line(
        &mut self,
        block: &Verified<Block>,
        certificate: Option<&Verified<Certificate>>,
    ) -> Result<String> {
        self.line_with(block, certificate, &|count, text| {
            (0..count).map(text).collect()
        })
    }

    /// [`Exporter::line`] with the transaction texts rendered by `render` (see
    /// [`block_line_with`]).
    pub fn line_with(
        &mut self,
        block: &Verified<Block>,
        certificate: Option<&Verified<Certificate>>,
        render: &RenderTxs<'_>,
    ) -> Result<String> {
        let line = self.render_with(block, certificate, render)?;
        self.apply(block)?;
        Ok(line)
    }

    /// The first half of [`Exporter::line_with`]: the checks and the line, on top of the
    /// blocks exported so far, without applying `block` (a host that spreads the work, or
    /// pauses between its parts, calls [`Exporter::apply`] next).
    pub fn render_with(
        &self,
        block: &Verified<Block>,
        certificate: Option<&Verified<Certificate>>,
        render: &RenderTxs<'_>,
    ) -> Result<String> {
        if let Some(c) = certificate {
            if c.block_hash != block.hash() || c.height != block.height() {
                return Err(LedgerError::Export {
                    reason: format!(
                        "certificate for height {} block {} does not match block {} at height {}",
                        c.height,
                        c.block_hash,
                        block.hash(),
                        block.height()
                    ),
                });
            }
            c.check_quorum(self.state.committee())?;
        }
        let state = &self.state;
        block_line_with(
            block,
            certificate.map(|c| c.get()),
            state.committee(),
            |r| state.public_key(r),
            render,
        )
    }

    /// The second half of [`Exporter::line_with`]: `block` applied, after its line.
    pub fn apply(&mut self, block: &Verified<Block>) -> Result<()> {
        self.state.apply_block(block)
    }

    /// [`Exporter::line`] for a block and its certificate as the consensus engine hands them
    /// out.
    pub fn certified_line(&mut self, certified: &Verified<CertifiedBlock>) -> Result<String> {
        let (block, certificate) = certified.clone().into_parts();
        self.line(&block, Some(&certificate))
    }

    /// [`Exporter::certified_line`] with the transaction texts rendered by `render`.
    pub fn certified_line_with(
        &mut self,
        certified: &Verified<CertifiedBlock>,
        render: &RenderTxs<'_>,
    ) -> Result<String> {
        let (block, certificate) = certified.clone().into_parts();
        self.line_with(&block, Some(&certificate), render)
    }
}

/// What [`check_line`] found on a valid line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineSummary {
    pub height: u64,
    pub hash: Hash,
    pub transactions: usize,
    pub signatures: usize,
    pub votes: usize,
    /// False when the line has no certificate (`null`).
    pub certified: bool,
}

/// Header layout of docs/FORMAT.md section 4: total size and field offsets.
const HEADER_BYTES: usize = 121;
const HEADER_PARENT: std::ops::Range<usize> = 9..41;
const HEADER_TX_ROOT: std::ops::Range<usize> = 49..81;
/// Offset of the block hash within a signed precommit message (`tag || vote`).
const VOTE_MESSAGE_BLOCK_HASH: usize = 30;

/// Checks one `chain.jsonl` line the way an outsider would, from the JSON and the byte layout
/// of docs/FORMAT.md alone (it does not use the ledger's decoders): `hash` = blake3 of
/// `header_bytes`, the parent link (when `previous_hash` is given), every transaction id, the
/// merkle root, every signature over its `message`, and a certificate of precommits for this
/// block holding more than 2/3 of `total_stake`. The error names the field at fault.
pub fn check_line(line: &str, previous_hash: Option<&Hash>) -> Result<LineSummary> {
    let fail = |reason: String| LedgerError::Export { reason };
    let v: Value = serde_json::from_str(line).map_err(|e| fail(format!("not JSON: {e}")))?;
    let header = hex_field(&v, "header_bytes")?;
    if header.len() != HEADER_BYTES || header[0] != crate::codec::VERSION {
        return Err(fail(format!(
            "header_bytes: {} bytes with version {:?}, expected {HEADER_BYTES} bytes of version 1",
            header.len(),
            header.first()
        )));
    }
    let hash = Hash::of(&header);
    if hex_field(&v, "hash")? != hash.0 {
        return Err(fail("hash is not blake3(header_bytes)".to_string()));
    }
    let mut height_bytes = [0u8; 8];
    height_bytes.copy_from_slice(&header[1..9]);
    let height = u64::from_le_bytes(height_bytes);
    if v["height"].as_u64() != Some(height) {
        return Err(fail(format!("height differs from header_bytes ({height})")));
    }
    if hex_field(&v, "parent")? != header[HEADER_PARENT] {
        return Err(fail("parent differs from header_bytes".to_string()));
    }
    if let Some(previous) = previous_hash
        && header[HEADER_PARENT] != previous.0
    {
        return Err(fail(format!(
            "parent is not the previous line's hash {previous}"
        )));
    }
    let txs = v["transactions"]
        .as_array()
        .ok_or_else(|| fail("transactions: not a list".to_string()))?;
    let mut ids = Vec::with_capacity(txs.len());
    let mut signature_count = 0;
    for (i, tx) in txs.iter().enumerate() {
        let bytes = hex_field(tx, "bytes")?;
        let id = Hash::of(&bytes);
        if hex_field(tx, "id")? != id.0 {
            return Err(fail(format!("transactions[{i}].id is not blake3(bytes)")));
        }
        ids.push(id);
        let sigs = tx["signatures"]
            .as_array()
            .ok_or_else(|| fail(format!("transactions[{i}].signatures: not a list")))?;
        let tail = crate::crypto::SIGNATURE_LEN * sigs.len();
        let tx_len = bytes.len().checked_sub(tail).ok_or_else(|| {
            fail(format!(
                "transactions[{i}].bytes shorter than its signatures"
            ))
        })?;
        for (k, sig) in sigs.iter().enumerate() {
            let message = hex_field(sig, "message")?;
            let signature = hex_field(sig, "signature")?;
            let start = tx_len + crate::crypto::SIGNATURE_LEN * k;
            // The author signs under the Tx tag; an Assist's second signer under the Assist tag.
            let tag = if k == 0 {
                crate::crypto::Namespace::Tx.tag()
            } else {
                crate::crypto::Namespace::Assist.tag()
            };
            let message_ok = message.len() == tag.len() + tx_len
                && message.starts_with(tag)
                && message.ends_with(&bytes[..tx_len]);
            if !message_ok || signature != bytes[start..start + 64] {
                return Err(fail(format!(
                    "transactions[{i}].signatures[{k}]: message or signature is not the transaction's"
                )));
            }
            ed25519_check(sig, &message, &signature)
                .map_err(|r| fail(format!("transactions[{i}].signatures[{k}]: {r}")))?;
            signature_count += 1;
        }
    }
    if crate::merkle::merkle_root(&ids).0[..] != header[HEADER_TX_ROOT] {
        return Err(fail(
            "tx_root in header_bytes is not the merkle root of the ids".to_string(),
        ));
    }
    let certificate = v
        .get("certificate")
        .ok_or_else(|| fail("certificate: missing (null when the block has none)".to_string()))?;
    if certificate.is_null() {
        return Ok(LineSummary {
            height,
            hash,
            transactions: txs.len(),
            signatures: signature_count,
            votes: 0,
            certified: false,
        });
    }
    let total = certificate["total_stake"]
        .as_u64()
        .ok_or_else(|| fail("certificate.total_stake: not a number".to_string()))?;
    let votes = certificate["votes"]
        .as_array()
        .ok_or_else(|| fail("certificate.votes: not a list".to_string()))?;
    let tag = crate::crypto::Namespace::Vote.tag();
    let mut power: u64 = 0;
    let mut voters = std::collections::BTreeSet::new();
    for (i, vote) in votes.iter().enumerate() {
        let message = hex_field(vote, "message")?;
        let body_ok = message.len() == VOTE_MESSAGE_BLOCK_HASH + 32 + 4
            && message.starts_with(tag)
            && message[tag.len() + 1] == 1
            && message[tag.len() + 2..tag.len() + 10] == height.to_le_bytes()
            && message[VOTE_MESSAGE_BLOCK_HASH - 1] == 1
            && message[VOTE_MESSAGE_BLOCK_HASH..VOTE_MESSAGE_BLOCK_HASH + 32] == hash.0;
        if !body_ok {
            return Err(fail(format!(
                "certificate.votes[{i}]: message is not a precommit for this block"
            )));
        }
        if !voters.insert(message[VOTE_MESSAGE_BLOCK_HASH + 32..].to_vec()) {
            return Err(fail(format!("certificate.votes[{i}]: voter votes twice")));
        }
        let signature = hex_field(vote, "signature")?;
        ed25519_check(vote, &message, &signature)
            .map_err(|r| fail(format!("certificate.votes[{i}]: {r}")))?;
        power = power.saturating_add(vote["stake"].as_u64().unwrap_or(0));
    }
    if u128::from(power) * 3 <= u128::from(total) * 2 {
        return Err(fail(format!(
            "certificate: votes carry {power} of {total}, not more than 2/3"
        )));
    }
    Ok(LineSummary {
        height,
        hash,
        transactions: txs.len(),
        signatures: signature_count,
        votes: votes.len(),
        certified: true,
    })
}

fn hex_field(v: &Value, field: &str) -> Result<Vec<u8>> {
    let text = v[field].as_str().ok_or_else(|| LedgerError::Export {
        reason: format!("{field}: missing or not a string"),
    })?;
    hex::decode(text).map_err(|e| LedgerError::Export {
        reason: format!("{field}: not hex ({e})"),
    })
}

fn ed25519_check(
    item: &Value,
    message: &[u8],
    signature: &[u8],
) -> std::result::Result<(), String> {
    let key = hex_field(item, "public_key").map_err(|e| e.to_string())?;
    let key: [u8; 32] = key
        .try_into()
        .map_err(|_| "public_key is not 32 bytes".to_string())?;
    let signature: [u8; 64] = signature
        .try_into()
        .map_err(|_| "signature is not 64 bytes".to_string())?;
    let namespace = crate::crypto::Namespace::ALL
        .into_iter()
        .find(|ns| message.starts_with(ns.tag()))
        .ok_or_else(|| "message does not start with a namespace tag".to_string())?;
    let body = message.get(namespace.tag().len()..).unwrap_or_default();
    crate::crypto::verify_signature(
        &PublicKey(key),
        namespace,
        body,
        &crate::crypto::Signature(signature),
    )
    .map_err(|e| e.to_string())
}
