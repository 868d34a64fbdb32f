//! The ROS 2 face against real node processes: tests/python/test_ros2.py (eclipse-zenoh and
//! rosbags only, no ROS install) plays rmw_zenoh's router and a ROS 2 node on its own, discovers
//! node r0's topics and service from their liveliness tokens, checks every key expression and
//! type hash against rosbags' type store, decodes the outputs, publishes an Observation and an
//! Outcome and calls the plan service as rmw_zenoh does, sees both final, and sees a bad CDR
//! payload, a wrong type hash, a missing attachment and refused requests counted with nothing
//! signed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;
mod python_support;

use std::process::Command;
use std::time::Duration;

use node_support::Team;
use python_support::{output_within, python, repo_root, skip_or_fail};

/// Longest the Python script may run.
const PYTHON_TIMEOUT: Duration = Duration::from_secs(150);

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn a_ros2_node_over_rmw_zenohs_conventions_drives_a_navchain_node() {
    // Proves the ROS 2 face end to end over real processes; the script checks each step and
    // exits 0 only if all hold.
    let python = match python() {
        Ok(python) => python,
        Err(looked_at) => {
            skip_or_fail("ros2", &looked_at);
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let mut team = Team::setup(&dir.path().join("tn"), 4);
    let router = format!("tcp/127.0.0.1:{}", free_port());
    let mut config = std::fs::read_to_string(team.config(0)).unwrap();
    config.push_str(&format!(
        "\n[ros2]\nenabled = true\ndomain_id = 7\nnamespace = \"/r0\"\nconnect = [\"{router}\"]\n"
    ));
    std::fs::write(team.config(0), config).unwrap();
    for node in 0..4 {
        team.start(node);
    }
    team.wait_height(0, 1, Duration::from_secs(60));
    let output = output_within(
        Command::new(&python)
            .arg(repo_root().join("tests/python/test_ros2.py"))
            .args(["--router", &router, "--domain", "7", "--namespace", "/r0"])
            .args(["--robot", "r0", "--msgs"])
            .arg(repo_root().join("ros2/navchain_msgs")),
        PYTHON_TIMEOUT,
        "the Python ROS 2 client",
    );
    let status = output.status;
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let log = std::fs::read_to_string(team.log(0)).unwrap_or_default();
    assert!(
        status.success(),
        "python ROS 2 client failed ({status}): {stdout} {stderr}\nnode 0 log: {log}"
    );
    let summary: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    println!("python ROS 2 client: {summary}");
    assert_eq!(summary["ok"], true, "{summary}");
    // The node's own log counts the same refusals (a `ros2` line with each telemetry sample).
    let counted = ["refused_type=1 ", "refused_cdr=1 ", "refused_attachment=1 "];
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    loop {
        let log = std::fs::read_to_string(team.log(0)).unwrap_or_default();
        let last = log.lines().rev().find(|l| l.starts_with("ros2 "));
        if last.is_some_and(|l| counted.iter().all(|c| l.contains(c))) {
            break;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "node 0 never logged {counted:?}: {last:?}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let clean = team.stop_all();
    assert!(
        clean.iter().all(|c| *c),
        "a node did not stop cleanly: {clean:?}"
    );
}
