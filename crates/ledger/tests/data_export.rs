//! chain.jsonl export: an outsider holding only the exported lines and docs/FORMAT.md can
//! re-check every hash, the tx merkle root, every signature and every certificate.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_core::Hash;
use navchain_ledger::block::Block;
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::export::{Exporter, check_line};
use navchain_ledger::state::State;
use navchain_ledger::tx::{ContradictedClaim, NavResult, SignedTx};
use navchain_ledger::verify::Verified;
use navchain_ledger::votes::{Certificate, SignedVote, Vote, VoteKind};
use serde_json::Value;

/// Every committee member's precommit for `block`, each signed as its member signs its own vote.
fn certificate(state: &State, block: &Block) -> Verified<Certificate> {
    let votes: Vec<Verified<SignedVote>> = state
        .committee()
        .members
        .iter()
        .map(|m| {
            let vote = Vote {
                kind: VoteKind::Precommit,
                height: block.height(),
                round: block.header.round,
                block: Some(block.hash()),
                voter: m.id,
            };
            Verified::<SignedVote>::sign(vote, &keypair(m.id.0), state.keys()).unwrap()
        })
        .collect();
    Verified::<Certificate>::assemble(block.height(), block.header.round, block.hash(), votes)
}

/// `txs` as the host admits them: each checked against the team's keys.
fn admitted(state: &State, txs: Vec<SignedTx>) -> Vec<Verified<SignedTx>> {
    txs.into_iter().map(|tx| checked(state, tx)).collect()
}

/// Builds a 3-block chain with every non-evidence kind and exports it.
fn export_chain() -> Vec<String> {
    let genesis_state = state(4, 10);
    let mut s = genesis_state.clone();
    let batches = vec![
        vec![
            observe(0, 0, 1, &[(1, 9000), (3, 4000)]),
            observe(1, 0, 1, &[(3, 10_000)]),
        ],
        vec![assist(1, 0, 1, &[3]), observe(2, 0, 2, &[])],
        vec![
            nav(0, 1, 9, &[1], &[3], NavResult::Reached),
            nav(
                3,
                0,
                9,
                &[1],
                &[3],
                NavResult::Failed {
                    hop: 0,
                    contradicted: Some(ContradictedClaim {
                        claimant: r(1),
                        landmark: l(3),
                    }),
                },
            ),
        ],
    ];
    let mut exporter = Exporter::new(genesis_state);
    let mut lines = Vec::new();
    for txs in batches {
        let txs = admitted(&s, txs);
        let block = s.propose_block(0, r(2), s.last_timestamp() + 3, txs);
        let cert = certificate(&s, &block);
        s.apply_block(&block).unwrap();
        lines.push(exporter.line(&block, Some(&cert)).unwrap());
    }
    assert_eq!(exporter.state(), &s);
    lines
}

fn hex(v: &Value) -> Vec<u8> {
    hex::decode(v.as_str().expect("hex string")).expect("valid hex")
}

fn blake3(bytes: &[u8]) -> [u8; 32] {
    *blake3::hash(bytes).as_bytes()
}

/// Merkle root as docs/FORMAT.md defines it.
fn merkle(ids: &[[u8; 32]]) -> [u8; 32] {
    if ids.is_empty() {
        return [0; 32];
    }
    let mut level: Vec<[u8; 32]> = ids
        .iter()
        .map(|id| blake3(&[&[0u8][..], id].concat()))
        .collect();
    while level.len() > 1 {
        level = level
            .chunks(2)
            .map(|p| {
                if p.len() == 2 {
                    blake3(&[&[1u8][..], &p[0], &p[1]].concat())
                } else {
                    p[0]
                }
            })
            .collect();
    }
    level[0]
}

fn ed25519_ok(public_key: &[u8], message: &[u8], signature: &[u8]) -> bool {
    let key = ed25519_dalek::VerifyingKey::from_bytes(public_key.try_into().unwrap()).unwrap();
    let sig = ed25519_dalek::Signature::from_bytes(signature.try_into().unwrap());
    key.verify_strict(message, &sig).is_ok()
}

