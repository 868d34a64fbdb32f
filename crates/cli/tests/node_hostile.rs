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
    team.stop_all_cleanly();
}

// The sync-request flood of issue 15: 20,000 requests for every block from height 1 under
// 20,000 made-up names (half a replay of a request robot 1 really signed, half signed by an
// impostor). Before the fix every node answered each name with up to 32 blocks and stopped
// finalizing for the whole flood. Now a node answers robot 1 at most once per retry period and
// drops the rest: what it publishes stays far below one answer per name, and the team
// finalizes through the flood.
#[test]
fn a_sync_request_flood_is_not_amplified() {
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    for node in 0..4 {
        team.start(node);
    }
    // Enough blocks that an answer from height 1 is a full response of 32.
    team.wait_height(0, 40, Duration::from_secs(90));
    std::thread::sleep(Duration::from_millis(1_200));
    let before = last_stats(&team);
    let config = NodeConfig::read(&team.config(0)).unwrap();
    let genesis = TeamGenesis::read(&config.genesis_file).unwrap();
    let robot1 =
        navchain_node::files::read_key_file(&team.config(1).with_file_name("r1.key")).unwrap();
    let height_before = team.height(0);
    const NAMES: u64 = 20_000;
    let sent = faults::send_sync_flood(
        &genesis,
        &config.net.listen,
        (&robot1, navchain_core::RobotId(1)),
        NAMES,
    )
    .unwrap();
    assert_eq!(sent, NAMES);
    team.wait_height(0, height_before + 5, Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(1_200));
    let after = last_stats(&team);
    let count = |stats: &serde_json::Value, key: &str| stats[key].as_u64().unwrap();
    let published = count(&after, "published") - count(&before, "published");
    // One answer per name would be 10,000 responses at least; honest traffic over these few
    // seconds is a few hundred messages.
    assert!(
        published < NAMES / 10,
        "node 0 published {published} messages during a flood of {NAMES}"
    );
    let dropped = count(&after, "dropped_bad_signature") - count(&before, "dropped_bad_signature");
    println!("flood of {NAMES}: node 0 published {published}, dropped {dropped} as badly signed");
    assert!(
        dropped >= NAMES / 2 / 2,
        "only {dropped} forged requests dropped"
    );
    team.stop_all_cleanly();
}
