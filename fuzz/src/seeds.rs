//! Valid inputs for every target, made with the real encoders and files, so that fuzzing
//! starts deep: libFuzzer mutates these rather than discovering the formats byte by byte.
//! `tests/seed_corpus.rs` runs each harness on them and, with `NAVCHAIN_FUZZ_SEED_DIR` set,
//! writes them to `corpus/<target>/`.

use navchain_consensus::messages::{Gossip, Proposal, SyncRequest, SyncResponse};
use navchain_consensus::{Message, NetMessage, SignedRecord, TxBatch};
use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId};
use navchain_ledger::assist::{AssistAsk, AssistOffer, AssistRefusal};
use navchain_ledger::block::{Block, CertifiedBlock};
use navchain_ledger::codec::Encode;
use navchain_ledger::state::State;
use navchain_ledger::tx::{
    Assist, ContradictedClaim, EVIDENCE_NONCE, Evidence, NavOutcome, NavResult, Observe, SignedTx,
    Transaction, TxBody,
};
use navchain_ledger::verify::Verified;
use navchain_ledger::votes::{Certificate, Equivocation, Vote, VoteKind};
use navchain_store::{Finalized, Link, Store};

use crate::{decode, team};

/// One seed: the target it is for, a name, the bytes.
pub struct Seed {
    pub target: &'static str,
    pub name: String,
    pub bytes: Vec<u8>,
}

fn seed(target: &'static str, name: impl Into<String>, bytes: Vec<u8>) -> Seed {
    Seed {
        target,
        name: name.into(),
        bytes,
    }
}

fn key(robot: u32) -> &'static navchain_ledger::crypto::Keypair {
    &team::keys()[robot as usize]
}

fn observe(robot: u32, nonce: u64, tick: u64) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::Observe(Observe {
            robot: RobotId(robot),
            tick,
            recognitions: (robot..robot + 3)
                .map(|k| Recognition::new(LandmarkId(k), Quality(7_000 + 100 * k as u16)))
                .collect(),
        }),
    }
    .sign(key(robot), None)
}

fn assist() -> Assist {
    Assist {
        helper: RobotId(1),
        helped: RobotId(2),
        landmarks: vec![LandmarkId(2), LandmarkId(3)],
        tick: 2,
    }
}

fn equivocation() -> Equivocation {
    let vote = |b: u8| Vote {
        kind: VoteKind::Prevote,
        height: 1,
        round: 0,
        block: Some(Hash([b; 32])),
        voter: RobotId(3),
    };
    Equivocation::votes(vote(1).sign(key(3)), vote(2).sign(key(3)))
}

/// A transaction of every kind, signed by its signers.
fn transactions() -> Vec<SignedTx> {
    vec![
        observe(0, 0, 1),
        observe(1, 0, 1),
        observe(2, 0, 1),
        Transaction {
            nonce: 1,
            body: TxBody::Assist(assist()),
        }
        .sign(key(1), Some(key(2))),
        Transaction {
            nonce: 1,
            body: TxBody::NavOutcome(NavOutcome {
                robot: RobotId(0),
                goal: LandmarkId(4),
                chain: vec![RobotId(1), RobotId(2)],
                landmarks: vec![LandmarkId(1), LandmarkId(2)],
                result: NavResult::Reached,
                tick: 3,
                recovered: Vec::new(),
            }),
        }
        .sign(key(0), None),
        Transaction {
            nonce: 1,
            body: TxBody::NavOutcome(NavOutcome {
                robot: RobotId(2),
                goal: LandmarkId(5),
                chain: vec![RobotId(1)],
                landmarks: vec![LandmarkId(1)],
                result: NavResult::Failed {
                    hop: 0,
                    contradicted: Some(ContradictedClaim {
                        claimant: RobotId(1),
                        landmark: LandmarkId(1),
                    }),
                },
                tick: 3,
                recovered: Vec::new(),
            }),
        }
        .sign(key(2), None),
        Transaction {
            nonce: EVIDENCE_NONCE,
            body: TxBody::Evidence(Evidence {
                reporter: RobotId(0),
                equivocation: equivocation(),
            }),
        }
        .sign(key(0), None),
    ]
}

