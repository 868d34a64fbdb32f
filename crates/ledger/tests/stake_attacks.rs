//! The outcome rules under attack, on the state machine (docs/PROTOCOL.md, "Outcome rules"):
//! a slander flood, a farming pair, and reported lies (recovered claims).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod data_support;

use data_support::*;
use navchain_core::Stake;
use navchain_core::fixed::STAKE_UNIT;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::error::LedgerError;
use navchain_ledger::state::State;
use navchain_ledger::tx::{
    ContradictedClaim, NavOutcome, NavResult, SignedTx, Transaction, TxBody,
};

const UNIT: u64 = STAKE_UNIT;

/// A team with the given stakes (units), keys from `data_support::keypair`.
fn team(stakes: &[u64], landmarks: u32, config: &LedgerConfig) -> State {
    State::genesis(&genesis_with_stakes(stakes, landmarks), config).unwrap()
}

fn claim(claimant: u32, landmark: u32) -> ContradictedClaim {
    ContradictedClaim {
        claimant: r(claimant),
        landmark: l(landmark),
    }
}

/// A NavOutcome of `robot` along `chain`/`landmarks` with `result` and `recovered` claims.
fn outcome(
    robot: u32,
    nonce: u64,
    chain: &[u32],
    landmarks: &[u32],
    result: NavResult,
    recovered: Vec<ContradictedClaim>,
) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::NavOutcome(NavOutcome {
            robot: r(robot),
            goal: l(9),
            chain: chain.iter().map(|&c| r(c)).collect(),
            landmarks: landmarks.iter().map(|&k| l(k)).collect(),
            result,
            tick: 1,
            recovered,
        }),
    }
    .sign(&keypair(robot), None)
}

/// A state restored from `s`'s snapshot (on the genesis of `stakes`, 10 landmarks) equals it.
fn assert_snapshot_restores(s: &State, stakes: &[u64], config: &LedgerConfig) {
    let again = State::from_snapshot(
        &genesis_with_stakes(stakes, 10),
        config,
        &s.snapshot_bytes(),
    )
    .unwrap();
    assert_eq!(&again, s);
}

fn failed_about(claimant: u32, landmark: u32) -> NavResult {
    NavResult::Failed {
        hop: 0,
        contradicted: Some(claim(claimant, landmark)),
    }
}

// A slander flood: robot 0 (stake 100) holds a real claim of landmark 5. A robot with zero
// stake and a group of six holding 30% of the stake send 3,500 failed outcomes that name that
// claim, 70 a block for 50 blocks. Under the old rule (0.05 a report, no bound) that is 175
// units: the victim would be empty. Now the zero-stake robot moves nothing, each of the six
// counts once in the window, and the victim loses at most b * f = 0.15 * 0.3 = 4.5% of its
// stake. The per-report cap is set high so that the stake weighting, not the cap, is what
// bounds the loss.
#[test]
fn slander_flood_costs_the_victim_at_most_the_bound() {
    let config = LedgerConfig {
        penalty_contradicted_micro: 1_000 * UNIT,
        ..LedgerConfig::default()
    };
    // Robots 0..=13 honest (100 each, 1400), 14..=19 the group (6 x 100 = 600 = 30% of
    // 2000), 20 a robot with zero stake.
    let mut stakes = vec![100u64; 20];
    stakes.push(0);
    let mut s = team(&stakes, 10, &config);
    let victim = 0u32;
    let group: Vec<u32> = (14..20).collect();
    let zero = 20u32;
    let total = s.total_stake();
    let f = 600.0 / 2000.0;
    assert_eq!(total, Stake(2000 * UNIT));
    commit(&mut s, vec![observe(victim, 0, 1, &[(5, 9000)])]);
    let start = s.stake_of(r(victim));

    // The zero-stake robot alone first: a whole block of its reports moves nothing.
    let mut nonces = [0u64; 21];
    let mut flood = |s: &mut State, authors: &[u32], per_author: usize| {
        let mut txs = Vec::new();
        for &a in authors {
            for _ in 0..per_author {
                txs.push(outcome(
                    a,
                    nonces[a as usize],
                    &[victim],
                    &[5],
                    failed_about(victim, 5),
                    vec![],
                ));
                nonces[a as usize] += 1;
            }
        }
        let n = txs.len();
        let block = commit(s, txs);
        assert_eq!(block.txs.len(), n, "every report is valid and final");
    };
    flood(&mut s, &[zero], 10);
    assert_eq!(
        s.stake_of(r(victim)),
        start,
        "a robot with no stake fines no one"
    );
    assert_eq!(s.accusations().count(), 0);

    let mut authors = group.clone();
    authors.push(zero);
    let mut sent = 10;
    for _ in 0..49 {
        flood(&mut s, &authors, 10);
        sent += authors.len() * 10;
    }
    assert_eq!(s.height(), 51, "50 blocks of flood after the observation");
    assert!(sent >= 3_400, "{sent} reports");
    let lost = start.0 - s.stake_of(r(victim)).0;
    let bound = 0.15 * f * start.0 as f64;
    assert!(lost > 0, "the group's reports do count");
    assert!(
        (lost as f64) <= bound,
        "victim lost {lost} micro-units, bound {bound}"
    );
    assert!((lost as f64) / start.0 as f64 <= 0.05, "within 5%");
    // One counted report per member of the group, none for the zero-stake robot.
    let counted: Vec<_> = s.accusations().map(|a| a.reporter.0).collect();
    assert_eq!(counted.len(), group.len(), "{counted:?}");
    assert!(!counted.contains(&zero));
    let share = s.accused_share_ppm(r(victim));
    assert!((299_000..=301_000).contains(&share), "{share} ppm");
    // The snapshot carries the accusations.
    assert_snapshot_restores(&s, &stakes, &config);

    // A new window: the reports of the first flood block fell out, so the group counts again
    // (at most the bound per window).
    let before = s.stake_of(r(victim));
    // The group's first counted reports are at height 3 (block 1 the observation, block 2 the
    // zero-stake robot alone); they leave the window when block 3 + W applies.
    while s.height() < 3 + config.outcome_window_blocks {
        flood(&mut s, &authors, 1);
    }
    assert!(s.stake_of(r(victim)) < before, "the window slides");
    let second = before.0 - s.stake_of(r(victim)).0;
    assert!((second as f64) <= 0.15 * f * before.0 as f64);
}

