//! `navchain testnet` with 4 node processes on loopback: blocks are finalized under load and
//! every node's chain is the same.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod node_support;

use std::process::Command;

use node_support::{navchain, run_testnet};

// A 4-node testnet fed transactions finalizes blocks on every node, the chains agree, and the
// report carries throughput and finality figures.
#[test]
fn four_node_testnet_finalizes_and_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let run = run_testnet(
        dir.path(),
        &["--nodes", "4", "--duration", "8", "--rate", "500"],
    );
    let (stdout, report) = (&run.stdout, &run.report);
    assert!(stdout.contains("chains agree: true"), "{stdout}");
    assert_eq!(report["nodes"], 4);
    assert_eq!(report["chains_agree"], true);
    // The feeder sent each slot's transactions as batches (kind 7) of up to 256.
    assert_eq!(report["tx_batch_max"], 256);
    let heights: Vec<u64> = report["finalized_height"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h.as_u64().unwrap())
        .collect();
    assert_eq!(heights.len(), 4);
    assert!(heights.iter().all(|&h| h >= 5), "{heights:?}");
    assert!(report["txs_committed"].as_u64().unwrap() > 500, "{report}");
    assert!(report["tx_per_s"].as_f64().unwrap() > 0.0, "{report}");
    assert!(report["finality_ms_p50"].as_u64().is_some(), "{report}");
    assert!(
        report["finality_ms_p99"].as_u64().unwrap() >= report["finality_ms_p50"].as_u64().unwrap()
    );
    assert_eq!(
        report["clean_stops"], 4,
        "every node must stop cleanly on SIGTERM: {report}"
    );
}

// A bad testnet argument is an input error: exit code 2 and one line naming the flag.
#[test]
fn bad_arguments_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(navchain())
        .args(["testnet", "--nodes", "0", "--out"])
        .arg(dir.path().join("x"))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.starts_with("navchain: --nodes"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}

/// The pids of the `navchain node` processes whose parent is `parent`, read from /proc.
fn node_children(parent: u32) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        let Some((_, rest)) = stat.rsplit_once(") ") else {
            continue;
        };
        let ppid: Option<u32> = rest.split_whitespace().nth(1).and_then(|p| p.parse().ok());
        let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let is_node = cmdline.split(|b| *b == 0).any(|arg| arg == b"node");
        if ppid == Some(parent) && is_node {
            pids.push(pid);
        }
    }
    pids.sort_unstable();
    pids
}

/// True while `pid` runs (a zombie has exited).
fn running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|stat| {
            let (_, rest) = stat.rsplit_once(") ")?;
            rest.chars().next()
        })
        .is_some_and(|state| state != 'Z' && state != 'X')
}

