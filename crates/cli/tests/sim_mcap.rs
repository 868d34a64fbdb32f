//! Interop: run.mcap of a short `navchain sim` run opens in the Python `mcap` reader
//! (tests/python/test_mcap.py, PyPI `mcap` only), whose channels, schemas and message counts
//! match the run's report.json, and whose `foxglove.*` messages validate against Foxglove's
//! published JSON schemas (tests/foxglove_schemas, PyPI `jsonschema`).
//!
//! The Python interpreter is `$NAVCHAIN_PYTHON`, else `<repo>/.venv/bin/python` (created by
//! scripts/python_env.sh). Without it the test prints why and passes, unless
//! `NAVCHAIN_REQUIRE_PYTHON=1` (set by CI), which turns a missing venv into a failure.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod python_support;

use std::process::Command;

use python_support::{python, repo_root, run_sim, skip_or_fail};

/// A short run (4 robots, 3 loops of 6 ticks, no plots) so the test stays fast in debug.
const SCENARIO: &str = r#"
name = "mcap-check"
loops = 3
ticks_per_loop = 6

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
mcap = true
"#;

#[test]
fn python_mcap_reader_matches_report() {
    // Proves that the Python mcap reader decodes every channel of run.mcap and finds the
    // message counts, block heights, proposers and transaction totals of report.json.
    let python = match python() {
        Ok(python) => python,
        Err(looked_at) => {
            skip_or_fail("python_mcap_reader_matches_report", &looked_at);
            return;
        }
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = dir.path().join("mcap-check.toml");
    std::fs::write(&scenario, SCENARIO).expect("write scenario");
    let out = dir.path().join("out");
    run_sim(&["--seed", "3"], Some(&scenario), &out);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert!(report["blocks"].as_u64().unwrap() > 0, "no block: {report}");
    assert!(
        !out.join("run.ros2.mcap").exists(),
        "run.ros2.mcap written without output.ros2_mcap"
    );

    let script = repo_root().join("tests/python/test_mcap.py");
    let checked = Command::new(&python)
        .arg(&script)
        .arg("--mcap")
        .arg(out.join("run.mcap"))
        .arg("--report")
        .arg(out.join("report.json"))
        .arg("--schemas")
        .arg(repo_root().join("tests/foxglove_schemas"))
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&checked.stdout);
    let stderr = String::from_utf8_lossy(&checked.stderr);
    assert!(
        checked.status.success(),
        "test_mcap.py failed ({}):\nstdout: {stdout}\nstderr: {stderr}",
        checked.status
    );
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or_default()).unwrap();
    assert_eq!(summary["ok"], true, "{summary}");
    let messages = &summary["messages"];
    assert_eq!(messages["/world"], 1, "{summary}");
    assert_eq!(messages["/robots/poses"], 3 * 6 + 1, "{summary}");
    assert_eq!(messages["/robots/observations"], 4 * 3, "{summary}");
    assert_eq!(messages["/ledger/blocks"], report["blocks"], "{summary}");
    // Shapes once (they follow /tf); no robot is found out in this honest run.
    assert_eq!(messages["/scene/robots"], 1, "{summary}");
    assert_eq!(messages["/tf"], 3 * 6 + 1, "{summary}");
    assert_eq!(
        messages["/log"].as_u64(),
        report["blocks"].as_u64(),
        "{summary}"
    );
    // Every foxglove.* message was checked against its published schema, none skipped.
    let foxglove: u64 = [
        "/scene/world",
        "/scene/robots",
        "/scene/links",
        "/scene/routes",
        "/tf",
        "/log",
    ]
    .iter()
    .map(|topic| messages[*topic].as_u64().unwrap_or(0))
    .sum();
    assert_eq!(summary["validated"].as_u64(), Some(foxglove), "{summary}");

    // The checker is not a rubber stamp: a report that disagrees with the file fails it.
    let mut wrong = report.clone();
    wrong["blocks"] = serde_json::json!(report["blocks"].as_u64().unwrap() + 1);
    let wrong_path = dir.path().join("wrong.json");
    std::fs::write(&wrong_path, wrong.to_string()).unwrap();
    let refused = Command::new(&python)
        .arg(&script)
        .arg("--mcap")
        .arg(out.join("run.mcap"))
        .arg("--report")
        .arg(&wrong_path)
        .output()
        .expect("run python");
    assert!(!refused.status.success(), "a wrong block count passed");
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("/ledger/blocks"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
}