// Conviction (rule 6): robot 0 (stake 100 of 2000) claims landmark 5, falsely. Navigators of
// stake 100 each report the lie, one a block. The first six (30 % of the stake, as many as the
// slanderers of the test above) take only the blame, 0.05 each. The seventh lifts the
// accusers' share to 35 %, past 1/3: robot 0 loses 90 % of what it had left. An eighth report
// in the same window is a plain report again.
#[test]
fn a_lie_reported_by_more_than_a_third_of_the_stake_is_convicted() {
    let config = LedgerConfig::default();
    let stakes = vec![100u64; 20];
    let mut s = team(&stakes, 10, &config);
    commit(&mut s, vec![observe(0, 0, 1, &[(5, 9000)])]);
    let start = s.stake_of(r(0));
    let report = |s: &mut State, reporter: u32| {
        commit(
            s,
            vec![outcome(reporter, 0, &[0], &[5], failed_about(0, 5), vec![])],
        );
    };
    for reporter in 1..=6 {
        report(&mut s, reporter);
    }
    let after_six = s.stake_of(r(0));
    assert_eq!(
        start.0 - after_six.0,
        6 * config.penalty_contradicted_micro,
        "under a third of the stake, each report takes only its blame"
    );
    assert!(s.accused_share_ppm(r(0)) < 333_333);
    report(&mut s, 7);
    assert!(s.accused_share_ppm(r(0)) > 333_334);
    let convicted = s.stake_of(r(0));
    let left = after_six.0 - config.penalty_contradicted_micro;
    assert_eq!(convicted.0, left - left * 9 / 10, "90 % of what was left");
    let record = s.accusations().last().unwrap();
    assert_eq!(
        record.amount.0,
        after_six.0 - convicted.0,
        "the record holds both"
    );
    report(&mut s, 8);
    assert_eq!(
        s.stake_of(r(0)).0,
        convicted.0 - config.penalty_contradicted_micro,
        "one conviction per crossing (the blame alone, at its cap)"
    );
    // The snapshot and the state root carry it: a replica from the snapshot is equal.
    assert_snapshot_restores(&s, &stakes, &config);
}

