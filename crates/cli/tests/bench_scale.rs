//! `navchain bench scale --quick` measures every series for real and writes SCALING.md, the CSVs
//! and the plots with content that makes sense; absurd sizes are refused before anything runs.
//! No timing figure is asserted: only that each was measured, and the sizes the code fixes.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// A CSV as rows of column name -> text.
fn read_csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|line| {
            // The only quoted field is the last one (failures); split the rest on commas.
            let cells: Vec<String> = line
                .splitn(header.len(), ',')
                .map(|c| c.trim_matches('"').to_string())
                .collect();
            assert_eq!(cells.len(), header.len(), "{}: {line}", path.display());
            header.iter().cloned().zip(cells).collect()
        })
        .collect()
}

fn number(row: &BTreeMap<String, String>, column: &str) -> f64 {
    row.get(column)
        .unwrap_or_else(|| panic!("no column {column}: {row:?}"))
        .parse()
        .unwrap_or_else(|_| panic!("{column} is not a number: {row:?}"))
}

// The quick mode writes every CSV with one row per point and measured (positive) figures, a
// plot pair per figure, the fits, and a SCALING.md whose every image exists.
#[test]
fn quick_mode_writes_data_plots_and_page() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("docs");
    let run = Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args(["bench", "scale", "--quick", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "bench scale --quick failed: {stderr}");
    let data = out.join("scaling");

    let robots = read_csv(&data.join("sim_robots.csv"));
    let team: Vec<f64> = robots.iter().map(|r| number(r, "robots")).collect();
    assert_eq!(team, vec![10.0, 20.0, 40.0]);
    for row in &robots {
        assert!(number(row, "wall_s") > 0.0, "{row:?}");
        // A process of the simulator holds at least a megabyte, and a 40-robot run far less
        // than a gigabyte.
        let rss = number(row, "peak_rss_mib");
        assert!(rss > 1.0 && rss < 1024.0, "{row:?}");
        assert!(number(row, "blocks") >= 1.0, "{row:?}");
        assert_eq!(number(row, "landmarks"), 10.0 * number(row, "robots"));
        // Each block is at least its header and a certificate of one vote.
        assert!(number(row, "bytes_per_block") > 121.0 + 100.0, "{row:?}");
        assert!(
            number(row, "signatures") >= number(row, "transactions"),
            "{row:?}"
        );
    }
    // More robots put more bytes on the chain.
    let bytes: Vec<f64> = robots.iter().map(|r| number(r, "ledger_bytes")).collect();
    assert!(bytes[0] < bytes[2], "{bytes:?}");
    assert_eq!(read_csv(&data.join("sim_landmarks.csv")).len(), 3);
    assert_eq!(read_csv(&data.join("sim_paper.csv")).len(), 1);

    // A certificate holds a quorum of votes (more than 2/3 of the committee) and grows with it.
    let committee = read_csv(&data.join("committee.csv"));
    let sizes: Vec<f64> = committee.iter().map(|r| number(r, "committee")).collect();
    assert_eq!(sizes, vec![4.0, 8.0, 16.0]);
    for row in &committee {
        let k = number(row, "committee");
        let votes = number(row, "votes_per_certificate");
        assert!(votes * 3.0 > 2.0 * k && votes <= k, "{row:?}");
        assert!(number(row, "certificate_bytes") > 64.0 * votes, "{row:?}");
        assert!(number(row, "ms_per_block") > 0.0, "{row:?}");
    }

    for (file, count) in [("nodes.csv", 2), ("rates.csv", 2)] {
        let rows = read_csv(&data.join(file));
        assert_eq!(rows.len(), count, "{file}");
        for row in &rows {
            assert_eq!(row["chains_agree"], "true", "{file}: {row:?}");
            assert!(number(row, "finality_p50_ms") > 0.0, "{file}: {row:?}");
            assert!(number(row, "finality_p99_ms") >= number(row, "finality_p50_ms"));
            assert!(number(row, "txs_final") > 0.0, "{file}: {row:?}");
        }
    }

    // Every fit is finite; a certificate's size grows about linearly with the committee (its
    // votes are a fixed share of it), so its exponent sits near 1.
    let fits = read_csv(&data.join("fits.csv"));
    let figures: Vec<&str> = fits.iter().map(|r| r["figure"].as_str()).collect();
    for figure in [
        "sim_time_robots",
        "sim_memory_robots",
        "sim_time_landmarks",
        "ledger_bytes_block",
        "ledger_bytes_robot_hour",
        "committee_cost",
        "certificate_bytes",
        "finality_nodes",
        "finality_rate",
    ] {
        assert!(
            figures.contains(&figure),
            "no fit for {figure}: {figures:?}"
        );
    }
    for row in &fits {
        assert!(number(row, "exponent").is_finite() && number(row, "constant") > 0.0);
    }
    let certificate = fits
        .iter()
        .find(|r| r["figure"] == "certificate_bytes" && r["series"] == "certificate")
        .unwrap();
    let b = number(certificate, "exponent");
    assert!(b > 0.6 && b < 1.2, "certificate growth {b}");

    let page = std::fs::read_to_string(out.join("SCALING.md")).unwrap();
    for heading in [
        "## Fitted growth rates",
        "## Simulator against robots",
        "## Ledger bytes at the paper's cadence",
        "## Committee: cost per block and certificate size",
        "## Nodes: finality against node count and offered rate",
        "## On paper: 100000 robots",
        "### What breaks first",
        "quick mode",
        "load average",
    ] {
        assert!(page.contains(heading), "SCALING.md has no '{heading}'");
    }
    let mut images = 0;
    for link in page.split("](scaling/").skip(1) {
        let file = link.split(')').next().unwrap();
        if file.is_empty() {
            continue; // the link to the folder itself
        }
        let path = data.join(file);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if file.ends_with(".png") {
            images += 1;
            assert_eq!(&bytes[1..4], b"PNG", "{file}");
        } else if file.ends_with(".svg") {
            assert!(String::from_utf8_lossy(&bytes).contains("<svg"), "{file}");
        }
    }
    assert_eq!(images, 11, "one PNG per figure");
}

// Sizes past a bound exit 2 with one line that names the flag, before anything runs or is
// written.
#[test]
fn absurd_sizes_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    for (flags, want) in [
        (
            vec!["--robots", "1000000"],
            "--robots '1000000': 1000000 is outside 10..=20000",
        ),
        (vec!["--committees", "100000"], "outside 4..=1000"),
        (vec!["--duration", "3600"], "--duration 3600"),
    ] {
        let run = Command::new(env!("CARGO_BIN_EXE_navchain"))
            .args(["bench", "scale", "--out"])
            .arg(&out)
            .args(&flags)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{flags:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        assert!(stderr.contains(want), "{flags:?}: {stderr}");
        assert!(!out.exists(), "{flags:?} wrote {}", out.display());
    }
}
