//! Bad scenario input makes `navchain sim` exit 2 with one line naming the file, key and problem.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::process::Command;

fn sim(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .arg("sim")
        .args(args)
        .output()
        .expect("run navchain");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    (out.status.code().unwrap_or(-1), stderr)
}

fn paper_with(replace: &str, with: &str) -> String {
    let text = include_str!("../../../scenarios/paper.toml");
    assert!(text.contains(replace), "paper.toml has no `{replace}`");
    text.replacen(replace, with, 1)
}

fn write_scenario(dir: &tempfile::TempDir, text: &str) -> String {
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).expect("write scenario");
    path.display().to_string()
}

fn assert_one_line(stderr: &str) {
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "not one line: {stderr}"
    );
    assert!(stderr.starts_with("navchain: "), "{stderr}");
}

// An unknown field in a table exits 2 and names the file, the dotted key and the line.
#[test]
fn unknown_field_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = write_scenario(&dir, &paper_with("[world]\n", "[world]\nwidht = 200.0\n"));
    let (code, stderr) = sim(&[
        "--scenario",
        &file,
        "--quiet",
        "--out",
        dir.path().to_str().expect("utf8"),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("bad.toml"), "{stderr}");
    assert!(stderr.contains("world.widht"), "{stderr}");
    assert!(stderr.contains("unknown field"), "{stderr}");
    assert!(stderr.contains("line "), "{stderr}");
}

