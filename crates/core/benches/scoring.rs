//! Scoring benchmarks at the sizes of issue #2, printed as a table of medians.
//!
//! `cargo bench -p navchain-core --bench scoring` (release profile). Optional arguments:
//! `--quick` (fewer repetitions), a filter: a size prefix such as `1000x10000`, or
//! `crossover`, and `--case TEXT` to run only the cases whose name contains TEXT (for
//! example `--case pairs` or `--case incremental`; the full recompute that the incremental
//! rows are compared against always runs).
//!
//! Every case is timed twice: wall time on the default rayon pool (2 threads here), and CPU
//! time of the one worker of a 1-thread pool, read from `/proc/thread-self/schedstat`. The
//! machine is shared by a team building at the same time, so wall times carry the load
//! (printed); CPU time does not, and the parallel paths split rows evenly, so on an idle
//! 2-core machine their wall time is about CPU / 2.
//!
//! Worlds: robots and landmarks uniform in 200 x 200, recognition by range, quality U[0.5, 1],
//! distinctiveness 1, stakes U[1, 10]. For each size it measures
//! - `by_range`: building Q from positions (grid + rayon);
//! - `reference`: the literal loops of eqs. (2)-(3); run in full at the smallest size, and at
//!   the larger ones a sampled estimate: `navigability_of` for a few robots, times n / sample;
//! - `fast N, alpha=1`: navigability with alpha 1 off the diagonal (column sums, O(nnz));
//! - `fast N, ledger alpha`: navigability with a sparse alpha of 32 partners per robot;
//! - `fast all pairs`: the n x n matrices of common counts and consensus (sparse path; the
//!   dense path is also timed where it fits), or at 10000 robots the sparse pair list
//!   (`shared_pairs`), since the matrices would take 1.2 GB. These are the exact integer
//!   kernels (`scoring::exact`); `(sparse float)`, `(dense float)` and `(shared_pairs float)`
//!   time the float paths they replaced, `(dense kernel)` the dense `PairSums` alone on the widest SIMD path of the CPU, `(dense kernel, baseline)` the same on SSE2 only (navchain-simd);
//! - `all pairs: numpy dense` / `all pairs: scipy sparse`: the same Q and D scored by numpy's
//!   `(Q * D) @ Q.T` and scipy's `Q @ diags(D) @ Q.T` (`scoring_baseline.py`, run with the venv
//!   of `scripts/bench_env.sh` or `NAVCHAIN_BENCH_PYTHON`), wall with the BLAS's default threads
//!   and CPU with one, and how many times faster the first `fast all pairs` row is;
//! - `incremental`: 1% of robots change, updated by `IncrementalScorer::update`, against the
//!   full recompute `fast N, ledger alpha`; once with robots that teleport (every entry of
//!   their rows changes) and once with robots that step 1 unit (most entries stay).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::{Duration, Instant};

