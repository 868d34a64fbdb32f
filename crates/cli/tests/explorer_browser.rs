//! The web explorer in a real browser: `navchain testnet --scenario` runs a team of real node
//! processes, `navchain explorer --connect` joins its network as a plain Zenoh session, and
//! tests/python/test_explorer_browser.py drives the page in Chromium (Debian's package,
//! scripts/install_chromium.sh) with Playwright (PyPI, scripts/python_env.sh): the page loads,
//! the map shows every robot, the block list advances, and a block's transactions open.
//!
//! Without Python, Playwright or Chromium the test says which is missing and passes, unless
//! `NAVCHAIN_REQUIRE_PYTHON=1` (CI), which makes any of them missing a failure.
//! `NAVCHAIN_EXPLORER_SCREENSHOTS=DIR` keeps the run's screenshots in DIR (docs/VIEWING.md's
//! come from such a run).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod python_support;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use python_support::{python, repo_root, skip_or_fail};

const ROBOTS: usize = 4;

/// 4 robots that see most of a small world and navigate, 60 loops of 10 ticks at 100 ms: about
/// 60 s of live team, longer than the browser needs (the test stops it when done).
const SCENARIO: &str = r#"
name = "explorer-check"
loops = 60
ticks_per_loop = 10

[world]
width = 100.0
height = 100.0
landmarks = 12

[[robot_types]]
name = "rover"
count = 2
range = 60.0
recognition_probability = 0.9
quality = { model = "uniform", min = 0.5, max = 1.0 }
speed = 4.0
stake = 100

[[robot_types]]
name = "drone"
count = 2
range = 70.0
recognition_probability = 0.9
quality = { model = "uniform", min = 0.5, max = 1.0 }
speed = 6.0
stake = 80

[ledger]
block_txs = 8
block_ticks = 5
assist_common_min = 2

[navigation]
tasks_per_loop = 2

[output]
plots = false
mcap = false
"#;

/// Kills the process on drop, so a failing test leaves nothing running.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .arg("-TERM")
            .arg(self.0.id().to_string())
            .status();
        let deadline = Instant::now() + Duration::from_secs(15);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn require() -> bool {
    std::env::var("NAVCHAIN_REQUIRE_PYTHON").as_deref() == Ok("1")
}

/// Passes with a message, or fails when CI requires the browser test.
fn skip(message: &str) {
    assert!(!require(), "NAVCHAIN_REQUIRE_PYTHON=1 but {message}");
    println!("skipping explorer_browser: {message}");
}

fn chromium() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("NAVCHAIN_CHROMIUM") {
        return Some(PathBuf::from(path)).filter(|p| p.is_file());
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|dir| [dir.join("chromium"), dir.join("chromium-browser")])
        .find(|p| p.is_file())
}

/// Waits for `path` to exist and returns its text.
fn wait_file(path: &Path, timeout: Duration) -> String {
    let deadline = Instant::now() + timeout;
    loop {
        if let Ok(text) = std::fs::read_to_string(path)
            && !text.is_empty()
        {
            return text;
        }
        assert!(
            Instant::now() < deadline,
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The first `tcp/...` listen endpoint of a node config.
fn listen_endpoint(config: &str) -> String {
    let line = config
        .lines()
        .find(|l| l.trim_start().starts_with("listen") && l.contains("tcp/"))
        .unwrap_or_else(|| panic!("no tcp listen line in {config}"));
    let start = line.find("tcp/").unwrap();
    let rest = &line[start..];
    rest[..rest.find('"').unwrap()].to_string()
}

#[test]
fn the_explorer_shows_a_live_testnet_in_chromium() {
    let python = match python() {
        Ok(p) => p,
        Err(looked_at) => {
            skip_or_fail("the_explorer_shows_a_live_testnet_in_chromium", &looked_at);
            return;
        }
    };
    let has_playwright = Command::new(&python)
        .args(["-c", "import playwright.sync_api"])
        .status()
        .is_ok_and(|s| s.success());
    if !has_playwright {
        skip(&format!(
            "{} has no playwright (run scripts/python_env.sh)",
            python.display()
        ));
        return;
    }
    let Some(chromium) = chromium() else {
        skip(
            "no chromium on PATH nor at $NAVCHAIN_CHROMIUM (run scripts/install_chromium.sh, or set NAVCHAIN_CHROMIUM to a Chromium)",
        );
        return;
    };

    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("explorer-check.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let out = dir.path().join("live");
    let testnet = Running(
        Command::new(env!("CARGO_BIN_EXE_navchain"))
            .args(["testnet", "--quiet", "--scenario"])
            .arg(&scenario)
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let nodes = out.join("nodes");
    let config = wait_file(&nodes.join("r0.toml"), Duration::from_secs(60));
    let genesis: serde_json::Value = serde_json::from_str(&wait_file(
        &nodes.join("genesis.json"),
        Duration::from_secs(60),
    ))
    .unwrap();
    let team = genesis["team"].as_str().unwrap().to_string();
    let endpoint = listen_endpoint(&config);

    let mut explorer = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args([
            "explorer",
            "--connect",
            &endpoint,
            "--listen",
            "127.0.0.1:0",
        ])
        .args(["--team", &team])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = explorer.stderr.take().unwrap();
    let explorer = Running(explorer);
    let (lines, received) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = lines.send(line);
        }
    });
    let url = loop {
        let line = received
            .recv_timeout(Duration::from_secs(30))
            .expect("navchain explorer printed no address");
        if let Some(rest) = line.strip_prefix("navchain explorer: http://") {
            break format!("http://{}", rest.split(' ').next().unwrap());
        }
    };

    let mut browser = Command::new(&python);
    browser
        .arg(repo_root().join("tests/python/test_explorer_browser.py"))
        .args(["--url", &url, "--robots", &ROBOTS.to_string()])
        .arg("--chromium")
        .arg(&chromium)
        .args(["--timeout", "40"]);
    if let Some(shots) = std::env::var_os("NAVCHAIN_EXPLORER_SCREENSHOTS") {
        browser.arg("--screenshots").arg(shots);
    }
    let output = browser.output().unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap_or("{}"))
        .unwrap_or_else(|_| {
            panic!(
                "browser test printed no summary: {stdout} {}",
                String::from_utf8_lossy(&output.stderr)
            )
        });
    println!("{summary}");
    assert_eq!(summary["ok"], true, "{summary}");
    assert!(output.status.success(), "{summary}");
    let heights = summary["heights"].as_array().unwrap();
    assert!(heights[1].as_u64() > heights[0].as_u64(), "{summary}");
    assert!(
        summary["block"]["transactions"].as_u64().unwrap() > 0,
        "{summary}"
    );
    drop(explorer);
    drop(testnet);
}
