//! The mempool's author-indexed cleanup (`remove_stale_after`) against the full walk
//! (`remove_stale`): after every block of a run with robots submitting ahead of the chain,
//! duplicates and stale nonces, both pools hold exactly the same transactions in the same order.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_ledger::mempool::{Mempool, Pooled};
use navchain_ledger::tx::SignedTx;

fn ids(pool: &Mempool) -> Vec<navchain_core::Hash> {
    pool.iter().map(SignedTx::id).collect()
}

#[test]
fn indexed_cleanup_matches_the_full_walk() {
    let robots = 5u32;
    let mut s = state(robots, 12);
    let mut walked = Mempool::new(1_000);
    let mut indexed = Mempool::new(1_000);
    // Each robot queues nonces 0..6 in a scrambled order; a second version of some nonces
    // (another tick) competes with the first, so one of the two goes stale when the other applies.
    let mut queued = Vec::new();
    for nonce in [2u64, 0, 1, 4, 3, 5] {
        for robot in 0..robots {
            let tick = 1 + nonce;
            queued.push(observe(robot, nonce, tick, &[(robot % 12, 5000)]));
            if (robot + nonce as u32).is_multiple_of(3) {
                queued.push(observe(
                    robot,
                    nonce,
                    tick + 100,
                    &[((robot + 1) % 12, 7000)],
                ));
            }
        }
    }
    let mut heights = 0;
    let mut rounds = queued.chunks(7).peekable();
    while heights < 20 {
        if let Some(batch) = rounds.next() {
            for tx in batch {
                let verified = checked(&s, tx.clone());
                // Only what the state admits enters, as a host admits it (a past nonce is refused).
                if s.check_tx(&verified).is_ok()
                    || matches!(
                        s.check_tx(&verified),
                        Err(navchain_ledger::error::LedgerError::FutureNonce { .. })
                    )
                {
                    let _ = walked.insert(Pooled::new(verified.clone()));
                    let _ = indexed.insert(Pooled::new(verified));
                }
            }
        }
        // Each block takes every waiting transaction the state accepts, lowest nonces first
        // (as a proposer does); the first blocks see only part of the queue.
        let candidates = walked.take(walked.len());
        let block = s.propose_block(0, r(0), heights + 1, candidates);
        s.apply_block(&block).unwrap();
        walked.remove_included(&block);
        walked.remove_stale(&s);
        indexed.remove_included(&block);
        indexed.remove_stale_after(&block, &s);
        assert_eq!(ids(&walked), ids(&indexed), "after height {}", s.height());
        heights += 1;
    }
    assert!(
        s.height() == 20 && walked.len() < queued.len(),
        "blocks applied and the pools emptied as they went"
    );
    // Every robot's nonces 0..6 applied: nothing but stale duplicates was ever waiting.
    for robot in 0..robots {
        assert_eq!(s.next_nonce(r(robot)), 6, "robot {robot}");
    }
    assert!(walked.is_empty() && indexed.is_empty());
}

// A block that spends only an author's first nonce leaves its later nonces waiting and drops
// the other version of the spent one: the cleanup removes exactly the nonces below the next.
#[test]
fn a_block_leaves_its_authors_later_nonces_waiting() {
    let mut s = state(2, 12);
    let mut pool = Mempool::new(100);
    let first = observe(0, 0, 1, &[(0, 5000)]);
    let rival = observe(0, 0, 101, &[(1, 7000)]);
    let later: Vec<SignedTx> = (1..4).map(|n| observe(0, n, 1 + n, &[(0, 5000)])).collect();
    for tx in std::iter::once(&first).chain(&later).chain([&rival]) {
        pool.insert(Pooled::new(checked(&s, tx.clone()))).unwrap();
    }
    let block = s.propose_block(0, r(0), 1, pool.take(1));
    assert_eq!(block.txs.len(), 1);
    s.apply_block(&block).unwrap();
    pool.remove_included(&block);
    pool.remove_stale_after(&block, &s);
    let left: Vec<navchain_core::Hash> = later.iter().map(SignedTx::id).collect();
    assert_eq!(ids(&pool), left);
}
