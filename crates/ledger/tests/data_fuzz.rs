//! Random and mutated bytes into every data-layer decoder and validator: nothing panics, and
//! whatever decodes re-encodes to exactly the input (one encoding per value).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_core::Hash;
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::block::{Block, Header};
use navchain_ledger::codec::{Decode, Encode, from_bytes};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::genesis::Genesis;
use navchain_ledger::state::State;
use navchain_ledger::tx::{ContradictedClaim, Evidence, NavResult, SignedTx, Transaction, TxBody};
use navchain_ledger::votes::{Certificate, Equivocation, Vote, VoteKind};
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

/// `tx` signed again with the keys of the robots it names (the equivocation of an `Evidence`
/// first, by its offender, since the transaction's bytes hold it), so that whatever fields it
/// decoded to, the verifier admits it when its signers are robots of the team. This is how
/// arbitrary field values reach the state's checks, which only take `Verified` values.
fn resign(tx: &Transaction) -> SignedTx {
    let mut tx = tx.clone();
    if let TxBody::Evidence(e) = &mut tx.body {
        e.equivocation = match e.equivocation {
            Equivocation::Proposals(a, b) => Equivocation::Proposals(
                a.id.sign(&keypair(a.id.proposer.0)),
                b.id.sign(&keypair(b.id.proposer.0)),
            ),
            Equivocation::Votes(a, b) => Equivocation::Votes(
                a.vote.sign(&keypair(a.vote.voter.0)),
                b.vote.sign(&keypair(b.vote.voter.0)),
            ),
        };
    }
    let signers = tx.signers();
    let cosigner = signers.as_slice().get(1).map(|(robot, _)| keypair(robot.0));
    let author = keypair(tx.author().0);
    tx.sign(&author, cosigner.as_ref())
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
            voter: r(3),
        }
        .sign(&keypair(3))
    };
    let evidence = Transaction {
        nonce: 0,
        body: TxBody::Evidence(Evidence {
            reporter: r(3),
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
                    claimant: r(1),
                    landmark: l(3),
                }),
            },
        ),
        evidence,
    ];
    let txs = txs.into_iter().map(|tx| checked(&s, tx)).collect();
    let block = s.propose_block(2, r(1), 9, txs);
    assert_eq!(block.txs.len(), 5, "fixture block must hold every kind");
    s.validate_block(&block).unwrap();
    (s, block.into_inner())
}

/// Runs every decoder and, on success, every validator, over `bytes`: the verifier on the value
/// as decoded, and the state's checks on it signed again (see [`resign`]).
fn exercise(state: &State, bytes: &[u8]) {
    let keys = state.keys();
    if let Some(tx) = decode_canonical::<SignedTx>(bytes) {
        let _ = tx.id();
        if let Ok(verified) = keys.verify(tx.clone()) {
            let _ = state.check_tx(&verified);
        }
        if let Ok(verified) = keys.verify(resign(&tx.tx)) {
            let _ = state.check_tx(&verified);
        }
    }
    if let Some(tx) = decode_canonical::<Transaction>(bytes) {
        let _ = tx.signers();
    }
    if let Some(block) = decode_canonical::<Block>(bytes) {
        let _ = block.compute_tx_root();
        if let Ok(verified) = keys.verify(block.clone()) {
            let _ = state.validate_block(&verified);
            let _ = state.clone().apply_block(&verified);
        }
        // Signed again, under the header as decoded and under a tx_root that matches, so the
        // checks after the transactions (tx_root, state_root) are reached too.
        let mut resigned = block.clone();
        *resigned.txs = block.txs.iter().map(|tx| resign(&tx.tx)).collect();
        if let Ok(verified) = keys.verify(resigned.clone()) {
            let _ = state.validate_block(&verified);
        }
        resigned.header.tx_root = resigned.compute_tx_root();
        if let Ok(verified) = keys.verify(resigned) {
            let _ = state.after_block(&verified);
            let _ = state.clone().apply_block(&verified);
        }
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
        let _ = e.check_conflict();
        let _ = (e.offender(), e.height(), e.round(), e.id());
        let _ = keys.verify(e);
    }
    if let Some(c) = decode_canonical::<Certificate>(bytes) {
        let _ = c.check_quorum(state.committee());
        let _ = c.power(state.committee());
        let _ = keys.verify(c);
    }
    if let Some(c) = decode_canonical::<CertifiedBlock>(bytes) {
        let _ = c.check_matches();
        let _ = keys.verify(c);
    }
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
