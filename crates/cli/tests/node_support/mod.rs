//! Shared helpers of the node process tests: set up a loopback team with `navchain testnet
//! --setup-only`, start and stop real `navchain node` processes, read what they reported.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use navchain_node::log::FinalizedLine;
use navchain_node::testnet::{NodeProcess, Reports, spawn_node};

pub fn navchain() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_navchain"))
}

/// A finished `navchain testnet` run: its stdout, its output directory and `testnet.json`.
pub struct TestnetRun {
    pub stdout: String,
    pub out: PathBuf,
    pub report: serde_json::Value,
}

/// Runs `navchain testnet <args> --out <dir>/tn`, asserts that it succeeded, and reads its
/// report.
pub fn run_testnet(dir: &Path, args: &[&str]) -> TestnetRun {
    let out = dir.join("tn");
    let output = Command::new(navchain())
        .arg("testnet")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout).to_string();
    assert!(
        output.status.success(),
        "testnet failed: {stdout} {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report =
        serde_json::from_str(&std::fs::read_to_string(out.join("testnet.json")).unwrap()).unwrap();
    TestnetRun {
        stdout,
        out,
        report,
    }
}

/// A team of `nodes` set up in `dir` (keys, genesis, configs on free loopback ports).
pub struct Team {
    pub dir: PathBuf,
    pub nodes: usize,
    pub reports: Reports,
    pub processes: Vec<Option<NodeProcess>>,
}

impl Team {
    pub fn setup(dir: &Path, nodes: usize) -> Team {
        Team::setup_with(dir, nodes, &[])
    }

    /// [`Team::setup`] with more `navchain testnet --setup-only` flags.
    pub fn setup_with(dir: &Path, nodes: usize, flags: &[&str]) -> Team {
        let status = Command::new(navchain())
            .args(["testnet", "--setup-only", "--nodes", &nodes.to_string()])
            .args(flags)
            .arg("--out")
            .arg(dir)
            .status()
            .unwrap();
        assert!(status.success(), "testnet --setup-only failed");
        Team {
            dir: dir.to_path_buf(),
            nodes,
            reports: Arc::new(Mutex::new(vec![BTreeMap::new(); nodes])),
            processes: (0..nodes).map(|_| None).collect(),
        }
    }

    pub fn config(&self, node: usize) -> PathBuf {
        self.dir.join(format!("r{node}.toml"))
    }

    pub fn store(&self, node: usize) -> PathBuf {
        self.dir.join(format!("r{node}.redb"))
    }

    /// The `listen` endpoint of node `node`'s team network, from its config.
    pub fn team_endpoint(&self, node: usize) -> String {
        let text = std::fs::read_to_string(self.config(node)).unwrap();
        let line = text
            .lines()
            .find(|l| l.starts_with("listen = [\"tcp/"))
            .unwrap();
        line.split('"').nth(1).unwrap().to_string()
    }

    /// Node `node`'s robot API endpoint (its Unix socket in the testnet directory).
    pub fn api_endpoint(&self, node: usize) -> String {
        format!(
            "unixsock-stream/{}",
            self.dir.join(format!("r{node}.api.sock")).display()
        )
    }

    pub fn log(&self, node: usize) -> PathBuf {
        self.dir.join(format!("r{node}.log"))
    }

    /// Room for one more node, `r<nodes>.toml` (written by the test), started with
    /// [`Team::start`]; returns its index.
    pub fn add_slot(&mut self) -> usize {
        self.processes.push(None);
        self.reports.lock().unwrap().push(BTreeMap::new());
        self.nodes += 1;
        self.nodes - 1
    }

    pub fn start(&mut self, node: usize) {
        let process = spawn_node(
            &navchain(),
            node,
            &self.config(node),
            &self.log(node),
            &self.reports,
        )
        .unwrap();
        self.processes[node] = Some(process);
    }

    pub fn kill(&mut self, node: usize) {
        if let Some(process) = self.processes[node].take() {
            process.kill();
        }
    }

    /// SIGTERM; true when the node exited cleanly.
    pub fn stop(&mut self, node: usize) -> bool {
        self.processes[node]
            .take()
            .map(NodeProcess::stop)
            .unwrap_or(false)
    }

    pub fn stop_all(&mut self) -> Vec<bool> {
        (0..self.nodes).map(|n| self.stop(n)).collect()
    }

    /// Stops every node still running; panics unless each exited cleanly, with the end of each
    /// log that did not (a node that failed on its own shows why).
    pub fn stop_all_cleanly(&mut self) {
        let clean: Vec<bool> = (0..self.nodes)
            .map(|n| self.processes[n].is_none() || self.stop(n))
            .collect();
        let unclean: Vec<String> = clean
            .iter()
            .enumerate()
            .filter(|(_, c)| !**c)
            .map(|(node, _)| {
                let log = std::fs::read_to_string(self.log(node)).unwrap_or_default();
                let lines: Vec<&str> = log.lines().collect();
                let tail = lines[lines.len().saturating_sub(20)..].join("\n");
                format!("node {node} did not stop cleanly; its log ends:\n{tail}")
            })
            .collect();
        assert!(
            unclean.is_empty(),
            "clean stops: {clean:?}\n{}",
            unclean.join("\n")
        );
    }

    /// The highest height node `node` reported final (0 if none).
    pub fn height(&self, node: usize) -> u64 {
        let reports = self.reports.lock().unwrap();
        reports[node].keys().next_back().copied().unwrap_or(0)
    }

    /// Every block node `node` reported final, by height.
    pub fn reported(&self, node: usize) -> BTreeMap<u64, FinalizedLine> {
        self.reports.lock().unwrap()[node].clone()
    }

    /// Waits until node `node` reported height `height` final; panics after `timeout`.
    pub fn wait_height(&self, node: usize, height: u64, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        while self.height(node) < height {
            assert!(
                Instant::now() < deadline,
                "node {node} reached only height {} of {height} within {timeout:?}; log: {}",
                self.height(node),
                std::fs::read_to_string(self.log(node)).unwrap_or_default()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        for process in self.processes.iter_mut().filter_map(Option::take) {
            process.kill();
        }
    }
}
