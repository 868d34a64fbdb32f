//! Random and mutated bytes into every data-layer decoder and validator: nothing panics, and
//! whatever decodes re-encodes to exactly the input (one encoding per value).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_ledger::block::{Block, Header};
use navchain_ledger::codec::{Decode, Encode, from_bytes};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Hash;
use navchain_ledger::genesis::Genesis;
use navchain_ledger::messages::{Certificate, Equivocation, Vote, VoteKind};
use navchain_ledger::state::State;
use navchain_ledger::tx::{ContradictedClaim, Evidence, NavResult, SignedTx, Transaction, TxBody};
use proptest::prelude::*;

/// Decodes `bytes` as T; when it decodes, checks the encoding is canonical.
fn decode_canonical<T: Decode + Encode>(bytes: &[u8]) -> Option<T> {
    let value = from_bytes::<T>(bytes).ok()?;
    assert_eq!(
        value.to_bytes(),
        bytes,
        "{} has a second encoding",
        std::any::type_name::<T>()
    );
    Some(value)
}

/// A state at height 1 with observations, and a valid block 2 holding every kind of tx.
fn fixture() -> (State, Block) {
    let mut s = state(4, 10);
    commit(
        &mut s,
        vec![
            observe(1, 0, 1, &[(3, 9000)]),
            observe(2, 0, 1, &[(4, 800)]),
        ],
    );
    let vote = |block: u8| {
        Vote {
            kind: VoteKind::Prevote,
            height: 1,
            round: 0,
            block: Some(Hash([block; 32])),
            voter: 3,
        }
        .sign(&keypair(3))
    };
    let evidence = Transaction {
        nonce: 0,
        body: TxBody::Evidence(Evidence {
            reporter: 3,
            equivocation: Equivocation::votes(vote(1), vote(2)),
        }),
    }
    .sign(&keypair(3), None);
    let txs = vec![
        observe(0, 0, 2, &[(1, 100), (3, 10_000)]),
        assist(1, 0, 1, &[3]),
        nav(0, 1, 9, &[1, 2], &[3, 4], NavResult::Reached),
        nav(
            2,
            1,
            9,
            &[1],
            &[3],
            NavResult::Failed {
                hop: 1,
                contradicted: Some(ContradictedClaim {
                    claimant: 1,
                    landmark: 3,
                }),
            },
        ),
        evidence,
    ];
    let block = s.propose_block(2, 1, 9, txs);
    assert_eq!(block.txs.len(), 5, "fixture block must hold every kind");
    s.validate_block(&block).unwrap();
    (s, block)
}

/// Runs every decoder and, on success, every validator, over `bytes`.
fn exercise(state: &State, bytes: &[u8]) {
    if let Some(tx) = decode_canonical::<SignedTx>(bytes) {
        let _ = state.check_tx(&tx);
        let _ = tx.id();
    }
    if let Some(tx) = decode_canonical::<Transaction>(bytes) {
        let _ = tx.signers();
    }
    if let Some(block) = decode_canonical::<Block>(bytes) {
        let _ = state.validate_block(&block);
        let _ = state.clone().apply_block(&block);
    }
    if let Some(header) = decode_canonical::<Header>(bytes) {
        let _ = header.hash();
    }
    if let Some(genesis) = decode_canonical::<Genesis>(bytes)
        && genesis.validate().is_ok()
    {
        let _ = State::genesis(&genesis, &LedgerConfig::default());
    }
    if let Some(config) = decode_canonical::<LedgerConfig>(bytes) {
        let _ = config.validate();
    }
    if let Some(e) = decode_canonical::<Equivocation>(bytes) {
        let _ = e.verify(&keypair(0).public());
    }
    let _ = decode_canonical::<Certificate>(bytes);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    // Proves arbitrary bytes (with a plausible version byte in front) never panic any decoder
    // or validator.
    #[test]
    fn random_bytes_never_panic(mut bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let (state, _) = fixture_cached();
        if let Some(first) = bytes.first_mut() && *first % 2 == 0 {
            *first = navchain_ledger::codec::VERSION;
        }
        exercise(&state, &bytes);
    }

    // Proves mutated valid encodings (byte flips, cuts, insertions) never panic, and decode
    // only to canonical values.
    #[test]
    fn mutated_encodings_never_panic(
        which in 0usize..4,
        edits in proptest::collection::vec((any::<u16>(), any::<u8>(), 0u8..3), 1..4),
    ) {
        let (state, block) = fixture_cached();
        let mut bytes = match which {
            0 => block.to_bytes(),
            1 => block.txs[(edits[0].0 as usize) % block.txs.len()].to_bytes(),
            2 => block.header.to_bytes(),
            _ => genesis(4, 10).to_bytes(),
        };
        for (pos, value, op) in edits {
            let at = pos as usize % (bytes.len() + 1);
            match op {
                0 if at < bytes.len() => bytes[at] ^= value | 1,
                1 => bytes.truncate(at),
                _ => bytes.insert(at, value),
            }
        }
        exercise(&state, &bytes);
    }
}

fn fixture_cached() -> (State, Block) {
    use std::sync::OnceLock;
    static FIXTURE: OnceLock<(State, Block)> = OnceLock::new();
    FIXTURE.get_or_init(fixture).clone()
}

// Proves every valid fixture encoding round-trips exactly.
#[test]
fn fixture_round_trips() {
    let (_, block) = fixture();
    assert_eq!(decode_canonical::<Block>(&block.to_bytes()).unwrap(), block);
    for tx in &block.txs {
        assert_eq!(decode_canonical::<SignedTx>(&tx.to_bytes()).unwrap(), *tx);
    }
    let g = genesis(4, 10);
    assert_eq!(decode_canonical::<Genesis>(&g.to_bytes()).unwrap(), g);
}
