//! The load test's signer: a thread that draws the world's transactions in order, signs and
//! encodes them (canonical bytes; the feeder wraps them in envelopes), and hands them to the
//! feeder through a bounded queue.
//!
//! Before the clock starts the feeder waits until the queue holds the whole run, or
//! [`PRESIGN_TXS_MAX`] of it, so that in a run that fits, signing (each robot's own cost, not the
//! ledger's) does not compete with the nodes for the CPU while throughput and finality are
//! measured. A longer run (the sustained-load test: 10 minutes at 8,000 tx/s is 4.8 million) is
//! signed on the fly from there, ahead of the feeder by up to that many transactions.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::Duration;

use navchain_consensus::messages::TX_BYTES_MAX;
use navchain_ledger::codec::Encode;

use super::world::World;

/// Most transactions signed ahead of the feeder (about 250 bytes each: 500 MB).
pub const PRESIGN_TXS_MAX: u64 = 2_000_000;

/// One transaction ready to publish.
pub struct Signed {
    pub author: u32,
    pub nonce: u64,
    /// The signed transaction's canonical bytes.
    pub bytes: Vec<u8>,
}

/// The feeder's end of the signer.
pub struct Signer {
    pub queue: Receiver<Signed>,
    produced: Arc<AtomicU64>,
    /// How many the run takes in all.
    pub total: u64,
}

impl Signer {
    /// Starts signing `total` transactions of `world`, the world moving one
    /// step every `per_step` transactions (one second of feeding).
    pub fn start(mut world: World, total: u64, per_step: u64) -> Signer {
        let capacity = total.clamp(1, PRESIGN_TXS_MAX);
        let (sender, queue) = std::sync::mpsc::sync_channel(capacity as usize);
        let produced = Arc::new(AtomicU64::new(0));
        let counter = Arc::clone(&produced);
        std::thread::spawn(move || sign_all(&mut world, total, per_step, &sender, &counter));
        Signer {
            queue,
            produced,
            total,
        }
    }

    /// Transactions signed so far.
    pub fn produced(&self) -> u64 {
        self.produced.load(Ordering::Relaxed)
    }

    /// Waits until the queue holds what the feeder takes before the clock starts.
    pub fn wait_presigned(&self) {
        let goal = self.total.min(PRESIGN_TXS_MAX);
        while self.produced() < goal {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

fn sign_all(
    world: &mut World,
    total: u64,
    per_step: u64,
    sender: &SyncSender<Signed>,
    produced: &AtomicU64,
) {
    for index in 0..total {
        if index > 0 && index.is_multiple_of(per_step.max(1)) {
            world.step();
        }
        let (author, nonce, tx) = world.next_tx();
        let bytes = tx.to_bytes();
        // A world transaction is far below the transaction bound; one that were not would be
        // skipped, and its author's later nonces would wait for it forever: count it as signed
        // so the feeder does not wait for it, and let the tally show the gap.
        if bytes.len() > TX_BYTES_MAX {
            produced.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        let item = Signed {
            author,
            nonce,
            bytes,
        };
        // Blocks while the queue is full; an error means the feeder is gone (the run ended).
        if sender.send(item).is_err() {
            return;
        }
        produced.fetch_add(1, Ordering::Relaxed);
    }
}
