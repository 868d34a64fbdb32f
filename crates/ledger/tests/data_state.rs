//! State transition tests: typed rejections, alpha, stake rules, evidence, blocks, committee,
//! leader weights and the mempool.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_core::{Hash, Quality, RobotId, Stake};
use navchain_ledger::block::Block;
use navchain_ledger::codec::{Encode, from_bytes};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Signature;
use navchain_ledger::error::LedgerError;
use navchain_ledger::mempool::{Mempool, Pooled};
use navchain_ledger::scoring::LEADER_WEIGHT_SCALE;
use navchain_ledger::state::State;
use navchain_ledger::tx::{ContradictedClaim, Evidence, NavResult, SignedTx, Transaction, TxBody};
use navchain_ledger::verify::{Verified, Verifier};
use navchain_ledger::votes::{Equivocation, SignedVote, Vote, VoteKind};

/// `block` changed by `edit`, as a host that received the changed bytes would hold it: its
/// signatures checked again by the key book (an edit of the header or of the transaction list
/// leaves every remaining signature valid).
fn edited(
    state: &State,
    block: &Verified<Block>,
    edit: impl FnOnce(&mut Block),
) -> Verified<Block> {
    let mut raw = block.get().clone();
    edit(&mut raw);
    state.keys().verify(raw).unwrap()
}

/// True when `error` is a bad signature by `robot`'s key.
fn bad_signature_by(error: &LedgerError, robot: u32) -> bool {
    matches!(error, LedgerError::BadSignature { signer, .. } if *signer == keypair(robot).public().to_hex())
}

// Proves an Observe goes through propose/apply: nonce advances, observation is stored, roots
// in the header match what a second node recomputes.
#[test]
fn observe_applies_and_second_node_agrees() {
    let mut a = state(4, 10);
    let mut b = a.clone();
    let block = commit(&mut a, vec![observe(1, 0, 5, &[(2, 9000), (7, 5000)])]);
    assert_eq!(block.txs.len(), 1);
    b.apply_block(&block).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.height(), 1);
    assert_eq!(a.last_hash(), block.hash());
    assert_eq!(a.next_nonce(r(1)), 1);
    let obs = a.observation(r(1)).unwrap();
    assert_eq!((obs.tick, obs.height, obs.recognitions.len()), (5, 1, 2));
    // The block round-trips through its canonical encoding.
    assert_eq!(
        from_bytes::<Block>(&block.to_bytes()).unwrap(),
        *block.get()
    );
}
// Proves each class of bad transaction gets its own typed error (a bad or misattributed
// signature from the verifier, where signatures are checked; everything else from the state).
#[test]
fn typed_rejections() {
    let s = state(3, 10);
    let good = observe(0, 0, 1, &[(1, 100)]);
    s.check_tx(&checked(&s, good.clone())).unwrap();

    let mut s1 = s.clone();
    commit(&mut s1, vec![good.clone()]);
    assert!(matches!(
        s1.check_tx(&checked(&s1, good.clone())),
        Err(LedgerError::Replay {
            robot: RobotId(0),
            nonce: 0,
            expected: 1
        })
    ));
    assert!(matches!(
        s.check_tx(&checked(&s, observe(0, 5, 1, &[]))),
        Err(LedgerError::FutureNonce {
            nonce: 5,
            expected: 0,
            ..
        })
    ));

    let mut forged = good.clone();
    forged.signatures[0] = Signature([3; 64]);
    let err = s.keys().verify(forged).unwrap_err();
    assert!(bad_signature_by(&err, 0), "{err}");
    let mut wrong_signer = good.clone();
    wrong_signer.signatures[0] = observe(1, 0, 1, &[(1, 100)]).signatures[0];
    let err = s.keys().verify(wrong_signer).unwrap_err();
    assert!(bad_signature_by(&err, 0), "{err}");

    // An unknown author has no key to check a signature with: the verifier names it. An
    // unknown robot that need not sign (a chain member) is the state's to name.
    assert!(matches!(
        s.keys().verify(observe(9, 0, 1, &[])),
        Err(LedgerError::UnknownRobot {
            robot: RobotId(9),
            robot_count: 3
        })
    ));
    assert!(matches!(
        s.check_tx(&checked(&s, nav(0, 0, 1, &[9], &[1], NavResult::Reached))),
        Err(LedgerError::UnknownRobot {
            robot: RobotId(9),
            robot_count: 3
        })
    ));
    assert!(matches!(
        s.check_tx(&checked(&s, observe(0, 0, 1, &[(1, 10_001)]))),
        Err(LedgerError::OutOfRange {
            field: "recognition quality",
            ..
        })
    ));
    assert!(matches!(
        s.check_tx(&checked(&s, observe(0, 0, 1, &[(10, 100)]))),
        Err(LedgerError::OutOfRange {
            field: "recognition landmark",
            value: 10,
            ..
        })
    ));
    assert!(matches!(
        s.check_tx(&checked(&s, observe(0, 0, 1, &[(3, 100), (3, 200)]))),
        Err(LedgerError::NotStrictlyIncreasing { .. })
    ));
    assert!(matches!(
        s.check_tx(&checked(&s, assist(1, 1, 0, &[1]))),
        Err(LedgerError::SameRobotTwice { .. })
    ));
}