/// Starts a 4-node load test for a minute, waits until every node finalized a block, sends
/// `signal` to the testnet alone, and returns its exit code, the node pids it had, and the dir.
fn signal_a_running_testnet(signal: &str) -> (Option<i32>, Vec<u32>, tempfile::TempDir) {
    use std::time::{Duration, Instant};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tn");
    let mut testnet = Command::new(navchain())
        .args([
            "testnet",
            "--nodes",
            "4",
            "--duration",
            "60",
            "--rate",
            "100",
        ])
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let finalized = (0..4).all(|i| {
            std::fs::read_to_string(out.join(format!("r{i}.log")))
                .is_ok_and(|log| log.contains("finalized height="))
        });
        if finalized {
            break;
        }
        assert!(Instant::now() < deadline, "the nodes never finalized");
        std::thread::sleep(Duration::from_millis(100));
    }
    let pids = node_children(testnet.id());
    assert_eq!(pids.len(), 4, "four node processes: {pids:?}");
    let status = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(testnet.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(30);
    let code = loop {
        if let Some(status) = testnet.try_wait().unwrap() {
            break status.code();
        }
        assert!(
            Instant::now() < deadline,
            "the testnet did not exit after {signal}"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(testnet.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(stderr.contains("4 node processes stopped"), "{stderr}");
    (code, pids, dir)
}

// SIGTERM to `navchain testnet` stops every node it started, each one cleanly (its log ends
// with a `stopped ... reason=terminate` line), and the testnet exits 143 (issue 15, item 8).
#[test]
fn sigterm_to_the_testnet_stops_every_node() {
    let (code, pids, dir) = signal_a_running_testnet("TERM");
    assert_eq!(code, Some(128 + 15));
    for pid in &pids {
        assert!(!running(*pid), "node {pid} survived the testnet's SIGTERM");
    }
    for i in 0..4 {
        let log = std::fs::read_to_string(dir.path().join(format!("tn/r{i}.log"))).unwrap();
        let last = log.lines().last().unwrap_or_default();
        assert!(
            last.starts_with("stopped ") && last.contains("reason=terminate"),
            "node {i} did not stop cleanly: {last}"
        );
    }
}

// Ctrl-C (SIGINT to the testnet alone, as `kill -INT` sends it) stops every node too, and the
// testnet exits 130.
#[test]
fn sigint_to_the_testnet_stops_every_node() {
    let (code, pids, _dir) = signal_a_running_testnet("INT");
    assert_eq!(code, Some(128 + 2));
    for pid in &pids {
        assert!(!running(*pid), "node {pid} survived the testnet's SIGINT");
    }
}

// Every argument is checked before anything is written: `--robots 70000` used to write 70,000
// key files in 3 minutes before refusing; now it, and every other out-of-range flag, exits 2 at
// once with one line naming the flag and its range, and the output directory is never created.
#[test]
fn arguments_are_checked_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["--nodes", "4", "--robots", "70000"],
            "--robots 70000: must be within 4..=4096",
        ),
        (&["--nodes", "65"], "--nodes 65: must be within 1..=64"),
        (
            &["--nodes", "4", "--robots", "2"],
            "--robots 2: must be within 4..=",
        ),
        (
            &["--nodes", "4", "--landmarks", "0"],
            "--landmarks 0: must be within 1..=",
        ),
        (
            &["--nodes", "4", "--landmarks", "4294967295"],
            "--landmarks 4294967295",
        ),
        (
            &["--nodes", "4", "--tick-ms", "0"],
            "--tick-ms 0: must be within 1..=60000",
        ),
        (
            &["--nodes", "4", "--rate", "200000"],
            "--rate 200000: must be within 0..=100000",
        ),
        (
            &["--nodes", "4", "--duration", "0"],
            "--duration 0: must be within",
        ),
        (
            &["--nodes", "4", "--duration", "inf"],
            "--duration inf: must be within",
        ),
        (
            &["--nodes", "4", "--block-txs-max", "0"],
            "--block-txs-max 0: must be within 1..=",
        ),
        (
            &["--nodes", "4", "--block-interval-ticks", "0"],
            "--block-interval-ticks 0",
        ),
        (
            &["--nodes", "4", "--kill-every", "0"],
            "--kill-every 0: must be within",
        ),
        (
            &["--nodes", "4", "--kill-all-every", "0.5"],
            "--kill-all-every 0.5: must be within",
        ),
        (
            &["--nodes", "4", "--kill-every", "1", "--kill-node", "4"],
            "--kill-node 4",
        ),
        (
            &["--nodes", "4", "--kill-node", "1"],
            "--kill-node 1: only with --kill-every",
        ),
        (
            &["--nodes", "4", "--faults", "jam"],
            "--faults: \"jam\" is not a fault",
        ),
        (
            &["--nodes", "1", "--faults", "loss"],
            "--faults loss: needs at least 2 --nodes",
        ),
        (
            &["--nodes", "4", "--faults", "loss", "--duration", "3"],
            "--duration 3: at least",
        ),
        (
            &["--nodes", "4", "--faults", "loss", "--setup-only"],
            "--setup-only: not with --faults",
        ),
        (
            &["--nodes", "4", "--rate", "100000", "--duration", "86400"],
            "--rate 100000 x --duration",
        ),
        (
            &["--nodes", "4", "--tx-batch", "0"],
            "--tx-batch 0: must be within 1..=256",
        ),
        (
            &["--nodes", "4", "--tx-batch", "257"],
            "--tx-batch 257: must be within 1..=256",
        ),
    ];
    for (args, expected) in cases {
        let out = dir.path().join("never");
        let started = std::time::Instant::now();
        let output = Command::new(navchain())
            .arg("testnet")
            .args(*args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
        assert!(
            started.elapsed() < std::time::Duration::from_secs(5),
            "{args:?} took {:?}",
            started.elapsed()
        );
    }
}

// A full disk while writing the team is a failure (exit 1) naming the file, not bad input
// (exit 2). Needs a 64 KiB tmpfs, so it runs as root only (skipped, with a note, otherwise).
#[test]
fn a_full_disk_while_writing_is_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let mount = dir.path().join("full");
    std::fs::create_dir(&mount).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
        .arg(&mount)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot mount a small tmpfs here (not root)");
        return;
    }
    let output = Command::new(navchain())
        .args([
            "testnet",
            "--setup-only",
            "--nodes",
            "4",
            "--robots",
            "4096",
            "--out",
        ])
        .arg(mount.join("tn"))
        .output()
        .unwrap();
    let _ = Command::new("umount").arg(&mount).status();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("No space left on device"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}