use navchain_core::scoring::exact::{PairSums, distinctiveness_units};
use navchain_core::scoring::fast::{self, Strategy};
use navchain_core::scoring::reference;
use navchain_core::{
    Alpha, IncrementalScorer, LandmarkId, Outputs, Point, QUALITY_ONE, Quality, Recognition,
    Recognitions, RobotId, ScoreInput,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SIZES: [(usize, usize, f64); 4] = [
    (200, 1911, 50.0),
    (1000, 10000, 50.0),
    (2000, 20000, 50.0),
    (10000, 100000, 5.0),
];
/// Partners per robot in the ledger-like sparse alpha.
const ALPHA_PARTNERS: usize = 32;
/// Least CPU time per sample, well above the scheduler-tick resolution of schedstat.
const CPU_SAMPLE_MIN: Duration = Duration::from_millis(60);
/// Update batches applied back to back per incremental measurement, times n.
const INCREMENTAL_BATCHES_TIMES_N: usize = 200_000;
/// Robots sampled for the reference estimate at the larger sizes.
const REFERENCE_SAMPLE: usize = 2;

#[derive(Clone, Copy)]
struct Timing {
    wall: Duration,
    cpu: Duration,
}

impl Timing {
    fn scale(self, f: f64) -> Timing {
        Timing {
            wall: self.wall.mul_f64(f),
            cpu: self.cpu.mul_f64(f),
        }
    }
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// CPU time this thread has run, in ns (Linux schedstat).
fn thread_cpu() -> Duration {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    let ns = text
        .split_whitespace()
        .next()
        .and_then(|x| x.parse().ok())
        .unwrap_or(0);
    Duration::from_nanos(ns)
}

/// Median wall time (default pool) and median CPU time (1-thread pool) of `f`.
fn time<T>(single: &rayon::ThreadPool, reps: usize, mut f: impl FnMut() -> T + Send) -> Timing {
    let reps = reps.max(1);
    let wall = median(
        (0..reps)
            .map(|_| {
                let start = Instant::now();
                std::hint::black_box(f());
                start.elapsed()
            })
            .collect(),
    );
    let cpu = median(
        (0..reps)
            .map(|_| {
                single.install(|| {
                    // The kernel's per-thread counter advances in scheduler ticks, so repeat
                    // until at least CPU_SAMPLE_MIN has run and divide.
                    let start = thread_cpu();
                    let mut runs = 0u32;
                    while runs == 0 || thread_cpu() - start < CPU_SAMPLE_MIN {
                        std::hint::black_box(f());
                        runs += 1;
                    }
                    (thread_cpu() - start) / runs
                })
            })
            .collect(),
    );
    Timing { wall, cpu }
}

fn ms(d: Duration) -> String {
    let x = d.as_secs_f64() * 1e3;
    if x >= 100.0 {
        format!("{x:.0} ms")
    } else if x >= 1.0 {
        format!("{x:.2} ms")
    } else {
        format!("{:.1} us", x * 1e3)
    }
}

fn point(rng: &mut ChaCha8Rng) -> Point {
    Point::new(rng.gen_range(0.0..200.0), rng.gen_range(0.0..200.0))
}

/// Recognition by range with the quality of each entry drawn from U[0.5, 1].
fn with_quality(q: &Recognitions, rng: &mut ChaCha8Rng) -> Vec<Vec<Recognition>> {
    q.rows()
        .iter()
        .map(|row| {
            row.iter()
                .map(|r| random_quality(r.landmark, rng))
                .collect()
        })
        .collect()
}

/// A recognition of `landmark` with a quality drawn from U[0.5, 1].
fn random_quality(landmark: LandmarkId, rng: &mut ChaCha8Rng) -> Recognition {
    Recognition::new(landmark, Quality(rng.gen_range(5_000..=QUALITY_ONE)))
}

fn ledger_alpha(n: usize, rng: &mut ChaCha8Rng) -> Alpha {
    let rows = (0..n)
        .map(|i| {
            let mut partners: Vec<u32> = (0..ALPHA_PARTNERS.min(n.saturating_sub(1)))
                .map(|_| rng.gen_range(0..n as u32))
                .filter(|&j| j as usize != i)
                .collect();
            partners.sort_unstable();
            partners.dedup();
            partners
                .into_iter()
                .map(|j| (RobotId(j), f64::from(rng.gen_range(1u32..=10)) / 10.0))
                .collect()
        })
        .collect();
    Alpha::sparse(rows, n).unwrap()
}

struct Row {
    size: String,
    case: &'static str,
    timing: Timing,
    note: String,
}

/// The rows that 1% of robots get after moving (teleport or a step), keeping the quality of
/// landmarks they still see.
fn moved_rows(
    rows: &mut [Vec<Recognition>],
    positions: &mut [Point],
    landmarks: &[Point],
    range: f64,
    step: Option<f64>,
    rng: &mut ChaCha8Rng,
) -> Vec<(RobotId, Vec<Recognition>)> {
    let n = positions.len();
    let who: Vec<usize> = (0..(n / 100).max(1)).map(|_| rng.gen_range(0..n)).collect();
    let moved: Vec<Point> = who
        .iter()
        .map(|&i| match step {
            None => point(rng),
            Some(s) => {
                let a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
                let p = positions[i];
                Point::new(
                    (p.x + s * a.cos()).clamp(0.0, 200.0),
                    (p.y + s * a.sin()).clamp(0.0, 200.0),
                )
            }
        })
        .collect();
    let seen = Recognitions::by_range(&moved, landmarks, &[], range);
    who.iter()
        .enumerate()
        .map(|(r, &i)| {
            positions[i] = moved[r];
            let old = &rows[i];
            let row = seen
                .row(r)
                .iter()
                .map(
                    |r| match old.binary_search_by_key(&r.landmark, |e| e.landmark) {
                        Ok(p) => old[p],
                        Err(_) => random_quality(r.landmark, rng),
                    },
                )
                .collect::<Vec<_>>();
            rows[i] = row.clone();
            (RobotId(i as u32), row)
        })
        .collect()
}

fn print_row(r: &Row) {
    println!(
        "{:<20} {:<30} {:>10} {:>10}  {}",
        r.size,
        r.case,
        ms(r.timing.cpu),
        ms(r.timing.wall),
        r.note
    );
}

/// Prints a row as soon as it is measured (long runs show progress) and keeps it for the
/// summary table at the end.
fn record(table: &mut Vec<Row>, row: Row) {
    print_row(&row);
    table.push(row);
}

/// Medians (seconds) of the numpy / scipy baseline on one world.
struct Baseline {
    numpy: Option<Timing>,
    numpy_gflops: f64,
    scipy: Timing,
    blas: String,
    versions: String,
}

/// The Python of scripts/bench_env.sh: `NAVCHAIN_BENCH_PYTHON`, else `.venv-bench` at the
/// repository root.
fn bench_python() -> std::path::PathBuf {
    std::env::var_os("NAVCHAIN_BENCH_PYTHON").map_or_else(
        || std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv-bench/bin/python"),
        std::path::PathBuf::from,
    )
}

/// Writes Q and D as raw arrays (the layout scoring_baseline.py reads) and times numpy's dense
/// and scipy's sparse `Q D Q^T` on them.
fn baseline(q: &Recognitions, d: &[f64], reps: usize, dense: bool) -> Result<Baseline, String> {
    let python = bench_python();
    if !python.exists() {
        return Err(format!(
            "{} is absent (run scripts/bench_env.sh); only navchain's figures are printed",
            python.display()
        ));
    }
    let d_units = distinctiveness_units(d).ok_or("d is not in 1/10000 units")?;
    let dir = std::env::temp_dir().join(format!("navchain-scoring-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let mut rows = Vec::with_capacity(q.nnz() * 4);
    let mut cols = Vec::with_capacity(q.nnz() * 4);
    let mut qs = Vec::with_capacity(q.nnz() * 2);
    for (i, row) in q.rows().iter().enumerate() {
        for r in row {
            rows.extend_from_slice(&(i as u32).to_le_bytes());
            cols.extend_from_slice(&r.landmark.0.to_le_bytes());
            qs.extend_from_slice(&r.quality.0.to_le_bytes());
        }
    }
    let shape: Vec<u8> = [q.robots() as u64, q.landmarks() as u64, q.nnz() as u64]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let ds: Vec<u8> = d_units.iter().flat_map(|x| x.to_le_bytes()).collect();
    for (name, bytes) in [
        ("shape", &shape),
        ("rows", &rows),
        ("cols", &cols),
        ("q", &qs),
        ("d", &ds),
    ] {
        std::fs::write(dir.join(name), bytes).map_err(|e| e.to_string())?;
    }
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/scoring_baseline.py");
    // Default BLAS threads for the wall times, one thread for the CPU times.
    let run = |one_thread: bool| -> Result<serde_json::Value, String> {
        let mut cmd = std::process::Command::new(&python);
        cmd.arg(&script).arg(&dir).arg(reps.to_string());
        if dense {
            cmd.arg("--dense");
        }
        if one_thread {
            cmd.env("OPENBLAS_NUM_THREADS", "1")
                .env("OMP_NUM_THREADS", "1");
        }
        let out = cmd.output().map_err(|e| e.to_string())?;
        if !out.status.success() {
            return Err(String::from_utf8_lossy(&out.stderr).trim().to_string());
        }
        serde_json::from_slice(&out.stdout).map_err(|e| format!("baseline output: {e}"))
    };
    let (v, one) = (run(false), run(true));
    let _ = std::fs::remove_dir_all(&dir);
    let (v, one) = (v?, one?);
    let secs = |x: &serde_json::Value| Duration::from_secs_f64(x.as_f64().unwrap_or(0.0));
    Ok(Baseline {
        numpy: v["numpy_dense_s"].as_f64().map(|_| Timing {
            wall: secs(&v["numpy_dense_s"]),
            cpu: secs(&one["numpy_dense_cpu_s"]),
        }),
        numpy_gflops: v["numpy_gflops"].as_f64().unwrap_or(0.0),
        scipy: Timing {
            wall: secs(&v["scipy_sparse_s"]),
            cpu: secs(&one["scipy_sparse_cpu_s"]),
        },
        blas: format!(
            "numpy {} {}",
            v["numpy"].as_str().unwrap_or("?"),
            v["blas"].as_str().unwrap_or("?")
        ),
        versions: v["scipy"].as_str().unwrap_or("?").to_string(),
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let case_filter = args
        .iter()
        .position(|a| a == "--case")
        .and_then(|p| args.get(p + 1))
        .cloned();
    let want = |case: &str| {
        case_filter
            .as_ref()
            .is_none_or(|c| case.contains(c.as_str()))
    };
    let filter = args
        .iter()
        .enumerate()
        .find(|(p, a)| !a.starts_with('-') && (*p == 0 || args[p - 1] != "--case"))
        .map(|(_, a)| a.clone());
    let reps = |big: bool| {
        if quick {
            3
        } else if big {
            5
        } else {
            21
        }
    };
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut table: Vec<Row> = Vec::new();
    let load = || {
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
            .to_string()
    };
    println!(
        "threads: {}, load average at start: {}",
        rayon::current_num_threads(),
        load()
    );
    for (n, m, range) in SIZES {
        let size = format!("{n}x{m} r{range}");
        if filter
            .as_ref()
            .is_some_and(|f| !size.starts_with(f.as_str()))
        {
            continue;
        }
        let big = n >= 1000;
        let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
        let robots: Vec<Point> = (0..n).map(|_| point(&mut rng)).collect();
        let landmarks: Vec<Point> = (0..m).map(|_| point(&mut rng)).collect();
        let by_range = want("by_range").then(|| {
            time(&single, reps(big), || {
                Recognitions::by_range(&robots, &landmarks, &[], range)
            })
        });
        let q0 = Recognitions::by_range(&robots, &landmarks, &[], range);
        let q = Recognitions::new(n, m, with_quality(&q0, &mut rng)).unwrap();
        let stakes: Vec<f64> = (0..n).map(|_| rng.gen_range(1.0..10.0)).collect();
        let d = vec![1.0; m];
        let ones = Alpha::OffDiagonalOnes;
        let ledger = ledger_alpha(n, &mut rng);
        let input_ones = ScoreInput::new(&stakes, &d, &q, &ones).unwrap();
        let input = ScoreInput::new(&stakes, &d, &q, &ledger).unwrap();
        let mut push = |case, timing, note: String| {
            record(
                &mut table,
                Row {
                    size: size.clone(),
                    case,
                    timing,
                    note,
                },
            )
        };
        if let Some(by_range) = by_range {
            push(
                "by_range (build Q)",
                by_range,
                format!("nnz {}, density {:.4}", q.nnz(), q.density()),
            );
        }

        // Reference: full at the small size, else a sampled estimate.
        if !want("reference") {
        } else if n <= 200 {
            let t = time(&single, if quick { 1 } else { 3 }, || {
                reference::score(&input_ones)
            });
            push("reference (all outputs)", t, "measured, full".to_string());
        } else {
            let t = time(&single, 1, || {
                (0..REFERENCE_SAMPLE)
                    .map(|i| reference::navigability_of(&input_ones, i))
                    .sum::<f64>()
            });
            push(
                "reference (N only)",
                t.scale(n as f64 / REFERENCE_SAMPLE as f64),
                format!("estimate: {REFERENCE_SAMPLE} robots measured, x n/{REFERENCE_SAMPLE}"),
            );
        }
        if want("fast N, alpha=1") {
            let t = time(&single, reps(big) * 4, || {
                fast::score(&input_ones, Outputs::NAVIGABILITY)
            });
            push("fast N, alpha=1", t, "column sums, O(nnz)".to_string());
        }
        // The full recompute is also the yardstick of the incremental rows.
        let need_full = [
            "fast N, ledger alpha",
            "incremental 1% teleport",
            "incremental 1% step 1",
        ]
        .iter()
        .any(|c| want(c));
        let t_full = need_full.then(|| {
            let t = time(&single, reps(big), || {
                fast::score(&input, Outputs::NAVIGABILITY)
            });
            push(
                "fast N, ledger alpha",
                t,
                format!("{:?} path", fast::choose(&input, Outputs::NAVIGABILITY)),
            );
            t
        });
        let mut ours_pairs: Option<Timing> = None;
        if n <= 2000 && want("fast all pairs (sparse)") {
            let t = time(&single, reps(big), || {
                fast::score_with(&input_ones, Outputs::ALL, Strategy::Sparse)
            });
            let exact = PairSums::new(&input_ones).is_some();
            push(
                "fast all pairs (sparse)",
                t,
                format!(
                    "n x n common + consensus, {}",
                    if exact {
                        "exact integers"
                    } else {
                        "float (not exact)"
                    }
                ),
            );
            ours_pairs = Some(t);
        }
        if n <= 2000 && want("fast all pairs (sparse float)") {
            let t = time(&single, reps(big), || {
                fast::score_with(&input_ones, Outputs::ALL, Strategy::SparseFloat)
            });
            push(
                "fast all pairs (sparse float)",
                t,
                "the float path before the exact kernel".to_string(),
            );
        }
        if n <= 1000 && want("fast all pairs (dense)") {
            let t = time(&single, if quick { 1 } else { 3 }, || {
                fast::score_with(&input_ones, Outputs::ALL, Strategy::Dense)
            });
            // Multiply-adds of the upper triangle, n (n - 1) / 2 pairs x m landmarks.
            let macs = (n * (n - 1) / 2 * m) as f64;
            push(
                "fast all pairs (dense)",
                t,
                format!(
                    "exact Q D Q^T, {:.1} GMAC/s wall, {:.1} GMAC/s CPU (incl. counts)",
                    macs / t.wall.as_secs_f64() / 1e9,
                    macs / t.cpu.as_secs_f64() / 1e9
                ),
            );
            let t = time(&single, if quick { 1 } else { 3 }, || {
                PairSums::new_dense(&input_ones)
            });
            let rate = |t: Timing, path: navchain_simd::Path| {
                format!(
                    "PairSums::new_dense_on({}): {:.1} GMAC/s wall ({:.1} GFLOP/s), {:.1} GMAC/s CPU",
                    path.name(),
                    macs / t.wall.as_secs_f64() / 1e9,
                    2.0 * macs / t.wall.as_secs_f64() / 1e9,
                    macs / t.cpu.as_secs_f64() / 1e9
                )
            };
            push(
                "fast all pairs (dense kernel)",
                t,
                rate(t, navchain_simd::Path::best()),
            );
            // The same kernel on the baseline's SSE2, for the ratio in the same run.
            if navchain_simd::Path::best() != navchain_simd::Path::Baseline {
                let path = navchain_simd::Path::Baseline;
                let t = time(&single, if quick { 1 } else { 3 }, || {
                    PairSums::new_dense_on(&input_ones, path)
                });
                push("fast all pairs (dense kernel, baseline)", t, rate(t, path));
            }
        }
        if n <= 1000 && want("fast all pairs (dense float)") {
            let t = time(&single, 1, || {
                fast::score_with(&input_ones, Outputs::ALL, Strategy::DenseFloat)
            });
            push(
                "fast all pairs (dense float)",
                t,
                "the float dense path before the exact kernel".to_string(),
            );
        }
        if n > 2000 && want("fast all pairs (shared_pairs)") {
            let t = time(&single, reps(big), || fast::shared_pairs(&input_ones));
            let pairs: usize = fast::shared_pairs(&input_ones).iter().map(Vec::len).sum();
            push(
                "fast all pairs (shared_pairs)",
                t,
                format!("{pairs} ordered pairs, sparse list"),
            );
            ours_pairs = Some(t);
        }
        if n > 2000 && want("fast all pairs (shared_pairs float)") {
            let t = time(&single, reps(big), || fast::shared_pairs_float(&input_ones));
            push(
                "fast all pairs (shared_pairs float)",
                t,
                "the float list before the exact kernel".to_string(),
            );
        }
        // numpy / scipy on the same matrices, right after ours (same load).
        if let Some(ours) = ours_pairs
            && want("all pairs (baseline)")
        {
            let dense = n * m <= 50_000_000;
            match baseline(&q, &d, if quick { 3 } else { 5 }, dense) {
                Err(why) => println!("{size}: numpy/scipy baseline not run: {why}"),
                Ok(b) => {
                    // How many times faster ours is: wall against wall (default threads on
                    // both sides), CPU against CPU (one thread on both sides).
                    let ratio = |t: Timing| {
                        format!(
                            "ours {:.2}x faster wall, {:.2}x CPU",
                            t.wall.as_secs_f64() / ours.wall.as_secs_f64(),
                            t.cpu.as_secs_f64() / ours.cpu.as_secs_f64()
                        )
                    };
                    if let Some(t) = b.numpy {
                        push(
                            "all pairs: numpy dense",
                            t,
                            format!(
                                "(Q*D) @ Q.T f64, {:.0} GFLOP/s wall, {}; {}",
                                b.numpy_gflops,
                                b.blas,
                                ratio(t)
                            ),
                        );
                    }
                    push(
                        "all pairs: scipy sparse",
                        b.scipy,
                        format!(
                            "Q @ diags(D) @ Q.T CSR, scipy {}; {}",
                            b.versions,
                            ratio(b.scipy)
                        ),
                    );
                }
            }
        }

        // Incremental: 1% of robots change. Batches are made first, then applied back to
        // back (sequential code), so CPU time covers many updates.
        for (case, step) in [
            ("incremental 1% teleport", None),
            ("incremental 1% step 1", Some(1.0)),
        ] {
            if !want(case) {
                continue;
            }
            let mut scorer = IncrementalScorer::new(&input);
            let mut positions = robots.clone();
            let mut rows = q.rows().to_vec();
            let batches_n = (INCREMENTAL_BATCHES_TIMES_N / n).max(20);
            let batches: Vec<_> = (0..batches_n)
                .map(|_| moved_rows(&mut rows, &mut positions, &landmarks, range, step, &mut rng))
                .collect();
            let (start, cpu) = (Instant::now(), thread_cpu());
            for updates in &batches {
                scorer.update(updates).unwrap();
            }
            let t = Timing {
                wall: start.elapsed() / batches_n as u32,
                cpu: (thread_cpu() - cpu) / batches_n as u32,
            };
            let full_cpu = t_full.map_or(Duration::ZERO, |t| t.cpu);
            let ratio = full_cpu.as_secs_f64() / t.cpu.as_secs_f64().max(1e-9);
            push(
                case,
                t,
                format!(
                    "{} robots; {ratio:.0}x less CPU than fast N, ledger alpha",
                    (n / 100).max(1)
                ),
            );
        }
    }
    // Where the dense path overtakes the sparse one (sets fast::DENSE_DENSITY_MIN).
    if filter.is_none() || filter.as_deref() == Some("crossover") {
        for range in [30.0, 40.0, 50.0, 70.0, 90.0, 120.0, 300.0] {
            let (n, m) = (300, 3000);
            let mut rng = ChaCha8Rng::seed_from_u64(range as u64);
            let robots: Vec<Point> = (0..n).map(|_| point(&mut rng)).collect();
            let landmarks: Vec<Point> = (0..m).map(|_| point(&mut rng)).collect();
            let q0 = Recognitions::by_range(&robots, &landmarks, &[], range);
            let q = Recognitions::new(n, m, with_quality(&q0, &mut rng)).unwrap();
            let (stakes, d, ones) = (vec![1.0; n], vec![1.0; m], Alpha::OffDiagonalOnes);
            let input = ScoreInput::new(&stakes, &d, &q, &ones).unwrap();
            let reps = if quick { 1 } else { 5 };
            let sparse = time(&single, reps, || {
                fast::score_with(&input, Outputs::ALL, Strategy::Sparse)
            });
            let dense = time(&single, reps, || {
                fast::score_with(&input, Outputs::ALL, Strategy::Dense)
            });
            let size = format!("{n}x{m} r{range}");
            let note = format!(
                "density {:.3}; dense/sparse CPU {:.2}",
                q.density(),
                dense.cpu.as_secs_f64() / sparse.cpu.as_secs_f64()
            );
            record(
                &mut table,
                Row {
                    size: size.clone(),
                    case: "crossover: sparse all",
                    timing: sparse,
                    note: note.clone(),
                },
            );
            record(
                &mut table,
                Row {
                    size,
                    case: "crossover: dense all",
                    timing: dense,
                    note,
                },
            );
        }
    }
    println!("load average at end: {}", load());
    println!(
        "{:<20} {:<30} {:>10} {:>10}  note",
        "size", "case", "CPU 1 thr", "wall"
    );
    table.iter().for_each(print_row);
}