// Proves an Assist needs the helped robot's co-signature, under the Assist namespace.
#[test]
fn assist_needs_both_signatures() {
    let s = state(3, 10);
    let both = assist(0, 1, 0, &[4]);
    s.check_tx(&checked(&s, both.clone())).unwrap();
    let mut one = both.clone();
    one.signatures.truncate(1);
    assert!(matches!(
        s.keys().verify(one),
        Err(LedgerError::InvalidTx { .. })
    ));
    // The helper signing twice (once under each namespace) is not the helped robot's consent.
    let mut self_signed = both.clone();
    let helper_as_cosigner = both.tx.clone().sign(&keypair(0), Some(&keypair(0)));
    self_signed.signatures[1] = helper_as_cosigner.signatures[1];
    let err = s.keys().verify(self_signed).unwrap_err();
    assert!(
        matches!(
            &err,
            LedgerError::BadSignature {
                namespace: "_NAVCHAIN_ASSIST",
                ..
            }
        ),
        "{err}"
    );
    assert!(
        bad_signature_by(&err, 1),
        "checked against the helped robot's key: {err}"
    );
}

// Proves alpha counts confirmed Assists per (helped, helper), caps at 10 and slides out of
// the window.
#[test]
fn alpha_counts_caps_and_slides() {
    let config = LedgerConfig {
        alpha_window_blocks: 3,
        ..LedgerConfig::default()
    };
    let mut s = State::genesis(&genesis(3, 10), &config).unwrap();
    let txs: Vec<SignedTx> = (0..12).map(|n| assist(2, 0, n, &[1, 2])).collect();
    commit(&mut s, txs);
    assert_eq!(s.alpha_count(r(0), r(2)), 12);
    assert_eq!(s.alpha(r(0), r(2)), 1.0);
    assert_eq!(
        s.alpha(r(2), r(0)),
        0.0,
        "alpha is directed: helped relies on helper"
    );
    commit(&mut s, vec![assist(2, 0, 12, &[1])]);
    assert_eq!(s.alpha_count(r(0), r(2)), 13);
    commit(&mut s, vec![]);
    commit(&mut s, vec![]); // height 4: block 1 leaves the window (blocks 2..=4 remain)
    assert_eq!(s.alpha_count(r(0), r(2)), 1);
    assert!((s.alpha(r(0), r(2)) - 0.1).abs() < 1e-12);
    commit(&mut s, vec![]);
    assert_eq!(s.alpha_count(r(0), r(2)), 0);
}

