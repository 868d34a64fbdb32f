//! Random and mutated bytes into every consensus decoder: nothing panics, what decodes
//! re-encodes to the same bytes, and the envelope refuses wrong teams and oversize payloads.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_consensus::messages::{Gossip, Proposal, SignedProposal, SyncRequest, SyncResponse};
use navchain_consensus::messages::{MessageKind, TX_BATCH_BYTES_MAX, TX_BATCH_TXS_MAX};
use navchain_consensus::{ConsensusError, Message, NetMessage, TxBatch};
use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId, Stake};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::codec::{Decode, Encode, from_bytes};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::state::State;
use navchain_ledger::tx::{Observe, SignedTx, Transaction, TxBody};
use navchain_ledger::votes::{
    Certificate, Equivocation, ProposalId, SignedProposalId, SignedVote, Vote, VoteKind,
};
use proptest::prelude::*;

fn team_key(robot: u32) -> Keypair {
    Keypair::from_seed([robot as u8 + 1; 32])
}

fn genesis_state() -> State {
    let robots = (0..4)
        .map(|i| GenesisRobot {
            key: team_key(i).public(),
            stake: Stake::from_units(10),
        })
        .collect();
    let genesis = Genesis {
        robots,
        landmark_count: 16,
        distinctiveness_bps: Vec::new(),
    };
    State::genesis(&genesis, &LedgerConfig::default()).unwrap()
}

fn decode_canonical<T: Decode + Encode>(bytes: &[u8]) {
    if let Ok(value) = from_bytes::<T>(bytes) {
        assert_eq!(
            value.to_bytes(),
            bytes,
            "{} has a second encoding",
            std::any::type_name::<T>()
        );
    }
}

fn vote(round: u32, block: Option<Hash>) -> SignedVote {
    Vote {
        kind: VoteKind::Precommit,
        height: 1,
        round,
        block,
        voter: RobotId(1),
    }
    .sign(&team_key(1))
}

/// One message of every kind, valid.
fn samples() -> (Hash, Vec<Message>) {
    let state = genesis_state();
    let block = state
        .propose_block(0, RobotId(1), 5, Vec::new())
        .into_inner();
    let hash = block.hash();
    let proposal = Proposal {
        height: 1,
        round: 0,
        block: block.clone(),
        pol_round: Some(0),
        proposer: RobotId(1),
    }
    .sign(&team_key(1));
    let id = ProposalId {
        height: 1,
        round: 2,
        pol_round: None,
        proposer: RobotId(1),
        block_hash: hash,
    }
    .sign(&team_key(1));
    let certificate = Certificate {
        height: 1,
        round: 0,
        block_hash: hash,
        votes: vec![vote(0, Some(hash))],
    };
    let messages = vec![
        Message::Proposal(proposal),
        Message::Vote(vote(3, None)),
        Message::Gossip(Gossip {
            height: 1,
            proposals: vec![id],
            votes: vec![vote(0, Some(hash)), vote(1, None)],
        }),
        Message::SyncRequest(SyncRequest::sign(7, RobotId(2), &team_key(2))),
        Message::SyncResponse(SyncResponse {
            blocks: vec![CertifiedBlock { block, certificate }],
        }),
        Message::Tx(observe(3, 0)),
        Message::TxBatch(TxBatch {
            txs: vec![observe(4, 2), observe(5, 0), observe(6, 1)],
        }),
    ];
    (state.genesis_hash(), messages)
}

/// A signed Observe by robot 1 with `nonce` and `recognitions` sightings.
fn observe(nonce: u64, recognitions: u32) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::Observe(Observe {
            robot: RobotId(1),
            tick: nonce,
            recognitions: (0..recognitions)
                .map(|landmark| Recognition::new(LandmarkId(landmark), Quality::ONE))
                .collect(),
        }),
    }
    .sign(&team_key(1), None)
}

// Every kind of message survives its wire encoding unchanged.
#[test]
fn envelope_round_trips_every_kind() {
    let (team, messages) = samples();
    for message in messages {
        let bytes = NetMessage {
            team,
            message: message.clone(),
        }
        .encode()
        .unwrap();
        let back = NetMessage::decode(&bytes, &team).unwrap();
        assert_eq!(back.message, message);
        assert_eq!(back.team, team);
    }
}

