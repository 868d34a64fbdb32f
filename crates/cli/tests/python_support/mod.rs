//! Shared by the tests that run a Python client from tests/python: where the interpreter is,
//! and what to do without one.
//!
//! The interpreter is `$NAVCHAIN_PYTHON`, else `<repo>/.venv/bin/python` (created by
//! scripts/python_env.sh). Without it a test prints why and passes, unless
//! `NAVCHAIN_REQUIRE_PYTHON=1` (set by CI), which turns a missing venv into a failure.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};

pub fn repo_root() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    root.canonicalize().unwrap_or(root)
}

/// The interpreter to use, or the path where it was looked for.
pub fn python() -> Result<PathBuf, PathBuf> {
    let candidate = std::env::var_os("NAVCHAIN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"));
    if candidate.exists() {
        Ok(candidate)
    } else {
        Err(candidate)
    }
}

/// Without an interpreter: print why and pass, or fail when CI requires Python.
pub fn skip_or_fail(test: &str, looked_at: &Path) {
    let message = format!(
        "no Python interpreter at {} (run scripts/python_env.sh, or set NAVCHAIN_PYTHON)",
        looked_at.display()
    );
    assert!(
        std::env::var("NAVCHAIN_REQUIRE_PYTHON").as_deref() != Ok("1"),
        "NAVCHAIN_REQUIRE_PYTHON=1 but {message}"
    );
    println!("skipping {test}: {message}");
}

/// Runs a Python client to its end with its output piped; kills it and panics naming `what`
/// when it takes longer than `timeout`.
pub fn output_within(
    command: &mut std::process::Command,
    timeout: std::time::Duration,
    what: &str,
) -> std::process::Output {
    let mut child = command
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + timeout;
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("{what} did not finish within {timeout:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    child.wait_with_output().unwrap()
}

/// Runs `navchain sim --quiet ARGS [--scenario FILE] --out OUT`; panics with its stderr unless
/// it succeeds.
pub fn run_sim(args: &[&str], scenario: Option<&Path>, out: &Path) {
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_navchain"));
    command.args(["sim", "--quiet"]).args(args);
    if let Some(scenario) = scenario {
        command.arg("--scenario").arg(scenario);
    }
    let sim = command
        .arg("--out")
        .arg(out)
        .output()
        .expect("run navchain sim");
    assert!(
        sim.status.success(),
        "navchain sim failed: {}",
        String::from_utf8_lossy(&sim.stderr)
    );
}
