//! Scoring benchmarks at the sizes of issue #2, printed as a table of medians.
//!
//! `cargo bench -p navchain-core --bench scoring` (release profile). Optional arguments:
//! `--quick` (fewer repetitions) and a size filter such as `1000x10000`.
//!
//! Worlds: robots and landmarks uniform in 200 x 200, recognition by range, quality U[0.5, 1],
//! distinctiveness 1, stakes U[1, 10]. For each size it measures
//! - `by_range`: building Q from positions (grid + rayon);
//! - `reference`: the literal loops of eqs. (2)-(3); run in full at the smallest size, and at
//!   the larger ones a sampled estimate: `navigability_of` for a few robots, times n / sample;
//! - `fast N, alpha=1`: navigability with alpha 1 off the diagonal (column sums, O(nnz));
//! - `fast N, ledger alpha`: navigability with a sparse alpha of 32 partners per robot, which
//!   forms every pair sum (sparse path);
//! - `fast all pairs`: the n x n matrices of common counts and consensus (sparse path; the
//!   dense path is also timed where it fits), or at 10000 robots the sparse pair list
//!   (`shared_pairs`), since the matrices would take 1.2 GB;
//! - `incremental`: 1% of robots change, updated by `IncrementalScorer::update`, against the
//!   full recompute `fast N, ledger alpha`; once with robots that teleport (every entry of
//!   their rows changes) and once with robots that step 1 unit (most entries stay).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::{Duration, Instant};

