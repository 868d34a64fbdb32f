//! The node processes of a testnet: starting them, stopping them (SIGTERM, then SIGKILL), killing
//! them, their memory, and what happens to them when the testnet itself is told to stop.
//!
//! Every node process started here is registered by pid until it is reaped. A testnet that gets
//! SIGTERM or Ctrl-C ([`install_stop_handler`]) stops every registered node: SIGTERM to all at
//! once, up to [`STOP_WAIT_MS`] for them to exit cleanly, SIGKILL for the rest, and no node is
//! started after the signal. A [`NodeProcess`] dropped without being stopped (an error on the
//! way) is killed, so no path of the testnet leaves a node behind.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::error::NodeError;
use crate::log::{FinalizedLine, parse_finalized_line};

/// How long a node gets to stop after SIGTERM before it is killed.
pub const STOP_WAIT_MS: u64 = 10_000;
/// How often a stopping node is looked at.
const STOP_POLL_MS: u64 = 20;
/// How long a reaped node's log reader gets to reach the end of its output before it is left
/// to finish on its own (a process the node started could hold the pipe open).
const READER_WAIT_MS: u64 = 2_000;

/// Finalized blocks reported by each node (height -> first report), shared with log readers.
pub type Reports = Arc<Mutex<Vec<BTreeMap<u64, FinalizedLine>>>>;

/// The node processes started and not yet reaped, and whether a stop signal came.
struct Children {
    pids: BTreeSet<u32>,
    stopping: bool,
}

static CHILDREN: Mutex<Children> = Mutex::new(Children {
    pids: BTreeSet::new(),
    stopping: false,
});

fn children() -> std::sync::MutexGuard<'static, Children> {
    // The registry holds plain data; a panic elsewhere while it was locked leaves it usable.
    CHILDREN
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn unregister(pid: u32) {
    children().pids.remove(&pid);
}

/// True once a stop signal came (the testnet winds down and starts no node).
pub fn stop_requested() -> bool {
    children().stopping
}

/// When a stop signal came, waits for the signal's handler to end the process (it is stopping
/// the nodes, and exits when they are gone); returns at once otherwise. Whoever drives node
/// processes calls it before starting or judging any, so that a stop is never mistaken for a
/// failure and no node is started behind the handler's back.
pub fn park_if_stopping() {
    while stop_requested() {
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// One node process, its log being copied to a file and parsed for finalized heights.
pub struct NodeProcess {
    pub index: usize,
    child: Child,
    pid: u32,
    reaped: bool,
    reader: Option<std::thread::JoinHandle<()>>,
    /// Says when the reader reached the end of the node's output.
    reader_done: std::sync::mpsc::Receiver<()>,
}

fn io_error(path: &Path, action: &'static str) -> impl Fn(std::io::Error) -> NodeError {
    let path = path.to_path_buf();
    move |source| NodeError::Io {
        path: path.clone(),
        action,
        source,
    }
}

/// Starts `navchain node --config <config>` for node `index`, appending its stdout to `log`
/// (and stderr to `log` + `.err`), recording its `finalized` lines into `reports`.
pub fn spawn_node(
    exe: &Path,
    index: usize,
    config: &Path,
    log: &Path,
    reports: &Reports,
) -> Result<NodeProcess, NodeError> {
    spawn_node_with(exe, index, config, log, reports, &[])
}

/// [`spawn_node`] with more arguments for `navchain node` (`--byzantine NAME`).
pub fn spawn_node_with(
    exe: &Path,
    index: usize,
    config: &Path,
    log: &Path,
    reports: &Reports,
    args: &[&str],
) -> Result<NodeProcess, NodeError> {
    let open_append = |path: &Path| {
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io_error(path, "opening a node log"))
    };
    let mut log_file = open_append(log)?;
    let err_path = log.with_extension("err");
    let err_file = open_append(&err_path)?;
    // Spawned under the registry's lock, so a stop signal either sees this node or prevents it.
    let mut registry = children();
    if registry.stopping {
        return Err(NodeError::Runtime(format!(
            "not starting node {index}: the testnet is stopping (a signal came)"
        )));
    }
    let mut child = Command::new(exe)
        .arg("node")
        .arg("--config")
        .arg(config)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::from(err_file))
        .spawn()
        .map_err(io_error(exe, "starting a node process"))?;
    let pid = child.id();
    registry.pids.insert(pid);
    drop(registry);
    let stdout = child.stdout.take();
    let reports = Arc::clone(reports);
    let (done, reader_done) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        // Dropped when the thread ends, however it ends: the receiver then sees it.
        let _done = done;
        let Some(stdout) = stdout else { return };
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            let _ = writeln!(log_file, "{line}");
            if let Some(report) = parse_finalized_line(&line)
                && let Ok(mut reports) = reports.lock()
                && let Some(node) = reports.get_mut(index)
            {
                node.entry(report.height).or_insert(report);
            }
        }
    });
    Ok(NodeProcess {
        index,
        child,
        pid,
        reaped: false,
        reader: Some(reader),
        reader_done,
    })
}

