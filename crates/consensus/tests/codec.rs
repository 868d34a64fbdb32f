//! Random and mutated bytes into every consensus decoder: nothing panics, what decodes
//! re-encodes to the same bytes, and the envelope refuses wrong teams and oversize payloads.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_consensus::messages::{Gossip, Proposal, SignedProposal, SyncRequest, SyncResponse};
use navchain_consensus::{ConsensusError, Message, NetMessage};
use navchain_core::{Hash, RobotId, Stake};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::codec::{Decode, Encode, from_bytes};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::state::State;
use navchain_ledger::tx::{Observe, Transaction, TxBody};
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
    ];
    (state.genesis_hash(), messages)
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

// A transaction envelope's id is read from its header alone and is the transaction's id; any
// other kind, team, length or version gives none (what a node tells the sender of a message
// its full queue dropped unread).
#[test]
fn a_transaction_id_from_the_envelope_alone() {
    let (team, messages) = samples();
    let tx = Transaction {
        nonce: 3,
        body: TxBody::Observe(Observe {
            robot: RobotId(1),
            tick: 3,
            recognitions: Vec::new(),
        }),
    }
    .sign(&team_key(1), None);
    let bytes = NetMessage {
        team,
        message: Message::Tx(tx.clone()),
    }
    .encode()
    .unwrap();
    assert_eq!(NetMessage::tx_id(&bytes, &team), Some(tx.id()));
    assert_eq!(NetMessage::tx_id(&bytes, &Hash([9; 32])), None);
    assert_eq!(NetMessage::tx_id(&bytes[..bytes.len() - 1], &team), None);
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(NetMessage::tx_id(&longer, &team), None);
    let mut version = bytes.clone();
    version[0] = 2;
    assert_eq!(NetMessage::tx_id(&version, &team), None);
    assert_eq!(NetMessage::tx_id(&bytes[..20], &team), None);
    let vote = NetMessage {
        team,
        message: messages[1].clone(),
    }
    .encode()
    .unwrap();
    assert_eq!(NetMessage::tx_id(&vote, &team), None);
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
    }

    // Valid messages with one byte changed, cut short or extended never make decoding panic.
    #[test]
    fn mutated_messages_never_panic(kind in 0usize..5, position in any::<prop::sample::Index>(), value in any::<u8>(), cut in any::<bool>()) {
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