// Proves the stake rules: every helper of a successful route gains, paid by the navigator,
// whatever it claims when the outcome lands (a late report still pays); a contradicted claimant
// loses only when the ledger holds the claim.
#[test]
fn stake_rules_reward_and_penalty() {
    let config = LedgerConfig::default();
    let mut s = state(4, 10);
    commit(
        &mut s,
        vec![
            observe(1, 0, 1, &[(3, 9000)]),
            observe(2, 0, 1, &[(5, 9000)]),
        ],
    );
    // Robot 1 has moved on (it no longer lists landmark 3) before the outcome is reported.
    commit(&mut s, vec![observe(1, 1, 2, &[(6, 9000)])]);
    let before: Vec<Stake> = (0..4).map(|i| s.stake_of(r(i))).collect();
    commit(
        &mut s,
        vec![nav(0, 0, 8, &[1, 2], &[3, 4], NavResult::Reached)],
    );
    for helper in [1, 2] {
        assert_eq!(
            s.stake_of(r(helper)),
            before[helper as usize].saturating_add(config.reward_helper()),
            "helper {helper} is paid whatever it claims now"
        );
    }
    assert_eq!(
        s.stake_of(r(0)),
        Stake(before[0].0 - 2 * config.reward_helper().0),
        "the navigator pays the rewards: nothing is minted"
    );
    assert_eq!(
        s.total_stake(),
        before.iter().fold(Stake::ZERO, |a, b| a.saturating_add(*b))
    );

    let claim = |claimant: u32, landmark: u32| NavResult::Failed {
        hop: 0,
        contradicted: Some(ContradictedClaim {
            claimant: r(claimant),
            landmark: l(landmark),
        }),
    };
    let mid: Vec<Stake> = (0..4).map(|i| s.stake_of(r(i))).collect();
    commit(
        &mut s,
        vec![
            nav(0, 1, 8, &[1], &[6], claim(1, 6)),
            nav(3, 0, 8, &[2], &[4], claim(2, 4)),
        ],
    );
    assert_eq!(
        s.stake_of(r(1)),
        mid[1].saturating_sub(config.penalty_contradicted())
    );
    assert_eq!(
        s.stake_of(r(2)),
        mid[2],
        "no on-chain claim of landmark 4, no penalty"
    );
    assert!(matches!(
        s.check_tx(&checked(&s, nav(0, 2, 8, &[1], &[6], claim(2, 6)))),
        Err(LedgerError::InvalidTx { .. })
    ));
}

fn vote(voter: u32, height: u64, block: u8) -> SignedVote {
    Vote {
        kind: VoteKind::Precommit,
        height,
        round: 0,
        block: Some(Hash([block; 32])),
        voter: r(voter),
    }
    .sign(&keypair(voter))
}

fn evidence(reporter: u32, nonce: u64, equivocation: Equivocation) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::Evidence(Evidence {
            reporter: r(reporter),
            equivocation,
        }),
    }
    .sign(&keypair(reporter), None)
}

// Proves evidence of a double vote slashes the offender once, keeps a record, and that the
// same (offender, height, round) cannot be slashed twice; a fake proof is refused (a proof of
// two identical votes by the state, a proof with a forged vote signature by the verifier).
#[test]
fn evidence_slashes_once() {
    let mut s = state(4, 10);
    commit(&mut s, vec![]);
    let stake = s.stake_of(r(3));
    let proof = Equivocation::votes(vote(3, 1, 1), vote(3, 1, 2));
    commit(&mut s, vec![evidence(0, 0, proof)]);
    let slashed = Quality(LedgerConfig::default().slash_bps).of_stake(stake);
    assert_eq!(s.stake_of(r(3)), stake.saturating_sub(slashed));
    assert_eq!(s.slashes().len(), 1);
    assert_eq!(s.slashes()[0].offender, r(3));
    let again = Equivocation::votes(vote(3, 1, 1), vote(3, 1, 9));
    assert!(matches!(
        s.check_tx(&checked(&s, evidence(1, 0, again))),
        Err(LedgerError::DuplicateEvidence {
            offender: RobotId(3),
            height: 1,
            round: 0
        })
    ));
    let same_twice = Equivocation::votes(vote(2, 1, 1), vote(2, 1, 1));
    assert!(matches!(
        s.check_tx(&checked(&s, evidence(1, 0, same_twice))),
        Err(LedgerError::NotEquivocation { .. })
    ));
    // A conflict in structure whose second vote the offender never signed: the reporter's own
    // signature is good, and the verifier refuses the proof for the offender's forged one.
    let mut forged = vote(2, 1, 5);
    forged.signature = Signature([1; 64]);
    let forged = Equivocation::votes(vote(2, 1, 4), forged);
    forged.check_conflict().unwrap();
    let err = s.keys().verify(evidence(1, 0, forged)).unwrap_err();
    assert!(bad_signature_by(&err, 2), "{err}");
    assert!(s.keys().verify(forged).is_err());
}