/// Blocks 1 and 2 of the fuzz team, each with the certificate of the committee's precommits,
/// and the state after each.
fn chain() -> Vec<(CertifiedBlock, State)> {
    let mut state = team::genesis_state();
    let mut out = Vec::new();
    let all = transactions();
    for txs in [all[..3].to_vec(), all[3..].to_vec()] {
        let verified: Vec<Verified<SignedTx>> = txs
            .into_iter()
            .filter_map(|tx| state.keys().verify(tx).ok())
            .collect();
        let proposer = state.committee().members[0].id;
        let block = state.propose_block(0, proposer, state.last_timestamp() + 5, verified);
        let Ok(after) = state.after_block(&block) else {
            break;
        };
        let hash = block.hash();
        let height = block.header.height;
        let votes = state
            .committee()
            .members
            .iter()
            .map(|m| {
                Vote {
                    kind: VoteKind::Precommit,
                    height,
                    round: 0,
                    block: Some(hash),
                    voter: m.id,
                }
                .sign(key(m.id.0))
            })
            .collect();
        let certified = CertifiedBlock {
            block: Block::clone(block.get()),
            certificate: Certificate {
                height,
                round: 0,
                block_hash: hash,
                votes,
            },
        };
        out.push((certified, after.clone()));
        state = after;
    }
    out
}

fn decode_seed(out: &mut Vec<Seed>, name: &str, bytes: Vec<u8>) {
    let Some(index) = decode::DECODERS.iter().position(|d| *d == name) else {
        return;
    };
    let mut input = vec![index as u8];
    input.extend_from_slice(&bytes);
    let tag = name.replace([' ', '(', ')'], "");
    out.push(seed("decode", format!("{tag}-{}", out.len()), input));
}

pub fn decode_seeds() -> Vec<Seed> {
    let mut out = Vec::new();
    let txs = transactions();
    let chain = chain();
    let team_hash = decode::team_hash();
    for tx in &txs {
        decode_seed(&mut out, "Transaction", tx.tx.to_bytes());
        decode_seed(&mut out, "SignedTx", tx.to_bytes());
    }
    for (certified, state) in &chain {
        let block = &certified.block;
        decode_seed(&mut out, "Header", block.header.to_bytes());
        decode_seed(&mut out, "Block", block.to_bytes());
        decode_seed(&mut out, "CertifiedBlock", certified.to_bytes());
        decode_seed(&mut out, "Certificate", certified.certificate.to_bytes());
        decode_seed(&mut out, "State snapshot", state.snapshot_bytes());
        let proposal = Proposal {
            height: block.header.height,
            round: 0,
            block: block.clone(),
            pol_round: None,
            proposer: block.header.proposer,
        }
        .sign(key(block.header.proposer.0));
        decode_seed(&mut out, "SignedProposal", proposal.to_bytes());
        let id = proposal.signed_id();
        decode_seed(&mut out, "ProposalId", id.id.to_bytes());
        decode_seed(&mut out, "SignedProposalId", id.to_bytes());
        let votes = certified.certificate.votes.clone();
        for vote in &votes {
            decode_seed(&mut out, "Vote", vote.vote.to_bytes());
            decode_seed(&mut out, "SignedVote", vote.to_bytes());
        }
        let gossip = Gossip {
            height: block.header.height,
            proposals: vec![id],
            votes: votes.clone(),
        };
        decode_seed(&mut out, "Gossip", gossip.to_bytes());
        let record = SignedRecord {
            height: block.header.height,
            round: 0,
            proposals: vec![id],
            votes: votes.iter().take(1).copied().collect(),
            lock: votes.first().copied(),
            lock_polka: votes.clone(),
            lock_block: Some(block.clone()),
        };
        decode_seed(&mut out, "SignedRecord", record.to_bytes());
        let request = SyncRequest::sign(block.header.height, RobotId(1), key(1));
        decode_seed(&mut out, "SyncRequest", request.to_bytes());
        let response = SyncResponse {
            blocks: vec![certified.clone()],
        };
        decode_seed(&mut out, "SyncResponse", response.to_bytes());
        let messages = [
            Message::Proposal(proposal),
            Message::Vote(votes[0]),
            Message::Gossip(gossip),
            Message::SyncRequest(request),
            Message::SyncResponse(response),
            Message::Tx(txs[0].clone()),
            Message::TxBatch(TxBatch {
                txs: txs.iter().take(3).cloned().collect(),
            }),
        ];
        for message in messages {
            let envelope = NetMessage {
                team: team_hash,
                message,
            };
            if let Ok(bytes) = envelope.encode() {
                decode_seed(&mut out, "NetMessage", bytes.clone());
                decode_seed(&mut out, "NetMessage (verified)", bytes);
            }
        }
    }
    decode_seed(&mut out, "SignedRecord", SignedRecord::default().to_bytes());
    decode_seed(&mut out, "VoteKind", VoteKind::Precommit.to_bytes());
    decode_seed(&mut out, "Equivocation", equivocation().to_bytes());
    let claim = ContradictedClaim {
        claimant: RobotId(1),
        landmark: LandmarkId(2),
    };
    decode_seed(&mut out, "ContradictedClaim", claim.to_bytes());
    decode_seed(&mut out, "Genesis", team::genesis().to_bytes());
    decode_seed(&mut out, "LedgerConfig", team::ledger_config().to_bytes());
    let ask = AssistAsk::sign(
        team_hash,
        RobotId(1),
        RobotId(2),
        4,
        vec![LandmarkId(2), LandmarkId(3)],
        key(2),
    );
    decode_seed(&mut out, "AssistAsk", ask.to_bytes());
    let offer = AssistOffer::sign(team_hash, 1, assist(), key(1));
    decode_seed(&mut out, "AssistOffer", offer.to_bytes());
    for refusal in AssistRefusal::ALL {
        decode_seed(&mut out, "AssistRefusal", refusal.to_bytes());
    }
    out
}

