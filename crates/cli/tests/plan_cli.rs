//! `navchain plan` end to end: routes, no route, robust output, and every bad input exiting 2
//! with one line.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;
use std::process::{Command, Output};

fn navchain(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args(args)
        .output()
        .unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// Robots on a line, 40 apart; landmarks between each pair (range 50 joins neighbours only),
/// and an isolated landmark far away that nobody sees.
const LINE_WORLD: &str = r#"{
  "robots": [[0, 0], [40, 0], [80, 0], [120, 0]],
  "landmarks": [[20, 0], [60, 0], [100, 0], [160, 0], [500, 500]],
  "walls": []
}"#;

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn one_line_error(out: &Output) -> String {
    assert_eq!(
        out.status.code(),
        Some(2),
        "stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err:?}");
    assert!(err.starts_with("navchain: "), "{err}");
    err
}

// Every planner finds the only route along the line, as robots and hop landmarks.
#[test]
fn plans_along_a_line() {
    let dir = tempfile::tempdir().unwrap();
    let world = write(dir.path(), "line.json", LINE_WORLD);
    for planner in ["bfs", "rsc", "pos"] {
        let out = navchain(&[
            "plan",
            "--world",
            &world,
            "--from",
            "0",
            "--to",
            "3",
            "--planner",
            planner,
        ]);
        let v = json(&out);
        assert_eq!(v["found"], true, "{planner}");
        assert_eq!(v["robots"], serde_json::json!([0, 1, 2, 3]), "{planner}");
        assert_eq!(v["landmarks"], serde_json::json!([0, 1, 2, 3]), "{planner}");
        assert!(v.get("hop_landmarks").is_none());
    }
}

// A start that sees the goal gives robots = [start], landmarks = [goal].
#[test]
fn start_sees_goal() {
    let dir = tempfile::tempdir().unwrap();
    let world = write(dir.path(), "line.json", LINE_WORLD);
    let v = json(&navchain(&[
        "plan",
        "--world",
        &world,
        "--from",
        "1",
        "--to",
        "1",
        "--planner",
        "pos",
    ]));
    assert_eq!(
        v,
        serde_json::json!({"found": true, "robots": [1], "landmarks": [1]})
    );
}

// No robot sees the goal: found=false, exit 0.
#[test]
fn no_route_is_not_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let world = write(dir.path(), "line.json", LINE_WORLD);
    let v = json(&navchain(&[
        "plan",
        "--world",
        &world,
        "--from",
        "0",
        "--to",
        "4",
        "--planner",
        "bfs",
    ]));
    assert_eq!(
        v,
        serde_json::json!({"found": false, "robots": [], "landmarks": []})
    );
}

// --robust lists every common landmark of each hop; pos uses the stakes in the file to route
// around a robot with almost no stake; the table format names the hops.
#[test]
fn robust_pos_and_table() {
    let dir = tempfile::tempdir().unwrap();
    // Robot 0 reaches robot 3 (which sees the goal, landmark 4) through robot 1 or robot 2.
    // Robots 0 and 2 share two landmarks (1 and 5).
    let world = write(
        dir.path(),
        "diamond.json",
        r#"{"robots": [[0,0],[1,0],[2,0],[3,0]], "landmarks": [[0,0],[0,0],[0,0],[0,0],[0,0],[0,0]],
            "stakes": [1, 0.001, 1, 1],
            "recognitions": [[[0,1],[1,1],[5,1]], [[0,1],[2,1]], [[1,1],[3,1],[5,1]], [[2,1],[3,1],[4,1]]]}"#,
    );
    let args = |planner: &'static str, extra: &'static [&'static str]| {
        let mut a = vec![
            "plan",
            "--world",
            world.as_str(),
            "--from",
            "0",
            "--to",
            "4",
            "--planner",
            planner,
        ];
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |a: Vec<String>| navchain(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let bfs = json(&run(args("bfs", &[])));
    assert_eq!(bfs["robots"], serde_json::json!([0, 1, 3]));
    let pos = json(&run(args("pos", &["--robust"])));
    assert_eq!(pos["robots"], serde_json::json!([0, 2, 3]));
    assert_eq!(pos["hop_landmarks"], serde_json::json!([[1, 5], [3], [4]]));
    let table = run(args("pos", &["--format", "table"]));
    assert!(table.status.success());
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("hops 2") && text.contains("r2"), "{text}");
}

