//! Refusals: how a node tells the sender of a transaction that it did not take it, and why
//! (docs/NETWORK.md section 5a).
//!
//! A node that drops or refuses a transaction put on `navchain/<team>/tx/<from>` (its inbound
//! queue is full, its mempool is full, the nonce is taken or too far ahead, a signature does
//! not verify...) lists it in a [`Refusals`] document put on
//! `navchain/<team>/refused/<from>/<node>`: the sender subscribes to
//! `navchain/<team>/refused/<itself>/*` and hears, per transaction, its id, the reason code and
//! a sentence. Duplicates of a transaction the node already holds are not refusals and are not
//! listed.
//!
//! The node gathers refusals in a [`RefusalBook`] and sends them in batches (after each burst
//! of transactions, and at each tick), at most [`REFUSALS_PER_MESSAGE_MAX`] per document. The
//! book is bounded: past [`REFUSALS_PENDING_MAX`] waiting entries a refusal is only counted in
//! its sender's `unlisted`, and past [`REFUSAL_SENDERS_MAX`] senders it is counted nowhere but
//! the node's `refusals_lost` counter. So a flood of bad transactions costs the node a bounded
//! amount of memory and at most one small put per batch per sender.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::stats::Reject;

/// `schema` of every refusal document this build writes and reads.
pub const REFUSAL_SCHEMA_VERSION: u32 = 1;
/// Most refused transactions listed in one document (about 150 bytes each).
pub const REFUSALS_PER_MESSAGE_MAX: usize = 256;
/// Largest refusal document a node sends or a subscriber accepts.
pub const REFUSAL_BYTES_MAX: usize = 64 * 1024;
/// Most refusals waiting in a node's book; past it they are only counted.
pub const REFUSALS_PENDING_MAX: usize = 16_384;
/// Most distinct senders with refusals waiting.
pub const REFUSAL_SENDERS_MAX: usize = 1_024;
/// Longest `detail` sentence, in bytes (longer ones are cut at a character boundary).
pub const REFUSAL_DETAIL_BYTES_MAX: usize = 200;

/// The reason code of a transaction dropped because the node's inbound transaction queue was
/// full (the node is overloaded; nothing about the transaction was checked).
pub const QUEUE_FULL: &str = "queue_full";

/// One refused transaction.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refused {
    /// The transaction id: blake3 of its canonical bytes, 64 lowercase hex digits.
    pub tx: String,
    /// Its author and nonce, when the node decoded it (absent for `queue_full`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub author: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nonce: Option<u64>,
    /// A stable snake_case code (docs/NETWORK.md section 5a lists them).
    pub reason: String,
    /// A sentence for people.
    pub detail: String,
}

impl Refused {
    pub fn new(tx: [u8; 32], author: Option<(u32, u64)>, reason: &str, detail: &str) -> Refused {
        let mut cut = detail.len().min(REFUSAL_DETAIL_BYTES_MAX);
        while !detail.is_char_boundary(cut) {
            cut -= 1;
        }
        Refused {
            tx: tx.iter().map(|b| format!("{b:02x}")).collect(),
            author: author.map(|(a, _)| a),
            nonce: author.map(|(_, n)| n),
            reason: reason.to_string(),
            detail: detail[..cut].to_string(),
        }
    }
}

/// What one node put for one sender: the document on `navchain/<team>/refused/<to>/<node>`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refusals {
    pub schema: u32,
    pub team: String,
    /// The refusing node's robot name (also the last key chunk).
    pub node: String,
    pub refused: Vec<Refused>,
    /// Refusals of this sender's transactions the node counted but did not list (its book
    /// was full) since its last document to this sender.
    pub unlisted: u64,
}

impl Refusals {
    pub fn to_json(&self) -> Result<Vec<u8>, serde_json::Error> {
        serde_json::to_vec(self)
    }

    /// Parses a document received on a key whose last chunk is `key_node`; refuses another
    /// schema, a node that is not the key's, and more entries than a document may hold.
    pub fn from_json(key_node: &str, bytes: &[u8]) -> Result<Refusals, Reject> {
        let refusals: Refusals = serde_json::from_slice(bytes).map_err(|_| Reject::Malformed)?;
        if refusals.schema != REFUSAL_SCHEMA_VERSION
            || refusals.node != key_node
            || refusals.refused.len() > REFUSALS_PER_MESSAGE_MAX
        {
            return Err(Reject::Malformed);
        }
        Ok(refusals)
    }
}