/// A byte string that `arbitrary` reads as variant `k` of an enum of `n` variants (it reads a
/// `u32` and maps it by multiply-and-shift; four equal bytes make the same `u32` in either
/// byte order).
pub fn variant(k: u32, n: u32) -> [u8; 4] {
    [(((2 * k + 1) * 255) / (2 * n)) as u8; 4]
}

/// Engine step variants, as `engine::Step` lists them.
const ENGINE_STEPS: u32 = 15;
const FLUSH: u32 = 3;
const CRASH: u32 = 7;
const RESTART: u32 = 8;
const SUBMIT: u32 = 9;
const BYZ_VOTE: u32 = 12;

fn flushes(out: &mut Vec<u8>, n: usize) {
    for _ in 0..n {
        out.extend_from_slice(&variant(FLUSH, ENGINE_STEPS));
    }
}

fn with_node(out: &mut Vec<u8>, step: u32, node: u8) {
    out.extend_from_slice(&variant(step, ENGINE_STEPS));
    out.push(node);
}

pub fn engine_seeds() -> Vec<Seed> {
    let mut plain = Vec::new();
    flushes(&mut plain, 40);
    let mut submits = Vec::new();
    for robot in 0..4u8 {
        with_node(&mut submits, SUBMIT, robot);
        submits.push(robot + 1);
        flushes(&mut submits, 4);
    }
    flushes(&mut submits, 20);
    let mut restarts = Vec::new();
    flushes(&mut restarts, 8);
    for node in 0..4u8 {
        with_node(&mut restarts, CRASH, node);
        flushes(&mut restarts, 3);
        with_node(&mut restarts, RESTART, node);
        flushes(&mut restarts, 5);
    }
    let mut all_down = Vec::new();
    flushes(&mut all_down, 6);
    for node in 0..4u8 {
        with_node(&mut all_down, CRASH, node);
    }
    for node in 0..4u8 {
        with_node(&mut all_down, RESTART, node);
    }
    flushes(&mut all_down, 30);
    let mut byzantine = Vec::new();
    flushes(&mut byzantine, 4);
    for round in 0..4u8 {
        byzantine.extend_from_slice(&variant(BYZ_VOTE, ENGINE_STEPS));
        byzantine.extend_from_slice(&[round, 0, round]);
        byzantine.extend_from_slice(&variant(1, 4)); // BlockChoice::Seen
        byzantine.extend_from_slice(&[round, 0xff]);
        flushes(&mut byzantine, 3);
    }
    flushes(&mut byzantine, 20);
    vec![
        seed("engine", "flush", plain),
        seed("engine", "submit", submits),
        seed("engine", "restart-each", restarts),
        seed("engine", "restart-all", all_down),
        seed("engine", "byzantine-votes", byzantine),
    ]
}

/// Pseudo-random bytes (SplitMix64), for the targets that read any bytes as steps.
fn noise(seed_value: u64, len: usize) -> Vec<u8> {
    let mut x = seed_value;
    (0..len)
        .map(|_| {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            (z ^ (z >> 31)) as u8
        })
        .collect()
}

pub fn state_seeds() -> Vec<Seed> {
    (0..8u64)
        .map(|i| seed("state", format!("noise-{i}"), noise(i, 64 << (i % 5))))
        .collect()
}

