//! The load generator's book of transactions: what it published (accepted), what the followed
//! chain finalized, what it must send again; and, counted on the stores at the end, what was
//! final, final twice or lost ([`Tally`]).
//!
//! Every transaction of a load test is signed by the load generator, authors in turn, each
//! author's nonces in order, and no node signs for a robot in a load test (nothing calls their
//! robot API). So `(author, nonce)` names one transaction, and the chain, which applies each
//! author's nonces strictly in order, holds an accepted transaction at most once per nonce: a
//! repeat is a transaction final twice.
//!
//! The load generator behaves as a client of a ledger should:
//! - **flow control**: the ledger refuses a transaction whose nonce is more than
//!   `NONCE_AHEAD_MAX` ahead of the chain, so a transaction that far ahead of the followed chain
//!   is held back (counted as held) and sent as soon as the chain catches up. Without it, a
//!   partition without quorum (the chain stops while the load goes on) made every author run
//!   past the bound; the nodes refused the rest, and the authors' later transactions waited
//!   behind the gap, a cascade of resends that took 20 s to drain after a 5 s partition;
//! - **sending again**: a node's mempool lives in memory, so what it held is gone when it is
//!   killed, and a transaction published while no node listens (all of them restarting) is in
//!   no mempool at all. A transaction not seen final [`RESUBMIT_AFTER_MS`] after it was last
//!   sent, while the chain finalized [`RESUBMIT_AFTER_BLOCKS`] blocks, is sent again; the same
//!   bytes have the same id, so a node that still holds it drops
//!   the copy as a duplicate, and one already final is refused for its spent nonce.
//!
//! A transaction is **accepted** once it was published to the team; its finality is timed from
//! then (a held transaction's wait for the chain is the client's, not the ledger's).

use std::collections::VecDeque;

use navchain_consensus::ledger_app::NONCE_AHEAD_MAX;

/// A transaction not seen final this long after it was last sent is sent again...
pub const RESUBMIT_AFTER_MS: u64 = 4_000;
/// ...once the followed chain has also finalized this many blocks since: while the chain stands
/// still (a partition without quorum) a transaction waits in the mempools, and sending it
/// again would only cost every node a signature check.
pub const RESUBMIT_AFTER_BLOCKS: u64 = 10;

struct Pending {
    nonce: u64,
    bytes: Vec<u8>,
    /// When it was last sent (milliseconds, followed blocks); `None` while held back.
    last_sent: Option<(u64, u64)>,
    /// A node refused it, or a later nonce of its author, as `replay`: its nonce is spent on
    /// that node's chain, so it is final there and is not sent again (the follower will see it).
    spent: bool,
}

#[derive(Default)]
struct Author {
    /// Nonces `0..offered` were handed to the book, in order.
    offered: u64,
    /// Nonces `0..published` were sent at least once (accepted).
    published: u64,
    /// The followed chain's next nonce for this author: everything below is final.
    final_next: u64,
    /// Offered, not seen final: nonces `final_next..offered`, in order (the sent ones first).
    pending: VecDeque<Pending>,
    /// When each accepted nonce was first sent, milliseconds after the run's start.
    first_sent_ms: Vec<u32>,
}

/// The live book.
pub struct Book {
    authors: Vec<Author>,
    /// Where the next resubmission round starts, so that a bounded round is fair.
    cursor: usize,
    resubmitted: u64,
    held: u64,
    /// Blocks the follower delivered.
    blocks_followed: u64,
    /// Repeats and skips the followed chain showed (it must show none).
    followed_anomalies: u64,
}

impl Book {
    pub fn new(authors: usize) -> Book {
        Book {
            authors: (0..authors).map(|_| Author::default()).collect(),
            cursor: 0,
            resubmitted: 0,
            held: 0,
            blocks_followed: 0,
            followed_anomalies: 0,
        }
    }

    /// Author `author`'s transaction of nonce `nonce` is due at `now_ms` (milliseconds after
    /// the start). Returns the bytes to publish now, or `None` when it is held back until the
    /// followed chain is within `NONCE_AHEAD_MAX` of it ([`Book::release`] sends it then). The
    /// world signs each author's nonces in order.
    pub fn offer(
        &mut self,
        author: u32,
        nonce: u64,
        bytes: Vec<u8>,
        now_ms: u64,
    ) -> Option<Vec<u8>> {
        let book = self.authors.get_mut(author as usize)?;
        if nonce != book.offered {
            // Out of order would break the accounting below; the world never does it.
            self.followed_anomalies += 1;
            return None;
        }
        book.offered += 1;
        let in_reach =
            book.published == nonce && nonce <= book.final_next.saturating_add(NONCE_AHEAD_MAX);
        let last_sent = match in_reach {
            true => {
                Self::sent_first(book, now_ms);
                Some((now_ms, self.blocks_followed))
            }
            false => {
                self.held += 1;
                None
            }
        };
        let out = in_reach.then(|| bytes.clone());
        if nonce >= book.final_next {
            book.pending.push_back(Pending {
                nonce,
                bytes,
                last_sent,
                spent: false,
            });
        }
        out
    }