use navchain_core::scoring::fast::{self, Strategy};
use navchain_core::scoring::reference;
use navchain_core::{
    Alpha, IncrementalScorer, LandmarkId, Outputs, Point, Recognitions, RobotId, ScoreInput,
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
/// Robots sampled for the reference estimate at the larger sizes.
const REFERENCE_SAMPLE: usize = 2;

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// Median wall time of `f` over `reps` runs (at least one).
fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> Duration {
    let runs = (0..reps.max(1))
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(f());
            start.elapsed()
        })
        .collect();
    median(runs)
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
fn with_quality(q: &Recognitions, rng: &mut ChaCha8Rng) -> Vec<Vec<(LandmarkId, f64)>> {
    q.rows()
        .iter()
        .map(|row| {
            row.iter()
                .map(|&(l, _)| (l, rng.gen_range(0.5..=1.0)))
                .collect()
        })
        .collect()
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
    median: Duration,
    note: String,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let filter = args
        .iter()
        .find(|a| a.contains('x') && !a.starts_with('-'))
        .cloned();
    let reps = |big: bool| {
        if quick {
            3
        } else if big {
            5
        } else {
            21
        }
    };
    let mut table: Vec<Row> = Vec::new();
    println!("threads: {}", rayon::current_num_threads());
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
        let by_range = time(reps(big), || {
            Recognitions::by_range(&robots, &landmarks, &[], range)
        });
        let q0 = Recognitions::by_range(&robots, &landmarks, &[], range);
        let q = Recognitions::new(n, m, with_quality(&q0, &mut rng)).unwrap();
        let stakes: Vec<f64> = (0..n).map(|_| rng.gen_range(1.0..10.0)).collect();
        let d = vec![1.0; m];
        let ones = Alpha::OffDiagonalOnes;
        let ledger = ledger_alpha(n, &mut rng);
        let input_ones = ScoreInput::new(&stakes, &d, &q, &ones).unwrap();
        let input = ScoreInput::new(&stakes, &d, &q, &ledger).unwrap();
        let mut push = |case, median, note: String| {
            table.push(Row {
                size: size.clone(),
                case,
                median,
                note,
            })
        };
        push(
            "by_range (build Q)",
            by_range,
            format!("nnz {}, density {:.4}", q.nnz(), q.density()),
        );

        // Reference: full at the small size, else a sampled estimate.
        if n <= 200 {
            let t = time(if quick { 1 } else { 3 }, || reference::score(&input_ones));
            push("reference (all outputs)", t, "measured, full".to_string());
        } else {
            let t = time(1, || {
                (0..REFERENCE_SAMPLE)
                    .map(|i| reference::navigability_of(&input_ones, i))
                    .sum::<f64>()
            });
            let est = t.mul_f64(n as f64 / REFERENCE_SAMPLE as f64);
            push(
                "reference (N only)",
                est,
                format!("estimate: {REFERENCE_SAMPLE} robots measured, x n/{REFERENCE_SAMPLE}"),
            );
        }
        let t_cols = time(reps(big) * 4, || {
            fast::score(&input_ones, Outputs::NAVIGABILITY)
        });
        push("fast N, alpha=1", t_cols, "column sums, O(nnz)".to_string());
        let t_full = time(reps(big), || fast::score(&input, Outputs::NAVIGABILITY));
        push(
            "fast N, ledger alpha",
            t_full,
            format!("{:?} path", fast::choose(&input, Outputs::NAVIGABILITY)),
        );
        if n <= 2000 {
            let t = time(reps(big), || {
                fast::score_with(&input_ones, Outputs::ALL, Strategy::Sparse)
            });
            push(
                "fast all pairs (sparse)",
                t,
                "n x n common + consensus".to_string(),
            );
            if n <= 1000 {
                let t = time(if quick { 1 } else { 3 }, || {
                    fast::score_with(&input_ones, Outputs::ALL, Strategy::Dense)
                });
                push(
                    "fast all pairs (dense)",
                    t,
                    "n x n, Q D Q^T blocked".to_string(),
                );
            }
        } else {
            let t = time(reps(big), || fast::shared_pairs(&input_ones));
            let pairs: usize = fast::shared_pairs(&input_ones).iter().map(Vec::len).sum();
            push(
                "fast all pairs (shared_pairs)",
                t,
                format!("{pairs} ordered pairs, sparse list"),
            );
        }

        // Incremental: 1% of robots change.
        let changed = (n / 100).max(1);
        for (case, step) in [
            ("incremental 1% teleport", None),
            ("incremental 1% step 1", Some(1.0)),
        ] {
            let mut scorer = IncrementalScorer::new(&input);
            let mut runs = Vec::new();
            let mut positions = robots.clone();
            for _ in 0..reps(big).max(5) {
                let who: Vec<usize> = (0..changed).map(|_| rng.gen_range(0..n)).collect();
                let moved: Vec<Point> = who
                    .iter()
                    .map(|&i| match step {
                        None => point(&mut rng),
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
                let seen = Recognitions::by_range(&moved, &landmarks, &[], range);
                // Landmarks still seen keep their quality; new ones draw a fresh one.
                let updates: Vec<(RobotId, Vec<(LandmarkId, f64)>)> = who
                    .iter()
                    .enumerate()
                    .map(|(r, &i)| {
                        let old = scorer.row(i);
                        let row = seen
                            .row(r)
                            .iter()
                            .map(|&(l, _)| match old.binary_search_by_key(&l, |e| e.0) {
                                Ok(p) => old[p],
                                Err(_) => (l, rng.gen_range(0.5..=1.0)),
                            })
                            .collect();
                        (RobotId(i as u32), row)
                    })
                    .collect();
                for (r, &i) in who.iter().enumerate() {
                    positions[i] = moved[r];
                }
                let start = Instant::now();
                scorer.update(&updates).unwrap();
                runs.push(start.elapsed());
            }
            let t = median(runs);
            let ratio = t_full.as_secs_f64() / t.as_secs_f64();
            push(
                case,
                t,
                format!("{changed} robots; {ratio:.0}x faster than fast N, ledger alpha"),
            );
        }
    }
    println!("{:<22} {:<30} {:>10}  note", "size", "case", "median");
    for r in &table {
        println!(
            "{:<22} {:<30} {:>10}  {}",
            r.size,
            r.case,
            ms(r.median),
            r.note
        );
    }
}
