//! Runs every harness on its seeds (each must pass, and the engine's must finalize blocks, so
//! that fuzzing starts deep) and, with `NAVCHAIN_FUZZ_SEED_DIR=DIR`, writes them to
//! `DIR/<target>/seed-<name>`. scripts/fuzz.sh calls it when a corpus is missing.

use navchain_fuzz::seeds::{self, Seed};

fn run(seed: &Seed) {
    match seed.target {
        "decode" => navchain_fuzz::decode::run(&seed.bytes),
        "state" => navchain_fuzz::state::run(&seed.bytes),
        "engine" => {
            let height = navchain_fuzz::engine::run(&seed.bytes);
            assert!(height >= 2, "engine seed {} finalized {height}", seed.name);
        }
        "store" => navchain_fuzz::store::run(&seed.bytes),
        #[cfg(feature = "parsers")]
        "config_files" => navchain_fuzz::parsers::config_files(&seed.bytes),
        #[cfg(feature = "parsers")]
        "world" => navchain_fuzz::parsers::world(&seed.bytes),
        #[cfg(feature = "parsers")]
        "scenario" => navchain_fuzz::parsers::scenario(&seed.bytes),
        #[cfg(feature = "parsers")]
        "robot_api" => navchain_fuzz::parsers::robot_api(&seed.bytes),
        _ => {}
    }
}

#[test]
fn seeds_pass_every_harness_and_are_written_when_asked() {
    // Proves that every seed is a valid input its harness accepts, and writes the corpora.
    let all = seeds::all();
    for target in [
        "decode",
        "state",
        "engine",
        "store",
        "config_files",
        "world",
        "scenario",
    ] {
        assert!(
            all.iter().any(|s| s.target == target),
            "no seed for {target}"
        );
    }
    for seed in &all {
        run(seed);
    }
    if let Ok(dir) = std::env::var("NAVCHAIN_FUZZ_SEED_DIR") {
        for seed in &all {
            let dir = std::path::Path::new(&dir).join(seed.target);
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join(format!("seed-{}", seed.name)), &seed.bytes).unwrap();
        }
    }
}

#[test]
fn store_seeds_open() {
    // Proves that the clean store seed is a store the node opens, so the store target starts
    // from real files.
    let all = seeds::store_seeds();
    let clean = all
        .iter()
        .find(|s| s.name == "clean")
        .expect("a clean store seed");
    let path = std::env::temp_dir().join(format!("navchain-fuzz-open-{}.redb", std::process::id()));
    std::fs::write(&path, &clean.bytes).unwrap();
    let store = navchain_store::Store::open_read_only(&path).expect("the clean seed opens");
    assert_eq!(store.tip().height, 2);
    drop(store);
    std::fs::remove_file(&path).unwrap();
}
