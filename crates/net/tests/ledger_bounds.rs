//! The transport's size bounds must admit every message the ledger can legitimately produce:
//! a bound below the ledger's would drop an honest leader's block at every peer.

use navchain_ledger::messages::{
    ENVELOPE_BYTES, MAX_GOSSIP_BYTES, MAX_PROPOSAL_BYTES, MAX_SYNC_REQUEST_BYTES, MAX_TX_BYTES,
    MAX_VOTE_BYTES,
};
use navchain_net::config::{
    CONSENSUS_BYTES_MAX, SYNC_ITEM_BYTES_MAX, SYNC_QUERY_BYTES_MAX, TRANSPORT_MESSAGE_BYTES_MAX,
    TX_BYTES_MAX,
};

#[test]
fn net_bounds_cover_the_ledger_bounds() {
    // Proves that the largest envelope of each ledger message kind fits its net channel.
    let consensus_payload_max = MAX_PROPOSAL_BYTES
        .max(MAX_VOTE_BYTES)
        .max(MAX_GOSSIP_BYTES)
        .max(MAX_SYNC_REQUEST_BYTES);
    // (what, bytes the ledger may need, bytes the net admits). A sync item is one finalized
    // block with its certificate; the ledger bounds blocks below the proposal bound.
    let checks = [
        (
            "consensus",
            ENVELOPE_BYTES + consensus_payload_max,
            CONSENSUS_BYTES_MAX,
        ),
        ("tx", ENVELOPE_BYTES + MAX_TX_BYTES, TX_BYTES_MAX),
        (
            "sync item",
            ENVELOPE_BYTES + MAX_PROPOSAL_BYTES,
            SYNC_ITEM_BYTES_MAX,
        ),
        ("sync query", SYNC_ITEM_BYTES_MAX, SYNC_QUERY_BYTES_MAX),
        (
            "zenoh consensus",
            CONSENSUS_BYTES_MAX,
            TRANSPORT_MESSAGE_BYTES_MAX,
        ),
        ("zenoh tx", TX_BYTES_MAX, TRANSPORT_MESSAGE_BYTES_MAX),
        (
            "zenoh sync item",
            SYNC_ITEM_BYTES_MAX,
            TRANSPORT_MESSAGE_BYTES_MAX,
        ),
    ];
    for (what, needed, admitted) in checks {
        assert!(
            needed <= admitted,
            "{what}: needs {needed} bytes, admits {admitted}"
        );
    }
}
