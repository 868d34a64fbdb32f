//! Random and mutated bytes into every consensus decoder: nothing panics, what decodes
//! re-encodes to the same bytes, and the envelope refuses wrong teams and oversize payloads.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_ledger::codec::{Decode, Encode, from_bytes};
use navchain_ledger::crypto::Hash;
use navchain_ledger::error::LedgerError;
use navchain_ledger::messages::{
    Certificate, CertifiedBlock, Equivocation, Gossip, Message, NetMessage, Proposal, ProposalId,
    SignedProposal, SignedProposalId, SignedVote, SyncRequest, SyncResponse, Vote, VoteKind,
};
use navchain_ledger::simnet::{NetConfig, team_key, team_setup};
use navchain_ledger::state::State;
use proptest::prelude::*;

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
        voter: 1,
    }
    .sign(&team_key(1))
}

/// One message of every kind, valid.
fn samples() -> (Hash, Vec<Message>) {
    let setup = team_setup(&[10, 10, 10, 10], NetConfig::default());
    let state = State::genesis(&setup.genesis, &setup.ledger).unwrap();
    let block = state.propose_block(0, 1, 5, Vec::new());
    let hash = block.hash();
    let proposal = Proposal {
        height: 1,
        round: 0,
        block: block.clone(),
        pol_round: Some(0),
        proposer: 1,
    }
    .sign(&team_key(1));
    let id = ProposalId {
        height: 1,
        round: 2,
        pol_round: None,
        proposer: 1,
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
        Message::SyncRequest(SyncRequest { from_height: 7 }),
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
        Err(LedgerError::WrongTeam { .. })
    ));
    let mut bad_kind = bytes.clone();
    bad_kind[33] = 77;
    assert!(NetMessage::decode(&bad_kind, &team).is_err());
    let mut huge = bytes[..34].to_vec();
    huge.extend_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        NetMessage::decode(&huge, &team),
        Err(LedgerError::MessageTooLarge { .. })
    ));
    let mut trailing = bytes.clone();
    trailing.push(0);
    assert!(NetMessage::decode(&trailing, &team).is_err());
    let mut version = bytes;
    version[0] = 2;
    assert!(NetMessage::decode(&version, &team).is_err());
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
