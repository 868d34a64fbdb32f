//! The shared pool's views answer exactly as a `Mempool` of their own would: random
//! sequences of arrivals (duplicates, future nonces, a full pool), proposals, blocks finalized by
//! each view at its own time, clones and drops of views, each run against one `Mempool` per view.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_consensus::admission;
use navchain_core::{Hash, RobotId};
use navchain_ledger::block::Block;
use navchain_ledger::mempool::{Mempool, Pooled, TxPool};
use navchain_ledger::state::State;
use navchain_ledger::tx::{Observe, SignedTx, Transaction, TxBody};
use navchain_ledger::verify::Verified;
use navchain_simnet::{NetConfig, PoolView, SharedPool, team_key, team_setup};
use proptest::prelude::*;

const ROBOTS: u32 = 4;
const CAPACITY: usize = 7;

/// Every transaction the runs draw from: each robot, nonces 0..5, two versions of each (ticks).
fn universe(state: &State) -> Vec<Verified<SignedTx>> {
    let mut txs = Vec::new();
    for robot in 0..ROBOTS {
        for nonce in 0..5u64 {
            for version in 0..2u64 {
                let body = TxBody::Observe(Observe {
                    robot: RobotId(robot),
                    tick: nonce * 10 + version,
                    recognitions: Vec::new(),
                });
                let tx = Transaction { nonce, body }.sign(&team_key(robot), None);
                txs.push(state.keys().verify(tx).unwrap());
            }
        }
    }
    txs
}

#[derive(Debug, Clone)]
enum Op {
    /// Transaction `tx` arrives at view `view` (admitted against the view's state).
    Arrive { view: usize, tx: usize },
    /// View `view` proposes a block on top of the chain from its oldest waiting transactions.
    Propose { view: usize },
    /// View `view` finalizes the next block of the chain it has not finalized yet.
    Finalize { view: usize },
    /// View `view` is cloned (a new view).
    Clone { view: usize },
    /// View `view` is dropped (a crashed engine).
    Drop { view: usize },
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        8 => (0..6usize, 0..40usize).prop_map(|(view, tx)| Op::Arrive { view, tx }),
        2 => (0..6usize).prop_map(|view| Op::Propose { view }),
        3 => (0..6usize).prop_map(|view| Op::Finalize { view }),
        1 => (0..6usize).prop_map(|view| Op::Clone { view }),
        1 => (0..6usize).prop_map(|view| Op::Drop { view }),
    ]
}

struct Pair {
    view: PoolView,
    mempool: Mempool,
    /// Blocks of the chain this view finalized.
    height: usize,
}

fn ids(txs: Vec<Verified<SignedTx>>) -> Vec<Hash> {
    txs.iter().map(|tx| tx.id()).collect()
}

fn same(pair: &Pair, txs: &[Verified<SignedTx>]) {
    assert_eq!(TxPool::len(&pair.view), pair.mempool.len());
    assert_eq!(
        ids(pair.view.take(usize::MAX)),
        ids(pair.mempool.take(usize::MAX))
    );
    assert_eq!(ids(pair.view.take(3)), ids(pair.mempool.take(3)));
    for tx in txs {
        let id = tx.id();
        assert_eq!(
            TxPool::contains(&pair.view, &id),
            pair.mempool.contains(&id)
        );
    }
}