    fn sent_first(book: &mut Author, now_ms: u64) {
        book.published += 1;
        book.first_sent_ms
            .push(u32::try_from(now_ms).unwrap_or(u32::MAX));
    }

    /// The held transactions the followed chain has come within reach of, to publish now (their
    /// first send), each author's in order.
    pub fn release(&mut self, now_ms: u64) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        let blocks = self.blocks_followed;
        for book in &mut self.authors {
            if book.published == book.offered {
                continue;
            }
            let horizon = book.final_next.saturating_add(NONCE_AHEAD_MAX);
            let first_held = book.published;
            for index in 0..book.pending.len() {
                let nonce = book.pending[index].nonce;
                if nonce < first_held {
                    continue;
                }
                if nonce > horizon {
                    break;
                }
                book.pending[index].last_sent = Some((now_ms, blocks));
                out.push(book.pending[index].bytes.clone());
                Self::sent_first(book, now_ms);
            }
        }
        out
    }

    /// The follower delivered one more block (its transactions come through `finalized`).
    pub fn block_followed(&mut self) {
        self.blocks_followed += 1;
    }

    /// The followed chain finalized `(author, nonce)`.
    pub fn finalized(&mut self, author: u32, nonce: u64) {
        let Some(book) = self.authors.get_mut(author as usize) else {
            return;
        };
        if nonce != book.final_next {
            // Below: final twice. Above: the chain skipped a nonce. Neither can happen.
            self.followed_anomalies += 1;
            if nonce < book.final_next {
                return;
            }
        }
        book.final_next = nonce + 1;
        while book.pending.front().is_some_and(|p| p.nonce <= nonce) {
            book.pending.pop_front();
        }
    }

    /// A node refused `(author, nonce)` as `replay` (docs/NETWORK.md section 5a): that nonce,
    /// and every one below it, is spent on the node's chain, so none of them is sent again.
    pub fn spent(&mut self, author: u32, nonce: u64) {
        let Some(book) = self.authors.get_mut(author as usize) else {
            return;
        };
        for pending in book.pending.iter_mut() {
            if pending.nonce > nonce {
                break;
            }
            pending.spent = true;
        }
    }

    /// Up to `max` transactions to send again at `now_ms`: sent, not seen final, last sent
    /// at least [`RESUBMIT_AFTER_MS`] and [`RESUBMIT_AFTER_BLOCKS`] ago, and within `NONCE_AHEAD_MAX` of the followed chain
    /// (a node refuses those further ahead); each author's oldest first.
    pub fn due(&mut self, now_ms: u64, max: usize) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        let count = self.authors.len();
        for step in 0..count {
            if out.len() >= max {
                self.cursor = (self.cursor + step) % count.max(1);
                break;
            }
            let book = &mut self.authors[(self.cursor + step) % count];
            let horizon = book.final_next.saturating_add(NONCE_AHEAD_MAX);
            for pending in book.pending.iter_mut() {
                if pending.nonce > horizon || out.len() >= max {
                    break;
                }
                // Held ones are `release`'s to send first.
                let Some((sent_ms, sent_blocks)) = pending.last_sent else {
                    break;
                };
                if pending.spent {
                    continue;
                }
                if now_ms.saturating_sub(sent_ms) >= RESUBMIT_AFTER_MS
                    && self.blocks_followed.saturating_sub(sent_blocks) >= RESUBMIT_AFTER_BLOCKS
                {
                    pending.last_sent = Some((now_ms, self.blocks_followed));
                    out.push(pending.bytes.clone());
                }
            }
        }
        self.resubmitted += out.len() as u64;
        out
    }

    /// Offered transactions not yet seen final (sent or held).
    pub fn pending(&self) -> u64 {
        self.authors.iter().map(|a| a.pending.len() as u64).sum()
    }

    /// Offered transactions never sent (held back until the end).
    pub fn unsent(&self) -> u64 {
        self.authors.iter().map(|a| a.offered - a.published).sum()
    }

    /// Transactions held back at least once, for the chain to come within reach.
    pub fn held(&self) -> u64 {
        self.held
    }

    pub fn accepted_count(&self) -> u64 {
        self.authors.iter().map(|a| a.published).sum()
    }

    pub fn resubmitted(&self) -> u64 {
        self.resubmitted
    }

    pub fn followed_anomalies(&self) -> u64 {
        self.followed_anomalies
    }

    /// Nonces accepted per author (`0..published[a]`).
    pub fn published(&self) -> Vec<u64> {
        self.authors.iter().map(|a| a.published).collect()
    }

    /// When `(author, nonce)` was first sent, milliseconds after the start.
    pub fn first_sent_ms(&self, author: u32, nonce: u64) -> Option<u64> {
        let book = self.authors.get(author as usize)?;
        book.first_sent_ms
            .get(usize::try_from(nonce).ok()?)
            .map(|&ms| u64::from(ms))
    }
}