/// Sends `signal` (a name `kill` knows: TERM, KILL) to `pid`; a process already gone is fine.
fn send_signal(pid: u32, signal: &str) {
    let _ = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(pid.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
}

impl NodeProcess {
    /// The process id (it changes when a node is restarted: a new `NodeProcess`).
    pub fn pid(&self) -> u32 {
        self.pid
    }

    /// Sends SIGKILL without waiting: [`NodeProcess::kill`] reaps it. Killing several nodes
    /// this way first kills them all at the same moment.
    pub fn send_kill(&mut self) {
        if !self.reaped {
            let _ = self.child.kill();
        }
    }

    /// SIGKILL, then wait for the process and its log reader.
    pub fn kill(mut self) {
        self.kill_and_reap();
    }

    fn kill_and_reap(&mut self) {
        if self.reaped {
            return;
        }
        let _ = self.child.kill();
        // Dead or dying, and not reaped yet, so the pid is not reused before it leaves the
        // registry.
        unregister(self.pid);
        let _ = self.child.wait();
        self.reaped = true;
        self.join_reader();
    }

    fn join_reader(&mut self) {
        let Some(reader) = self.reader.take() else {
            return;
        };
        let waited = self
            .reader_done
            .recv_timeout(Duration::from_millis(READER_WAIT_MS));
        if matches!(waited, Err(std::sync::mpsc::RecvTimeoutError::Disconnected)) {
            let _ = reader.join();
        }
        // Otherwise the pipe is still open: the reader finishes when it closes (detached).
    }

    /// SIGTERM (a clean shutdown), then SIGKILL if it has not exited within `STOP_WAIT_MS`.
    /// Returns whether it exited cleanly with status 0.
    pub fn stop(mut self) -> bool {
        send_signal(self.pid, "TERM");
        let deadline = Instant::now() + Duration::from_millis(STOP_WAIT_MS);
        let mut clean = false;
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) => {
                    self.reaped = true;
                    unregister(self.pid);
                    clean = status.success();
                    break;
                }
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(STOP_POLL_MS))
                }
                _ => {
                    self.kill_and_reap();
                    break;
                }
            }
        }
        self.join_reader();
        clean
    }

    /// True while the process runs.
    pub fn running(&mut self) -> bool {
        if self.reaped {
            return false;
        }
        match self.child.try_wait() {
            Ok(None) => true,
            _ => {
                self.reaped = true;
                unregister(self.pid);
                false
            }
        }
    }

    /// Its resident memory now, in KiB (`VmRSS` of /proc/<pid>/status); `None` once it is gone.
    pub fn rss_kb(&self) -> Option<u64> {
        if self.reaped {
            return None;
        }
        rss_kb(self.pid)
    }
}

impl Drop for NodeProcess {
    /// A node never outlives its handle: one dropped on an error path is killed.
    fn drop(&mut self) {
        self.kill_and_reap();
    }
}

/// `VmRSS` of process `pid` in KiB, from /proc/<pid>/status.
pub fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    parse_vm_rss_kb(&status)
}

fn parse_vm_rss_kb(status: &str) -> Option<u64> {
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// True while `pid` is a process that has not exited (a zombie has exited).
fn alive(pid: u32) -> bool {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    // The state follows the parenthesized command name, which may itself hold ") ".
    stat.rsplit_once(") ")
        .and_then(|(_, rest)| rest.chars().next())
        .is_some_and(|state| state != 'Z' && state != 'X')
}

/// What [`stop_all_children`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stopped {
    pub stopped: usize,
    pub killed: usize,
}

/// Stops every node process this process started: SIGTERM to all, up to `wait` for them to
/// exit, SIGKILL for the rest. From then on no node is started.
pub fn stop_all_children(wait: Duration) -> Stopped {
    let pids: Vec<u32> = {
        let mut registry = children();
        registry.stopping = true;
        registry.pids.iter().copied().collect()
    };
    for &pid in &pids {
        send_signal(pid, "TERM");
    }
    let deadline = Instant::now() + wait;
    let mut remaining: Vec<u32> = pids.clone();
    while !remaining.is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(STOP_POLL_MS));
        remaining.retain(|&pid| alive(pid));
    }
    for &pid in &remaining {
        send_signal(pid, "KILL");
    }
    Stopped {
        stopped: pids.len() - remaining.len(),
        killed: remaining.len(),
    }
}

/// Installs the testnet's handler of SIGTERM and SIGINT (Ctrl-C): on either, a thread stops
/// every node process ([`stop_all_children`]), prints one line on stderr and exits with
/// 128 + the signal's number. The handler is in place when this returns.
pub fn install_stop_handler() -> Result<(), NodeError> {
    use tokio::signal::unix::{SignalKind, signal};
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))?;
    let signals = runtime.block_on(async {
        Ok::<_, std::io::Error>((
            signal(SignalKind::terminate())?,
            signal(SignalKind::interrupt())?,
        ))
    });
    let (mut terminate, mut interrupt) =
        signals.map_err(|e| NodeError::Runtime(format!("installing the signal handler: {e}")))?;
    std::thread::spawn(move || {
        let (name, number) = runtime.block_on(async {
            tokio::select! {
                _ = terminate.recv() => ("SIGTERM", 15),
                _ = interrupt.recv() => ("SIGINT", 2),
            }
        });
        let stopped = stop_all_children(Duration::from_millis(STOP_WAIT_MS));
        eprintln!(
            "navchain: testnet: {name}: {} node processes stopped, {} killed (still running {} s after SIGTERM)",
            stopped.stopped,
            stopped.killed,
            STOP_WAIT_MS / 1000
        );
        std::process::exit(128 + number);
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    // VmRSS is read from the kernel's status text, and this process has some.
    #[test]
    fn vm_rss_parses() {
        let status = "Name:\tnavchain\nVmPeak:\t  9000 kB\nVmRSS:\t  12345 kB\nThreads:\t3\n";
        assert_eq!(parse_vm_rss_kb(status), Some(12345));
        assert_eq!(parse_vm_rss_kb("Name:\tx\n"), None);
        assert!(rss_kb(std::process::id()).is_some_and(|kb| kb > 0));
        assert!(alive(std::process::id()));
    }
}
