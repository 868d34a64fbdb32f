//! Shared fixtures for the data-layer tests: a genesis of n robots with keys from fixed seeds,
//! and transaction builders. (Cargo also builds this file as its own, empty test target.)
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_core::{LandmarkId, Quality, Recognition, RobotId, Stake};
use navchain_ledger::block::Block;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::state::State;
use navchain_ledger::tx::{Assist, NavOutcome, NavResult, Observe, SignedTx, Transaction, TxBody};
use navchain_ledger::verify::Verified;

pub fn keypair(robot: u32) -> Keypair {
    let mut seed = [7u8; 32];
    seed[..4].copy_from_slice(&robot.to_le_bytes());
    Keypair::from_seed(seed)
}

pub fn r(robot: u32) -> RobotId {
    RobotId(robot)
}

pub fn l(landmark: u32) -> LandmarkId {
    LandmarkId(landmark)
}

/// The host boundary: the transaction's signatures checked against the team's keys.
pub fn checked(state: &State, tx: SignedTx) -> Verified<SignedTx> {
    state.keys().verify(tx).unwrap()
}

pub fn genesis(robots: u32, landmarks: u32) -> Genesis {
    Genesis {
        robots: (0..robots)
            .map(|i| GenesisRobot {
                key: keypair(i).public(),
                stake: Stake::from_units(10 + u64::from(i)),
            })
            .collect(),
        landmark_count: landmarks,
        distinctiveness_bps: Vec::new(),
    }
}

/// A team with the given stakes (whole units), robot `i` holding `keypair(i)`.
pub fn genesis_with_stakes(stakes: &[u64], landmarks: u32) -> Genesis {
    Genesis {
        robots: stakes
            .iter()
            .enumerate()
            .map(|(i, &units)| GenesisRobot {
                key: keypair(i as u32).public(),
                stake: Stake::from_units(units),
            })
            .collect(),
        landmark_count: landmarks,
        distinctiveness_bps: Vec::new(),
    }
}

pub fn state(robots: u32, landmarks: u32) -> State {
    State::genesis(&genesis(robots, landmarks), &LedgerConfig::default()).unwrap()
}

pub fn observe(robot: u32, nonce: u64, tick: u64, seen: &[(u32, u16)]) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::Observe(Observe {
            robot: r(robot),
            tick,
            recognitions: seen
                .iter()
                .map(|&(landmark, q)| Recognition::new(l(landmark), Quality(q)))
                .collect(),
        }),
    }
    .sign(&keypair(robot), None)
}

pub fn assist(helper: u32, helped: u32, nonce: u64, landmarks: &[u32]) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::Assist(Assist {
            helper: r(helper),
            helped: r(helped),
            landmarks: landmarks.iter().map(|&k| l(k)).collect(),
            tick: 1,
        }),
    }
    .sign(&keypair(helper), Some(&keypair(helped)))
}

pub fn nav(
    robot: u32,
    nonce: u64,
    goal: u32,
    chain: &[u32],
    landmarks: &[u32],
    result: NavResult,
) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::NavOutcome(NavOutcome {
            robot: r(robot),
            goal: l(goal),
            chain: chain.iter().map(|&c| r(c)).collect(),
            landmarks: landmarks.iter().map(|&k| l(k)).collect(),
            result,
            tick: 1,
            recovered: Vec::new(),
        }),
    }
    .sign(&keypair(robot), None)
}

/// Checks `txs`, proposes a block of them with the first member as proposer, applies it, and
/// returns it.
pub fn commit(state: &mut State, txs: Vec<SignedTx>) -> Verified<Block> {
    let proposer = state.committee().members[0].id;
    let txs = txs.into_iter().map(|tx| checked(state, tx)).collect();
    let block = state.propose_block(0, proposer, state.last_timestamp() + 1, txs);
    state.apply_block(&block).unwrap();
    block
}