#[test]
fn foxglove_scene_marks_liars_and_routes() {
    // Proves, on the built-in byzantine scenario (a liar, an equivocator, navigation tasks),
    // that the foxglove.* messages validate against Foxglove's schemas, routes are drawn,
    // and the robots the ledger found out (contradicted claim or evidence) are marked from
    // that moment on and not before.
    let python = match python() {
        Ok(python) => python,
        Err(looked_at) => {
            skip_or_fail("foxglove_scene_marks_liars_and_routes", &looked_at);
            return;
        }
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    run_sim(&["--scenario", "byzantine"], None, &out);
    let checked = Command::new(&python)
        .arg(repo_root().join("tests/python/test_mcap.py"))
        .arg("--mcap")
        .arg(out.join("run.mcap"))
        .arg("--report")
        .arg(out.join("report.json"))
        .arg("--schemas")
        .arg(repo_root().join("tests/foxglove_schemas"))
        .arg("--expect-found-out")
        .output()
        .expect("run python");
    let stdout = String::from_utf8_lossy(&checked.stdout);
    assert!(
        checked.status.success(),
        "test_mcap.py failed ({}):\nstdout: {stdout}\nstderr: {}",
        checked.status,
        String::from_utf8_lossy(&checked.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or_default()).unwrap();
    let found_out = summary["foxglove"]["found_out"].as_array().unwrap();
    assert!(!found_out.is_empty(), "{summary}");
    // Only the scenario's liar (5) and equivocator (6) can be found out.
    for robot in found_out {
        let robot = robot.as_u64().unwrap();
        assert!(
            robot == 5 || robot == 6,
            "robot {robot} found out: {summary}"
        );
    }
}

#[test]
fn ros2_decoders_read_run_ros2_mcap() {
    // Proves that run.ros2.mcap is a ROS 2 recording: Foxglove's ROS 2 decoder
    // (mcap-ros2-support) and rosbags decode every message, each schema hashes to the ROS 2 type
    // it names, and the counts match report.json (tests/python/test_mcap_ros2.py).
    let python = match python() {
        Ok(python) => python,
        Err(looked_at) => {
            skip_or_fail("ros2_decoders_read_run_ros2_mcap", &looked_at);
            return;
        }
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = dir.path().join("mcap-ros2-check.toml");
    let text = SCENARIO.replace("mcap = true", "mcap = false\nros2_mcap = true");
    std::fs::write(&scenario, text).expect("write scenario");
    let out = dir.path().join("out");
    run_sim(&["--seed", "3"], Some(&scenario), &out);
    assert!(
        !out.join("run.mcap").exists(),
        "run.mcap written with mcap = false"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let script = repo_root().join("tests/python/test_mcap_ros2.py");
    let check = |report_path: &std::path::Path| {
        Command::new(&python)
            .arg(&script)
            .arg("--mcap")
            .arg(out.join("run.ros2.mcap"))
            .arg("--report")
            .arg(report_path)
            .arg("--msgs")
            .arg(repo_root().join("ros2/navchain_msgs"))
            .output()
            .expect("run python")
    };
    let checked = check(&out.join("report.json"));
    let stdout = String::from_utf8_lossy(&checked.stdout);
    let stderr = String::from_utf8_lossy(&checked.stderr);
    assert!(
        checked.status.success(),
        "test_mcap_ros2.py failed ({}):\nstdout: {stdout}\nstderr: {stderr}",
        checked.status
    );
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or_default()).unwrap();
    assert_eq!(summary["ok"], true, "{summary}");
    let messages = &summary["messages"];
    assert_eq!(messages["/world"], 1, "{summary}");
    assert_eq!(messages["/robots/poses"], 3 * 6 + 1, "{summary}");
    assert_eq!(messages["/robots/observations"], 4 * 3, "{summary}");
    assert_eq!(messages["/ledger/blocks"], report["blocks"], "{summary}");
    // The schemas hash to Jazzy's published hashes of the standard types.
    let hashes = &summary["type_hashes"];
    assert_eq!(
        hashes["visualization_msgs/msg/MarkerArray"],
        "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
        "{summary}"
    );
    assert_eq!(
        hashes["std_msgs/msg/String"],
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
        "{summary}"
    );

    // Not a rubber stamp: a report that disagrees with the file fails the check.
    let mut wrong = report.clone();
    wrong["loops"] = serde_json::json!(report["loops"].as_u64().unwrap() + 1);
    let wrong_path = dir.path().join("wrong.json");
    std::fs::write(&wrong_path, wrong.to_string()).unwrap();
    let refused = check(&wrong_path);
    assert!(!refused.status.success(), "a wrong loop count passed");
}
