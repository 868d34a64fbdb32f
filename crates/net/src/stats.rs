//! Counters of everything the transport accepted, sent and dropped.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

/// Why a decoder refused an inbound message. Each reason has its own counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// The bytes are not a valid envelope/message (bad version byte, truncated, bad field).
    Malformed,
    /// The envelope names another team.
    WrongTeam,
    /// A signature in the message does not verify.
    BadSignature,
}

/// A snapshot of the transport's counters (all since open).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct NetStats {
    /// Inbound messages decoded and handed to a queue (consensus, tx, telemetry).
    pub received: u64,
    /// Inbound messages above their size bound, dropped before decoding.
    pub dropped_oversize: u64,
    /// Inbound messages the decoder refused as malformed.
    pub dropped_malformed: u64,
    /// Inbound messages whose envelope names another team.
    pub dropped_wrong_team: u64,
    /// Inbound messages with a signature that does not verify.
    pub dropped_bad_signature: u64,
    /// Inbound messages on a key whose sender chunk is not a valid robot id.
    pub dropped_bad_key: u64,
    /// Inbound messages dropped because their queue was full (the consumer is too slow).
    pub dropped_queue_full: u64,
    /// Messages sent (consensus, tx, telemetry, raw).
    pub published: u64,
    /// Outbound messages Zenoh refused to send (the session is closing, or a link failed).
    pub send_failed: u64,
    /// Outbound messages above their channel's bound, refused before sending (no peer would
    /// take them).
    pub send_oversize: u64,
    /// Refused transactions listed in the refusal documents this node sent their senders
    /// (docs/NETWORK.md section 5a).
    pub refusals_sent: u64,
    /// Refused transactions counted in a document's `unlisted` (the node's book was full).
    pub refusals_unlisted: u64,
    /// Refusals neither listed nor counted to a sender (too many senders at once), or whose
    /// document could not be sent.
    pub refusals_lost: u64,
}

/// The live counters behind [`NetStats`], shared by the subscriber callbacks.
#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub received: AtomicU64,
    pub dropped_oversize: AtomicU64,
    pub dropped_malformed: AtomicU64,
    pub dropped_wrong_team: AtomicU64,
    pub dropped_bad_signature: AtomicU64,
    pub dropped_bad_key: AtomicU64,
    pub dropped_queue_full: AtomicU64,
    pub published: AtomicU64,
    pub send_failed: AtomicU64,
    pub send_oversize: AtomicU64,
    pub refusals_sent: AtomicU64,
    pub refusals_unlisted: AtomicU64,
    pub refusals_lost: AtomicU64,
}

/// Adds one to a counter; counters are statistics, so relaxed ordering is enough.
pub(crate) fn bump(counter: &AtomicU64) {
    counter.fetch_add(1, Ordering::Relaxed);
}

impl Counters {
    pub fn reject(&self, reason: Reject) {
        match reason {
            Reject::Malformed => bump(&self.dropped_malformed),
            Reject::WrongTeam => bump(&self.dropped_wrong_team),
            Reject::BadSignature => bump(&self.dropped_bad_signature),
        }
    }

    pub fn snapshot(&self) -> NetStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        NetStats {
            received: get(&self.received),
            dropped_oversize: get(&self.dropped_oversize),
            dropped_malformed: get(&self.dropped_malformed),
            dropped_wrong_team: get(&self.dropped_wrong_team),
            dropped_bad_signature: get(&self.dropped_bad_signature),
            dropped_bad_key: get(&self.dropped_bad_key),
            dropped_queue_full: get(&self.dropped_queue_full),
            published: get(&self.published),
            send_failed: get(&self.send_failed),
            send_oversize: get(&self.send_oversize),
            refusals_sent: get(&self.refusals_sent),
            refusals_unlisted: get(&self.refusals_unlisted),
            refusals_lost: get(&self.refusals_lost),
        }
    }
}

impl NetStats {
    /// Every inbound message dropped, for any reason.
    pub fn dropped_total(&self) -> u64 {
        self.dropped_oversize
            + self.dropped_malformed
            + self.dropped_wrong_team
            + self.dropped_bad_signature
            + self.dropped_bad_key
            + self.dropped_queue_full
    }
}
