//! Every consensus message kind fits the transport channel it travels on, and a sync answer at
//! the largest size crosses a real Zenoh link whole (a bound below the consensus layer's would
//! drop an honest leader's block, or a catch-up answer, at every peer).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::*;
use navchain_consensus::messages::TX_BATCH_BYTES_MAX;
use navchain_consensus::messages::{
    Channel as MessageChannel, ENVELOPE_BYTES, MessageKind, SYNC_RESPONSE_BYTES_MAX, SyncResponse,
};
use navchain_consensus::{Message, NetMessage, TxBatch};
use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::block::{BLOCK_TX_BYTES_MAX, Block, Header};
use navchain_ledger::codec::Encode;
use navchain_ledger::crypto::Signature;
use navchain_ledger::tx::{Observe, RECOGNITIONS_MAX, SignedTx, Transaction, TxBody};
use navchain_ledger::votes::{CERTIFICATE_VOTES_MAX, Certificate, SignedVote, Vote, VoteKind};
use navchain_net::config::{CONSENSUS_BYTES_MAX, TRANSPORT_MESSAGE_BYTES_MAX, TX_BYTES_MAX};
use navchain_net::{Reject, Transport};

#[test]
fn every_message_kind_fits_its_channel() {
    // Proves that the largest envelope of each kind is within the bound the transport admits
    // on its channel, and those bounds within Zenoh's own message limit.
    for kind in MessageKind::ALL {
        let needed = ENVELOPE_BYTES + kind.bytes_max();
        let (channel, admitted) = match kind.channel() {
            MessageChannel::Consensus => ("consensus", CONSENSUS_BYTES_MAX),
            MessageChannel::Tx => ("tx", TX_BYTES_MAX),
        };
        assert!(
            needed <= admitted,
            "{}: needs {needed} bytes on the {channel} channel, which admits {admitted}",
            kind.name()
        );
        assert!(
            kind.channel().envelope_bytes_max() <= admitted,
            "{}",
            kind.name()
        );
    }
    for admitted in [CONSENSUS_BYTES_MAX, TX_BYTES_MAX] {
        assert!(admitted <= TRANSPORT_MESSAGE_BYTES_MAX);
    }
}

/// An `Observe` carrying the most recognitions a transaction may (signature bytes arbitrary:
/// sizes and decoding do not look at them).
fn largest_observe(nonce: u64) -> SignedTx {
    let recognitions = (0..RECOGNITIONS_MAX)
        .map(|k| Recognition::new(LandmarkId(k), Quality(5000)))
        .collect();
    SignedTx {
        tx: Transaction {
            nonce,
            body: TxBody::Observe(Observe {
                robot: RobotId(0),
                tick: nonce,
                recognitions,
            }),
        },
        signatures: vec![Signature([7; 64])],
    }
}

/// A block whose transactions take as many bytes as a block may, with a certificate of the
/// largest committee.
fn largest_certified(height: u64) -> CertifiedBlock {
    let tx_bytes = largest_observe(0).to_bytes().len();
    let txs: Vec<SignedTx> = (0..(BLOCK_TX_BYTES_MAX / tx_bytes) as u64)
        .map(largest_observe)
        .collect();
    let block = Block {
        header: Header {
            version: 1,
            height,
            parent: Hash::of(&height.to_le_bytes()),
            round: 0,
            proposer: RobotId(0),
            tx_root: Hash::ZERO,
            state_root: Hash::ZERO,
            timestamp: height,
        },
        txs: txs.into(),
    };
    let votes = (0..CERTIFICATE_VOTES_MAX)
        .map(|voter| SignedVote {
            vote: Vote {
                kind: VoteKind::Precommit,
                height,
                round: 0,
                block: Some(block.hash()),
                voter: RobotId(voter),
            },
            signature: Signature([9; 64]),
        })
        .collect();
    CertifiedBlock {
        certificate: Certificate {
            height,
            round: 0,
            block_hash: block.hash(),
            votes,
        },
        block,
    }
}

