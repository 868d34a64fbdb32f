//! Membership on the state machine (docs/PROTOCOL.md, "Membership"): a join with a bond, a
//! leave, an unbond after the delay, the committee changing only between heights, and no power
//! without stake.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_core::Hash;
use navchain_core::Stake;
use navchain_core::fixed::STAKE_UNIT;
use navchain_ledger::codec::{Encode, from_bytes};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::error::LedgerError;
use navchain_ledger::genesis::Genesis;
use navchain_ledger::state::State;
use navchain_ledger::tx::{Evidence, Member, MemberOp, NavResult, SignedTx, Transaction, TxBody};
use navchain_ledger::verify::Verifier;
use navchain_ledger::votes::{Equivocation, SignedVote, Vote, VoteKind};

const UNIT: u64 = STAKE_UNIT;

fn genesis_of(stakes: &[u64]) -> Genesis {
    genesis_with_stakes(stakes, 10)
}

fn config() -> LedgerConfig {
    LedgerConfig {
        committee_size: 3,
        unbond_delay_blocks: 5,
        ..LedgerConfig::default()
    }
}

fn member(robot: u32, nonce: u64, op: MemberOp) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::Member(Member {
            robot: r(robot),
            op,
        }),
    }
    .sign(&keypair(robot), None)
}

fn join(sponsor: u32, nonce: u64, newcomer: u32, bond_micro: u64) -> SignedTx {
    member(
        sponsor,
        nonce,
        MemberOp::Join {
            key: keypair(newcomer).public(),
            bond: Stake(bond_micro),
        },
    )
}

fn refusal(s: &State, tx: SignedTx) -> LedgerError {
    s.check_tx(&checked(s, tx)).unwrap_err()
}

fn members(s: &State) -> Vec<u32> {
    s.committee().members.iter().map(|m| m.id.0).collect()
}

// A join moves the bond from the sponsor to a new robot (id = the robot count), whose key then
// verifies its transactions; the committee it enters is the one after the join's block, and it
// holds exactly the power the sponsor gave up. A join below the bond, beyond the sponsor's
// stake, or with a key already in the team is refused; so is a transaction of the newcomer
// before its join applied.
#[test]
fn join_with_a_bond_enters_the_committee_at_the_next_height() {
    let mut s = State::genesis(&genesis_of(&[50, 40, 30, 5]), &config()).unwrap();
    assert_eq!(members(&s), vec![0, 1, 2]);
    let bond = config().join_bond_micro;
    assert!(matches!(
        refusal(&s, join(3, 0, 4, bond - 1)),
        LedgerError::OutOfRange {
            field: "join bond",
            ..
        }
    ));
    assert!(matches!(
        refusal(&s, join(3, 0, 4, 6 * UNIT)),
        LedgerError::OutOfRange {
            field: "join bond",
            ..
        }
    ));
    assert!(matches!(
        refusal(&s, join(3, 0, 1, bond)),
        LedgerError::InvalidTx { .. }
    ));
    // Robot 4 does not exist yet: its transactions are from an unknown robot.
    assert!(s.keys().verify(observe(4, 0, 1, &[(2, 9000)])).is_err());
    let mut verifier = Verifier::new(s.keys().clone(), 64);
    assert!(verifier.verify(observe(4, 0, 1, &[(2, 9000)])).is_err());

    // Robot 0 sponsors robot 4 with 45 of its 50 units: 4 is then the biggest.
    let total = s.total_stake();
    let block = commit(&mut s, vec![join(0, 0, 4, 45 * UNIT)]);
    assert_eq!(block.txs.len(), 1);
    assert_eq!(s.robot_count(), 5);
    assert_eq!(s.stake_of(r(4)), Stake(45 * UNIT));
    assert_eq!(s.stake_of(r(0)), Stake(5 * UNIT));
    assert_eq!(s.total_stake(), total, "a join moves stake, it mints none");
    // The committee of the next height: 4, 1, 2 (robot 0 and 3 hold 5 each).
    assert_eq!(members(&s), vec![1, 2, 4]);
    assert_eq!(s.committee().power_of(r(4)), 45 * UNIT);
    // A host's verifier that follows the chain's book checks the newcomer's signatures.
    verifier.set_keys(s.keys().clone());
    assert!(verifier.verify(observe(4, 0, 1, &[(2, 9000)])).is_ok());
    // The newcomer signs with its own key, nonce 0, from the next block on.
    let block = commit(&mut s, vec![observe(4, 0, 1, &[(2, 9000)])]);
    assert_eq!(block.txs.len(), 1);
    assert_eq!(s.next_nonce(r(4)), 1);
    // Its key is taken now.
    assert!(matches!(
        refusal(&s, join(1, 0, 4, bond)),
        LedgerError::InvalidTx { .. }
    ));
}

