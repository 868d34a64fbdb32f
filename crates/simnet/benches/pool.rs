//! The simulated committee's pool work: a committee of 100 engines each taking every one of
//! 20,000 transactions and clearing them with one finalized block, with a `Mempool` per engine
//! (as before) against views of one `SharedPool` (as the simulated network does now). Both do
//! the same operations in the same order, the order the simulated network hands them out (one
//! transaction to every member in a row).
//!
//! `cargo bench -p navchain-simnet --bench pool`. Prints the median of 5 runs of each phase
//! (arrivals: `contains` + `insert` at every member; clearing: `remove_included` +
//! `remove_stale_after` at every member), per operation, and the ratio of the two pools; no
//! figure is asserted.

use std::time::{Duration, Instant};

use navchain_core::RobotId;
use navchain_ledger::block::{Block, Header, Txs};
use navchain_ledger::mempool::{Mempool, Pooled, TxPool};
use navchain_ledger::state::State;
use navchain_ledger::tx::{Observe, SignedTx, Transaction, TxBody};
use navchain_ledger::verify::Verified;
use navchain_simnet::{NetConfig, SharedPool, team_key, team_setup};

const COMMITTEE: usize = 100;
const ROBOTS: u32 = 1_000;
const NONCES: u64 = 20;
const RUNS: usize = 5;

fn median(mut times: Vec<Duration>) -> Duration {
    times.sort_unstable();
    times.get(times.len() / 2).copied().unwrap_or_default()
}

/// Arrivals at every member, then the block cleared at every member; (arrivals, clearing).
fn run<P: TxPool>(
    pools: &mut [P],
    txs: &[Pooled],
    block: &Block,
    state: &State,
) -> (Duration, Duration) {
    let started = Instant::now();
    for tx in txs {
        for pool in pools.iter_mut() {
            if !pool.contains(&tx.id) {
                let _ = pool.insert(tx.clone());
            }
        }
    }
    let arrivals = started.elapsed();
    let started = Instant::now();
    for pool in pools.iter_mut() {
        pool.remove_included(block);
        pool.remove_stale_after(block, state);
    }
    let clearing = started.elapsed();
    assert!(
        pools.iter().all(|p| p.is_empty()),
        "the block clears every pool"
    );
    (arrivals, clearing)
}

fn main() {
    let setup = team_setup(&vec![10; ROBOTS as usize], NetConfig::default());
    let Ok(state) = State::genesis(&setup.genesis, &setup.ledger) else {
        eprintln!("genesis failed");
        return;
    };
    let mut signed: Vec<SignedTx> = Vec::new();
    let mut txs: Vec<Pooled> = Vec::new();
    for nonce in 0..NONCES {
        for robot in 0..ROBOTS {
            let body = TxBody::Observe(Observe {
                robot: RobotId(robot),
                tick: nonce,
                recognitions: Vec::new(),
            });
            let tx = Transaction { nonce, body }.sign(&team_key(robot), None);
            let Ok(verified): Result<Verified<SignedTx>, _> = state.keys().verify(tx.clone())
            else {
                eprintln!("a signature failed");
                return;
            };
            signed.push(tx);
            txs.push(Pooled::new(verified));
        }
    }
    let header = Header {
        version: navchain_ledger::codec::VERSION,
        height: 1,
        parent: state.last_hash(),
        round: 0,
        proposer: RobotId(0),
        tx_root: navchain_core::Hash::ZERO,
        state_root: navchain_core::Hash::ZERO,
        timestamp: 1,
    };
    let block = Block {
        header,
        txs: Txs::new(signed),
    };
    let _ = block.txs.ids();
    let capacity = txs.len();
    let ops = (txs.len() * COMMITTEE) as f64;
    let mut own = (Vec::new(), Vec::new());
    let mut shared = (Vec::new(), Vec::new());
    for _ in 0..RUNS {
        let mut pools: Vec<Mempool> = (0..COMMITTEE).map(|_| Mempool::new(capacity)).collect();
        let (a, c) = run(&mut pools, &txs, &block, &state);
        own.0.push(a);
        own.1.push(c);
        let store = SharedPool::default();
        let mut views: Vec<_> = (0..COMMITTEE).map(|_| store.view(capacity)).collect();
        let (a, c) = run(&mut views, &txs, &block, &state);
        shared.0.push(a);
        shared.1.push(c);
    }
    println!(
        "pool work of a committee of {COMMITTEE}, {} transactions each, median of {RUNS}",
        txs.len()
    );
    println!(
        "{:>24} {:>12} {:>10} {:>12} {:>10}",
        "pool", "arrivals ms", "ns/op", "clearing ms", "ns/op"
    );
    let rows = [
        ("Mempool per engine", median(own.0), median(own.1)),
        ("SharedPool views", median(shared.0), median(shared.1)),
    ];
    for (name, arrivals, clearing) in rows {
        println!(
            "{:>24} {:>12.1} {:>10.1} {:>12.1} {:>10.1}",
            name,
            arrivals.as_secs_f64() * 1e3,
            arrivals.as_secs_f64() * 1e9 / ops,
            clearing.as_secs_f64() * 1e3,
            clearing.as_secs_f64() * 1e9 / ops,
        );
    }
    let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64().max(1e-12);
    println!(
        "Mempool / SharedPool: arrivals {:.1}x, clearing {:.1}x",
        ratio(rows[0].1, rows[1].1),
        ratio(rows[0].2, rows[1].2)
    );
}