// The envelope refuses another team, an unknown kind, a length over the kind's bound (before
// reading it), and trailing bytes.
#[test]
fn envelope_refusals() {
    let (team, messages) = samples();
    let bytes = NetMessage {
        team,
        message: messages[1].clone(),
    }
    .encode()
    .unwrap();
    assert!(matches!(
        NetMessage::decode(&bytes, &Hash([9; 32])),
        Err(ConsensusError::WrongTeam { .. })
    ));
    let mut bad_kind = bytes.clone();
    bad_kind[33] = 77;
    assert!(NetMessage::decode(&bad_kind, &team).is_err());
    let mut huge = bytes[..34].to_vec();
    huge.extend_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        NetMessage::decode(&huge, &team),
        Err(ConsensusError::MessageTooLarge { .. })
    ));
    let mut trailing = bytes.clone();
    trailing.push(0);
    assert!(NetMessage::decode(&trailing, &team).is_err());
    let mut version = bytes;
    version[0] = 2;
    assert!(NetMessage::decode(&version, &team).is_err());
}

// A transaction envelope's ids are read from its framing alone and are the transactions' ids,
// one for kind 6 and one per element for kind 7; any other kind, team, length, version or broken
// batch framing gives none (what a node tells the sender of a message its full queue dropped
// unread).
#[test]
fn transaction_ids_from_the_envelope_alone() {
    let (team, messages) = samples();
    let tx = observe(3, 0);
    let bytes = NetMessage {
        team,
        message: Message::Tx(tx.clone()),
    }
    .encode()
    .unwrap();
    assert_eq!(NetMessage::tx_ids(&bytes, &team), vec![tx.id()]);
    assert!(NetMessage::tx_ids(&bytes, &Hash([9; 32])).is_empty());
    assert!(NetMessage::tx_ids(&bytes[..bytes.len() - 1], &team).is_empty());
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(NetMessage::tx_ids(&longer, &team).is_empty());
    let mut version = bytes.clone();
    version[0] = 2;
    assert!(NetMessage::tx_ids(&version, &team).is_empty());
    assert!(NetMessage::tx_ids(&bytes[..20], &team).is_empty());
    let vote = NetMessage {
        team,
        message: messages[1].clone(),
    }
    .encode()
    .unwrap();
    assert!(NetMessage::tx_ids(&vote, &team).is_empty());

    let txs = vec![observe(4, 2), observe(5, 0), observe(6, 1)];
    let batch = NetMessage {
        team,
        message: Message::TxBatch(TxBatch { txs: txs.clone() }),
    }
    .encode()
    .unwrap();
    let ids: Vec<Hash> = txs.iter().map(SignedTx::id).collect();
    assert_eq!(NetMessage::tx_ids(&batch, &team), ids);
    // A batch whose count or an element's length does not match its bytes names nothing.
    let mut short_count = batch.clone();
    short_count[39] = 2;
    assert!(NetMessage::tx_ids(&short_count, &team).is_empty());
    let mut long_element = batch.clone();
    long_element[43] += 1;
    assert!(NetMessage::tx_ids(&long_element, &team).is_empty());
    assert!(NetMessage::decode(&long_element, &team).is_err());
}

// The sender's packing: runs of at most the asked count, one transaction alone as kind 6, and
// every envelope decodes to the transactions in order.
#[test]
fn batch_envelopes_pack_in_order_within_their_bounds() {
    let team = Hash([3; 32]);
    let txs: Vec<SignedTx> = (0..10).map(|nonce| observe(nonce, 1)).collect();
    let bytes: Vec<Vec<u8>> = txs.iter().map(|tx| tx.to_bytes()).collect();
    let slices: Vec<&[u8]> = bytes.iter().map(Vec::as_slice).collect();
    for (per_message, kinds) in [
        (1, vec![6; 10]),
        (4, vec![7, 7, 7]),
        (9, vec![7, 6]),
        (10, vec![7]),
        (1000, vec![7]),
        (0, vec![6; 10]),
    ] {
        let envelopes = TxBatch::envelopes(&team, &slices, per_message);
        assert_eq!(
            envelopes.iter().map(|e| e[33]).collect::<Vec<u8>>(),
            kinds,
            "{per_message} a message"
        );
        let mut back = Vec::new();
        for envelope in &envelopes {
            match NetMessage::decode(envelope, &team).unwrap().message {
                Message::Tx(tx) => back.push(tx),
                Message::TxBatch(batch) => back.extend(batch.txs),
                other => panic!("{:?} on the transaction channel", other.kind()),
            }
        }
        assert_eq!(back, txs);
    }
    assert!(TxBatch::envelopes(&team, &[], 8).is_empty());
}