// The committee that votes on a height is fixed before it: a block whose transactions change
// the stakes (a join and a leave) is checked against the committee of its parent, and the
// change shows from the next height on.
#[test]
fn committee_changes_only_between_heights() {
    let mut s = State::genesis(&genesis_of(&[50, 40, 30, 5]), &config()).unwrap();
    let before = s.committee().clone();
    // Robot 2 leaves and robot 1 sponsors a newcomer with 20: the block's own proposer check
    // used the committee before it.
    let block = commit(
        &mut s,
        vec![member(2, 0, MemberOp::Leave), join(1, 0, 4, 20 * UNIT)],
    );
    assert_eq!(block.txs.len(), 2);
    assert!(before.is_member(block.header.proposer));
    assert_eq!(
        members(&s),
        vec![0, 1, 4],
        "2 left (no stake), 4 joined with 20"
    );
    assert_eq!(s.committee().power_of(r(2)), 0);
    assert_ne!(&before, s.committee());
    // A block with no membership change keeps it.
    let now = s.committee().clone();
    commit(&mut s, vec![observe(0, 0, 1, &[(1, 9000)])]);
    assert_eq!(&now, s.committee());
}

// Leave, then unbond after the delay: the stake leaves the committee and the total at once,
// stays unbonding (still slashable) for `unbond_delay_blocks`, and an unbond before then is
// refused with the height it may come. After it, nothing unbonds.
#[test]
fn leave_then_unbond_after_the_delay() {
    let cfg = config();
    let mut s = State::genesis(&genesis_of(&[50, 40, 30, 5]), &cfg).unwrap();
    assert!(matches!(
        refusal(&s, member(1, 0, MemberOp::Unbond)),
        LedgerError::InvalidTx { .. }
    ));
    commit(&mut s, vec![member(1, 0, MemberOp::Leave)]);
    let left_at = s.height();
    assert_eq!(s.stake_of(r(1)), Stake::ZERO);
    assert_eq!(
        s.unbonding_of(r(1)),
        (Stake(40 * UNIT), left_at + cfg.unbond_delay_blocks)
    );
    assert_eq!(
        s.total_stake(),
        Stake(85 * UNIT),
        "unbonding stake has no weight"
    );
    assert_eq!(members(&s), vec![0, 2, 3]);
    // A robot that left has nothing to leave with, and cannot sponsor.
    assert!(matches!(
        refusal(&s, member(1, 1, MemberOp::Leave)),
        LedgerError::InvalidTx { .. }
    ));
    assert!(matches!(
        refusal(&s, join(1, 1, 9, cfg.join_bond_micro)),
        LedgerError::OutOfRange { .. }
    ));
    // Too early, block after block, until the delay has passed.
    while s.height() + 1 < left_at + cfg.unbond_delay_blocks {
        match refusal(&s, member(1, 1, MemberOp::Unbond)) {
            LedgerError::OutOfRange {
                field: "unbond height",
                value,
                min,
                ..
            } => {
                assert_eq!(value, s.height() + 1);
                assert_eq!(min, left_at + cfg.unbond_delay_blocks);
            }
            other => panic!("{other:?}"),
        }
        commit(&mut s, vec![]);
    }
    let block = commit(&mut s, vec![member(1, 1, MemberOp::Unbond)]);
    assert_eq!(block.txs.len(), 1);
    assert_eq!(s.height(), left_at + cfg.unbond_delay_blocks);
    assert_eq!(s.unbonding_of(r(1)), (Stake::ZERO, 0));
    assert_eq!(s.total_stake(), Stake(85 * UNIT));
    assert!(matches!(
        refusal(&s, member(1, 2, MemberOp::Unbond)),
        LedgerError::InvalidTx { .. }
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

// The delay keeps an equivocation punishable after its author left: evidence of a double vote
// cast while bonded slashes the unbonding stake.
#[test]
fn unbonding_stake_is_still_slashed() {
    let cfg = config();
    let mut s = State::genesis(&genesis_of(&[50, 40, 30, 5]), &cfg).unwrap();
    commit(&mut s, vec![]);
    commit(&mut s, vec![member(2, 0, MemberOp::Leave)]);
    let (unbonding, at) = s.unbonding_of(r(2));
    assert_eq!(unbonding, Stake(30 * UNIT));
    let proof = Equivocation::votes(vote(2, 1, 1), vote(2, 1, 2));
    let evidence = Transaction {
        nonce: 0,
        body: TxBody::Evidence(Evidence {
            reporter: r(0),
            equivocation: proof,
        }),
    }
    .sign(&keypair(0), None);
    assert_eq!(commit(&mut s, vec![evidence]).txs.len(), 1);
    let slashed = navchain_core::Quality(cfg.slash_bps).of_stake(unbonding);
    assert_eq!(s.unbonding_of(r(2)), (Stake(unbonding.0 - slashed.0), at));
    assert_eq!(s.slashes()[0].amount, slashed);
}

// No power without stake: a thousand identities that joined nowhere (genesis robots listed with
// stake 0) and a robot that left hold no committee seat and no leader weight, and their
// reports move no one's stake; a joined identity holds its bond and nothing more.
#[test]
fn no_power_without_stake() {
    let mut stakes = vec![50u64, 40, 30, 20];
    stakes.extend(std::iter::repeat_n(0, 1000));
    let cfg = LedgerConfig {
        committee_size: 100,
        block_txs_max: 4000,
        ..config()
    };
    let mut s = State::genesis(&genesis_of(&stakes), &cfg).unwrap();
    assert_eq!(members(&s), vec![0, 1, 2, 3]);
    commit(
        &mut s,
        vec![
            observe(0, 0, 1, &[(5, 9000)]),
            member(3, 0, MemberOp::Leave),
        ],
    );
    assert_eq!(members(&s), vec![0, 1, 2]);
    let victim = s.stake_of(r(0));
    let mut txs: Vec<SignedTx> = (4..1004u32)
        .map(|i| {
            nav(
                i,
                0,
                9,
                &[0],
                &[5],
                NavResult::Failed {
                    hop: 0,
                    contradicted: Some(navchain_ledger::tx::ContradictedClaim {
                        claimant: r(0),
                        landmark: l(5),
                    }),
                },
            )
        })
        .collect();
    txs.push(nav(
        3,
        1,
        9,
        &[0],
        &[5],
        NavResult::Failed {
            hop: 0,
            contradicted: Some(navchain_ledger::tx::ContradictedClaim {
                claimant: r(0),
                landmark: l(5),
            }),
        },
    ));
    assert_eq!(
        commit(&mut s, txs).txs.len(),
        1001,
        "valid, final, and worthless"
    );
    assert_eq!(s.stake_of(r(0)), victim);
    assert_eq!(s.accusations().count(), 0);
    let weights = s.leader_weights();
    assert!(weights.iter().all(|(id, _)| id.0 < 3), "{weights:?}");
    // A zero-stake identity cannot sponsor: the bond must be stake someone held.
    assert!(matches!(
        refusal(&s, join(4, 1, 2000, cfg.join_bond_micro)),
        LedgerError::OutOfRange { .. }
    ));
}

// Membership transactions encode as docs/FORMAT.md section 3 says, and a snapshot of a state
// with a joined robot and an unbonding one loads back equal (the joined key from the snapshot).
#[test]
fn member_bytes_and_snapshot() {
    let key = Keypair::from_seed([9u8; 32]).public();
    let tx = Transaction {
        nonce: 7,
        body: TxBody::Member(Member {
            robot: r(2),
            op: MemberOp::Join {
                key,
                bond: Stake(0x0102),
            },
        }),
    };
    let bytes = tx.to_bytes();
    let mut expected = vec![1u8, 5];
    expected.extend(7u64.to_le_bytes());
    expected.extend(2u32.to_le_bytes());
    expected.push(0);
    expected.extend(key.0);
    expected.extend(0x0102u64.to_le_bytes());
    assert_eq!(bytes, expected);
    assert_eq!(from_bytes::<Transaction>(&bytes).unwrap(), tx);
    for (op, byte) in [(MemberOp::Leave, 1u8), (MemberOp::Unbond, 2)] {
        let tx = Transaction {
            nonce: 0,
            body: TxBody::Member(Member { robot: r(1), op }),
        };
        let bytes = tx.to_bytes();
        assert_eq!(bytes.len(), 1 + 1 + 8 + 4 + 1);
        assert_eq!(bytes[14], byte);
        assert_eq!(from_bytes::<Transaction>(&bytes).unwrap(), tx);
    }
    let mut bad = tx.to_bytes();
    bad[14] = 3;
    assert!(from_bytes::<Transaction>(&bad).is_err());

    let cfg = config();
    let genesis = genesis_of(&[50, 40, 30, 5]);
    let mut s = State::genesis(&genesis, &cfg).unwrap();
    commit(
        &mut s,
        vec![join(0, 0, 4, 10 * UNIT), member(1, 0, MemberOp::Leave)],
    );
    commit(&mut s, vec![observe(4, 0, 1, &[(3, 9000)])]);
    let again = State::from_snapshot(&genesis, &cfg, &s.snapshot_bytes()).unwrap();
    assert_eq!(again, s);
    assert_eq!(again.keys().public_key(r(4)), Some(keypair(4).public()));
    // A snapshot of another team (a genesis robot's key differs) is refused.
    let other = genesis_of(&[50, 40, 31, 5]);
    assert!(State::from_snapshot(&other, &cfg, &s.snapshot_bytes()).is_err());
}
