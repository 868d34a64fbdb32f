//! Interop: `navchain sim --live` serves the Foxglove WebSocket protocol to a Python
//! `websockets` client (tests/python/test_foxglove_live.py): the handshake, serverInfo, the
//! channel advertisements with Foxglove's published schemas, and SceneUpdate messages after a
//! subscribe, while the run goes; the run then ends normally with its outputs.
//!
//! The Python interpreter is found as in sim_mcap.rs (python_support).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod python_support;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use python_support::{python, repo_root, skip_or_fail};

/// 4 robots, 12 loops of 10 ticks at 50 ms a tick: about 6 s of live run.
const SCENARIO: &str = r#"
name = "live-check"
loops = 12
ticks_per_loop = 10

[world]
width = 100.0
height = 100.0
landmarks = 12
walls = 2

[[robot_types]]
name = "rover"
count = 2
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

[output]
plots = false
mcap = false
"#;

#[test]
fn foxglove_websocket_client_sees_the_run() {
    let python = match python() {
        Ok(python) => python,
        Err(looked_at) => {
            skip_or_fail("foxglove_websocket_client_sees_the_run", &looked_at);
            return;
        }
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = dir.path().join("live-check.toml");
    std::fs::write(&scenario, SCENARIO).expect("write scenario");
    let mut sim = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args([
            "sim",
            "--quiet",
            "--live",
            "127.0.0.1:0",
            "--live-tick-ms",
            "50",
        ])
        .arg("--scenario")
        .arg(&scenario)
        .arg("--out")
        .arg(dir.path().join("out"))
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .expect("run navchain sim --live");
    let stderr = sim.stderr.take().unwrap();
    let (url_tx, url_rx) = mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut lines = Vec::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(rest) = line.split("Foxglove WebSocket on ").nth(1) {
                let url = rest
                    .split_whitespace()
                    .next()
                    .unwrap_or_default()
                    .to_string();
                let _ = url_tx.send(url);
            }
            lines.push(line);
        }
        lines
    });
    let url = url_rx
        .recv_timeout(Duration::from_secs(60))
        .expect("navchain sim --live printed no address");
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    let checked = Command::new(&python)
        .arg(repo_root().join("tests/python/test_foxglove_live.py"))
        .args([
            "--url",
            &url,
            "--robots",
            "4",
            "--timeout",
            "30",
            "--schemas",
        ])
        .arg(repo_root().join("tests/foxglove_schemas"))
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&checked.stdout);
    assert!(
        checked.status.success(),
        "test_foxglove_live.py failed ({}):\nstdout: {stdout}\nstderr: {}",
        checked.status,
        String::from_utf8_lossy(&checked.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or_default()).unwrap();
    assert_eq!(summary["ok"], true, "{summary}");
    assert!(
        summary["received"]["/scene/robots"].as_u64().unwrap() >= 1,
        "{summary}"
    );
    assert!(
        summary["received"]["/tf"].as_u64().unwrap() >= 3,
        "{summary}"
    );
    let status = sim.wait().expect("wait for sim");
    let lines = reader.join().unwrap();
    assert!(status.success(), "navchain sim --live failed: {lines:?}");
    assert!(dir.path().join("out/report.json").exists());
}

#[test]
fn live_refuses_an_address_it_cannot_listen_on() {
    let out = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args([
            "sim",
            "--quiet",
            "--live",
            "256.1.1.1:80",
            "--scenario",
            "paper",
        ])
        .output()
        .expect("run navchain sim");
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--live 256.1.1.1:80: cannot listen"),
        "{stderr}"
    );
}