/// The final count, over the longest chain read from the stores.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Tally {
    /// Per author, the chain's next nonce so far.
    next: Vec<u64>,
    /// An accepted nonce seen again.
    pub final_twice: u64,
    /// A nonce above the next one (the chain skipped one: it must not).
    pub out_of_order: u64,
    /// Transactions of authors the load generator does not know.
    pub foreign: u64,
}

impl Tally {
    pub fn new(authors: usize) -> Tally {
        Tally {
            next: vec![0; authors],
            ..Tally::default()
        }
    }

    /// One block's transactions (Evidence left out: it is outside the nonce sequence), in order.
    pub fn block(&mut self, txs: &[(u32, u64)]) {
        for &(author, nonce) in txs {
            let Some(next) = self.next.get_mut(author as usize) else {
                self.foreign += 1;
                continue;
            };
            if nonce < *next {
                self.final_twice += 1;
            } else {
                if nonce > *next {
                    self.out_of_order += 1;
                }
                *next = nonce + 1;
            }
        }
    }

    /// Accepted transactions the chain holds: per author, the accepted nonces below its next.
    pub fn final_count(&self, published: &[u64]) -> u64 {
        self.next
            .iter()
            .zip(published)
            .map(|(next, published)| (*next).min(*published))
            .sum()
    }
}

/// Latencies by millisecond up to [`Histogram::MS_MAX`], and a count above: percentiles of
/// millions of samples in bounded memory.
#[derive(Debug, Clone)]
pub struct Histogram {
    counts: Vec<u64>,
    above: u64,
    total: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            counts: vec![0; Histogram::MS_MAX as usize + 1],
            above: 0,
            total: 0,
        }
    }
}

impl Histogram {
    pub const MS_MAX: u64 = 600_000;

    pub fn add(&mut self, ms: u64) {
        match self.counts.get_mut(ms as usize) {
            Some(count) => *count += 1,
            None => self.above += 1,
        }
        self.total += 1;
    }

