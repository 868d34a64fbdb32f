//! A node's live Foxglove view against real node processes: node r0 of a 4-node team serves
//! the Foxglove WebSocket protocol (`[foxglove] listen`); tests/python/test_foxglove_live.py
//! plays each robot's software through its robot API, then checks, as Foxglove would, the
//! handshake, the advertisements with Foxglove's published schemas, transforms of every robot
//! at the poses they reported, the landmark estimates, the links, a `block N final` log line
//! and the stakes plot, every payload valid against its schema.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;
mod python_support;

use std::process::Command;
use std::time::{Duration, Instant};

use node_support::{Team, navchain};
use python_support::{output_within, python, repo_root, skip_or_fail};

/// Longest the Python script may run.
const PYTHON_TIMEOUT: Duration = Duration::from_secs(120);

/// The `ws://` address node `node` logged, waiting for it.
fn live_url(team: &Team, node: usize) -> String {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let log = std::fs::read_to_string(team.log(node)).unwrap_or_default();
        if let Some(url) = log.lines().find_map(|l| l.strip_prefix("foxglove listen=")) {
            return url.trim().to_string();
        }
        assert!(
            Instant::now() < deadline,
            "node {node} never logged its Foxglove address: {log}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn foxglove_websocket_client_sees_a_nodes_team() {
    let python = match python() {
        Ok(python) => python,
        Err(looked_at) => {
            skip_or_fail("foxglove_websocket_client_sees_a_nodes_team", &looked_at);
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    let mut config = std::fs::read_to_string(team.config(0)).unwrap();
    config.push_str("\n[foxglove]\nlisten = \"127.0.0.1:0\"\n");
    std::fs::write(team.config(0), config).unwrap();
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 1, Duration::from_secs(60));
    let url = live_url(&team, 0);
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let mut client = Command::new(&python);
    client
        .arg(repo_root().join("tests/python/test_foxglove_live.py"))
        .args(["--url", &url, "--robots", "4", "--timeout", "60"])
        .args(["--team", "testnet", "--schemas"])
        .arg(repo_root().join("tests/foxglove_schemas"));
    for node in 0..4 {
        client.arg("--api").arg(team.api_endpoint(node));
    }
    let output = output_within(&mut client, PYTHON_TIMEOUT, "the Python Foxglove client");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let log = std::fs::read_to_string(team.log(0)).unwrap_or_default();
    assert!(
        output.status.success(),
        "test_foxglove_live.py failed ({}):\nstdout: {stdout}\nstderr: {}\nnode 0 log: {log}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or_default()).unwrap();
    println!("python Foxglove client: {summary}");
    assert_eq!(summary["ok"], true, "{summary}");
    assert!(summary["full_tf"].as_u64().unwrap() >= 3, "{summary}");
    assert!(summary["blocks_logged"].as_u64().unwrap() >= 1, "{summary}");
    team.stop_all_cleanly();
}

#[test]
fn a_foxglove_address_that_cannot_be_listened_on_is_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let team = Team::setup(&dir.path().join("tn"), 4);
    // In the config: refused by the config check, naming file, line and key.
    let mut config = std::fs::read_to_string(team.config(1)).unwrap();
    config.push_str("\n[foxglove]\nlisten = \"no port here\"\n");
    std::fs::write(team.config(1), config).unwrap();
    let out = Command::new(navchain())
        .arg("node")
        .arg("--config")
        .arg(team.config(1))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("foxglove.listen"), "{stderr}");
    assert!(stderr.contains("is not HOST:PORT"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    // On the command line: the bind fails, one line, exit 2.
    let out = Command::new(navchain())
        .arg("node")
        .arg("--config")
        .arg(team.config(0))
        .args(["--live", "256.1.1.1:80"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("foxglove.listen 256.1.1.1:80: cannot listen"),
        "{stderr}"
    );
}
