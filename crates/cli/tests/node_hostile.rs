//! Malformed, oversize, wrong-team and badly signed messages sent to a node are dropped and
//! counted, and the node keeps finalizing.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use std::time::Duration;

use navchain_node::{NodeConfig, TeamGenesis, faults};
use node_support::Team;

/// The last `net {...}` counters line node 0 logged.
fn last_stats(team: &Team) -> serde_json::Value {
    let log = std::fs::read_to_string(team.log(0)).unwrap();
    let line = log
        .lines()
        .rfind(|l| l.starts_with("net "))
        .expect("a net line");
    serde_json::from_str(&line["net ".len()..]).unwrap()
}

// An attacker on the team's network sends 20 rounds of each hostile message to node 0; node 0
// counts each kind as dropped, and it and the team keep finalizing blocks.
#[test]
fn hostile_messages_are_dropped_and_the_node_keeps_finalizing() {
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 3, Duration::from_secs(30));
    let config = NodeConfig::read(&team.config(0)).unwrap();
    let genesis = TeamGenesis::read(&config.genesis_file).unwrap();
    let height = team.height(0) + 1;
    let oversize = config.net.limits.consensus_bytes_max + 1;
    let sent = faults::send_hostile(&genesis, &config.net.listen, height, 20, oversize).unwrap();
    assert!(
        sent.malformed > 0 && sent.oversize > 0 && sent.wrong_team > 0 && sent.bad_signature > 0
    );
    let after_attack = team.height(0);
    team.wait_height(0, after_attack + 10, Duration::from_secs(20));
    // Counters are logged every telemetry period; wait for one after the attack.
    std::thread::sleep(Duration::from_millis(1_200));
    let stats = last_stats(&team);
    for counter in [
        "dropped_malformed",
        "dropped_oversize",
        "dropped_wrong_team",
        "dropped_bad_signature",
    ] {
        assert!(
            stats[counter].as_u64().unwrap() > 0,
            "{counter} not counted: {stats}"
        );
    }
    let clean = team.stop_all();
    assert!(clean.iter().all(|&c| c), "clean stops: {clean:?}");
}
