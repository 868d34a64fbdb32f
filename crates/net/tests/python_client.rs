//! Interop: the Python client tests/python/test_telemetry.py, which uses only eclipse-zenoh from
//! PyPI and docs/NETWORK.md, decodes telemetry that this crate publishes.
//!
//! The Python interpreter is `$NAVCHAIN_PYTHON`, else `<repo>/.venv/bin/python` (created by
//! scripts/python_env.sh). Without it the test prints why and passes, unless
//! `NAVCHAIN_REQUIRE_PYTHON=1` (set by CI), which turns a missing venv into a failure.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use common::*;
use navchain_net::{LandmarkSeen, Position, TELEMETRY_SCHEMA_VERSION, Telemetry, Transport};

/// Longest the Python client may run, including its own Zenoh start-up.
const PYTHON_TIMEOUT: Duration = Duration::from_secs(90);

fn repo_root() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    root.canonicalize().unwrap_or(root)
}

/// The interpreter to use, or the path where it was looked for.
fn python() -> Result<PathBuf, PathBuf> {
    let candidate = std::env::var_os("NAVCHAIN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"));
    if candidate.exists() {
        Ok(candidate)
    } else {
        Err(candidate)
    }
}

fn telemetry_of(robot: &str, tick: u64) -> Telemetry {
    Telemetry {
        schema: TELEMETRY_SCHEMA_VERSION,
        team: TEAM.to_string(),
        robot: robot.to_string(),
        public_key: "c3".repeat(32),
        // r1 does not know where it is: the client must accept `null`.
        position: (robot == "r0").then_some(Position {
            x_m: 3.5,
            y_m: -1.0,
        }),
        landmarks: vec![LandmarkSeen {
            id: 9,
            quality: 0.8,
        }],
        finalized_height: tick,
        stake: 50.0,
        navigability: 0.125,
        timestamp_ms: 1_765_612_800_000 + tick,
        assist: Default::default(),
    }
}

/// Without an interpreter: print why and pass, or fail when CI requires Python.
fn skip_or_fail(looked_at: &std::path::Path) {
    let message = format!(
        "no Python interpreter at {} (run scripts/python_env.sh, or set NAVCHAIN_PYTHON)",
        looked_at.display()
    );
    assert!(
        std::env::var("NAVCHAIN_REQUIRE_PYTHON").as_deref() != Ok("1"),
        "NAVCHAIN_REQUIRE_PYTHON=1 but {message}"
    );
    println!("skipping python_client_decodes_rust_telemetry: {message}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn python_client_decodes_rust_telemetry() {
    // Proves that a Python eclipse-zenoh client, connecting to one robot's endpoint, receives
    // and validates the telemetry of that robot and of a robot behind it.
    let python = match python() {
        Ok(python) => python,
        Err(looked_at) => {
            skip_or_fail(&looked_at);
            return;
        }
    };
    let port_r0 = free_port();
    let r0 = Arc::new(
        Transport::open(loopback_config("r0", port_r0, &[]))
            .await
            .unwrap(),
    );
    let r1 = Arc::new(
        Transport::open(loopback_config("r1", free_port(), &[port_r0]))
            .await
            .unwrap(),
    );
    let publishers = [Arc::clone(&r0), Arc::clone(&r1)];
    let publishing = tokio::spawn(async move {
        for tick in 0u64.. {
            for transport in &publishers {
                let sample = telemetry_of(transport.robot(), tick);
                transport.publish_telemetry(&sample).await.unwrap();
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    });

    let script = repo_root().join("tests/python/test_telemetry.py");
    let child = tokio::process::Command::new(&python)
        .arg(&script)
        .args(["--connect", &endpoint(port_r0)])
        .args(["--team", TEAM, "--robots", "r0,r1", "--timeout", "60"])
        .kill_on_drop(true)
        .output();
    let output = tokio::time::timeout(PYTHON_TIMEOUT, child)
        .await
        .expect("python client timed out")
        .expect("python client did not start");
    publishing.abort();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "python client failed ({}):\nstdout: {stdout}\nstderr: {stderr}",
        output.status
    );
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or_default()).unwrap();
    assert_eq!(summary["ok"], true, "{summary}");
    assert_eq!(
        summary["robots"],
        serde_json::json!(["r0", "r1"]),
        "{summary}"
    );
    assert!(r0.stats().published > 0 && r1.stats().published > 0);
    println!("python client summary: {summary}");
}