/// Store files: a clean one with two blocks and a consensus record, and the same store as a
/// killed writer leaves it (copied while open).
pub fn store_seeds() -> Vec<Seed> {
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir =
        std::env::temp_dir().join(format!("navchain-fuzz-seed-{}-{call}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("seed.redb");
    let _ = std::fs::remove_file(&path);
    let genesis = team::genesis_state();
    let anchor = Link {
        height: 0,
        hash: genesis.genesis_hash(),
    };
    let mut out = Vec::new();
    let Ok(mut store) = Store::create(&path, anchor) else {
        return out;
    };
    let mut parent = anchor.hash;
    for (certified, state) in chain() {
        let block = certified.block.to_bytes();
        let certificate = certified.certificate.to_bytes();
        let snapshot = state.snapshot_bytes();
        let hash = certified.block.hash();
        let finalized = Finalized {
            height: certified.block.header.height,
            hash,
            parent,
            block: &block,
            certificate: &certificate,
            state: &snapshot,
        };
        if store.put_finalized(&finalized).is_err() {
            break;
        }
        parent = hash;
    }
    let _ = store.put_consensus(&SignedRecord::default().to_bytes());
    if let Ok(bytes) = std::fs::read(&path) {
        out.push(seed("store", "killed", bytes));
    }
    drop(store);
    if let Ok(bytes) = std::fs::read(&path) {
        out.push(seed("store", "clean", bytes));
    }
    let _ = std::fs::remove_dir_all(&dir);
    out
}

/// The text files of the repository (scenarios, example worlds) and hand-written files in the
/// documented formats.
pub fn text_seeds() -> Vec<Seed> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut out = Vec::new();
    for (dir, target) in [("scenarios", "scenario"), ("examples", "world")] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        let mut paths: Vec<_> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for path in paths {
            if let Ok(bytes) = std::fs::read(&path) {
                let name = path.file_stem().map(|s| s.to_string_lossy().to_string());
                out.push(seed(target, name.unwrap_or_default(), bytes));
            }
        }
    }
    let config = "key_file = \"r0.key\"\ngenesis_file = \"genesis.json\"\nstore_path = \"r0.redb\"\n\n\
        [net]\nmode = \"peer\"\nlisten = [\"tcp/127.0.0.1:17000\"]\nconnect = [\"tcp/127.0.0.1:17001\"]\n\
        multicast_scouting = false\ngossip_scouting = true\n\n[timing]\ntick_ms = 10\ntelemetry_ms = 1000\n\n\
        [robot_api]\nlisten = \"unixsock-stream/r0.api.sock\"\n\n[assist]\ncommon_min = 1\nfresh_ticks = 10\n";
    let keypair = key(0);
    let key_file = format!(
        "{{\n  \"version\": 1,\n  \"public_key\": \"{}\",\n  \"secret_seed\": \"{}\"\n}}\n",
        keypair.public().to_hex(),
        keypair
            .seed()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
    );
    let genesis = serde_json::json!({
        "team": "fuzz",
        "genesis": team::genesis(),
        "ledger": team::ledger_config(),
    });
    let log_line = format!(
        "finalized height=7 hash={} txs=3 round=0 unix_ms=1700000000123",
        Hash::of(b"block").to_hex()
    );
    for (selector, name, text) in [
        (0u8, "node-config", config.to_string()),
        (1, "key-file", key_file),
        (2, "genesis-file", genesis.to_string()),
        (3, "log-line", log_line),
    ] {
        let mut bytes = vec![selector];
        bytes.extend_from_slice(text.as_bytes());
        out.push(seed("config_files", name, bytes));
    }
    let requests = [
        (
            0u8,
            r#"{"recognitions":[{"landmark":1,"quality":0.9},{"landmark":4,"quality":0.5}],"pose":{"x_m":1.5,"y_m":-2.0,"yaw_rad":0.3}}"#,
        ),
        (1, r#"{"goal":3,"planner":"pos","robust":true}"#),
        (1, r#"{"goal":2,"planner":"rsc"}"#),
        (
            2,
            r#"{"route":{"robots":[0,1],"landmarks":[1,2]},"result":"failed","hop":0,"absent_landmark":1,"claimant":1}"#,
        ),
        (
            2,
            r#"{"route":{"robots":[0,1],"landmarks":[1,2]},"result":"reached"}"#,
        ),
        (3, "{}"),
        (4, r#"{"id":"00"}"#),
        (5, r#"{"height":1}"#),
        (6, r#"{"tx":"ab","nonce":1,"tick":5}"#),
        (
            7,
            r#"{"height":3,"found":true,"route":{"robots":[0,1],"landmarks":[1,2],"hops":1,"reliability":0.5}}"#,
        ),
        (8, r#"{"id":"ab","status":"final","height":2}"#),
        (
            10,
            r#"{"event":"finalized","height":1,"hash":"ab","round":0,"proposer":1,"timestamp":5,"final_unix_ms":1,"txs":[{"id":"cd","kind":"Observe","author":0,"nonce":0}]}"#,
        ),
        (
            11,
            r#"{"error":"bad_request","field":"goal","message":"no"}"#,
        ),
    ];
    for (i, (selector, json)) in requests.iter().enumerate() {
        let mut bytes = vec![*selector];
        bytes.extend_from_slice(json.as_bytes());
        out.push(seed("robot_api", format!("json-{i}"), bytes));
    }
    out
}

pub fn all() -> Vec<Seed> {
    let mut out = decode_seeds();
    out.extend(state_seeds());
    out.extend(engine_seeds());
    out.extend(store_seeds());
    out.extend(text_seeds());
    out
}