// A farming pair: robots 1 and 2 claim landmarks 3 and 4 and, for 50 blocks, each reports 20
// made-up successful navigations a block along the other. Rewards are paid by the navigator,
// so the pair's stake, and the team's, is exactly what it was: nothing is minted. A real
// navigation by robot 3 through robot 1 still pays robot 1, out of robot 3's stake.
#[test]
fn farming_pair_gains_nothing_over_50_blocks() {
    let config = LedgerConfig {
        reward_helper_micro: UNIT,
        ..LedgerConfig::default()
    };
    let mut s = team(&[100, 80, 60, 100], 10, &config);
    commit(
        &mut s,
        vec![
            observe(1, 0, 1, &[(3, 9000), (4, 9000)]),
            observe(2, 0, 1, &[(3, 9000), (4, 9000)]),
        ],
    );
    let pair_start = s.stake_of(r(1)).0 + s.stake_of(r(2)).0;
    let total_start = s.total_stake();
    let mut nonce = [0u64, 1, 1, 0];
    for block in 0..50 {
        let mut txs = Vec::new();
        for _ in 0..20 {
            txs.push(outcome(1, nonce[1], &[2], &[3], NavResult::Reached, vec![]));
            nonce[1] += 1;
            txs.push(outcome(2, nonce[2], &[1], &[4], NavResult::Reached, vec![]));
            nonce[2] += 1;
        }
        if block == 10 {
            txs.push(outcome(3, nonce[3], &[1], &[3], NavResult::Reached, vec![]));
            nonce[3] += 1;
        }
        let n = txs.len();
        assert_eq!(commit(&mut s, txs).txs.len(), n);
        assert_eq!(s.total_stake(), total_start, "no outcome mints stake");
    }
    let pair_end = s.stake_of(r(1)).0 + s.stake_of(r(2)).0;
    assert_eq!(
        pair_end,
        pair_start + UNIT,
        "the pair holds what it held, plus robot 3's one real reward"
    );
    assert_eq!(s.stake_of(r(3)).0, 99 * UNIT);
    // A navigator with nothing left pays nothing, and no helper is paid from nowhere.
    let mut poor = team(&[0, 10, 10], 10, &config);
    commit(&mut poor, vec![observe(1, 0, 1, &[(3, 9000)])]);
    commit(
        &mut poor,
        vec![outcome(0, 0, &[1], &[3], NavResult::Reached, vec![])],
    );
    assert_eq!(poor.stake_of(r(1)).0, 10 * UNIT);
    assert_eq!(poor.total_stake().0, 20 * UNIT);
}

// Lies reported: a robust route that reached its goal past robot 1's false claim of landmark 7
// lists it as recovered, and robot 1 is penalized for it; the same navigator's second report
// within the window counts nothing, another navigator's does. A recovered claim must name a
// robot of the route, once.
#[test]
fn recovered_lies_are_penalized() {
    let config = LedgerConfig {
        blame_bps: 10_000,
        penalty_contradicted_micro: 1_000 * UNIT,
        ..LedgerConfig::default()
    };
    let mut s = team(&[100, 100, 100, 100], 10, &config);
    commit(
        &mut s,
        vec![
            observe(1, 0, 1, &[(3, 9000), (7, 9500)]),
            observe(2, 0, 1, &[(3, 9000), (6, 9000)]),
        ],
    );
    let start = s.stake_of(r(1));
    // Navigator 0: chain [1, 2]; hop 1 homed along landmark 3 after 7 (robot 1's fake) was
    // absent.
    commit(
        &mut s,
        vec![outcome(
            0,
            0,
            &[1, 2],
            &[3, 6],
            NavResult::Reached,
            vec![claim(1, 7)],
        )],
    );
    let after_one = s.stake_of(r(1));
    // Robot 1 was paid for its real claim of landmark 3 first, then b = 1 and s_r / S = (about
    // 1/4) take a quarter of its stake: s_1 * s_0 / S, with the navigator's stake after paying.
    let reward = config.reward_helper_micro;
    let (s1, s0) = (
        u128::from(start.0 + reward),
        u128::from(100 * UNIT - 2 * reward),
    );
    let taken = (s1 * s0 / u128::from(400 * UNIT)) as u64;
    assert_eq!(after_one.0, start.0 + reward - taken);
    // The honest helper 2 was paid by the navigator for its real claim of 6.
    assert_eq!(s.stake_of(r(2)).0, 100 * UNIT + config.reward_helper_micro);
    commit(
        &mut s,
        vec![
            outcome(
                0,
                1,
                &[1, 2],
                &[3, 6],
                NavResult::Reached,
                vec![claim(1, 7)],
            ),
            outcome(3, 0, &[1], &[7], failed_about(1, 7), vec![]),
        ],
    );
    let accusations: Vec<_> = s
        .accusations()
        .map(|a| (a.claimant.0, a.reporter.0))
        .collect();
    assert_eq!(
        accusations,
        vec![(1, 0), (1, 3)],
        "navigator 0 counted once"
    );
    assert!(s.stake_of(r(1)) < after_one);

    let refused = |s: &State, tx: SignedTx| {
        matches!(
            s.check_tx(&checked(s, tx)),
            Err(LedgerError::InvalidTx { .. })
        )
    };
    assert!(refused(
        &s,
        outcome(0, 2, &[2], &[6], NavResult::Reached, vec![claim(1, 7)])
    ));
    assert!(refused(
        &s,
        outcome(
            0,
            2,
            &[1],
            &[3],
            NavResult::Reached,
            vec![claim(1, 7), claim(1, 7)]
        )
    ));
    assert!(refused(
        &s,
        outcome(0, 2, &[1], &[7], failed_about(1, 7), vec![claim(1, 7)])
    ));
    assert!(
        s.check_tx(&checked(
            &s,
            outcome(0, 2, &[1], &[3], NavResult::Reached, vec![claim(1, 7)])
        ))
        .is_ok()
    );
}

