//! Planning time per query, against networkx on the same graphs in the same run.
//!
//! Worlds are the peer's kind: robots and landmarks uniform in a square, recognition by
//! distance <= 50 (quality 1 here, so all planners see the same graph). Two landmark densities:
//! - `seen10`: landmarks placed so that each robot sees about 10 of them (the mean area of a
//!   range disk inside the square, `pi r^2 - 8 r^3 / (3 a) + r^4 / (2 a^2)`, sets the count);
//! - `m=10n`: ten landmarks per robot in the world (the scoring benchmarks' convention,
//!   200 x 1911), so each robot sees far more.
//!
//! Both at 40, 100 and 200 robots in 200 x 200. Then `pos` at 10,000 robots in a square grown
//! to keep the 200-robot world's robot density (1414 x 1414, still ~10 landmarks seen each).
//!
//! Each case plans the same seeded list of (start robot, goal landmark) queries; the time per
//! query is the median over repeated passes of the whole list. The graphs and queries are
//! written to a temporary folder and `scripts/bench_networkx.py` times networkx on exactly
//! them: a BFS to the set of robots that see the goal (`nx.bfs_layers`, stopping at the first
//! layer that holds one), and Dijkstra on the `pos` costs (`nx.dijkstra_path` to a sink joined
//! to the goal robots). The python is `$NAVCHAIN_BENCH_PYTHON`, else `/work/venv-bench/bin/python`
//! when it exists, else `python3`; without networkx the issue's figures (28, 100, 363 us) are
//! printed as the baseline instead.
//!
//! Run: `cargo bench -p navchain-plan --bench plan`

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use navchain_core::{LandmarkId, Point, Recognitions, RobotId};
use navchain_plan::{LandmarkGraph, Planner, PlannerKind, Reliability};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const RANGE: f64 = 50.0;
const QUERIES: usize = 400;
const PASSES: usize = 15;
/// The issue's networkx figures (us per query) at 40, 100, 200 robots.
const ISSUE_NETWORKX_US: [(usize, f64); 3] = [(40, 28.0), (100, 100.0), (200, 363.0)];

struct Case {
    name: String,
    robots: usize,
    recognitions: Recognitions,
    queries: Vec<(RobotId, LandmarkId)>,
}

/// Landmarks for a mean of `seen` per robot in a `side` x `side` square.
fn landmarks_for(seen: f64, side: f64) -> usize {
    let r = RANGE.min(side);
    let disk = std::f64::consts::PI * r * r - 8.0 * r.powi(3) / (3.0 * side)
        + r.powi(4) / (2.0 * side * side);
    (seen * side * side / disk).round() as usize
}

fn case(name: &str, robots: usize, landmarks: usize, side: f64, seed: u64) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let point =
        |rng: &mut ChaCha8Rng| Point::new(rng.gen_range(0.0..side), rng.gen_range(0.0..side));
    let r: Vec<Point> = (0..robots).map(|_| point(&mut rng)).collect();
    let l: Vec<Point> = (0..landmarks).map(|_| point(&mut rng)).collect();
    let recognitions = Recognitions::by_range(&r, &l, &[], RANGE);
    let queries = (0..QUERIES)
        .map(|_| {
            (
                RobotId(rng.gen_range(0..robots as u32)),
                LandmarkId(rng.gen_range(0..landmarks as u32)),
            )
        })
        .collect();
    Case {
        name: name.to_string(),
        robots,
        recognitions,
        queries,
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median microseconds per query of `f` over the case's query list.
fn time_per_query(
    queries: &[(RobotId, LandmarkId)],
    passes: usize,
    mut f: impl FnMut(RobotId, LandmarkId) -> usize,
) -> (f64, usize) {
    let mut found = 0;
    let samples: Vec<f64> = (0..passes)
        .map(|_| {
            let t = Instant::now();
            found = queries.iter().map(|&(s, g)| f(s, g)).sum();
            t.elapsed().as_secs_f64() * 1e6 / queries.len() as f64
        })
        .collect();
    (median(samples), found)
}

/// Writes the graph (undirected edges, goal sets, pos costs) and queries for the python side.
fn export(dir: &Path, case: &Case, graph: &LandmarkGraph, rel: &Reliability) -> PathBuf {
    let path = dir.join(format!("{}.txt", case.name));
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    writeln!(out, "name {}", case.name).unwrap();
    writeln!(out, "robots {}", graph.robots()).unwrap();
    for i in 0..graph.robots() {
        let base = graph.edge_base(i);
        for (t, &j) in graph.neighbors(i).iter().enumerate() {
            writeln!(out, "e {i} {j} {:.17e}", rel.edge_cost(base + t, false)).unwrap();
        }
    }
    let mut goals: Vec<u32> = case.queries.iter().map(|q| q.1.0).collect();
    goals.sort_unstable();
    goals.dedup();
    for g in goals {
        let robots: Vec<String> = graph
            .seen_by(g as usize)
            .0
            .iter()
            .map(|r| r.to_string())
            .collect();
        writeln!(out, "g {g} {}", robots.join(" ")).unwrap();
    }
    for (s, g) in &case.queries {
        writeln!(out, "q {} {}", s.0, g.0).unwrap();
    }
    path
}

fn python() -> String {
    if let Ok(p) = std::env::var("NAVCHAIN_BENCH_PYTHON") {
        return p;
    }
    let venv = "/work/venv-bench/bin/python";
    if Path::new(venv).exists() {
        venv.to_string()
    } else {
        "python3".to_string()
    }
}

/// networkx's us per query for (bfs, dijkstra), or None when it cannot run.
fn networkx(file: &Path, big: bool) -> Option<(f64, Option<f64>)> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/bench_networkx.py");
    let mut cmd = std::process::Command::new(python());
    cmd.arg(script).arg(file);
    if big {
        // networkx takes seconds per query here: a sample is enough.
        cmd.args(["--passes", "1", "--max-queries", "40"]);
    } else {
        cmd.args(["--passes", "5"]);
    }
    let out = cmd.output().ok()?;
    if !out.status.success() {
        eprintln!("networkx: {}", String::from_utf8_lossy(&out.stderr).trim());
        return None;
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.trim()).ok()?;
    Some((v["bfs_us"].as_f64()?, v["dijkstra_us"].as_f64()))
}