// Proves every hash, merkle root, signature and certificate in the export checks out from the
// file and the documented byte layout alone, and that a tampered line fails the same checks.
#[test]
fn exported_lines_verify_from_format_alone() {
    let lines = export_chain();
    let mut previous_hash: Option<String> = None;
    for line in &lines {
        let v: Value = serde_json::from_str(line).unwrap();
        verify_line(&v, previous_hash.as_deref()).unwrap();
        let previous = previous_hash.as_deref().map(|h| Hash::from_hex(h).unwrap());
        let summary = check_line(line, previous.as_ref()).unwrap();
        assert!(summary.certified && summary.votes == 4);
        previous_hash = Some(v["hash"].as_str().unwrap().to_string());
    }
    // Tampering with a signed field breaks verification.
    let mut v: Value = serde_json::from_str(&lines[1]).unwrap();
    let assist = v["transactions"]
        .as_array()
        .unwrap()
        .iter()
        .position(|t| t["kind"] == "Assist")
        .unwrap();
    let cosig = &mut v["transactions"][assist]["signatures"][1];
    assert_eq!(cosig["namespace"], "_NAVCHAIN_ASSIST");
    let mut msg = hex(&cosig["message"]);
    let last = msg.len() - 1;
    msg[last] ^= 1;
    cosig["message"] = Value::String(hex::encode(msg));
    assert!(verify_line(&v, None).is_err());
    assert!(check_line(&v.to_string(), None).is_err());
    let mut v: Value = serde_json::from_str(&lines[2]).unwrap();
    v["certificate"]["votes"]
        .as_array_mut()
        .unwrap()
        .truncate(2);
    assert!(
        verify_line(&v, None).is_err(),
        "2 of 4 equal-ish stakes is not a quorum"
    );
    let err = check_line(&v.to_string(), None).unwrap_err().to_string();
    assert!(err.contains("not more than 2/3"), "{err}");
    // A wrong parent link is named.
    let err = check_line(&lines[2], Some(&Hash([9; 32])))
        .unwrap_err()
        .to_string();
    assert!(err.contains("parent"), "{err}");
}

/// The outsider's check of one line, using only docs/FORMAT.md.
fn verify_line(v: &Value, previous_hash: Option<&str>) -> Result<(), String> {
    // Header: hash = blake3(header_bytes); layout version(1) height(8) parent(32) round(4)
    // proposer(4) tx_root(32) state_root(32) timestamp(8), little-endian.
    let header = hex(&v["header_bytes"]);
    if header.len() != 121 || header[0] != 1 {
        return Err("header length or version".into());
    }
    let hash = blake3(&header);
    if hash.to_vec() != hex(&v["hash"]) {
        return Err("hash".into());
    }
    let height = u64::from_le_bytes(header[1..9].try_into().unwrap());
    if Some(height) != v["height"].as_u64() || header[9..41] != hex(&v["parent"])[..] {
        return Err("height or parent".into());
    }
    if let Some(p) = previous_hash
        && hex::encode(&header[9..41]) != p
    {
        return Err("parent chain".into());
    }
    let proposer = u32::from_le_bytes(header[45..49].try_into().unwrap());
    if Some(u64::from(proposer)) != v["proposer"].as_u64() {
        return Err("proposer".into());
    }
    // Transactions: id = blake3(bytes); tx_root = merkle(ids); each signature over `message`,
    // which is a namespace tag then the transaction bytes (the signed bytes minus the trailing
    // signatures).
    let mut ids = Vec::new();
    for tx in v["transactions"].as_array().unwrap() {
        let bytes = hex(&tx["bytes"]);
        let id = blake3(&bytes);
        if id.to_vec() != hex(&tx["id"]) {
            return Err("tx id".into());
        }
        ids.push(id);
        let signatures = tx["signatures"].as_array().unwrap();
        let tx_bytes = &bytes[..bytes.len() - 64 * signatures.len()];
        for (k, sig) in signatures.iter().enumerate() {
            let message = hex(&sig["message"]);
            let tag: &[u8] = if k == 0 {
                b"_NAVCHAIN_TX\0"
            } else {
                b"_NAVCHAIN_ASSIST\0"
            };
            if message != [tag, tx_bytes].concat() {
                return Err("signed message is not tag || tx bytes".into());
            }
            let signature = hex(&sig["signature"]);
            if signature != bytes[tx_bytes.len() + 64 * k..tx_bytes.len() + 64 * (k + 1)] {
                return Err("signature not the one in the tx bytes".into());
            }
            if !ed25519_ok(&hex(&sig["public_key"]), &message, &signature) {
                return Err("tx signature".into());
            }
        }
    }
    if merkle(&ids)[..] != header[49..81] {
        return Err("tx_root".into());
    }
    // Certificate: each vote message is "_NAVCHAIN_VOTE\0" then the vote encoding: version(1)
    // kind(1, 1 = precommit) height(8) round(4) option(1) block hash(32) voter(4); stakes sum to
    // more than 2/3 of total_stake.
    let cert = &v["certificate"];
    let total = cert["total_stake"].as_u64().unwrap();
    let mut power = 0u64;
    for vote in cert["votes"].as_array().unwrap() {
        let message = hex(&vote["message"]);
        let tag = b"_NAVCHAIN_VOTE\0";
        if message.len() != tag.len() + 51 || &message[..tag.len()] != tag {
            return Err("vote message layout".into());
        }
        let body = &message[tag.len()..];
        if body[1] != 1
            || body[2..10] != height.to_le_bytes()
            || body[14] != 1
            || body[15..47] != hash
        {
            return Err("vote is not a precommit for this block".into());
        }
        if !ed25519_ok(
            &hex(&vote["public_key"]),
            &message,
            &hex(&vote["signature"]),
        ) {
            return Err("vote signature".into());
        }
        power += vote["stake"].as_u64().unwrap();
    }
    if u128::from(power) * 3 <= u128::from(total) * 2 {
        return Err("certificate below 2/3".into());
    }
    Ok(())
}