// A value out of range exits 2 and names the key with what is allowed.
#[test]
fn bad_value_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = write_scenario(
        &dir,
        &paper_with(
            "recognition_probability = 0.9",
            "recognition_probability = 1.7",
        ),
    );
    let (code, stderr) = sim(&["--scenario", &file, "--quiet"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(
        stderr.contains("robot_types[0].recognition_probability"),
        "{stderr}"
    );
    assert!(stderr.contains("[0, 1]"), "{stderr}");
}

// A value of the wrong type exits 2 and names the key.
#[test]
fn wrong_type_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = write_scenario(&dir, &paper_with("loops = 10", "loops = \"ten\""));
    let (code, stderr) = sim(&["--scenario", &file, "--quiet"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("`loops`"), "{stderr}");
}

// A missing scenario file exits 2 and names the file.
#[test]
fn missing_file_exits_2() {
    let (code, stderr) = sim(&["--scenario", "/nonexistent/dir/s.toml", "--quiet"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("/nonexistent/dir/s.toml"), "{stderr}");
}

// An unknown built-in name exits 2 and lists the built-ins.
#[test]
fn unknown_builtin_exits_2() {
    let (code, stderr) = sim(&["--scenario", "papr", "--quiet"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(
        stderr.contains("papr") && stderr.contains("paper"),
        "{stderr}"
    );
}

// A scenario whose world file is missing exits 2 and names the world file.
#[test]
fn missing_world_file_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = write_scenario(
        &dir,
        &paper_with("# file = \"world.json\"", "file = \"no-such-world.json\""),
    );
    let (code, stderr) = sim(&["--scenario", &file, "--quiet"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("no-such-world.json"), "{stderr}");
}

// A mistyped flag or a bad flag value is a usage error: exit 2, one line, with the flag named
// and a pointer to --help (clap's own multi-line usage block is not printed).
#[test]
fn usage_errors_are_one_line() {
    let (code, stderr) = sim(&["--seeed", "3"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("--seeed"), "{stderr}");
    assert!(stderr.contains("--help"), "{stderr}");
    let (code, stderr) = sim(&["--seed", "many"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("many"), "{stderr}");
}

// Values that overflowed, ran for hours or failed deep in the ledger with no file or key named
// are refused up front: exit 2, one line, the file and the key (issue 15).
#[test]
fn absurd_values_are_refused_with_their_key() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases = [
        (
            "count = 4\n",
            "count = 4294967295\n",
            "robot_types[0].count",
        ),
        (
            "stake = 100 ",
            "stake = 18446744073709551615 ",
            "robot_types[0].stake",
        ),
        (
            "committee = 100 ",
            "committee = 4000000000 ",
            "ledger.committee",
        ),
        (
            "alpha_window = 50 ",
            "alpha_window = 4000000000 ",
            "ledger.alpha_window",
        ),
    ];
    for (replace, with, key) in cases {
        let file = write_scenario(&dir, &paper_with(replace, with));
        let (code, stderr) = sim(&["--scenario", &file, "--quiet", "--out", "/nonexistent/x"]);
        assert_eq!(code, 2, "{key}: {stderr}");
        assert_one_line(&stderr);
        assert!(
            stderr.contains("bad.toml") && stderr.contains(key),
            "{stderr}"
        );
    }
    let liar = include_str!("../../../scenarios/byzantine.toml").replacen(
        "fake_landmarks = 3",
        "fake_landmarks = 4294967295",
        1,
    );
    let file = write_scenario(&dir, &liar);
    let (code, stderr) = sim(&["--scenario", &file, "--quiet"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("byzantine[0].fake_landmarks"), "{stderr}");
}

// --out naming a file is refused before the run, not after it (issue 15).
#[test]
fn out_that_is_a_file_is_refused_first() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("taken");
    std::fs::write(&file, "x").expect("write");
    let (code, stderr) = sim(&["--quiet", "--out", file.to_str().expect("utf8")]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(
        stderr.contains("--out") && stderr.contains("taken"),
        "{stderr}"
    );
    // Before the fix the run went on and only writing failed, with exit 1.
    assert_eq!(std::fs::read_to_string(&file).expect("read"), "x");
}

// A missing required flag is named in the one line (issue 15), and a flag that only means
// something with another is refused rather than ignored.
#[test]
fn missing_and_conflicting_flags_are_named() {
    let out = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .arg("node")
        .output()
        .expect("run navchain");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("--config"), "{stderr}");
    let out = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args(["inspect", "--chain", "c.jsonl", "--genesis", "g.json"])
        .output()
        .expect("run navchain");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("--store"), "{stderr}");
}

// Issue 15, items 4 and 5: `check --threads 100000` panicked on thread spawn; a 1.2 MB world of
// 100,000 robots made `score` ask for 160 GB and `plan` and `score --format table` run for
// minutes. Each is refused at once with one line naming the bound.
#[test]
fn work_bounds_are_refused_with_one_line() {
    let navchain = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_navchain"))
            .args(args)
            .output()
            .expect("run navchain");
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        (out.status.code().unwrap_or(-1), stderr)
    };
    let (code, stderr) = navchain(&["check", "--seeds", "1", "--threads", "100000"]);
    assert_eq!(code, 2, "{stderr}");
    assert_one_line(&stderr);
    assert!(stderr.contains("--threads"), "{stderr}");

    let dir = tempfile::tempdir().expect("tempdir");
    let world = dir.path().join("crowd.json");
    let robots: Vec<String> = (0..100_000).map(|i| format!("[{}, 0]", i % 100)).collect();
    std::fs::write(
        &world,
        format!(
            r#"{{"robots": [{}], "landmarks": [[0, 0]]}}"#,
            robots.join(",")
        ),
    )
    .expect("write world");
    let world = world.to_str().expect("utf8");
    for args in [
        vec!["score", "--world", world],
        vec!["score", "--world", world, "--format", "table"],
        vec![
            "plan",
            "--world",
            world,
            "--from",
            "0",
            "--to",
            "0",
            "--planner",
            "bfs",
        ],
    ] {
        let (code, stderr) = navchain(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert_one_line(&stderr);
        assert!(
            stderr.contains("crowd.json") && stderr.contains("100000 robots"),
            "{args:?}: {stderr}"
        );
    }
}

// `navchain ... | head`: when the reader of stdout goes away the command stops quietly with
// exit 0, as Unix tools do, instead of "internal error" (Rust ignores SIGPIPE, so a print
// panics). The output here is about 1 MB, far past a pipe's buffer.
#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    let dir = tempfile::tempdir().expect("tempdir");
    let world = dir.path().join("w.json");
    let robots: Vec<String> = (0..300).map(|i| format!("[{i}, 0]")).collect();
    std::fs::write(
        &world,
        format!(
            r#"{{"robots": [{}], "landmarks": [[150, 0]], "range": 1000}}"#,
            robots.join(",")
        ),
    )
    .expect("write world");
    // score writes its document itself; sim --list prints with println!.
    for args in [
        vec!["score", "--world", world.to_str().expect("utf8")],
        vec!["sim", "--list"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_navchain"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("run navchain");
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("wait");
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(0), "{args:?}: {stderr}");
        assert!(stderr.is_empty(), "{args:?}: {stderr}");
    }
}
