//! Transactions verified and applied per second (the ledger path a node takes for a received
//! block: `KeyBook::verify` of the block, one ed25519 batch per block, then
//! `State::apply_block` of the `Verified` block), against this machine's raw ed25519-dalek
//! batch-verify rate on the same signed bytes, measured in the same run. Target: the ledger
//! reaches at least 80% of the raw rate.
//!
//! Run: `cargo bench -p navchain-ledger --bench verify` (optional args: robots, block size,
//! blocks, repeats).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::Instant;

use navchain_core::{LandmarkId, Quality, Recognition, RobotId, Stake};
use navchain_ledger::block::Block;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::state::State;
use navchain_ledger::tx::{Assist, Observe, Transaction, TxBody};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn keypair(i: u32) -> Keypair {
    let mut seed = [42u8; 32];
    seed[..4].copy_from_slice(&i.to_le_bytes());
    Keypair::from_seed(seed)
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

struct Workload {
    name: &'static str,
    genesis_state: State,
    /// The blocks as a node receives them: bytes decoded, signatures not yet checked.
    blocks: Vec<Block>,
    txs: usize,
    signatures: usize,
}

/// `blocks` blocks of `block_txs` transactions; `assist_every` > 0 makes every n-th tx an
/// Assist (two signatures).
fn workload(
    name: &'static str,
    robots: u32,
    block_txs: usize,
    blocks: usize,
    assist_every: usize,
) -> Workload {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let keys: Vec<Keypair> = (0..robots).map(keypair).collect();
    let landmarks = 1000u32;
    let genesis = Genesis {
        robots: keys
            .iter()
            .map(|k| GenesisRobot {
                key: k.public(),
                stake: Stake::from_units(100),
            })
            .collect(),
        landmark_count: landmarks,
        distinctiveness_bps: Vec::new(),
    };
    let config = LedgerConfig {
        block_txs_max: block_txs as u32,
        ..LedgerConfig::default()
    };
    let genesis_state = State::genesis(&genesis, &config).unwrap();
    let mut state = genesis_state.clone();
    let mut nonces = vec![0u64; robots as usize];
    let mut out = Vec::new();
    let (mut txs, mut signatures) = (0, 0);
    for b in 0..blocks {
        let mut candidates = Vec::with_capacity(block_txs);
        for t in 0..block_txs {
            let robot = ((b * block_txs + t) % robots as usize) as u32;
            let nonce = nonces[robot as usize];
            nonces[robot as usize] += 1;
            let tx = if assist_every > 0 && t % assist_every == 0 {
                let helped = (robot + 1) % robots;
                Transaction {
                    nonce,
                    body: TxBody::Assist(Assist {
                        helper: RobotId(robot),
                        helped: RobotId(helped),
                        landmarks: vec![LandmarkId(rng.gen_range(0..landmarks))],
                        tick: b as u64,
                    }),
                }
                .sign(&keys[robot as usize], Some(&keys[helped as usize]))
            } else {
                let mut seen: Vec<u32> = (0..8).map(|_| rng.gen_range(0..landmarks)).collect();
                seen.sort_unstable();
                seen.dedup();
                Transaction {
                    nonce,
                    body: TxBody::Observe(Observe {
                        robot: RobotId(robot),
                        tick: b as u64,
                        recognitions: seen
                            .into_iter()
                            .map(|landmark| {
                                Recognition::new(
                                    LandmarkId(landmark),
                                    Quality(rng.gen_range(1..=10_000)),
                                )
                            })
                            .collect(),
                    }),
                }
                .sign(&keys[robot as usize], None)
            };
            candidates.push(tx);
        }
        let candidates = state
            .keys()
            .verify_all(candidates)
            .into_iter()
            .map(|tx| tx.expect("every generated tx is signed"))
            .collect();
        let proposer = state.committee().members[0].id;
        let block = state.propose_block(0, proposer, b as u64 + 1, candidates);
        assert_eq!(block.txs.len(), block_txs, "every generated tx must apply");
        txs += block.txs.len();
        signatures += block.txs.iter().map(|t| t.signatures.len()).sum::<usize>();
        state.apply_block(&block).unwrap();
        // Kept unverified: each timed run checks its signatures again, as a follower does.
        out.push(block.into_inner());
    }
    Workload {
        name,
        genesis_state,
        blocks: out,
        txs,
        signatures,
    }
}

/// Seconds to verify (one batch per block, through the key book: no cache) and apply every
/// block to a fresh copy of the genesis state.
fn time_apply(w: &Workload) -> f64 {
    let mut state = w.genesis_state.clone();
    let keys = state.keys().clone();
    let start = Instant::now();
    for block in &w.blocks {
        let block = keys.verify(block.clone()).unwrap();
        state.apply_block(&block).unwrap();
    }
    start.elapsed().as_secs_f64()
}

type Prepared = Vec<(
    Vec<Vec<u8>>,
    Vec<ed25519_dalek::Signature>,
    Vec<ed25519_dalek::VerifyingKey>,
)>;

/// The exact signed bytes, signatures and keys of every block, for the raw baseline.
fn prepare(w: &Workload) -> Prepared {
    w.blocks
        .iter()
        .map(|block| {
            let (mut msgs, mut sigs, mut keys) = (Vec::new(), Vec::new(), Vec::new());
            for stx in &block.txs {
                for (robot, _, message, sig) in stx.signed_messages() {
                    msgs.push(message);
                    sigs.push(ed25519_dalek::Signature::from_bytes(&sig.0));
                    let key = w.genesis_state.public_key(robot).unwrap();
                    keys.push(ed25519_dalek::VerifyingKey::from_bytes(&key.0).unwrap());
                }
            }
            (msgs, sigs, keys)
        })
        .collect()
}

/// Seconds for ed25519-dalek alone to batch-verify the same signatures, block by block.
fn time_raw_batch(prepared: &Prepared) -> f64 {
    let start = Instant::now();
    for (msgs, sigs, keys) in prepared {
        let refs: Vec<&[u8]> = msgs.iter().map(Vec::as_slice).collect();
        ed25519_dalek::verify_batch(&refs, sigs, keys).unwrap();
    }
    start.elapsed().as_secs_f64()
}

/// Seconds for ed25519-dalek to verify the same signatures one by one (strict).
fn time_raw_single(prepared: &Prepared) -> f64 {
    let start = Instant::now();
    for (msgs, sigs, keys) in prepared {
        for ((m, s), k) in msgs.iter().zip(sigs).zip(keys) {
            k.verify_strict(m, s).unwrap();
        }
    }
    start.elapsed().as_secs_f64()
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let robots = args.first().copied().unwrap_or(1000) as u32;
    let block_txs = args.get(1).copied().unwrap_or(1000);
    let blocks = args.get(2).copied().unwrap_or(8);
    let repeats = args.get(3).copied().unwrap_or(9);
    println!(
        "navchain-ledger verify benchmark: {robots} robots, {block_txs} txs/block, {blocks} blocks, median of {repeats} runs"
    );
    println!(
        "{:<28} {:>8} {:>14} {:>14} {:>16} {:>16} {:>9}",
        "workload",
        "txs",
        "ledger tx/s",
        "ledger sig/s",
        "raw batch sig/s",
        "raw single sig/s",
        "ratio"
    );
    let workloads = [
        workload("observe (1 sig/tx)", robots, block_txs, blocks, 0),
        workload("mixed 1/4 assist (2 sigs)", robots, block_txs, blocks, 4),
    ];
    for w in &workloads {
        let prepared = prepare(w);
        // Warm up caches and the allocator once.
        time_apply(w);
        time_raw_batch(&prepared);
        // Ledger and raw runs alternate, and the ratio is the median of each adjacent pair's
        // ratio, so load from other processes on a shared machine hits both sides alike.
        let (mut ledger, mut raw, mut single, mut ratios) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..repeats {
            let l = time_apply(w);
            let r = time_raw_batch(&prepared);
            ratios.push(r / l);
            ledger.push(l);
            raw.push(r);
            single.push(time_raw_single(&prepared));
        }
        let (ledger, raw, single) = (median(ledger), median(raw), median(single));
        let sigs = w.signatures as f64;
        let ratio = median(ratios);
        println!(
            "{:<28} {:>8} {:>14.0} {:>14.0} {:>16.0} {:>16.0} {:>8.1}%",
            w.name,
            w.txs,
            w.txs as f64 / ledger,
            sigs / ledger,
            sigs / raw,
            sigs / single,
            ratio * 100.0
        );
    }
    println!(
        "ratio = ledger sig/s over raw ed25519-dalek batch sig/s on the same signatures, median of adjacent run pairs (target >= 80%)"
    );
}
