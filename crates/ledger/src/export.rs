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

use serde_json::{Value, json};

use crate::block::Block;
use crate::codec::Encode;
use crate::crypto::PublicKey;
use crate::error::{LedgerError, Result};
use crate::messages::{Certificate, Equivocation, SignedProposalId, SignedVote};
use crate::state::{Committee, State};
use crate::tx::{NavResult, SignedTx, TxBody};

/// The JSON of one block, given the committee that voted on it and a key lookup for signers.
pub fn block_json(
    block: &Block,
    certificate: Option<&Certificate>,
    committee: &Committee,
    key_of: impl Fn(u32) -> Option<PublicKey>,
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
        "header_bytes": hex::encode(header.to_bytes()),
        "proposer": header.proposer,
        "round": header.round,
        "timestamp": header.timestamp,
        "tx_root": header.tx_root.to_hex(),
        "state_root": header.state_root.to_hex(),
        "transactions": transactions,
        "certificate": certificate,
    }))
}

/// One `chain.jsonl` line (no trailing newline).
pub fn block_line(
    block: &Block,
    certificate: Option<&Certificate>,
    committee: &Committee,
    key_of: impl Fn(u32) -> Option<PublicKey>,
) -> Result<String> {
    Ok(block_json(block, certificate, committee, key_of)?.to_string())
}

fn tx_json(
    stx: &SignedTx,
    key_of: &impl Fn(u32) -> Option<PublicKey>,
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
                "message": hex::encode(message),
                "signature": signature.to_hex(),
            }))
        })
        .collect::<Result<Vec<Value>>>()?;
    let mut object = json!({
        "id": stx.id().to_hex(),
        "bytes": hex::encode(stx.to_bytes()),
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

fn body_json(body: &TxBody) -> Value {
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
            })
        }
        TxBody::Evidence(e) => json!({
            "reporter": e.reporter,
            "offender": e.equivocation.offender(),
            "equivocation_height": e.equivocation.height(),
            "equivocation_round": e.equivocation.round(),
            "equivocation": equivocation_json(&e.equivocation),
        }),
    }
}

fn equivocation_json(e: &Equivocation) -> Value {
    let proposal = |p: &SignedProposalId| {
        json!({
            "proposer": p.id.proposer,
            "height": p.id.height,
            "round": p.id.round,
            "block_hash": p.id.block_hash.to_hex(),
            "message_bytes": hex::encode(p.id.to_bytes()),
            "signature": p.signature.to_hex(),
        })
    };
    let vote = |v: &SignedVote| {
        json!({
            "voter": v.vote.voter,
            "height": v.vote.height,
            "round": v.vote.round,
            "block_hash": v.vote.block.map(|h| h.to_hex()),
            "message": hex::encode(v.signed_message()),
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
                "message": hex::encode(v.signed_message()),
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

    /// Validates and applies `block`, checks the certificate (when given) against the
    /// committee that voted, and returns the block's line.
    pub fn line(&mut self, block: &Block, certificate: Option<&Certificate>) -> Result<String> {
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
            c.verify(self.state.committee())?;
        }
        let line = {
            let state = &self.state;
            block_line(block, certificate, state.committee(), |r| {
                state.public_key(r)
            })?
        };
        self.state.apply_block(block)?;
        Ok(line)
    }
}