#[test]
fn a_sync_answer_is_split_within_its_bound() {
    // Proves that `SyncResponse::fill` keeps every answer within the consensus bound, never
    // sends an empty one, and that each answer encodes (an honest node never builds one a
    // peer must refuse).
    let blocks: Vec<CertifiedBlock> = (1..=3).map(largest_certified).collect();
    assert!(blocks[0].to_bytes().len() > SYNC_RESPONSE_BYTES_MAX / 2);
    let mut sent = 0;
    let mut answers = 0;
    while sent < blocks.len() {
        let response = SyncResponse::fill(blocks[sent..].to_vec());
        assert!(
            !response.blocks.is_empty(),
            "an empty answer at block {sent}"
        );
        assert!(response.to_bytes().len() <= SYNC_RESPONSE_BYTES_MAX);
        assert_eq!(
            response.blocks[..],
            blocks[sent..sent + response.blocks.len()]
        );
        sent += response.blocks.len();
        answers += 1;
        let envelope = NetMessage {
            team: Hash::ZERO,
            message: Message::SyncResponse(response),
        };
        assert!(envelope.encode().unwrap().len() <= CONSENSUS_BYTES_MAX);
    }
    // Three of the largest blocks do not fit one answer: they were split.
    assert!(answers > 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_largest_sync_answer_crosses_a_real_link() {
    // Proves that a sync answer at the largest size one response holds is delivered whole on
    // the consensus channel and decodes to what was sent.
    let (a, b): (Transport, Transport) = pair().await;
    let team = Hash::of(b"bounds");
    let mut inbound = b.subscribe_consensus(ledger_decode(team)).await.unwrap();
    let response = SyncResponse::fill((1..=3).map(largest_certified));
    assert!(!response.blocks.is_empty());
    let bytes = NetMessage {
        team,
        message: Message::SyncResponse(response.clone()),
    }
    .encode()
    .unwrap();
    let size = bytes.len();
    assert!(size > SYNC_RESPONSE_BYTES_MAX / 2, "{size} bytes");
    let received = send_until_received(&mut inbound, || {
        let bytes = bytes.clone();
        let a = &a;
        async move { a.publish_consensus(bytes).await.unwrap() }
    })
    .await;
    assert_eq!(received.size_bytes, size);
    assert_eq!(received.message, Message::SyncResponse(response));
    assert_eq!(b.stats().dropped_oversize, 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_largest_transaction_batch_crosses_a_real_link() {
    // Proves that a batch at the transaction channel's bound (kind 7, 1 MiB of the largest
    // transactions) is sent, delivered whole and decodes to the transactions in order.
    let (a, b): (Transport, Transport) = pair().await;
    let team = Hash::of(b"bounds");
    let mut inbound = b.subscribe_tx(ledger_decode(team)).await.unwrap();
    let txs: Vec<Vec<u8>> = (0..64).map(|n| largest_observe(n).to_bytes()).collect();
    let slices: Vec<&[u8]> = txs.iter().map(Vec::as_slice).collect();
    let envelopes = TxBatch::envelopes(&team, &slices, 256);
    let bytes = envelopes[0].clone();
    assert!(
        bytes.len() > TX_BATCH_BYTES_MAX - txs[0].len() - 8,
        "{}",
        bytes.len()
    );
    assert!(bytes.len() <= TX_BYTES_MAX);
    let received = send_until_received(&mut inbound, || {
        let bytes = bytes.clone();
        let a = &a;
        async move { a.publish_tx(bytes).await.unwrap() }
    })
    .await;
    assert_eq!(received.size_bytes, bytes.len());
    let Message::TxBatch(batch) = received.message else {
        panic!("not a batch: {:?}", received.message.kind());
    };
    let count = batch.txs.len();
    assert_eq!(
        batch.txs,
        (0..count as u64).map(largest_observe).collect::<Vec<_>>()
    );
    assert_eq!(b.stats().dropped_oversize, 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_queue_refuses_every_transaction_of_a_batch_it_drops() {
    // Proves that a batch the receiver's full queue drops unread is refused to its sender as
    // `queue_full` once for each transaction in it, by id, with no author or nonce.
    let team_hash = Hash::of(b"refusals");
    let (a, b) = pair_with_small_receiver(2_000, 2_000).await;
    let mut refused_in = a.subscribe_refusals().await.unwrap();
    let inbound = b
        .subscribe_tx_refusing(ledger_decode(team_hash), move |bytes: &[u8]| {
            NetMessage::tx_ids(bytes, &team_hash)
                .into_iter()
                .map(|id| id.0)
                .collect()
        })
        .await
        .unwrap();
    let small = |nonce: u64| SignedTx {
        tx: Transaction {
            nonce,
            body: TxBody::Observe(Observe {
                robot: RobotId(0),
                tick: nonce,
                recognitions: Vec::new(),
            }),
        },
        signatures: vec![Signature([7; 64])],
    };
    let batch = |nonces: std::ops::Range<u64>| {
        let txs: Vec<Vec<u8>> = nonces.map(|n| small(n).to_bytes()).collect();
        let slices: Vec<&[u8]> = txs.iter().map(Vec::as_slice).collect();
        let mut envelopes = TxBatch::envelopes(&team_hash, &slices, 256);
        assert_eq!(envelopes.len(), 1);
        envelopes.remove(0)
    };
    // The first batch (about 1,000 bytes) fills the unread queue's budget.
    let first = batch(0..10);
    let start = std::time::Instant::now();
    while inbound.queued_bytes() == 0 {
        assert!(
            start.elapsed() < SETTLE_TIMEOUT,
            "the first batch never arrived"
        );
        a.publish_tx(first.clone()).await.unwrap();
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    let second_ids: Vec<String> = (10..25).map(|n| hex(small(n).id())).collect();
    let second = batch(10..25);
    assert!(first.len() + second.len() > 2_000 && second.len() <= 2_000);
    a.publish_tx(second).await.unwrap();
    tokio::time::sleep(GRACE).await;
    b.flush_refusals().await;
    let mut refused: Vec<navchain_net::Refused> = Vec::new();
    while let Some(received) = refused_in.recv_timeout(GRACE).await {
        assert_eq!(received.message.node, "rb");
        refused.extend(received.message.refused);
    }
    let first_ids: Vec<String> = (0..10).map(|n| hex(small(n).id())).collect();
    for r in &refused {
        assert_eq!(r.reason, "queue_full", "{r:?}");
        assert_eq!((r.author, r.nonce), (None, None), "{r:?}");
        assert!(
            second_ids.contains(&r.tx) || first_ids.contains(&r.tx),
            "{r:?}"
        );
    }
    for id in &second_ids {
        assert!(refused.iter().any(|r| &r.tx == id), "{id} not refused");
    }
    assert!(b.stats().dropped_queue_full >= 1);
}

/// The ledger's envelope decoder for `team`, as a node's receive thread runs it (signatures
/// aside).
fn ledger_decode(team: Hash) -> impl Fn(&[u8]) -> Result<Message, Reject> + Send + Sync + 'static {
    move |bytes: &[u8]| {
        NetMessage::decode(bytes, &team)
            .map(|m| m.message)
            .map_err(|_| Reject::Malformed)
    }
}

/// How long in-flight messages are given to land.
const GRACE: std::time::Duration = std::time::Duration::from_millis(300);

fn hex(id: Hash) -> String {
    id.0.iter().map(|b| format!("{b:02x}")).collect()
}
