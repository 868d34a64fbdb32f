//! Properties of the state transition over random transaction mixes: a proposed block always
//! validates on another node, and every transaction kind survives an encode/decode round trip.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_core::{Quality, Recognition, RobotId};
use navchain_ledger::codec::{Encode, from_bytes};
use navchain_ledger::tx::{ContradictedClaim, NavResult, Observe, SignedTx, Transaction, TxBody};
use navchain_ledger::verify::Verified;
use proptest::prelude::*;

/// A random transaction: kind, author (4 = unknown robot), nonce (often right, sometimes a
/// replay or a gap), landmarks (10 and up are out of range), qualities (0 and > 10000 are out
/// of range), and a flag that corrupts a signature.
#[derive(Clone, Debug)]
struct Spec {
    kind: u8,
    robot: u32,
    other: u32,
    nonce_shift: i8,
    landmarks: Vec<u32>,
    quality: u16,
    bad_signature: bool,
    hop: u32,
}

fn spec() -> impl Strategy<Value = Spec> {
    (
        0u8..3,
        0u32..5,
        0u32..5,
        prop_oneof![6 => Just(0i8), 1 => Just(-1i8), 1 => Just(1i8)],
        proptest::collection::vec(prop_oneof![9 => 0u32..10, 1 => 10u32..12], 0..4),
        prop_oneof![8 => 1u16..=10_000, 1 => Just(0u16), 1 => 10_001u16..=u16::MAX],
        proptest::bool::weighted(0.1),
        0u32..3,
    )
        .prop_map(
            |(kind, robot, other, nonce_shift, landmarks, quality, bad_signature, hop)| Spec {
                kind,
                robot,
                other,
                nonce_shift,
                landmarks,
                quality,
                bad_signature,
                hop,
            },
        )
}

/// Builds the transaction a spec describes, with the nonce taken relative to `next_nonce`.
fn build(spec: &Spec, next_nonce: u64) -> SignedTx {
    let nonce = next_nonce.saturating_add_signed(i64::from(spec.nonce_shift));
    let mut sorted = spec.landmarks.clone();
    sorted.sort_unstable();
    sorted.dedup();
    let body = match spec.kind {
        0 => TxBody::Observe(Observe {
            robot: r(spec.robot),
            tick: 1,
            recognitions: sorted
                .iter()
                .map(|&landmark| Recognition::new(l(landmark), Quality(spec.quality)))
                .collect(),
        }),
        1 => TxBody::Assist(navchain_ledger::tx::Assist {
            helper: r(spec.robot),
            helped: r(spec.other),
            landmarks: sorted.into_iter().map(l).collect(),
            tick: 1,
        }),
        _ => {
            let chain: Vec<RobotId> = (spec.other..spec.other + 1)
                .filter(|&o| o != spec.robot)
                .map(r)
                .collect();
            let landmarks = vec![l(spec.landmarks.first().copied().unwrap_or(0)); chain.len()];
            let result = if spec.hop == 0 {
                NavResult::Reached
            } else {
                NavResult::Failed {
                    hop: spec.hop - 1,
                    contradicted: chain.first().map(|&claimant| ContradictedClaim {
                        claimant,
                        landmark: landmarks[0],
                    }),
                }
            };
            TxBody::NavOutcome(navchain_ledger::tx::NavOutcome {
                robot: r(spec.robot),
                goal: l(spec.landmarks.last().copied().unwrap_or(1)),
                chain,
                landmarks,
                result,
                tick: 1,
                recovered: Vec::new(),
            })
        }
    };
    let tx = Transaction { nonce, body };
    let cosigner = keypair(spec.other);
    let mut stx = tx.sign(&keypair(spec.robot), Some(&cosigner));
    if spec.bad_signature {
        stx.signatures[0].0[7] ^= 0x40;
    }
    stx
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    // Proves that whatever mix of good and bad transactions a leader is offered, the block it
    // proposes validates on a second node, and both nodes end in the same state. Offers go
    // through the verifier, as at a node's door: every badly signed one is refused there, and
    // the follower checks the received block's signatures with its own key book.
    #[test]
    fn proposed_blocks_always_validate(blocks in proptest::collection::vec(proptest::collection::vec(spec(), 0..12), 1..4)) {
        let mut leader = state(4, 10);
        let mut follower = leader.clone();
        for specs in blocks {
            // Nonces are relative to the state, counting earlier specs of the same author.
            let mut pending = [0u64; 5];
            let candidates: Vec<SignedTx> = specs
                .iter()
                .map(|s| {
                    let slot = s.robot as usize;
                    let tx = build(s, leader.next_nonce(r(s.robot)) + pending[slot]);
                    pending[slot] += 1;
                    tx
                })
                .collect();
            let verdicts = leader.keys().verify_all(candidates.clone());
            let mut admitted: Vec<Verified<SignedTx>> = Vec::new();
            for (spec, verdict) in specs.iter().zip(verdicts) {
                match verdict {
                    Ok(tx) => {
                        prop_assert!(!spec.bad_signature, "a corrupted signature was admitted");
                        admitted.push(tx);
                    }
                    // A bad signature, or a signer outside the team (robot 4; an Assist's
                    // helped robot co-signs).
                    Err(_) => prop_assert!(
                        spec.bad_signature || spec.robot == 4 || (spec.kind == 1 && spec.other == 4)
                    ),
                }
            }
            let block = leader.propose_block(0, r(1), leader.last_timestamp() + 1, admitted);
            for tx in &block.txs {
                prop_assert!(candidates.contains(tx));
            }
            let block = follower.keys().verify(block.into_inner()).unwrap();
            follower.validate_block(&block).unwrap();
            follower.apply_block(&block).unwrap();
            leader.apply_block(&block).unwrap();
            prop_assert_eq!(&leader, &follower);
        }
    }

    // Proves every generated transaction, valid or not, has exactly one encoding.
    #[test]
    fn every_kind_round_trips(s in spec(), nonce in any::<u64>()) {
        let stx = build(&s, nonce);
        let bytes = stx.to_bytes();
        let back: SignedTx = from_bytes(&bytes).unwrap();
        prop_assert_eq!(&back, &stx);
        prop_assert_eq!(back.to_bytes(), bytes);
    }
}
