//! The robot API against real node processes: tests/python/test_robot_api.py (eclipse-zenoh
//! only, written from docs/ROBOT_API.md) drives two robots of a four-node loopback team through
//! their own nodes (observe, the Assist agreement, plan, outcome, bad requests) and plays a
//! hostile client on the team network that must get nothing signed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;
mod python_support;

use std::process::Command;
use std::time::Duration;

use node_support::Team;
use python_support::{output_within, python, repo_root, skip_or_fail};

/// Longest the Python client may run.
const PYTHON_TIMEOUT: Duration = Duration::from_secs(150);

#[test]
fn a_python_robot_drives_its_node_and_a_hostile_client_gets_nothing_signed() {
    // Proves the robot API end to end over real processes: what a robot reports is signed and
    // final, Assists are agreed by the two nodes, routes come from the finalized state, bad
    // requests are refused by field with nothing signed, and the team network cannot reach
    // the API. The Python script checks each step and exits 0 only if all hold.
    let python = match python() {
        Ok(python) => python,
        Err(looked_at) => {
            skip_or_fail("robot_api", &looked_at);
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 1, Duration::from_secs(60));
    let output = output_within(
        Command::new(&python)
            .arg(repo_root().join("tests/python/test_robot_api.py"))
            .args(["--team", "testnet", "--api0"])
            .arg(team.api_endpoint(0))
            .arg("--api1")
            .arg(team.api_endpoint(1))
            .arg("--team-endpoint")
            .arg(team.team_endpoint(0)),
        PYTHON_TIMEOUT,
        "the Python robot client",
    );
    let status = output.status;
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        status.success(),
        "python robot client failed ({status}): {stdout} {stderr}\nnode 0 log: {}",
        std::fs::read_to_string(team.log(0)).unwrap_or_default()
    );
    let summary: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    println!("python robot client: {summary}");
    assert_eq!(summary["ok"], true, "{summary}");
    assert_eq!(summary["hostile_answers"], 0, "{summary}");
    let clean = team.stop_all();
    assert!(
        clean.iter().all(|c| *c),
        "a node did not stop cleanly: {clean:?}"
    );
}
