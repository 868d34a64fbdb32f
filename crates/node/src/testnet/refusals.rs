//! What the load test's feeder hears of the transactions the nodes refused (the `refused`
//! channel, docs/NETWORK.md section 5a), set beside what the nodes say they sent (the
//! `refusals_*` counters of their `net` lines): testnet.json's `refusals`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::{Arc, Mutex};

use navchain_net::{Inbound, Refusals};
use serde::Serialize;

/// The refusals the feeder received.
#[derive(Debug, Default)]
pub struct Heard {
    documents: u64,
    by_reason: BTreeMap<String, u64>,
    unlisted: u64,
    /// Distinct refused transactions (ids), at most `TXS_TRACKED_MAX`.
    txs: BTreeSet<String>,
    /// `(author, nonce)` of the `replay` refusals not yet handed to the book.
    spent: Vec<(u32, u64)>,
}

/// Most distinct refused ids the feeder keeps (a run offers at most `FEED_TXS_MAX`).
const TXS_TRACKED_MAX: usize = 2_000_000;

impl Heard {
    fn add(&mut self, doc: Refusals) {
        self.documents += 1;
        self.unlisted += doc.unlisted;
        for refused in doc.refused {
            if refused.reason == "replay"
                && self.spent.len() < TXS_TRACKED_MAX
                && let (Some(author), Some(nonce)) = (refused.author, refused.nonce)
            {
                self.spent.push((author, nonce));
            }
            *self.by_reason.entry(refused.reason).or_default() += 1;
            if self.txs.len() < TXS_TRACKED_MAX {
                self.txs.insert(refused.tx);
            }
        }
    }
}

impl Heard {
    /// The `replay` refusals heard since the last call: `(author, nonce)` spent on a chain.
    pub fn take_spent(&mut self) -> Vec<(u32, u64)> {
        std::mem::take(&mut self.spent)
    }
}

/// Reads the feeder's refusals until the transport closes.
pub async fn listen(mut inbound: Inbound<Refusals>, heard: Arc<Mutex<Heard>>) {
    while let Some(received) = inbound.recv().await {
        if let Ok(mut heard) = heard.lock() {
            heard.add(received.message);
        }
    }
}

/// testnet.json's `refusals`.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct RefusalReport {
    /// Refused transactions the feeder heard of, listed, by reason code.
    pub by_reason: BTreeMap<String, u64>,
    /// Listed refusals the feeder heard (the sum of `by_reason`).
    pub heard: u64,
    /// Refusals the nodes counted but did not list (their book was full), as heard.
    pub heard_unlisted: u64,
    /// Distinct transactions refused by at least one node.
    pub txs_refused: u64,
    /// Refusal documents received.
    pub documents: u64,
    /// What the nodes' last `net` lines say they sent (listed, unlisted) and lost.
    pub nodes_sent: u64,
    pub nodes_unlisted: u64,
    pub nodes_lost: u64,
}

impl RefusalReport {
    pub fn new(heard: &Heard, logs: &[impl AsRef<Path>]) -> RefusalReport {
        let mut report = RefusalReport {
            by_reason: heard.by_reason.clone(),
            heard: heard.by_reason.values().sum(),
            heard_unlisted: heard.unlisted,
            txs_refused: heard.txs.len() as u64,
            documents: heard.documents,
            ..RefusalReport::default()
        };
        for log in logs {
            let text = std::fs::read_to_string(log).unwrap_or_default();
            let [sent, unlisted, lost] = sent_by_node(&text);
            report.nodes_sent += sent;
            report.nodes_unlisted += unlisted;
            report.nodes_lost += lost;
        }
        report
    }
}

/// A node log's refusal counters over all its runs: the counters start again at 0 when the
/// process restarts, so each run's last values are summed.
fn sent_by_node(log: &str) -> [u64; 3] {
    const FIELDS: [&str; 3] = ["refusals_sent", "refusals_unlisted", "refusals_lost"];
    let mut total = [0u64; 3];
    let mut run = [0u64; 3];
    for line in log.lines() {
        if line.starts_with("started ") {
            for (t, r) in total.iter_mut().zip(&mut run) {
                *t += std::mem::take(r);
            }
            continue;
        }
        let Some(json) = line.strip_prefix("net ") else {
            continue;
        };
        let Ok(stats) = serde_json::from_str::<serde_json::Value>(json) else {
            continue;
        };
        for (field, r) in FIELDS.iter().zip(&mut run) {
            *r = stats[*field].as_u64().unwrap_or(*r);
        }
    }
    for (t, r) in total.iter_mut().zip(run) {
        *t += r;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use navchain_net::{REFUSAL_SCHEMA_VERSION, Refused};

    #[test]
    fn a_log_sums_its_runs() {
        let log = "started robot=r0\n\
                   net {\"refusals_sent\":3,\"refusals_unlisted\":0,\"refusals_lost\":0}\n\
                   net {\"refusals_sent\":7,\"refusals_unlisted\":1,\"refusals_lost\":0}\n\
                   finalized height=3\n\
                   started robot=r0\n\
                   net {\"refusals_sent\":2,\"refusals_unlisted\":0,\"refusals_lost\":4}\n";
        assert_eq!(sent_by_node(log), [9, 1, 4]);
        assert_eq!(sent_by_node(""), [0, 0, 0]);
    }

    #[test]
    fn heard_counts_reasons_and_distinct_txs() {
        let mut heard = Heard::default();
        let doc = |ids: &[u8], reason: &str| Refusals {
            schema: REFUSAL_SCHEMA_VERSION,
            team: "t".into(),
            node: "r1".into(),
            refused: ids
                .iter()
                .map(|&i| Refused::new([i; 32], None, reason, "why"))
                .collect(),
            unlisted: 2,
        };
        heard.add(doc(&[1, 2], "mempool_full"));
        heard.add(doc(&[2, 3], "queue_full"));
        let report = RefusalReport::new(&heard, &[] as &[&Path]);
        assert_eq!(report.heard, 4);
        assert_eq!(report.by_reason["mempool_full"], 2);
        assert_eq!(report.txs_refused, 3);
        assert_eq!(report.heard_unlisted, 4);
        assert_eq!(report.documents, 2);
    }
}
