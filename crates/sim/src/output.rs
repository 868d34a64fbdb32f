//! Everything a run writes into its out folder.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use navchain_node::TeamGenesis;

use crate::error::SimError;
use crate::report::{self, Report};
use crate::run::RunResult;

/// The files written, and how long writing took.
pub struct Written {
    pub files: Vec<PathBuf>,
    pub io: Duration,
    pub plots: Duration,
    /// Wall time of each file of the I/O phase (making its bytes and writing them): genesis.json,
    /// report.json, metrics.csv and chain.jsonl one after the other (chain.jsonl's is the wait
    /// for its last blocks when it was written while the run went), while the recordings are
    /// written beside them (their times overlap).
    pub io_parts: Vec<(&'static str, Duration)>,
}

/// The run's team genesis file (docs/NODE.md, "Files"): the one `navchain node` reads, so that
/// a reader of the outputs can rebuild the genesis hash (the `parent` of chain.jsonl's first
/// line) with every robot's key, a silent robot's included, and the exact fixed-point rules.
///
/// Rebuilt from the scenario, team, world and seed the run started from (`team_genesis`), and
/// checked against the genesis hash the run's ledger actually had: a file that named another
/// chain would be worse than none.
pub fn team_genesis_file(run: &RunResult) -> Result<TeamGenesis, SimError> {
    let (_, genesis, ledger) =
        crate::ledger_host::team_genesis(&run.scenario, &run.team, &run.world, run.seed);
    let team = TeamGenesis {
        team: crate::live::team_name(&run.scenario),
        genesis,
        ledger,
    };
    let written = team.hash();
    let ran = run.ledger.genesis.genesis_hash();
    if written != ran {
        return Err(SimError::Ledger {
            context: "genesis.json".to_string(),
            reason: format!("the rebuilt genesis hash {written} is not the run's {ran}"),
        });
    }
    Ok(team)
}

/// chain.jsonl.
fn write_chain(run: &RunResult, dir: &Path) -> Result<(), SimError> {
    let path = dir.join("chain.jsonl");
    let file = std::fs::File::create(&path).map_err(|error| SimError::output(&path, error))?;
    let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
    run.ledger.write_chain_jsonl(&mut out, &path)?;
    std::io::Write::flush(&mut out).map_err(|error| SimError::output(&path, error))
}

/// run.mcap and run.ros2.mcap, those the scenario asks for: each file's name and the wall time
/// it took.
fn write_recordings(
    run: &RunResult,
    dir: &Path,
) -> Result<Vec<(&'static str, Duration)>, SimError> {
    let mut parts = Vec::new();
    if run.scenario.output.mcap {
        let clock = Instant::now();
        crate::mcap_out::write_mcap(run, &dir.join("run.mcap"))?;
        parts.push(("run.mcap", clock.elapsed()));
    }
    if run.scenario.output.ros2_mcap {
        let clock = Instant::now();
        crate::mcap_ros2::write_mcap_ros2(run, &dir.join("run.ros2.mcap"))?;
        parts.push(("run.ros2.mcap", clock.elapsed()));
    }
    Ok(parts)
}

/// genesis.json, report.json and metrics.csv, one after the other: each file's name and the
/// wall time it took.
fn write_small(
    run: &RunResult,
    report: &Report,
    dir: &Path,
) -> Result<Vec<(&'static str, Duration)>, SimError> {
    let mut parts = Vec::new();
    let clock = Instant::now();
    report::write(dir, "genesis.json", &team_genesis_file(run)?.to_json())?;
    parts.push(("genesis.json", clock.elapsed()));
    let clock = Instant::now();
    report::write(dir, "report.json", &report.to_json())?;
    parts.push(("report.json", clock.elapsed()));
    let clock = Instant::now();
    report::write(dir, "metrics.csv", &report::metrics_csv(run))?;
    parts.push(("metrics.csv", clock.elapsed()));
    Ok(parts)
}

/// Write report.json, genesis.json, metrics.csv, chain.jsonl, run.mcap, run.ros2.mcap, the plots and
/// timings.json.
pub fn write_all(run: &RunResult, report: &Report, dir: &Path) -> Result<Written, SimError> {
    let started = Instant::now();
    std::fs::create_dir_all(dir).map_err(|error| SimError::output(dir, error))?;
    let mut files = Vec::new();
    let mut io_parts = Vec::new();
    // The recordings are written on a thread of their own while the other files are written
    // here: all only read the finished run, and each file's bytes are the same as one after
    // the other. Each part's time is its own wall time, so the parts overlap.
    let recordings = std::thread::scope(|scope| {
        let recorder = scope.spawn(|| write_recordings(run, dir));
        let small = write_small(run, report, dir);
        let clock = Instant::now();
        let chain = match &run.chain_stream {
            Some(stream) => stream
                .finish(&run.ledger.genesis, &run.ledger.chain)
                .map(Some),
            None => write_chain(run, dir).map(|()| None),
        };
        let chain_time = clock.elapsed();
        let recorded = recorder.join().unwrap_or_else(|_| {
            Err(SimError::output(
                dir,
                "the thread writing the recordings stopped",
            ))
        });
        let (small, streamed) = (small?, chain?);
        recorded.map(|parts| (small, streamed, chain_time, parts))
    });
    let (small, streamed, chain_time, recorded) = recordings?;
    for (name, time) in small {
        io_parts.push((name, time));
        files.push(dir.join(name));
    }
    io_parts.push(("chain.jsonl", chain_time));
    files.push(dir.join("chain.jsonl"));
    for (name, time) in recorded {
        io_parts.push((name, time));
        files.push(dir.join(name));
    }
    let mut plots = Duration::ZERO;
    if run.scenario.output.plots {
        let clock = Instant::now();
        files.extend(crate::figures::draw_all(run, dir)?);
        plots = clock.elapsed();
    }
    let io = started.elapsed().saturating_sub(plots);
    let t = &run.timings;
    let mut timings = serde_json::json!({
        "note": "wall-clock seconds per phase; not deterministic, so not in report.json",
        "setup": t.setup.as_secs_f64(),
        "recognition": t.recognition.as_secs_f64(),
        "scoring": t.scoring.as_secs_f64(),
        "ledger": t.ledger.as_secs_f64(),
        "signing": t.signing.as_secs_f64(),
        "hooks": t.hooks.as_secs_f64(),
        "plots": plots.as_secs_f64(),
        "io": io.as_secs_f64(),
        "io_parts": io_parts
            .iter()
            .map(|(name, d)| (name.to_string(), serde_json::json!(d.as_secs_f64())))
            .collect::<serde_json::Map<_, _>>(),
    });
    if let (Some(s), Some(map)) = (streamed, timings.as_object_mut()) {
        // chain.jsonl was written while the run went: io_parts holds the wait for its last
        // blocks at the end, and this the writer's own time over the run.
        map.insert(
            "chain_jsonl_during_run".into(),
            serde_json::json!(s.busy.as_secs_f64()),
        );
    }
    report::write(dir, "timings.json", &format!("{timings:#}\n"))?;
    files.push(dir.join("timings.json"));
    Ok(Written {
        files,
        io,
        plots,
        io_parts,
    })
}