// Proves that evidence is outside its reporter's nonce sequence: it must carry nonce 0, it
// applies beside the reporter's own transaction at the reporter's next nonce (the race that left
// a detected equivocation unslashed: both wanted one nonce and one went stale), it leaves the
// reporter's nonce alone, and a mempool keeps it until its offence is slashed, not until the
// reporter's nonce moves.
#[test]
fn evidence_does_not_take_the_reporters_nonce() {
    let mut s = state(4, 10);
    commit(&mut s, vec![observe(0, 0, 1, &[(1, 100)])]);
    let proof = Equivocation::votes(vote(3, 1, 1), vote(3, 1, 2));
    assert!(matches!(
        s.check_tx(&checked(&s, evidence(0, 1, proof))),
        Err(LedgerError::OutOfRange {
            field: "evidence nonce",
            ..
        })
    ));
    let filed = checked(&s, evidence(0, 0, proof));
    let mut pool = Mempool::new(16);
    pool.insert(Pooled::new(filed.clone())).unwrap();
    // The reporter's own next transaction moves its nonce; the evidence stays pooled.
    commit(&mut s, vec![observe(0, 1, 2, &[(2, 100)])]);
    pool.remove_stale(&s);
    assert_eq!(
        pool.len(),
        1,
        "evidence is not stale when its reporter's nonce moves"
    );
    let stake = s.stake_of(r(3));
    let block = s.propose_block(
        0,
        r(1),
        3,
        vec![filed, checked(&s, observe(0, 2, 3, &[(3, 100)]))],
    );
    assert_eq!(
        block.txs.len(),
        2,
        "evidence and the reporter's own tx both apply"
    );
    s.apply_block(&block).unwrap();
    assert!(s.stake_of(r(3)) < stake);
    assert_eq!(
        s.next_nonce(r(0)),
        3,
        "evidence did not advance the reporter's nonce"
    );
    pool.remove_stale(&s);
    assert!(pool.is_empty(), "slashed: the evidence is spent");
}

// Proves validate_block refuses wrong height, parent, proposer, tx_root and state_root, that a
// bad signature inside is refused where blocks are verified (the verifier names the transaction
// at fault), and that a refused block leaves the state untouched.
#[test]
fn block_validation_refuses_and_leaves_state() {
    let mut s = state(4, 10);
    let txs = vec![
        checked(&s, observe(0, 0, 1, &[(1, 100)])),
        checked(&s, observe(2, 0, 1, &[(3, 200)])),
    ];
    let block = s.propose_block(0, r(1), 1, txs);
    assert_eq!(block.txs.len(), 2);
    s.validate_block(&block).unwrap();

    let bad = edited(&s, &block, |b| b.header.height = 2);
    assert!(matches!(
        s.validate_block(&bad),
        Err(LedgerError::InvalidBlockHeight { .. })
    ));
    let bad = edited(&s, &block, |b| b.header.parent = Hash([1; 32]));
    assert!(matches!(
        s.validate_block(&bad),
        Err(LedgerError::InvalidParent { .. })
    ));
    let bad = edited(&s, &block, |b| b.header.proposer = r(77));
    assert!(matches!(
        s.validate_block(&bad),
        Err(LedgerError::ProposerNotInCommittee { .. })
    ));
    let bad = edited(&s, &block, |b| b.txs.push(observe(1, 0, 1, &[])));
    assert!(matches!(
        s.validate_block(&bad),
        Err(LedgerError::TxRootMismatch { .. })
    ));
    let bad = edited(&s, &block, |b| b.header.state_root = Hash([2; 32]));
    let before = s.clone();
    assert!(matches!(
        s.apply_block(&bad),
        Err(LedgerError::StateRootMismatch { .. })
    ));
    assert_eq!(s, before, "a refused block leaves the state untouched");

    // A broken signature in transaction 1, under a recomputed tx_root: only the signature is
    // wrong. The verifier refuses the block, so no `Verified` block exists to hand the state.
    let mut bad = block.get().clone();
    bad.txs[1].signatures[0].0[5] ^= 1;
    bad.header.tx_root = bad.compute_tx_root();
    let err = s.keys().verify(bad.clone()).unwrap_err();
    assert!(
        bad_signature_by(&err, 2),
        "names transaction 1's author: {err}"
    );
    let verdicts = s.keys().verify_all(bad.txs.to_vec());
    assert!(verdicts[0].is_ok());
    let err = verdicts[1].as_ref().unwrap_err();
    assert!(bad_signature_by(err, 2), "{err}");
    assert_eq!(s, before);
    s.apply_block(&block).unwrap();
}

