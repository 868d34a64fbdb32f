//! One measured point as a child process of this executable: its wall time and its peak
//! resident memory.
//!
//! The peak is the kernel's own high-water mark, `VmHWM` of /proc/<pid>/status, read every
//! `POLL_MS` while the child runs. The mark only grows, so the last read before the child
//! exits holds every peak but one reached in its last `POLL_MS` (the status file is gone once
//! the child has exited). No `unsafe`, no `wait4`: the workspace forbids `unsafe`.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::CliError;

/// How often the child's memory high-water mark is read.
pub const POLL_MS: u64 = 10;
/// How long an overrunning child has to stop after SIGTERM before it is killed.
const STOP_WAIT: Duration = Duration::from_secs(15);
/// Most bytes of a failed child's stderr quoted in the error.
const STDERR_QUOTED_MAX: usize = 400;

/// What one child run cost.
#[derive(Clone, Copy, Debug, Default)]
pub struct ChildCost {
    pub wall_s: f64,
    /// Peak resident memory (`VmHWM`), bytes; 0 when /proc could not be read (not Linux).
    pub peak_rss_bytes: u64,
    /// Exit code (`None`: killed by a signal).
    pub exit_code: Option<i32>,
}

/// `VmHWM` of `pid` in bytes, from /proc/<pid>/status.
pub fn vm_hwm_bytes(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| {
            rest.trim()
                .trim_end_matches("kB")
                .trim()
                .parse::<u64>()
                .ok()
        })
        .map(|kib| kib * 1024)
}

/// Runs `exe args..` with stdout and stderr in `log_dir/NAME.out` and `NAME.err`, killing it
/// after `timeout`. Returns its cost; an error when it cannot start or overran.
pub fn run_measured(
    exe: &Path,
    args: &[String],
    log_dir: &Path,
    name: &str,
    timeout: Duration,
) -> Result<ChildCost, CliError> {
    let out_path = log_dir.join(format!("{name}.out"));
    let err_path = log_dir.join(format!("{name}.err"));
    let open = |path: &Path| {
        std::fs::File::create(path).map_err(|e| CliError::run(format!("{}: {e}", path.display())))
    };
    let started = Instant::now();
    let mut child = Command::new(exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(open(&out_path)?)
        .stderr(open(&err_path)?)
        .spawn()
        .map_err(|e| CliError::run(format!("cannot start {}: {e}", exe.display())))?;
    let pid = child.id();
    let mut peak = 0u64;
    let status = loop {
        if let Some(bytes) = vm_hwm_bytes(pid) {
            peak = peak.max(bytes);
        }
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) => {}
            Err(e) => return Err(CliError::run(format!("{name}: waiting for it: {e}"))),
        }
        if started.elapsed() > timeout {
            stop(&mut child);
            return Err(CliError::run(format!(
                "{name}: still running after {} s, killed (see {})",
                timeout.as_secs(),
                err_path.display()
            )));
        }
        std::thread::sleep(Duration::from_millis(POLL_MS));
    };
    Ok(ChildCost {
        wall_s: started.elapsed().as_secs_f64(),
        peak_rss_bytes: peak,
        exit_code: status.code(),
    })
}

/// Stops our own overrunning child by its pid: SIGTERM first (a testnet stops its nodes on
/// it), SIGKILL after `STOP_WAIT`, then reaps it. std has no SIGTERM, and `unsafe` is
/// forbidden, so the signal goes through kill(1).
fn stop(child: &mut std::process::Child) {
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    let asked = Instant::now();
    while asked.elapsed() < STOP_WAIT {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(POLL_MS));
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// The start of a failed child's stderr, on one line, for an error message.
pub fn stderr_excerpt(log_dir: &Path, name: &str) -> String {
    let text = std::fs::read_to_string(log_dir.join(format!("{name}.err"))).unwrap_or_default();
    let line = text.split_whitespace().collect::<Vec<_>>().join(" ");
    match line.char_indices().nth(STDERR_QUOTED_MAX) {
        Some((cut, _)) => format!("{}...", &line[..cut]),
        None => line,
    }
}