// Bad input of every kind exits 2 with one line that names what is wrong.
#[test]
fn bad_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let world = write(dir.path(), "line.json", LINE_WORLD);
    let broken = write(
        dir.path(),
        "broken.json",
        "{\"robots\": [[0, 0]], \"landmarks\": [[1, 2]",
    );
    let missing = dir.path().join("missing.json").display().to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "--world",
                &missing,
                "--from",
                "0",
                "--to",
                "0",
                "--planner",
                "bfs",
            ],
            "missing.json",
        ),
        (
            vec![
                "--world",
                &broken,
                "--from",
                "0",
                "--to",
                "0",
                "--planner",
                "bfs",
            ],
            "broken.json",
        ),
        (
            vec![
                "--world",
                &world,
                "--from",
                "9",
                "--to",
                "0",
                "--planner",
                "bfs",
            ],
            "--from 9",
        ),
        (
            vec![
                "--world",
                &world,
                "--from",
                "0",
                "--to",
                "5",
                "--planner",
                "bfs",
            ],
            "--to 5",
        ),
        (
            vec![
                "--world",
                &world,
                "--from",
                "-1",
                "--to",
                "0",
                "--planner",
                "bfs",
            ],
            "--from -1",
        ),
        (
            vec![
                "--world",
                &world,
                "--from",
                "0",
                "--to",
                "x",
                "--planner",
                "bfs",
            ],
            "--to x",
        ),
        (
            vec![
                "--world",
                &world,
                "--from",
                "0",
                "--to",
                "0",
                "--planner",
                "dfs",
            ],
            "dfs",
        ),
        (
            vec!["--world", &world, "--from", "0", "--to", "0"],
            "--planner",
        ),
        (
            vec!["--from", "0", "--to", "0", "--planner", "bfs"],
            "--world",
        ),
        (
            vec![
                "--world",
                &world,
                "--from",
                "0",
                "--to",
                "0",
                "--planner",
                "bfs",
                "--format",
                "xml",
            ],
            "xml",
        ),
        (
            vec![
                "--world",
                &world,
                "--from",
                "0",
                "--to",
                "0",
                "--planner",
                "rsc",
                "--rounds",
                "0",
            ],
            "Nr",
        ),
    ];
    for (args, needle) in cases {
        let mut full = vec!["plan"];
        full.extend(args);
        let err = one_line_error(&navchain(&full));
        assert!(err.contains(needle), "{err:?} should name {needle:?}");
    }
}

// `navchain experiment` refuses a seed count out of range and an unknown experiment with exit 2
// and one line, before running anything.
#[test]
fn experiment_bad_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().display().to_string();
    for (args, needle) in [
        (
            vec!["experiment", "liars", "--seeds", "0", "--out", &out],
            "--seeds 0",
        ),
        (
            vec!["experiment", "liars", "--seeds", "10001", "--out", &out],
            "--seeds 10001",
        ),
        (vec!["experiment", "honesty", "--out", &out], "honesty"),
    ] {
        let err = one_line_error(&navchain(&args));
        assert!(err.contains(needle), "{err:?} should name {needle:?}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

// `navchain experiment attacks` with one seed runs every attack on the real ledger and writes
// attacks.json with the fields docs/RESULTS.md reads (each a number in its range), attacks.md
// and the plot. It checks the command works, not the figures' targets.
#[test]
fn experiment_attacks_writes_its_figures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("attacks");
    let run = navchain(&[
        "experiment",
        "attacks",
        "--seeds",
        "1",
        "--quiet",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(out.join("attacks.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["seeds"], 1);
    for (section, field) in [
        ("slander", "honest_stake_loss_max_fraction"),
        ("farming", "colluders_net_gain_fraction"),
        ("farming", "colluders_farming_gain_fraction"),
        ("sybil", "sybil_power_fraction_max"),
        ("liars", "pos_vs_honest"),
        ("liars", "pos_vs_honest_last_third"),
        ("liars", "liar_stake_share_block_30"),
    ] {
        let x = v[section][field]
            .as_f64()
            .unwrap_or_else(|| panic!("{section}.{field} in {text}"));
        assert!((-1.0..=2.0).contains(&x), "{section}.{field} = {x}");
    }
    // The slander run really sent reports, and they were bounded.
    assert!(v["slander"]["reports_sent_mean"].as_f64().unwrap() > 0.0);
    assert!(
        v["slander"]["honest_stake_loss_max_fraction"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    for file in ["attacks.md", "attacks_stake.svg", "attacks_stake.png"] {
        assert!(out.join(file).is_file(), "{file}");
    }
}