// Proves propose_block keeps only transactions that apply in order: replays, gaps and
// duplicates are dropped, out-of-order nonces are sorted, and a bad signature never becomes a
// candidate (the verifier refuses it, alone, where candidates enter).
#[test]
fn propose_keeps_only_applicable() {
    let s = state(3, 10);
    let mut bad_sig = observe(2, 0, 1, &[]);
    bad_sig.signatures[0].0[0] ^= 1;
    let offered = vec![
        observe(0, 1, 2, &[]), // nonce 1 before nonce 0: sorted into place
        observe(0, 0, 1, &[]),
        observe(0, 0, 1, &[]), // duplicate
        observe(1, 3, 1, &[]), // gap
        bad_sig,
    ];
    let verdicts = s.keys().verify_all(offered);
    let refused: Vec<usize> = (0..verdicts.len())
        .filter(|&i| verdicts[i].is_err())
        .collect();
    assert_eq!(refused, vec![4], "only the bad signature is refused");
    let candidates: Vec<Verified<SignedTx>> = verdicts.into_iter().flatten().collect();
    let block = s.propose_block(0, r(0), 1, candidates);
    let kept: Vec<(RobotId, u64)> = block
        .txs
        .iter()
        .map(|t| (t.tx.author(), t.tx.nonce))
        .collect();
    assert_eq!(kept, vec![(r(0), 0), (r(0), 1)]);
    s.validate_block(&block).unwrap();
    s.keys().verify(block.into_inner()).unwrap();
}

// Proves the committee is the top K by stake with ties to the lower id, and quorum is more
// than 2/3.
#[test]
fn committee_top_k_and_quorum() {
    let config = LedgerConfig {
        committee_size: 2,
        ..LedgerConfig::default()
    };
    let s = State::genesis(&genesis(4, 1), &config).unwrap();
    let ids: Vec<RobotId> = s.committee().members.iter().map(|m| m.id).collect();
    assert_eq!(ids, vec![r(2), r(3)]); // stakes are 10 + i units
    let total = s.committee().total_power;
    assert_eq!(total, Stake::from_units(25).0);
    let q = s.committee().quorum();
    assert!(s.committee().is_quorum(q) && !s.committee().is_quorum(q - 1));
    assert!(u128::from(q) * 3 > u128::from(total) * 2);
    assert_eq!(s.committee().power_of(r(0)), 0);
}

// Proves leader weights are stake alone before any observation, and move toward the robots
// with navigability once observations and confirmed assists exist.
#[test]
fn leader_weights_follow_stake_then_navigability() {
    let mut s = state(3, 5);
    let weights = s.leader_weights();
    let total: u64 = weights.iter().map(|w| w.1).sum();
    let expect0 = (10.0 / 33.0) * LEADER_WEIGHT_SCALE as f64;
    assert!((weights[0].1 as f64 - expect0).abs() < 2.0, "{weights:?}");
    assert!(total <= LEADER_WEIGHT_SCALE);
    // Robots 0 and 1 share landmarks and robot 0 relied on robot 1; robot 2 sees nothing shared.
    commit(
        &mut s,
        vec![
            observe(0, 0, 1, &[(1, 10_000), (2, 10_000)]),
            observe(1, 0, 1, &[(1, 10_000), (2, 10_000)]),
            observe(2, 0, 1, &[(4, 10_000)]),
            assist(1, 0, 1, &[1]),
            assist(0, 1, 1, &[2]),
        ],
    );
    let n = s.navigability();
    assert!(n[0] > 0.0 && n[1] > 0.0 && n[2] == 0.0, "{n:?}");
    let after = s.leader_weights();
    assert!(after[2].1 < weights[2].1, "{weights:?} -> {after:?}");
    assert!(after[0].1 > weights[0].1);
    // Deterministic: a second node computes identical integers.
    assert_eq!(s.clone().leader_weights(), after);
}

