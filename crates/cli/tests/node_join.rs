//! A robot that joined the team after the genesis runs a node of its own (docs/NODE.md, "A
//! robot that joined"): robot r0 sponsors a new key through its robot API (`member` join, half
//! its stake as the bond), the new robot's node starts from a copy of a teammate's store that
//! holds the join, finds its id in that chain, follows the chain, and votes: with one genesis
//! node stopped, the team finalizes only because the new robot's stake signs.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use std::time::Duration;

use navchain_net::api::json::ErrorReply;
use navchain_net::api::{ApiClient, ApiOp};
use navchain_node::files;
use node_support::Team;

#[test]
fn a_robot_that_joined_runs_a_node_and_votes() {
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 2, Duration::from_secs(60));
    // The new identity, and its join sponsored by r0 with a bond of 50 of its 100.
    let key = files::generate_keypair();
    files::write_key_file(&team.dir.join("joined.key"), &key).unwrap();
    // Its config: node 1's, with its own key, store, API socket and listen port, and node 1
    // among the peers it connects to.
    let r1 = std::fs::read_to_string(team.config(1)).unwrap();
    let listen1 = team.team_endpoint(1);
    let port = navchain_node::testnet::free_ports(1).unwrap()[0];
    let mut config = String::new();
    for line in r1.lines() {
        let line = match line {
            l if l.starts_with("key_file") => "key_file = \"joined.key\"".to_string(),
            l if l.starts_with("store_path") => "store_path = \"r4.redb\"".to_string(),
            l if l.starts_with("listen = [\"tcp/") => {
                format!("listen = [\"tcp/127.0.0.1:{port}\"]")
            }
            l if l.starts_with("connect = [") => {
                format!("connect = [\"{listen1}\", {}", &l["connect = [".len()..])
            }
            l if l.starts_with("listen = \"unixsock") => {
                "listen = \"unixsock-stream/r4.api.sock\"".to_string()
            }
            l => l.to_string(),
        };
        config.push_str(&line);
        config.push('\n');
    }
    std::fs::write(team.config(4), config).unwrap();
    // Before its join, the key is no robot of the team: the node refuses to start (exit 2),
    // naming the key, the genesis and the store, and makes no store.
    let refused = std::process::Command::new(node_support::navchain())
        .args(["node", "--config"])
        .arg(team.config(4))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&key.public().to_hex()) && stderr.contains("nor of the chain in store"),
        "{stderr}"
    );
    assert!(
        !team.store(4).exists(),
        "a store was made for a key of no robot"
    );
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .unwrap();
    let endpoint = team.api_endpoint(0);
    let reply: Result<serde_json::Value, ErrorReply> = runtime.block_on(async {
        let api = ApiClient::connect(&endpoint, "testnet", "r0", Duration::from_secs(10))
            .await
            .unwrap();
        let request = serde_json::json!({"op": "join", "key": key.public().to_hex(), "bond": 50.0});
        api.call_json(ApiOp::Member, &request, Duration::from_secs(5))
            .await
            .unwrap()
    });
    let reply = reply.unwrap_or_else(|e| panic!("join refused: {e:?}"));
    assert!(
        reply["tx"].as_str().is_some_and(|t| t.len() == 64),
        "{reply}"
    );
    // A few blocks on, the join is final everywhere; node 1 stops cleanly and its store is
    // copied for the new robot (a store in use is never copied), then node 1 runs on.
    let height = team.height(0);
    team.wait_height(0, height + 5, Duration::from_secs(30));
    assert!(team.stop(1), "node 1 did not stop cleanly");
    std::fs::copy(team.store(1), team.store(4)).unwrap();
    team.start(1);
    let joined = team.add_slot();
    team.start(joined);
    // It found its id in the chain (64 robots in the genesis: it is r64), and follows.
    let at = team.height(0);
    team.wait_height(joined, at + 2, Duration::from_secs(30));
    let log = std::fs::read_to_string(team.log(joined)).unwrap();
    assert!(log.contains("joined robot=r64"), "{log}");
    assert!(log.contains("started robot=r64"), "{log}");
    // With node 3 stopped, the genesis nodes left hold 250 of the 400 stake, not more than
    // 2/3: blocks are final only with the joined robot's 50.
    assert!(team.stop(3));
    let at = team.height(0);
    team.wait_height(0, at + 3, Duration::from_secs(40));
    team.wait_height(joined, at + 3, Duration::from_secs(20));
    // And without it, they are not: the team stands still (no quorum can form).
    assert!(team.stop(joined));
    std::thread::sleep(Duration::from_millis(500));
    let stalled = team.height(0);
    std::thread::sleep(Duration::from_secs(3));
    assert_eq!(
        team.height(0),
        stalled,
        "blocks final without the joined robot's stake"
    );
    team.stop_all_cleanly();
}