fn run(ops: Vec<Op>) {
    let setup = team_setup(&[10; ROBOTS as usize], NetConfig::default());
    let genesis = State::genesis(&setup.genesis, &setup.ledger).unwrap();
    let txs = universe(&genesis);
    let shared = SharedPool::default();
    // The chain: each block with the state after it.
    let mut chain: Vec<(Block, State)> = Vec::new();
    let mut pairs: Vec<Pair> = (0..3)
        .map(|_| Pair {
            view: shared.view(CAPACITY),
            mempool: Mempool::new(CAPACITY),
            height: 0,
        })
        .collect();
    let state_of = |chain: &[(Block, State)], height: usize| -> State {
        if height == 0 {
            genesis.clone()
        } else {
            chain[height - 1].1.clone()
        }
    };
    for op in ops {
        if pairs.is_empty() {
            break;
        }
        match op {
            Op::Arrive { view, tx } => {
                let count = pairs.len();
                let pair = &mut pairs[view % count];
                let tx = &txs[tx % txs.len()];
                let state = state_of(&chain, pair.height);
                // Half the arrivals as an engine admits them (the view under one lock, the
                // mempool through the trait's plain form), half checked before.
                if tx.tx.nonce.is_multiple_of(2) {
                    let mut admit = |p: &Pooled| admission(&state, &p.tx);
                    let a = pair
                        .view
                        .insert_admitted(Pooled::new(tx.clone()), &mut admit);
                    let b = pair
                        .mempool
                        .insert_admitted(Pooled::new(tx.clone()), &mut admit);
                    assert_eq!(a, b);
                } else if admission(&state, tx).is_ok() {
                    let a = pair.view.insert(Pooled::new(tx.clone()));
                    let b = pair.mempool.insert(Pooled::new(tx.clone()));
                    assert_eq!(a, b);
                }
            }
            Op::Propose { view } => {
                let pair = &pairs[view % pairs.len()];
                let candidates = pair.view.take(pair.view.len());
                assert_eq!(ids(candidates.clone()), ids(pair.mempool.take(usize::MAX)));
                let tip = state_of(&chain, chain.len());
                let block = tip.propose_block(0, RobotId(0), chain.len() as u64 + 1, candidates);
                let mut next = tip.clone();
                next.apply_block(&block).unwrap();
                chain.push((Block::clone(&block), next));
            }
            Op::Finalize { view } => {
                let count = pairs.len();
                let pair = &mut pairs[view % count];
                if let Some((block, state)) = chain.get(pair.height) {
                    pair.view.remove_included(block);
                    pair.view.remove_stale_after(block, state);
                    pair.mempool.remove_included(block);
                    pair.mempool.remove_stale_after(block, state);
                    pair.height += 1;
                }
            }
            Op::Clone { view } => {
                if pairs.len() < 6 {
                    let pair = &pairs[view % pairs.len()];
                    let clone = Pair {
                        view: pair.view.clone(),
                        mempool: pair.mempool.clone(),
                        height: pair.height,
                    };
                    pairs.push(clone);
                }
            }
            Op::Drop { view } => {
                let index = view % pairs.len();
                pairs.remove(index);
            }
        }
        for pair in &pairs {
            same(pair, &txs);
        }
        // The store holds exactly what some view holds.
        let mut held: Vec<Hash> = pairs
            .iter()
            .flat_map(|p| ids(p.mempool.take(usize::MAX)))
            .collect();
        held.sort_unstable();
        held.dedup();
        assert_eq!(shared.len(), held.len());
    }
    drop(pairs);
    assert!(shared.is_empty(), "a dropped view holds nothing");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn a_view_answers_as_a_mempool(ops in proptest::collection::vec(op(), 1..120)) {
        run(ops);
    }
}

// One long scripted run: every robot's nonces arrive out of order at three views, each view
// finalizes at its own pace, and a full pool refuses as a `Mempool` does.
#[test]
fn a_view_answers_as_a_mempool_over_a_long_run() {
    let mut ops = Vec::new();
    for round in 0..40usize {
        for view in 0..3 {
            ops.push(Op::Arrive {
                view,
                tx: (round * 7 + view * 3) % 40,
            });
        }
        if round % 4 == 3 {
            ops.push(Op::Propose { view: round });
        }
        ops.push(Op::Finalize { view: round % 3 });
        if round % 3 == 0 {
            ops.push(Op::Finalize {
                view: (round + 1) % 3,
            });
        }
    }
    ops.push(Op::Clone { view: 1 });
    ops.push(Op::Drop { view: 0 });
    run(ops);
}