fn main() {
    let dir = tempfile_dir();
    let mut cases = Vec::new();
    for (n, seed) in [(40, 1), (100, 2), (200, 3)] {
        cases.push(case(
            &format!("seen10-{n}"),
            n,
            landmarks_for(10.0, 200.0),
            200.0,
            seed,
        ));
    }
    for (n, seed) in [(40, 11), (100, 12), (200, 13)] {
        cases.push(case(&format!("m=10n-{n}"), n, 10 * n, 200.0, seed));
    }
    let side = (10_000.0f64 / 200.0).sqrt() * 200.0;
    cases.push(case(
        "seen10-10000",
        10_000,
        landmarks_for(10.0, side),
        side,
        4,
    ));

    println!(
        "{:<14} {:>6} {:>6} {:>8} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8}",
        "world",
        "robots",
        "lmarks",
        "edges",
        "seen",
        "build_ms",
        "bfs_us",
        "bfsR_us",
        "rsc_us",
        "pos_us",
        "posR_us",
        "nx_bfs",
        "nx_dijk"
    );
    let mut rows = Vec::new();
    for c in &cases {
        let t = Instant::now();
        let graph = LandmarkGraph::from_recognitions(&c.recognitions).unwrap();
        let rel = Reliability::uniform(&graph);
        let build_ms = t.elapsed().as_secs_f64() * 1e3;
        let inputs = navchain_plan::PlanInputs {
            reliability: rel.clone(),
            order: navchain_plan::LedgerOrder::identity(graph.robots()),
            rsc: navchain_plan::RscParams::default(),
        };
        let mut planner = Planner::new(graph.robots());
        let big = c.robots > 1000;
        let mut run = |kind, robust| {
            time_per_query(&c.queries, if big { 3 } else { PASSES }, |s, g| {
                usize::from(
                    planner
                        .plan(&graph, &inputs, kind, robust, s, g)
                        .unwrap()
                        .is_some(),
                )
            })
        };
        let (bfs, found) = run(PlannerKind::Bfs, false);
        let (bfs_r, _) = run(PlannerKind::Bfs, true);
        let (rsc, _) = run(PlannerKind::Rsc, false);
        let (pos, found_pos) = run(PlannerKind::Pos, false);
        let (pos_r, _) = run(PlannerKind::Pos, true);
        assert_eq!(found, found_pos, "bfs and pos disagree on reachability");
        let file = export(&dir, c, &graph, &rel);
        let nx = networkx(&file, big);
        let seen = c.recognitions.nnz() as f64 / c.robots as f64;
        let fmt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.1}"));
        println!(
            "{:<14} {:>6} {:>6} {:>8} {:>7.1} {:>9.1} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>8} {:>8}",
            c.name,
            c.robots,
            c.recognitions.landmarks(),
            graph.edges(),
            seen,
            build_ms,
            bfs,
            bfs_r,
            rsc,
            pos,
            pos_r,
            fmt(nx.map(|x| x.0)),
            fmt(nx.and_then(|x| x.1)),
        );
        rows.push((c.name.clone(), c.robots, bfs, pos, nx, found));
    }
    println!();
    println!("ratios (networkx time / ours, same graph and queries; >= 10 meets the target):");
    for (name, n, bfs, pos, nx, found) in &rows {
        let issue = ISSUE_NETWORKX_US
            .iter()
            .find(|(m, _)| m == n)
            .map(|(_, us)| *us);
        let measured = nx
            .map(|x| format!("nx_bfs/bfs {:.0}x", x.0 / bfs))
            .unwrap_or_else(|| "networkx not run".into());
        let dijkstra = nx
            .and_then(|x| x.1)
            .map(|d| format!(", nx_dijkstra/pos {:.0}x", d / pos))
            .unwrap_or_default();
        let quoted = issue
            .map(|us| format!(", issue's {us} us / bfs {:.0}x", us / bfs))
            .unwrap_or_default();
        println!(
            "  {name:<14} {measured}{dijkstra}{quoted}  ({found}/{QUERIES} queries have a route)"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn tempfile_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("navchain-plan-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