// A Sybil wave: 1,000 new identities with no stake observe what the team observes, assist the
// team's robots both ways, and slander robot 0, block after block. The committee and the leader
// weights of every height are exactly those of the same team without them (so is every leader
// draw, a function of the weights and the parent hash), and robot 0 loses nothing: an identity
// has no power until it holds stake.
#[test]
fn sybil_wave_changes_no_committee_or_leader_weight() {
    let config = LedgerConfig {
        committee_size: 7,
        block_txs_max: 8_000,
        ..LedgerConfig::default()
    };
    let honest: Vec<u64> = (0..20).map(|i| 60 + 2 * i).collect();
    let mut with_sybils = honest.clone();
    with_sybils.extend(std::iter::repeat_n(0, 1000));
    let mut plain = team(&honest, 16, &config);
    let mut waved = team(&with_sybils, 16, &config);
    // Nonces on each chain (the honest robots sign more on the waved one).
    let mut plain_nonce = vec![0u64; 20];
    let mut waved_nonce = vec![0u64; with_sybils.len()];
    let take = |nonces: &mut Vec<u64>, robot: u32| {
        let n = nonces[robot as usize];
        nonces[robot as usize] += 1;
        n
    };
    for height in 0..12u64 {
        let mut plain_txs = Vec::new();
        let mut waved_txs = Vec::new();
        for i in 0..20u32 {
            let mut seen = vec![((i + height as u32) % 16, 9000), ((i * 7 + 3) % 16, 8000)];
            seen.sort();
            seen.dedup_by_key(|x| x.0);
            plain_txs.push(observe(i, take(&mut plain_nonce, i), height + 1, &seen));
            waved_txs.push(observe(i, take(&mut waved_nonce, i), height + 1, &seen));
        }
        for i in 0..19u32 {
            let landmarks = [(i + height as u32) % 16];
            plain_txs.push(assist(i, i + 1, take(&mut plain_nonce, i), &landmarks));
            waved_txs.push(assist(i, i + 1, take(&mut waved_nonce, i), &landmarks));
        }
        if height > 0 {
            for s in 20..1020u32 {
                let buddy = s % 20;
                let seen = [(0, 9000), (1, 9000), (buddy % 16, 9500)];
                let mut seen = seen.to_vec();
                seen.sort();
                seen.dedup_by_key(|x| x.0);
                waved_txs.push(observe(s, take(&mut waved_nonce, s), height + 1, &seen));
                waved_txs.push(assist(s, buddy, take(&mut waved_nonce, s), &[0]));
                waved_txs.push(outcome(
                    s,
                    take(&mut waved_nonce, s),
                    &[0],
                    &[0],
                    failed_about(0, 0),
                    vec![],
                ));
                waved_txs.push(outcome(
                    s,
                    take(&mut waved_nonce, s),
                    &[buddy],
                    &[0],
                    NavResult::Reached,
                    vec![],
                ));
            }
            for buddy in 0..20u32 {
                for k in 0..3u32 {
                    let s = 20 + buddy + 20 * k;
                    waved_txs.push(assist(buddy, s, take(&mut waved_nonce, buddy), &[0]));
                }
            }
        }
        let (np, nw) = (plain_txs.len(), waved_txs.len());
        assert_eq!(commit(&mut plain, plain_txs).txs.len(), np);
        assert_eq!(
            commit(&mut waved, waved_txs).txs.len(),
            nw,
            "every wave tx is final"
        );
        assert_eq!(
            plain.committee().members,
            waved.committee().members,
            "height {height}"
        );
        assert_eq!(
            plain.leader_weights(),
            waved.leader_weights(),
            "height {height}"
        );
        assert_eq!(waved.stake_of(r(0)), plain.stake_of(r(0)));
    }
    assert_eq!(waved.accusations().count(), 0);
    assert!((20..1020).all(|s| waved.stake_of(r(s)) == Stake::ZERO));
}