    pub fn len(&self) -> u64 {
        self.total
    }

    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// The nearest-rank percentile `p` (0 to 100); `None` without samples, `MS_MAX + 1` when it
    /// falls above the histogram.
    pub fn percentile(&self, p: f64) -> Option<u64> {
        if self.total == 0 {
            return None;
        }
        let rank = ((p / 100.0) * (self.total - 1) as f64).round() as u64;
        let mut seen = 0;
        for (ms, count) in self.counts.iter().enumerate() {
            seen += count;
            if seen > rank {
                return Some(ms as u64);
            }
        }
        Some(Histogram::MS_MAX + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Accepted transactions leave the book when the followed chain finalizes them, in order;
    // a repeat or a skip is an anomaly.
    #[test]
    fn the_book_follows_the_chain() {
        let mut book = Book::new(2);
        for nonce in 0..3 {
            let sent = book.offer(0, nonce, vec![nonce as u8], 0);
            assert_eq!(sent, Some(vec![nonce as u8]));
        }
        assert!(book.offer(1, 0, vec![9], 0).is_some());
        assert_eq!((book.accepted_count(), book.pending()), (4, 4));
        book.finalized(0, 0);
        book.finalized(0, 1);
        assert_eq!(book.pending(), 2);
        book.finalized(0, 1);
        assert_eq!(book.followed_anomalies(), 1, "a repeat");
        book.finalized(1, 0);
        book.finalized(0, 2);
        assert_eq!((book.pending(), book.followed_anomalies()), (0, 1));
        assert_eq!(book.first_sent_ms(0, 2), Some(0));
        assert_eq!(book.published(), vec![3, 1]);
    }

    // A transaction more than NONCE_AHEAD_MAX ahead of the followed chain is held, not sent,
    // and released in order once the chain is within reach; it is accepted only then.
    #[test]
    fn flow_control_holds_what_a_node_would_refuse() {
        let mut book = Book::new(1);
        let horizon = NONCE_AHEAD_MAX;
        for nonce in 0..=horizon {
            assert!(book.offer(0, nonce, vec![1], 0).is_some());
        }
        assert_eq!(book.offer(0, horizon + 1, vec![2], 5), None);
        assert_eq!(book.offer(0, horizon + 2, vec![3], 5), None);
        assert_eq!((book.held(), book.unsent()), (2, 2));
        assert_eq!(book.accepted_count(), horizon + 1);
        assert!(book.release(6).is_empty(), "the chain has not moved");
        book.finalized(0, 0);
        assert_eq!(book.release(7), vec![vec![2]]);
        // Nonces 1..=horizon + 1 go again; the held one is never resent before its first send.
        for _ in 0..RESUBMIT_AFTER_BLOCKS {
            book.block_followed();
        }
        assert_eq!(
            book.due(7 + RESUBMIT_AFTER_MS, 1_000).len() as u64,
            horizon + 1
        );
        book.finalized(0, 1);
        assert_eq!(book.release(8), vec![vec![3]]);
        assert_eq!((book.unsent(), book.accepted_count()), (0, horizon + 3));
        assert_eq!(book.first_sent_ms(0, horizon + 1), Some(7));
    }

    // Only transactions sent long enough ago and within the nonce horizon go again, each author
    // oldest first, bounded per round and fair across rounds.
    #[test]
    fn resubmission_waits_and_is_bounded() {
        let mut book = Book::new(3);
        for author in 0..3 {
            for nonce in 0..(NONCE_AHEAD_MAX + 10) {
                book.offer(author, nonce, vec![author as u8, nonce as u8], 0);
            }
        }
        assert!(book.due(RESUBMIT_AFTER_MS - 1, 1_000).is_empty());
        assert!(
            book.due(RESUBMIT_AFTER_MS, 1_000).is_empty(),
            "the chain stood still: they wait in the mempools"
        );
        for _ in 0..RESUBMIT_AFTER_BLOCKS {
            book.block_followed();
        }
        let all = book.due(RESUBMIT_AFTER_MS, 1_000);
        // Nonces 0..=NONCE_AHEAD_MAX of each author were sent; the rest are held.
        assert_eq!(all.len() as u64, 3 * (NONCE_AHEAD_MAX + 1));
        assert_eq!(all[0], vec![0, 0]);
        assert_eq!(all[1], vec![0, 1]);
        assert!(
            book.due(RESUBMIT_AFTER_MS + 1, 1_000).is_empty(),
            "just sent"
        );
        for _ in 0..RESUBMIT_AFTER_BLOCKS {
            book.block_followed();
        }
        let later = 3 * RESUBMIT_AFTER_MS;
        let first = book.due(later, 10);
        assert_eq!(first.len(), 10);
        let second = book.due(later, 1_000);
        assert_eq!(second.len() as u64, 3 * (NONCE_AHEAD_MAX + 1) - 10);
        assert_eq!(book.resubmitted(), 2 * 3 * (NONCE_AHEAD_MAX + 1));
    }

    // A replay refusal of a nonce settles it and every nonce below it: they are not sent again,
    // while the author's later ones and the other authors' still are; the follower's finality
    // then clears them as usual.
    #[test]
    fn a_replay_refusal_stops_the_resends_up_to_its_nonce() {
        let mut book = Book::new(2);
        for author in 0..2 {
            for nonce in 0..4 {
                book.offer(author, nonce, vec![author as u8, nonce as u8], 0);
            }
        }
        for _ in 0..RESUBMIT_AFTER_BLOCKS {
            book.block_followed();
        }
        book.spent(0, 2);
        book.spent(7, 0);
        let due = book.due(RESUBMIT_AFTER_MS, 1_000);
        assert_eq!(
            due,
            vec![vec![0, 3], vec![1, 0], vec![1, 1], vec![1, 2], vec![1, 3]]
        );
        for nonce in 0..3 {
            book.finalized(0, nonce);
        }
        assert_eq!(book.pending(), 5);
    }

    // The store tally counts what is final per author, a repeat as final twice and a skip as out
    // of order.
    #[test]
    fn the_tally_counts_final_twice_and_skips() {
        let mut tally = Tally::new(2);
        tally.block(&[(0, 0), (0, 1), (1, 0)]);
        tally.block(&[(0, 1), (1, 2), (5, 0)]);
        assert_eq!(tally.final_twice, 1);
        assert_eq!(tally.out_of_order, 1);
        assert_eq!(tally.foreign, 1);
        assert_eq!(tally.final_count(&[2, 5]), 2 + 3);
        assert_eq!(tally.final_count(&[1, 1]), 1 + 1);
    }

    // Percentiles of the histogram match the nearest rank of the sorted samples.
    #[test]
    fn histogram_percentiles() {
        let mut histogram = Histogram::default();
        assert_eq!(histogram.percentile(50.0), None);
        for ms in 1..=100 {
            histogram.add(ms);
        }
        assert_eq!(histogram.percentile(50.0), Some(51));
        assert_eq!(histogram.percentile(99.0), Some(99));
        histogram.add(Histogram::MS_MAX + 5);
        assert_eq!(histogram.percentile(100.0), Some(Histogram::MS_MAX + 1));
        assert_eq!(histogram.len(), 101);
    }
}