/// The refusals a node has yet to send, per sender (see the module docs for the bounds).
#[derive(Debug, Default)]
pub struct RefusalBook {
    pending: BTreeMap<String, (Vec<Refused>, u64)>,
    listed: usize,
    /// Refusals that fit in no sender's entry (too many senders).
    lost: u64,
}

impl RefusalBook {
    /// Notes that `sender`'s transaction was refused.
    pub fn add(&mut self, sender: &str, refused: Refused) {
        if !self.pending.contains_key(sender) && self.pending.len() >= REFUSAL_SENDERS_MAX {
            self.lost += 1;
            return;
        }
        let entry = self.pending.entry(sender.to_string()).or_default();
        if self.listed >= REFUSALS_PENDING_MAX {
            entry.1 += 1;
        } else {
            entry.0.push(refused);
            self.listed += 1;
        }
    }

    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }

    /// Every sender's waiting refusals, emptied: (sender, listed, unlisted).
    pub fn take(&mut self) -> Vec<(String, Vec<Refused>, u64)> {
        self.listed = 0;
        std::mem::take(&mut self.pending)
            .into_iter()
            .map(|(sender, (refused, unlisted))| (sender, refused, unlisted))
            .collect()
    }

    /// Refusals counted nowhere since the last call (too many senders).
    pub fn take_lost(&mut self) -> u64 {
        std::mem::take(&mut self.lost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(i: u8) -> Refused {
        Refused::new([i; 32], Some((u32::from(i), 7)), "mempool_full", "full")
    }

    #[test]
    fn a_document_round_trips_and_is_checked() {
        let doc = Refusals {
            schema: REFUSAL_SCHEMA_VERSION,
            team: "t".into(),
            node: "r1".into(),
            refused: vec![refused(1), Refused::new([2; 32], None, QUEUE_FULL, "queue")],
            unlisted: 3,
        };
        let json = doc.to_json().unwrap();
        let text = String::from_utf8(json.clone()).unwrap();
        // queue_full carries no author or nonce; the id is 64 hex digits.
        assert!(
            text.contains(&format!("\"tx\":\"{}\"", "02".repeat(32))),
            "{text}"
        );
        assert_eq!(text.matches("\"author\"").count(), 1, "{text}");
        assert_eq!(Refusals::from_json("r1", &json).unwrap(), doc);
        assert_eq!(Refusals::from_json("r2", &json), Err(Reject::Malformed));
        let mut other = doc.clone();
        other.schema = 2;
        assert_eq!(
            Refusals::from_json("r1", &other.to_json().unwrap()),
            Err(Reject::Malformed)
        );
        other.schema = REFUSAL_SCHEMA_VERSION;
        other.refused = vec![refused(1); REFUSALS_PER_MESSAGE_MAX + 1];
        assert_eq!(
            Refusals::from_json("r1", &other.to_json().unwrap()),
            Err(Reject::Malformed)
        );
        assert_eq!(Refusals::from_json("r1", b"{"), Err(Reject::Malformed));
    }

    #[test]
    fn a_long_detail_is_cut_at_a_character() {
        let detail = "é".repeat(REFUSAL_DETAIL_BYTES_MAX);
        let r = Refused::new([0; 32], None, QUEUE_FULL, &detail);
        assert!(r.detail.len() <= REFUSAL_DETAIL_BYTES_MAX && r.detail.len() >= 198);
    }

    #[test]
    fn the_book_is_bounded_and_counts_what_it_cannot_list() {
        let mut book = RefusalBook::default();
        for i in 0..(REFUSALS_PENDING_MAX + 10) {
            book.add(if i % 2 == 0 { "a" } else { "b" }, refused(0));
        }
        for i in 0..(REFUSAL_SENDERS_MAX + 5) {
            book.add(&format!("s{i}"), refused(0));
        }
        let taken = book.take();
        let listed: usize = taken.iter().map(|(_, r, _)| r.len()).sum();
        let unlisted: u64 = taken.iter().map(|(_, _, u)| *u).sum();
        assert_eq!(listed, REFUSALS_PENDING_MAX);
        // The 10 past the listing bound, and the senders' entries after it, are counted...
        assert_eq!(unlisted, 10 + (REFUSAL_SENDERS_MAX - 2) as u64);
        // ...and the senders past the bound are lost.
        assert_eq!(taken.len(), REFUSAL_SENDERS_MAX);
        assert_eq!(book.take_lost(), 7);
        assert!(book.is_empty() && book.take().is_empty());
    }
}