fn lines_cached() -> &'static [String] {
    static LINES: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    LINES.get_or_init(export_chain)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 500,
        failure_persistence: None,
        ..proptest::prelude::ProptestConfig::default()
    })]

    // Proves check_line never panics on a damaged line (characters replaced, cut or inserted)
    // and never accepts one whose hashed or signed bytes changed.
    #[test]
    fn damaged_lines_never_panic(which in 0usize..3, pos in proptest::prelude::any::<u32>(), c in 0u8..16, op in 0u8..3) {
        let line = &lines_cached()[which];
        let at = pos as usize % line.len();
        let hexdigit = char::from(b"0123456789abcdef"[c as usize]);
        let mut damaged: String = line.clone();
        match op {
            0 => damaged.replace_range(at..at + 1, &hexdigit.to_string()),
            1 => damaged.truncate(at),
            _ => damaged.insert(at, hexdigit),
        }
        if check_line(&damaged, None).is_ok() {
            let v: Value = serde_json::from_str(&damaged).unwrap();
            assert_eq!(signed_fields(&v), signed_fields(&serde_json::from_str(line).unwrap()));
        }
    }
}

/// Every hashed or signed hex field of a line, in order.
fn signed_fields(v: &Value) -> Vec<String> {
    let mut out = vec![v["header_bytes"].to_string()];
    for tx in v["transactions"].as_array().unwrap() {
        out.push(tx["bytes"].to_string());
        for sig in tx["signatures"].as_array().unwrap() {
            out.push(sig["message"].to_string());
            out.push(sig["signature"].to_string());
            out.push(sig["public_key"].to_string());
        }
    }
    for vote in v["certificate"]["votes"].as_array().into_iter().flatten() {
        out.push(vote["message"].to_string());
        out.push(vote["signature"].to_string());
        out.push(vote["public_key"].to_string());
    }
    out
}

// The exporter checks no signature (they are checked where values become `Verified`): a chain
// assembled from transactions admitted one by one and votes signed by their voters (the
// simulator's path) exports the very lines a reader writes after verifying each whole certified
// block through the key book; a forged vote is refused by that verifier; and a block whose state
// root was altered is still refused by the exporter, which keeps its state.
#[test]
fn export_of_verified_values_still_validates_the_rest() {
    let genesis_state = state(4, 10);
    let mut s = genesis_state.clone();
    let mut reader = Exporter::new(genesis_state.clone());
    let mut trusted = Exporter::new(genesis_state);
    for txs in [
        vec![
            observe(0, 0, 1, &[(1, 9000)]),
            observe(1, 0, 1, &[(1, 8000)]),
        ],
        vec![assist(1, 0, 1, &[1])],
    ] {
        let txs = admitted(&s, txs);
        let block = s.propose_block(0, r(2), s.last_timestamp() + 3, txs);
        let certificate = certificate(&s, &block);
        let assembled = Verified::<CertifiedBlock>::new(block.clone(), certificate.clone());
        // The reader holds only the bytes: it checks every signature of the certified block.
        let raw = CertifiedBlock {
            block: block.get().clone(),
            certificate: certificate.get().clone(),
        };
        raw.check_matches().unwrap();
        let mut forged = raw.clone();
        forged.certificate.votes[1].signature.0[9] ^= 1;
        assert!(s.keys().verify(forged).is_err());
        let read = s.keys().verify(raw).unwrap();
        s.apply_block(&block).unwrap();
        assert_eq!(
            trusted.certified_line(&assembled).unwrap(),
            reader.certified_line(&read).unwrap()
        );
    }
    assert_eq!(trusted.state(), &s);
    assert_eq!(reader.state(), &s);

    let block = s.propose_block(
        0,
        r(2),
        s.last_timestamp() + 3,
        admitted(&s, vec![observe(2, 0, 1, &[])]),
    );
    let mut altered = block.get().clone();
    altered.header.state_root = Hash::default();
    // The header carries no signature: the altered block verifies, and only the state refuses it.
    let altered = s.keys().verify(altered).unwrap();
    let certified = Verified::<CertifiedBlock>::new(altered.clone(), certificate(&s, &altered));
    assert!(trusted.certified_line(&certified).is_err());
    assert_eq!(trusted.state(), &s);
}
