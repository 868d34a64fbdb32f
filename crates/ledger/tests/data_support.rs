//! Shared fixtures for the data-layer tests: a genesis of n robots with keys from fixed seeds,
//! and transaction builders. (Cargo also builds this file as its own, empty test target.)
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_ledger::block::Block;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::fixed::{Quality, Stake};
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::state::State;
use navchain_ledger::tx::{
    Assist, NavOutcome, NavResult, Observe, Recognition, RobotId, SignedTx, Transaction, TxBody,
};

pub fn keypair(robot: RobotId) -> Keypair {
    let mut seed = [7u8; 32];
    seed[..4].copy_from_slice(&robot.to_le_bytes());
    Keypair::from_seed(seed)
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

pub fn state(robots: u32, landmarks: u32) -> State {
    State::genesis(&genesis(robots, landmarks), &LedgerConfig::default()).unwrap()
}

pub fn observe(robot: RobotId, nonce: u64, tick: u64, seen: &[(u32, u16)]) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::Observe(Observe {
            robot,
            tick,
            recognitions: seen
                .iter()
                .map(|&(landmark, q)| Recognition {
                    landmark,
                    quality: Quality(q),
                })
                .collect(),
        }),
    }
    .sign(&keypair(robot), None)
}

pub fn assist(helper: RobotId, helped: RobotId, nonce: u64, landmarks: &[u32]) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::Assist(Assist {
            helper,
            helped,
            landmarks: landmarks.to_vec(),
            tick: 1,
        }),
    }
    .sign(&keypair(helper), Some(&keypair(helped)))
}

pub fn nav(
    robot: RobotId,
    nonce: u64,
    goal: u32,
    chain: &[RobotId],
    landmarks: &[u32],
    result: NavResult,
) -> SignedTx {
    Transaction {
        nonce,
        body: TxBody::NavOutcome(NavOutcome {
            robot,
            goal,
            chain: chain.to_vec(),
            landmarks: landmarks.to_vec(),
            result,
            tick: 1,
        }),
    }
    .sign(&keypair(robot), None)
}

/// Proposes a block from `txs` with proposer 0, applies it, and returns it.
pub fn commit(state: &mut State, txs: Vec<SignedTx>) -> Block {
    let proposer = state.committee().members[0].id;
    let block = state.propose_block(0, proposer, state.last_timestamp() + 1, txs);
    state.apply_block(&block).unwrap();
    block
}