// A batch stops at its count bound and at its byte bound, and the decoder refuses past either.
#[test]
fn batches_keep_their_bounds() {
    let team = Hash([3; 32]);
    let small = observe(0, 0).to_bytes();
    let many: Vec<&[u8]> = vec![small.as_slice(); TX_BATCH_TXS_MAX as usize + 1];
    let envelopes = TxBatch::envelopes(&team, &many, usize::MAX);
    assert_eq!(envelopes.len(), 2);
    assert_eq!(
        NetMessage::tx_ids(&envelopes[0], &team).len(),
        TX_BATCH_TXS_MAX as usize
    );
    // The largest Observe (4096 sightings) is about 24 KiB: 50 of them pass 1 MiB.
    let big = observe(0, 4096).to_bytes();
    let bigs: Vec<&[u8]> = vec![big.as_slice(); 50];
    let envelopes = TxBatch::envelopes(&team, &bigs, usize::MAX);
    assert!(envelopes.len() >= 2);
    for envelope in &envelopes {
        assert!(envelope.len() <= MessageKind::TxBatch.bytes_max() + 38);
        NetMessage::decode(envelope, &team).unwrap();
    }
    let full = TxBatch::envelopes(&team, &bigs[..1], 1)[0].len() - 38;
    let per = (TX_BATCH_BYTES_MAX - 5) / (full + 4);
    assert_eq!(NetMessage::tx_ids(&envelopes[0], &team).len(), per);
    // One element over the count: refused.
    let mut over = envelopes[0].clone();
    over[34..38].copy_from_slice(&(TX_BATCH_BYTES_MAX as u32 + 1).to_le_bytes());
    assert!(matches!(
        NetMessage::decode(&over, &team),
        Err(ConsensusError::MessageTooLarge { .. })
    ));
    let mut count = TxBatch::envelopes(&team, &many[..2], 2)[0].clone();
    count[39..43].copy_from_slice(&(TX_BATCH_TXS_MAX + 1).to_le_bytes());
    assert!(NetMessage::decode(&count, &team).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, .. ProptestConfig::default() })]

    // Random bytes never make a consensus decoder panic, and what decodes is canonical.
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let team = Hash([0; 32]);
        let _ = NetMessage::decode(&bytes, &team);
        decode_canonical::<Vote>(&bytes);
        decode_canonical::<SignedVote>(&bytes);
        decode_canonical::<ProposalId>(&bytes);
        decode_canonical::<SignedProposalId>(&bytes);
        decode_canonical::<SignedProposal>(&bytes);
        decode_canonical::<Certificate>(&bytes);
        decode_canonical::<Equivocation>(&bytes);
        decode_canonical::<Gossip>(&bytes);
        decode_canonical::<SyncRequest>(&bytes);
        decode_canonical::<SyncResponse>(&bytes);
        decode_canonical::<TxBatch>(&bytes);
    }

    // Valid messages with one byte changed, cut short or extended never make decoding panic.
    #[test]
    fn mutated_messages_never_panic(kind in 0usize..7, position in any::<prop::sample::Index>(), value in any::<u8>(), cut in any::<bool>()) {
        let (team, messages) = samples();
        let mut bytes = NetMessage { team, message: messages[kind].clone() }.encode().unwrap();
        let i = position.index(bytes.len());
        if cut {
            bytes.truncate(i);
        } else {
            bytes[i] = value;
        }
        if let Ok(decoded) = NetMessage::decode(&bytes, &team) {
            prop_assert_eq!(decoded.encode().unwrap(), bytes);
        }
    }
}