// Proves the mempool is bounded, deduplicates by id, hands out in arrival order without
// removing, and drops included and stale transactions.
#[test]
fn mempool_bounded_dedup_and_cleanup() {
    let mut s = state(3, 5);
    let mut pool = Mempool::new(3);
    let a = observe(0, 0, 1, &[]);
    let b = observe(1, 0, 1, &[]);
    let c = observe(2, 0, 1, &[]);
    let (va, vb, vc) = (
        checked(&s, a.clone()),
        checked(&s, b.clone()),
        checked(&s, c.clone()),
    );
    assert_eq!(pool.insert(Pooled::new(va.clone())).unwrap(), a.id());
    assert!(matches!(
        pool.insert(Pooled::new(va.clone())),
        Err(LedgerError::DuplicateTx { .. })
    ));
    pool.insert(Pooled::new(vb.clone())).unwrap();
    pool.insert(Pooled::new(vc.clone())).unwrap();
    assert!(matches!(
        pool.insert(Pooled::new(checked(&s, observe(0, 1, 2, &[])))),
        Err(LedgerError::MempoolFull { capacity: 3 })
    ));
    assert_eq!(pool.take(2), vec![va.clone(), vb.clone()]);
    assert_eq!(pool.len(), 3);
    let block = commit(&mut s, vec![a.clone()]);
    pool.remove_included(&block);
    assert_eq!(pool.len(), 2);
    commit(&mut s, vec![b.clone()]);
    pool.remove_stale(&s);
    assert_eq!(pool.take(10), vec![vc]);
}

// Proves the leader weights, which score only the committee and its alpha partners, match the
// formula applied to the full-team navigability, with partners outside the committee.
#[test]
fn leader_weights_subset_matches_full_scoring() {
    let config = LedgerConfig {
        committee_size: 3,
        ..LedgerConfig::default()
    };
    // Stakes 10..16 units: the committee is robots 4, 5, 6.
    let mut s = State::genesis(&genesis(7, 6), &config).unwrap();
    let mut txs: Vec<SignedTx> = (0..7)
        .map(|r| {
            observe(
                r,
                0,
                1,
                &[(r % 3, 9000), (3, 5000 + 500 * r as u16), (5, 7000)],
            )
        })
        .collect();
    // Members rely on non-members (0, 1) and on each other; non-members rely on members.
    txs.push(assist(0, 4, 1, &[3]));
    txs.push(assist(1, 5, 1, &[3]));
    txs.push(assist(6, 4, 1, &[5]));
    txs.push(assist(4, 2, 1, &[3]));
    commit(&mut s, txs);
    let ids: Vec<RobotId> = s.committee().members.iter().map(|m| m.id).collect();
    assert_eq!(ids, vec![r(4), r(5), r(6)]);
    let n = s.navigability();
    let n_sum: f64 = ids.iter().map(|&i| n[i.index()]).sum();
    assert!(n_sum > 0.0);
    let total = s.committee().total_power as u128;
    let scale = u128::from(LEADER_WEIGHT_SCALE);
    let beta = u128::from(config.beta_bps);
    for (id, weight) in s.leader_weights() {
        let w_fixed = u128::from(s.committee().power_of(id)) * scale / total;
        let n_fixed = (n[id.index()] / n_sum * scale as f64) as u128;
        let expected = ((10_000 - beta) * w_fixed + beta * n_fixed) / 10_000;
        let diff = (expected as i128 - i128::from(weight)).abs();
        assert!(diff <= 2, "robot {id}: {weight} vs {expected}");
    }
}

// Proves state_root() is the root committed by the last applied header, on every node.
#[test]
fn state_root_is_the_last_headers() {
    let mut s = state(3, 5);
    let genesis_root = s.state_root();
    assert_ne!(genesis_root, Hash::ZERO);
    let block = commit(&mut s, vec![observe(0, 0, 1, &[(1, 10)])]);
    assert_eq!(s.state_root(), block.header.state_root);
    assert_ne!(s.state_root(), genesis_root);
    let block = commit(&mut s, vec![]);
    assert_eq!(s.state_root(), block.header.state_root);
}

