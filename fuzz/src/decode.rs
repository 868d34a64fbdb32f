//! Every binary decoder of the ledger and the consensus crate, on arbitrary bytes.
//!
//! Asserted for each: decoding returns `Ok` or `Err` and never panics; a value that decodes
//! encodes back to exactly the input bytes (the encoding is canonical: one value, one byte
//! string, which is what makes hashes and signatures of it meaningful); and checking the
//! signatures of a decoded value against the team's keys returns `Ok` or `Err`.

use std::sync::OnceLock;

use navchain_consensus::messages::{Gossip, SignedProposal, SyncRequest, SyncResponse};
use navchain_consensus::{Message, NetMessage, SignedRecord, VerifiedMessage};
use navchain_core::Hash;
use navchain_ledger::assist::{AssistAsk, AssistOffer, AssistRefusal};
use navchain_ledger::block::{Block, CertifiedBlock, Header};
use navchain_ledger::codec::{Decode, Encode, from_bytes};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::genesis::Genesis;
use navchain_ledger::state::State;
use navchain_ledger::tx::{ContradictedClaim, SignedTx, Transaction};
use navchain_ledger::verify::{KeyBook, Signed, Verifier};
use navchain_ledger::votes::{
    Certificate, Equivocation, ProposalId, SignedProposalId, SignedVote, Vote, VoteKind,
};

use crate::team;

/// The decoders, in the order the selector byte picks them (`data[0] % DECODERS.len()`).
pub const DECODERS: [&str; 26] = [
    "Transaction",
    "SignedTx",
    "Header",
    "Block",
    "CertifiedBlock",
    "VoteKind",
    "Vote",
    "SignedVote",
    "ProposalId",
    "SignedProposalId",
    "Certificate",
    "Equivocation",
    "ContradictedClaim",
    "Genesis",
    "LedgerConfig",
    "AssistAsk",
    "AssistOffer",
    "AssistRefusal",
    "SignedProposal",
    "Gossip",
    "SyncRequest",
    "SyncResponse",
    "SignedRecord",
    "NetMessage",
    "State snapshot",
    "NetMessage (verified)",
];

/// Decodes `bytes` as `T`; when that works, asserts that it encodes back to `bytes`.
fn round_trip<T: Decode + Encode + PartialEq + std::fmt::Debug>(bytes: &[u8]) -> Option<T> {
    let value = from_bytes::<T>(bytes).ok()?;
    let encoded = value.to_bytes();
    assert_eq!(
        encoded,
        bytes,
        "{} decoded from bytes that are not its encoding",
        std::any::type_name::<T>()
    );
    Some(value)
}

/// As [`round_trip`], then checks the value's signatures against the team's keys.
fn round_trip_signed<T>(bytes: &[u8], keys: &KeyBook)
where
    T: Decode + Encode + PartialEq + std::fmt::Debug + Signed,
{
    if let Some(value) = round_trip::<T>(bytes) {
        let _ = keys.verify(value);
    }
}

/// The team's key book (decoding a key costs a third of a verification: made once).
fn keybook() -> KeyBook {
    static KEYS: OnceLock<KeyBook> = OnceLock::new();
    KEYS.get_or_init(|| team::genesis_state().keys().clone())
        .clone()
}

/// The team id the envelope decoder expects.
pub fn team_hash() -> Hash {
    static HASH: OnceLock<Hash> = OnceLock::new();
    *HASH.get_or_init(|| team::genesis_state().genesis_hash())
}

/// One input: the first byte picks the decoder, the rest is its input.
pub fn run(data: &[u8]) {
    let Some((&selector, bytes)) = data.split_first() else {
        return;
    };
    let keys = keybook();
    match usize::from(selector) % DECODERS.len() {
        0 => drop(round_trip::<Transaction>(bytes)),
        1 => round_trip_signed::<SignedTx>(bytes, &keys),
        2 => drop(round_trip::<Header>(bytes)),
        3 => round_trip_signed::<Block>(bytes, &keys),
        4 => {
            if let Some(certified) = round_trip::<CertifiedBlock>(bytes) {
                let _ = certified.check_matches();
                let _ = keys.verify(certified);
            }
        }
        5 => drop(round_trip::<VoteKind>(bytes)),
        6 => drop(round_trip::<Vote>(bytes)),
        7 => round_trip_signed::<SignedVote>(bytes, &keys),
        8 => drop(round_trip::<ProposalId>(bytes)),
        9 => round_trip_signed::<SignedProposalId>(bytes, &keys),
        10 => {
            if let Some(certificate) = round_trip::<Certificate>(bytes) {
                let _ = certificate.check_quorum(team::genesis_state().committee());
                let _ = keys.verify(certificate);
            }
        }
        11 => {
            if let Some(equivocation) = round_trip::<Equivocation>(bytes) {
                let _ = equivocation.check_conflict();
                let _ = keys.verify(equivocation);
            }
        }
        12 => drop(round_trip::<ContradictedClaim>(bytes)),
        13 => {
            if let Some(genesis) = round_trip::<Genesis>(bytes) {
                let _ = genesis.validate();
            }
        }
        14 => {
            if let Some(config) = round_trip::<LedgerConfig>(bytes) {
                let _ = config.validate();
            }
        }
        15 => round_trip_signed::<AssistAsk>(bytes, &keys),
        16 => round_trip_signed::<AssistOffer>(bytes, &keys),
        17 => drop(round_trip::<AssistRefusal>(bytes)),
        18 => drop(round_trip::<SignedProposal>(bytes)),
        19 => drop(round_trip::<Gossip>(bytes)),
        20 => round_trip_signed::<SyncRequest>(bytes, &keys),
        21 => drop(round_trip::<SyncResponse>(bytes)),
        22 => {
            if let Some(record) = round_trip::<SignedRecord>(bytes) {
                let mut verifier = Verifier::new(keys, 64);
                let _ = record.verify(&mut verifier);
            }
        }
        23 => envelope(bytes, false),
        24 => snapshot(bytes),
        _ => envelope(bytes, true),
    }
}

/// The wire envelope: decoded against the team id, re-encoded to the same bytes, and (with
/// `verify`) its signatures checked as a node's receive path does.
fn envelope(bytes: &[u8], verify: bool) {
    let Ok(message) = NetMessage::decode(bytes, &team_hash()) else {
        return;
    };
    match message.encode() {
        Ok(encoded) => assert_eq!(encoded, bytes, "an envelope that is not its encoding"),
        Err(e) => panic!("a decoded envelope does not encode again: {e}"),
    }
    if verify {
        let mut verifier = Verifier::new(keybook(), 64);
        match message.message {
            // A host checks a batch's transactions as one burst (the engine never sees a batch).
            Message::TxBatch(batch) => drop(verifier.verify_all(batch.txs)),
            other => drop(VerifiedMessage::verify(&mut verifier, other)),
        }
    }
}

/// A state snapshot read back for the fuzz team: a state that loads writes the same bytes.
fn snapshot(bytes: &[u8]) {
    let genesis = team::genesis();
    let Ok(state) = State::from_snapshot(&genesis, &team::ledger_config(), bytes) else {
        return;
    };
    assert_eq!(
        state.snapshot_bytes(),
        bytes,
        "a snapshot that loads is not the snapshot of what it loads"
    );
    // Everything a host reads off a loaded state must answer without panicking.
    let _ = state.committee();
    let _ = state.navigability();
    let _ = state.total_stake();
}
