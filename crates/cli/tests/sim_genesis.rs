//! `navchain sim` writes the team's genesis file into its out folder, and from it alone (with
//! docs/FORMAT.md section 5) a reader rebuilds the genesis hash that chain.jsonl and report.json
//! name, a silent robot's key included (issue 15, item 10).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;
use std::process::Command;

use navchain_core::Hash;
use navchain_node::TeamGenesis;
use serde_json::Value;

/// A short run with a silent robot (it never signs, so its key is in no chain.jsonl line), a
/// mempool capacity and a distinctiveness that are not the defaults (both are in the hash).
const SCENARIO: &str = r#"
name = "genesis check"
loops = 3
ticks_per_loop = 6

[world]
width = 100.0
height = 100.0
landmarks = 12
distinctiveness = 0.8

[[robot_types]]
name = "rover"
count = 3
range = 60.0
recognition_probability = 0.9
quality = { model = "uniform", min = 0.4, max = 1.0 }
speed = 5.0
stake = 100

[[robot_types]]
name = "drone"
count = 2
range = 80.0
recognition_probability = 0.8
quality = { model = "uniform", min = 0.2, max = 0.9 }
speed = 8.0
stake = 60

[ledger]
block_txs = 4
block_ticks = 3
mempool_capacity = 777

[[byzantine]]
robot = 4
behaviour = "silent"

[output]
plots = false
mcap = false
"#;

const SILENT: usize = 4;

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("JSON")
}

fn u64_of(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key}: not an integer in {v}"))
}

/// The genesis hash from genesis.json's JSON and docs/FORMAT.md sections 1 and 5 only:
/// `blake3(genesis bytes || config bytes)`, little-endian integers, `u32`-counted lists.
fn genesis_hash_from_docs(file: &Value) -> Hash {
    let genesis = &file["genesis"];
    let ledger = &file["ledger"];
    let mut bytes = vec![1u8];
    let robots = genesis["robots"].as_array().expect("robots");
    bytes.extend((robots.len() as u32).to_le_bytes());
    for robot in robots {
        let key = hex::decode(robot["key"].as_str().expect("key hex")).expect("hex");
        assert_eq!(key.len(), 32, "a public key is 32 bytes");
        bytes.extend(key);
        bytes.extend(u64_of(robot, "stake").to_le_bytes());
    }
    bytes.extend((u64_of(genesis, "landmark_count") as u32).to_le_bytes());
    let distinctiveness = genesis["distinctiveness_bps"].as_array().expect("list");
    bytes.extend((distinctiveness.len() as u32).to_le_bytes());
    for d in distinctiveness {
        bytes.extend((d.as_u64().expect("bps") as u16).to_le_bytes());
    }
    let config_start = bytes.len();
    bytes.push(1);
    let u32_of = |key: &str| (u64_of(ledger, key) as u32).to_le_bytes();
    let u16_of = |key: &str| (u64_of(ledger, key) as u16).to_le_bytes();
    bytes.extend(u32_of("committee_size"));
    bytes.extend(u16_of("beta_bps"));
    bytes.extend(u32_of("mempool_capacity"));
    bytes.extend(u32_of("block_txs_max"));
    for key in [
        "block_interval_ticks",
        "alpha_window_blocks",
        "reward_helper_micro",
        "penalty_contradicted_micro",
    ] {
        bytes.extend(u64_of(ledger, key).to_le_bytes());
    }
    bytes.extend(u16_of("slash_bps"));
    for key in ["outcome_window_blocks", "report_bond_micro"] {
        bytes.extend(u64_of(ledger, key).to_le_bytes());
    }
    bytes.extend(u16_of("blame_bps"));
    for key in ["join_bond_micro", "unbond_delay_blocks"] {
        bytes.extend(u64_of(ledger, key).to_le_bytes());
    }
    bytes.extend(u16_of("convict_bps"));
    assert_eq!(bytes.len() - config_start, 85, "the config is 85 bytes");
    Hash::of(&bytes)
}

#[test]
fn sim_writes_the_genesis_whose_hash_the_chain_names() {
    // Proves that genesis.json from a real `navchain sim` reads as a node's genesis file, that
    // its hash rebuilt from the docs alone is chain.jsonl's first parent and report.json's
    // genesis_hash, that it holds the silent robot's key and the run's mempool capacity, and
    // that every certificate vote's key and stake are the genesis robot's.
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = dir.path().join("genesis-check.toml");
    std::fs::write(&scenario, SCENARIO).expect("write scenario");
    let out = dir.path().join("out");
    let sim = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args(["sim", "--quiet", "--seed", "5", "--scenario"])
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run navchain sim");
    assert!(
        sim.status.success(),
        "navchain sim failed: {}",
        String::from_utf8_lossy(&sim.stderr)
    );

    let path = out.join("genesis.json");
    let team = TeamGenesis::read(&path).expect("genesis.json is a valid team genesis file");
    let file = read_json(&path);
    let hash = genesis_hash_from_docs(&file);
    assert_eq!(
        hash,
        team.hash(),
        "FORMAT.md's encoding and the node's reader"
    );
    assert_eq!(
        team.team, "genesis-check",
        "the scenario name as one key chunk"
    );

    let report = read_json(&out.join("report.json"));
    assert_eq!(
        report["genesis_hash"].as_str(),
        Some(hash.to_hex().as_str())
    );
    assert_eq!(u64_of(&report["ledger"], "mempool_capacity"), 777);
    assert_eq!(team.ledger.mempool_capacity, 777);
    assert_eq!(team.genesis.robots.len() as u64, u64_of(&report, "robots"));
    assert_eq!(
        team.genesis.distinctiveness_bps,
        vec![8000; 12],
        "d_k = 0.8 of every landmark"
    );
    // report.json's stakes are floats in whole units; the genesis file's integers in micro-units.
    let stakes_initial = report["stakes_initial"].as_array().expect("stakes_initial");
    for (robot, units) in team.genesis.robots.iter().zip(stakes_initial) {
        assert_eq!(
            robot.stake.0,
            (units.as_f64().unwrap() * 1e6).round() as u64
        );
    }

    let chain = std::fs::read_to_string(out.join("chain.jsonl")).expect("chain.jsonl");
    let lines: Vec<Value> = chain
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(!lines.is_empty(), "the run finalized no block");
    assert_eq!(lines[0]["parent"].as_str(), Some(hash.to_hex().as_str()));
    let silent_key = team.genesis.robots[SILENT].key.to_hex();
    assert!(
        !chain.contains(&silent_key),
        "the silent robot's key is in chain.jsonl, so this test would prove less"
    );
    // The certificate of block 1 is priced against the genesis committee: every vote's key is
    // its robot's genesis key and its stake the genesis stake, in micro-units.
    for vote in lines[0]["certificate"]["votes"].as_array().expect("votes") {
        let robot = &team.genesis.robots[u64_of(vote, "voter") as usize];
        assert_eq!(
            vote["public_key"].as_str(),
            Some(robot.key.to_hex().as_str())
        );
        assert_eq!(u64_of(vote, "stake"), robot.stake.0);
    }

    let inspect = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args(["inspect", "--quiet", "--chain"])
        .arg(out.join("chain.jsonl"))
        .output()
        .expect("run navchain inspect");
    assert!(
        inspect.status.success(),
        "navchain inspect --chain failed: {}",
        String::from_utf8_lossy(&inspect.stderr)
    );
}