// Proves the verified-signature path skips exactly the vouched-for statements: a block with a
// broken signature is refused by the verifier (batch and value by value) and so never reaches
// apply_block; a verifier that vouches for a transaction (it verified it before) answers only
// that very transaction from its cache, and refuses the block again when the broken signature
// is another transaction's, leaving the state untouched.
#[test]
fn verifier_skips_only_vouched_transactions() {
    let s = state(3, 10);
    let good = observe(0, 0, 1, &[]);
    let honest = observe(1, 0, 1, &[]);
    let mut bad_sig = honest.clone();
    bad_sig.signatures[0].0[0] ^= 1;
    let verdicts = s.keys().verify_all(vec![good.clone()]);
    assert!(verdicts[0].is_ok());
    let verdicts = s.keys().verify_all(vec![good.clone(), bad_sig.clone()]);
    assert!(verdicts[0].is_ok() && verdicts[1].is_err());

    // The block of both transactions with the second one's signature broken, under the right
    // tx_root: only that signature is wrong (the state root does not depend on signatures, and
    // with the honest signature the block validates).
    let honest_block = s.propose_block(
        0,
        r(0),
        1,
        vec![checked(&s, good.clone()), checked(&s, honest)],
    );
    s.validate_block(&honest_block).unwrap();
    let mut both = honest_block.get().clone();
    both.txs[1] = bad_sig.clone();
    both.header.tx_root = both.compute_tx_root();
    assert!(s.keys().verify(both.clone()).is_err());

    // Vouching for the good transaction (a host that verified it on another thread and told its
    // verifier) skips exactly its statement, and nothing else.
    let block = s.propose_block(0, r(0), 1, vec![checked(&s, good.clone())]);
    let mut verifier = Verifier::new(s.keys().clone(), 1024);
    verifier.remember(&checked(&s, good.clone()));
    let alone = verifier.verify(block.get().clone()).unwrap();
    assert_eq!(
        verifier.counts(),
        (0, 1),
        "the vouched-for signature is not checked again"
    );
    let mut trusting = s.clone();
    trusting.apply_block(&alone).unwrap();
    assert_eq!(trusting.height(), 1);
    let err = verifier.verify(both.clone()).unwrap_err();
    assert!(bad_signature_by(&err, 1), "{err}");
    let (checks, hits) = verifier.counts();
    assert_eq!(hits, 2, "the good transaction again came from the cache");
    assert_eq!(
        checks, 1,
        "the broken signature was checked, not vouched for"
    );
    // A refused signature is never remembered: it is refused every time it is offered.
    assert!(verifier.verify(bad_sig).is_err());
    assert!(verifier.verify(both).is_err());
    assert_eq!(s, state(3, 10), "nothing reached the state");
}

// Proves a state snapshot loads back to exactly the state that wrote it (stakes, nonces,
// observations, the alpha window and committee included), and that bytes of another team, a
// truncated snapshot and flipped bytes are refused or at least never load as the same state.
#[test]
fn state_snapshot_roundtrips_and_refuses_foreign_or_damaged_bytes() {
    let mut s = state(4, 10);
    commit(&mut s, vec![observe(0, 0, 1, &[(1, 9000), (2, 5000)])]);
    commit(
        &mut s,
        vec![observe(1, 0, 2, &[(1, 8000)]), assist(0, 1, 1, &[1])],
    );
    let bytes = s.snapshot_bytes();
    let config = LedgerConfig::default();
    let loaded = State::from_snapshot(&genesis(4, 10), &config, &bytes).unwrap();
    assert_eq!(loaded, s);
    assert_eq!(loaded.state_root(), s.state_root());
    assert!(matches!(
        State::from_snapshot(&genesis(5, 10), &config, &bytes),
        Err(LedgerError::SnapshotMismatch { .. })
    ));
    assert!(State::from_snapshot(&genesis(4, 10), &config, &bytes[..bytes.len() - 1]).is_err());
    for i in 0..bytes.len() {
        let mut bad = bytes.clone();
        bad[i] ^= 0x40;
        if let Ok(other) = State::from_snapshot(&genesis(4, 10), &config, &bad) {
            assert_ne!(other, s, "a flipped byte {i} loaded as the same state");
        }
    }
}
