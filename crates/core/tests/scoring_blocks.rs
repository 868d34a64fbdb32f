//! The fast paths on worlds larger than the proptests draw: enough robots that the sparse
//! scatter spans several row blocks (at 400 robots a block is 163 rows, see
//! `fast::scatter_rows`) and the incremental scorer takes both of its update
//! paths. Each is checked against the literal loops and across thread counts.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_core::scoring::fast::{self, Strategy as Path};
use navchain_core::scoring::reference;
use navchain_core::{
    Alpha, IncrementalScorer, LandmarkId, Outputs, Recognition, Recognitions, RobotId, ScoreInput,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod world_support;
use world_support::{World, sparse_alpha};

const RELATIVE: f64 = 1e-9;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= RELATIVE * a.abs().max(b.abs())
}

fn random_row(rng: &mut ChaCha8Rng, m: usize, p: f64) -> Vec<Recognition> {
    let mut row = Vec::new();
    for k in 0..m {
        if rng.gen_bool(p) {
            let q = rng.gen_range(0.05..=1.0);
            row.extend(Recognition::from_f64(LandmarkId(k as u32), q));
        }
    }
    row
}

/// n robots, m landmarks, each entry present with probability p; a sparse alpha with about
/// `partners` entries per row (or 1 off the diagonal when `partners` is 0).
fn world(seed: u64, n: usize, m: usize, p: f64, partners: usize) -> World {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows = (0..n).map(|_| random_row(&mut rng, m, p)).collect();
    let q = Recognitions::new(n, m, rows).unwrap();
    let stakes = (0..n).map(|_| rng.gen_range(0.5..5.0)).collect();
    let d = (0..m).map(|_| rng.gen_range(0.1..=1.0)).collect();
    let alpha = if partners == 0 {
        Alpha::OffDiagonalOnes
    } else {
        sparse_alpha(&mut rng, n, partners, 0)
    };
    World {
        stakes,
        d,
        q,
        alpha,
    }
}

// Sparse (three row blocks), dense and the edge list all equal the literal loops on a
// 400-robot world, for both alpha shapes.
#[test]
fn multi_block_paths_equal_reference() {
    for (seed, partners) in [(1, 0), (2, 6)] {
        let w = world(seed, 400, 80, 0.25, partners);
        let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
        let want = reference::score(&input);
        for path in [Path::Sparse, Path::Dense, Path::Auto] {
            let got = fast::score_with(&input, Outputs::ALL, path);
            assert_eq!(got.common_landmarks, want.common_landmarks, "{path:?}");
            let (gc, wc) = (got.consensus.unwrap(), want.consensus.clone().unwrap());
            for (i, (g, r)) in gc.iter().zip(&wc).enumerate() {
                for (j, (a, b)) in g.iter().zip(r).enumerate() {
                    assert!(close(*a, *b), "{path:?} consensus[{i}][{j}]: {a} vs {b}");
                }
            }
            for (i, (a, b)) in got.navigability.iter().zip(&want.navigability).enumerate() {
                assert!(close(*a, *b), "{path:?} navigability[{i}]: {a} vs {b}");
            }
            let nav = fast::score_with(&input, Outputs::NAVIGABILITY, path).navigability;
            for (i, (a, b)) in nav.iter().zip(&want.navigability).enumerate() {
                assert!(close(*a, *b), "{path:?} N only [{i}]: {a} vs {b}");
            }
        }
        let (common, consensus) = (
            want.common_landmarks.clone().unwrap(),
            want.consensus.clone().unwrap(),
        );
        for (i, list) in fast::shared_pairs(&input).iter().enumerate() {
            let listed: Vec<usize> = list.iter().map(|e| e.other.index()).collect();
            let expected: Vec<usize> = (0..400).filter(|&j| common[i][j] > 0).collect();
            assert_eq!(listed, expected, "shared_pairs[{i}]");
            for e in list {
                assert_eq!(e.common_landmarks, common[i][e.other.index()]);
                assert!(close(e.consensus, consensus[i][e.other.index()]));
            }
        }
    }
}

// Every output of every path is bit-identical on 1 and 2 threads for a multi-block world.
#[test]
fn multi_block_bits_do_not_depend_on_threads() {
    let w = world(3, 400, 100, 0.2, 8);
    let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let all = fast::score_with(&input, Outputs::ALL, Path::Sparse);
            let nav = fast::score(&input, Outputs::NAVIGABILITY).navigability;
            let pairs: Vec<Vec<(u32, u32, u64)>> = fast::shared_pairs(&input)
                .iter()
                .map(|l| {
                    l.iter()
                        .map(|e| (e.other.0, e.common_landmarks, e.consensus.to_bits()))
                        .collect()
                })
                .collect();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let consensus: Vec<Vec<u64>> = all.consensus.unwrap().iter().map(|r| bits(r)).collect();
            (bits(&all.navigability), consensus, bits(&nav), pairs)
        })
    };
    assert_eq!(run(1), run(2));
}

// Moving 1 robot in 50 (a teleport changes every entry, a small step a few) keeps the
// incremental scorer equal to the literal loops, and bit-identical to a fresh build.
#[test]
fn incremental_large_updates_equal_full() {
    for partners in [0, 5] {
        let w = world(4, 120, 150, 0.3, partners);
        let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
        let mut scorer = IncrementalScorer::new(&input);
        let mut rows = w.q.rows().to_vec();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for round in 0..6 {
            let changed: Vec<(RobotId, Vec<Recognition>)> = (0..3)
                .map(|_| {
                    let c = rng.gen_range(0..120);
                    let row = if round % 2 == 0 {
                        random_row(&mut rng, 150, 0.3)
                    } else {
                        // A small step: drop one entry and add one.
                        let mut row = rows[c].clone();
                        if !row.is_empty() {
                            row.remove(rng.gen_range(0..row.len()));
                        }
                        let k = rng.gen_range(0..150u32);
                        if !row.iter().any(|e| e.landmark == LandmarkId(k)) {
                            row.extend(Recognition::from_f64(LandmarkId(k), 0.7));
                        }
                        row
                    };
                    rows[c] = row.clone();
                    (RobotId(c as u32), row)
                })
                .collect();
            scorer.update(&changed).unwrap();
        }
        let q2 = Recognitions::new(120, 150, rows).unwrap();
        let input2 = ScoreInput::new(&w.stakes, &w.d, &q2, &w.alpha).unwrap();
        let want = reference::navigability(&input2);
        for (i, (a, b)) in scorer.navigability().iter().zip(&want).enumerate() {
            assert!(close(*a, *b), "partners {partners}: N[{i}] {a} vs {b}");
        }
        let fresh = IncrementalScorer::new(&input2);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(scorer.navigability()), bits(fresh.navigability()));
    }
}
