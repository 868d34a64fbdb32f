//! The small fixed team every harness runs on: four robots with fixed keys, eight landmarks.

use std::sync::OnceLock;

use navchain_core::{Hash, RobotId, Stake};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::state::State;

/// Robots in the team.
pub const ROBOTS: u32 = 4;
/// Landmarks in the team's world.
pub const LANDMARKS: u32 = 8;

/// The key of robot `index`: a fixed seed, so every run signs the same bytes.
pub fn key(index: u32) -> Keypair {
    let mut seed = *b"navchain-fuzz-team-key-seed-0000";
    seed[28..].copy_from_slice(&index.to_le_bytes());
    Keypair::from_seed(Hash::of(&seed).0)
}

/// Every robot's key, by robot id (made once per process: deriving a key costs a scalar
/// multiplication).
pub fn keys() -> &'static [Keypair] {
    static KEYS: OnceLock<Vec<Keypair>> = OnceLock::new();
    KEYS.get_or_init(|| (0..ROBOTS).map(key).collect())
}

/// The genesis with the given stakes, in whole units (one per robot).
pub fn genesis_with(stakes: &[u64]) -> Genesis {
    Genesis {
        robots: stakes
            .iter()
            .zip(0u32..)
            .map(|(stake, i)| GenesisRobot {
                key: key(i).public(),
                stake: Stake::from_units(*stake),
            })
            .collect(),
        landmark_count: LANDMARKS,
        distinctiveness_bps: (0..LANDMARKS as u16).map(|k| 10_000 - 1_000 * k).collect(),
    }
}

/// Unequal stakes, so that rewards and slashes reorder the committee.
pub fn genesis() -> Genesis {
    genesis_with(&[40, 30, 20, 10])
}

/// Rules with a committee of three (of four robots) and a short alpha window, so that a few
/// blocks move robots in and out of both.
pub fn ledger_config() -> LedgerConfig {
    LedgerConfig {
        committee_size: 3,
        alpha_window_blocks: 3,
        block_txs_max: 32,
        mempool_capacity: 256,
        reward_helper_micro: 2_000_000,
        penalty_contradicted_micro: 3_000_000,
        ..LedgerConfig::default()
    }
}

/// The state at height 0 (built once per process, cloned for each input).
pub fn genesis_state() -> State {
    static STATE: OnceLock<State> = OnceLock::new();
    STATE
        .get_or_init(|| match State::genesis(&genesis(), &ledger_config()) {
            Ok(state) => state,
            Err(e) => unreachable!("the fuzz team's genesis is valid: {e}"),
        })
        .clone()
}

pub fn robot(index: u8) -> RobotId {
    RobotId(u32::from(index) % ROBOTS)
}
