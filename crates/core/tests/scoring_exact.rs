//! The exact integer pair sums (`scoring::exact`): equal to a literal integer triple loop,
//! bit-identical across thread counts, equal to the reference within float rounding, and
//! refused (so the float path runs) past their documented bound or for a distinctiveness that
//! is not in 1/10000 units.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_core::scoring::exact::{PairSums, distinctiveness_units};
use navchain_core::scoring::fast::{self, Strategy};
use navchain_core::scoring::reference;
use navchain_core::{
    Alpha, LandmarkId, Outputs, Quality, Recognition, Recognitions, ScoreInput, Scores,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod world_support;
use world_support::{World, sparse_alpha};

/// n robots, m landmarks, each entry present with probability p, qualities and d in whole
/// 1/10000 units (as the ledger's are); alpha sparse with a few partners, or 1 off the diagonal.
fn world(seed: u64, n: usize, m: usize, p: f64, partnered: bool) -> World {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows = (0..n)
        .map(|_| {
            let mut row = Vec::new();
            for k in 0..m {
                if rng.gen_bool(p) {
                    let quality = Quality(rng.gen_range(1..=10_000));
                    row.push(Recognition::new(LandmarkId(k as u32), quality));
                }
            }
            row
        })
        .collect();
    let q = Recognitions::new(n, m, rows).unwrap();
    let stakes = (0..n).map(|_| rng.gen_range(0.5..5.0)).collect();
    let d = (0..m)
        .map(|_| Quality(rng.gen_range(1..=10_000)).to_f64())
        .collect();
    let alpha = if partnered {
        sparse_alpha(&mut rng, n, 6, 1)
    } else {
        Alpha::OffDiagonalOnes
    };
    World {
        stakes,
        d,
        q,
        alpha,
    }
}

/// `sum_k d_k q_ik q_jk` and the common count by the literal loop over landmarks, in u128.
fn literal(q: &Recognitions, d: &[u16], i: usize, j: usize) -> (u128, u32) {
    let (mut sum, mut count) = (0u128, 0u32);
    for a in q.row(i) {
        if let Some(b) = q.row(j).iter().find(|b| b.landmark == a.landmark) {
            let k = a.landmark.index();
            sum += u128::from(d[k]) * u128::from(a.quality.0) * u128::from(b.quality.0);
            count += 1;
        }
    }
    (sum, count)
}

/// Every pair's packed sum and count equal the literal loop's; returns how many pairs share a
/// landmark.
fn assert_literal(q: &Recognitions, d: &[u16], sums: &PairSums) -> usize {
    let n = q.robots();
    let mut nonzero = 0;
    for i in 0..n {
        for j in 0..n {
            let (s, c) = if i == j { (0, 0) } else { literal(q, d, i, j) };
            assert_eq!(
                u128::from(sums.sum(i, j)),
                s,
                "S_int[{i}][{j}] of {n} robots"
            );
            assert_eq!(sums.count(i, j), c, "count[{i}][{j}] of {n} robots");
            nonzero += usize::from(c > 0);
        }
    }
    nonzero
}

/// Navigability and consensus as bit patterns, and the counts.
type Bits = (Vec<u64>, Vec<Vec<u64>>, Option<Vec<Vec<u32>>>);

fn bits(scores: &Scores) -> Bits {
    (
        scores.navigability.iter().map(|v| v.to_bits()).collect(),
        scores
            .consensus
            .as_ref()
            .unwrap()
            .iter()
            .map(|r| r.iter().map(|v| v.to_bits()).collect())
            .collect(),
        scores.common_landmarks.clone(),
    )
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

// The packed sums equal the literal integer loop for every pair, at a size that spans several
// scatter blocks (400 robots: 163 rows per block).
#[test]
fn pair_sums_equal_literal_integer_loop() {
    let w = world(7, 400, 90, 0.2, false);
    let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
    let d = distinctiveness_units(&w.d).unwrap();
    let sums = PairSums::new(&input).expect("within the exact bound");
    assert_eq!(sums.robots(), 400);
    // The dense kernel gives the same integers.
    assert!(
        PairSums::new_dense(&input).unwrap() == sums,
        "dense == sparse"
    );
    let nonzero = assert_literal(&w.q, &d, &sums);
    assert!(nonzero > 10_000, "the world has pairs ({nonzero})");
}

// The dense kernel on each SIMD path over several k-blocks (513 to 1300 landmarks against
// dense::K_BLOCK = 512) and row blocks, with robot counts below a tile's 8 rows, at a multiple
// of 8 and 32, and at each remainder mod 4 and 8: the same sums as the sparse kernel and the
// literal loop, bit for bit. Rows that hold
// only the first or only the last landmarks walk the packing's per-row cursors to their ends.
#[test]
fn dense_paths_agree_over_several_k_blocks() {
    use navchain_simd::Path;
    for (seed, n, m, p) in [
        (21, 77, 1300, 0.3),
        (22, 41, 1025, 0.9),
        (23, 9, 513, 0.5),
        (24, 6, 600, 0.5),
        (25, 64, 520, 0.4),
        (26, 34, 1030, 0.2),
    ] {
        let mut w = world(seed, n, m, p, false);
        let mut rows: Vec<Vec<Recognition>> = w.q.rows().to_vec();
        rows[0] = (0..5)
            .map(|k| Recognition::new(LandmarkId(k), Quality(10_000)))
            .collect();
        rows[1] = (m as u32 - 5..m as u32)
            .map(|k| Recognition::new(LandmarkId(k), Quality(10_000)))
            .collect();
        rows[2].clear();
        w.q = Recognitions::new(n, m, rows).unwrap();
        let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
        let d = distinctiveness_units(&w.d).unwrap();
        let sums = PairSums::new(&input).unwrap();
        let paths: Vec<Path> = [Path::Baseline, Path::Avx2Fma]
            .into_iter()
            .filter_map(Path::available)
            .collect();
        for &path in &paths {
            let dense = PairSums::new_dense_on(&input, path).unwrap();
            assert!(dense == sums, "{path:?} dense == sparse, {n} x {m}");
        }
        assert_literal(&w.q, &d, &sums);
        // Robots 0 and 1 share no landmark (m > 10).
        assert_eq!(sums.count(0, 1), 0);
    }
}

// Between the two crossovers the choice follows the CPU only when the sums are exact (and then
// both paths give the same bits); off the 1/10000 grid it stays the input's alone.
#[test]
fn the_dense_choice_follows_the_cpu_only_for_exact_sums() {
    use navchain_simd::Path;
    let mut w = world(31, 60, 300, 0.45, false);
    let density = w.q.density();
    assert!(
        (fast::DENSE_EXACT_DENSITY_MIN..fast::DENSE_DENSITY_MIN).contains(&density),
        "density {density} lies between the crossovers"
    );
    let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
    let want = if Path::best() == Path::Avx2Fma {
        Strategy::Dense
    } else {
        Strategy::Sparse
    };
    assert_eq!(fast::choose(&input, Outputs::ALL), want);
    let chosen = bits(&fast::score(&input, Outputs::ALL));
    assert!(chosen == bits(&fast::score_with(&input, Outputs::ALL, Strategy::Sparse)));
    assert!(chosen == bits(&fast::score_with(&input, Outputs::ALL, Strategy::Dense)));
    // N alone with a dense alpha: the sparse path sums N in floating point, the dense one from
    // the exact sums, so the choice must be the input's alone.
    let n = w.stakes.len();
    let dense_alpha = Alpha::Dense(
        (0..n)
            .map(|i| (0..n).map(|j| if i == j { 0.0 } else { 0.5 }).collect())
            .collect(),
    );
    let input_n = ScoreInput::new(&w.stakes, &w.d, &w.q, &dense_alpha).unwrap();
    assert_eq!(
        fast::choose(&input_n, Outputs::NAVIGABILITY),
        Strategy::Sparse
    );
    for d in &mut w.d {
        *d *= 1.0 / 3.0;
    }
    let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
    assert_eq!(fast::choose(&input, Outputs::ALL), Strategy::Sparse);
}

// Sums and every output are bit-identical whatever the number of threads.
#[test]
fn exact_paths_are_bit_identical_across_thread_counts() {
    for (seed, sparse_alpha) in [(1, false), (2, true)] {
        let w = world(seed, 300, 120, 0.3, sparse_alpha);
        let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                (
                    PairSums::new(&input).unwrap(),
                    PairSums::new_dense(&input).unwrap(),
                    bits(&fast::score_with(&input, Outputs::ALL, Strategy::Sparse)),
                    bits(&fast::score_with(&input, Outputs::ALL, Strategy::Dense)),
                )
            })
        };
        let one = run(1);
        assert!(one.0 == one.1 && one.2 == one.3, "dense == sparse");
        for threads in [2, 3, 4, 7] {
            assert!(run(threads) == one, "{threads} threads differ from 1");
        }
    }
}

// The exact path agrees with the literal float loops of eqs. (2)-(3); counts exactly.
#[test]
fn exact_path_equals_reference() {
    for (seed, sparse_alpha) in [(3, false), (4, true)] {
        let w = world(seed, 150, 200, 0.25, sparse_alpha);
        let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
        assert!(PairSums::new(&input).is_some());
        let want = reference::score(&input);
        for strategy in [Strategy::Auto, Strategy::Sparse, Strategy::Dense] {
            let got = fast::score_with(&input, Outputs::ALL, strategy);
            assert_eq!(got.common_landmarks, want.common_landmarks);
            let (gc, wc) = (got.consensus.unwrap(), want.consensus.clone().unwrap());
            for (i, (a, b)) in gc.iter().zip(&wc).enumerate() {
                for (j, (x, y)) in a.iter().zip(b).enumerate() {
                    assert!(close(*x, *y), "C[{i}][{j}] {x} vs {y}");
                }
            }
            for (i, (x, y)) in got.navigability.iter().zip(&want.navigability).enumerate() {
                assert!(close(*x, *y), "N[{i}] {x} vs {y}");
            }
        }
    }
}

// A distinctiveness off the 1/10000 grid is refused, and the pair matrices come from the float
// path, still equal to the reference.
#[test]
fn off_grid_distinctiveness_falls_back_to_float() {
    let mut w = world(5, 60, 40, 0.3, false);
    w.d[3] = 0.123_456_7;
    assert!(distinctiveness_units(&w.d).is_none());
    let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
    assert!(PairSums::new(&input).is_none());
    let got = fast::score_with(&input, Outputs::ALL, Strategy::Sparse);
    let want = reference::score(&input);
    assert_eq!(got.common_landmarks, want.common_landmarks);
    assert!(close(got.navigability[0], want.navigability[0]));
}

/// Two robots that see the same `len` landmarks with quality 1, d = 1.
fn two_full_rows(len: usize) -> (Vec<f64>, Vec<f64>, Recognitions) {
    let row: Vec<Recognition> = (0..len)
        .map(|k| Recognition::new(LandmarkId(k as u32), Quality::ONE))
        .collect();
    let q = Recognitions::new(2, len, vec![row.clone(), row]).unwrap();
    (vec![1.0, 1.0], vec![1.0; len], q)
}

// The bound of the module docs, at its edge: 4095 landmarks of quality 1 fit the packing
// (S_int = 4095 * 10^12 < 2^52, counts in 12 bits), 4096 do not (13 bits for the count leave
// 2^51 < 4096 * 10^12), and then the float path answers, with the same value.
#[test]
fn bound_is_checked_at_its_edge() {
    let ones = Alpha::OffDiagonalOnes;
    let (stakes, d, q) = two_full_rows(4095);
    let input = ScoreInput::new(&stakes, &d, &q, &ones).unwrap();
    let sums = PairSums::new(&input).expect("4095 fits");
    assert!(PairSums::new_dense(&input).unwrap() == sums);
    assert_eq!(sums.sum(0, 1), 4095 * 1_000_000_000_000);
    assert_eq!(sums.count(1, 0), 4095);

    let (stakes, d, q) = two_full_rows(4096);
    let input = ScoreInput::new(&stakes, &d, &q, &ones).unwrap();
    assert!(PairSums::new(&input).is_none(), "4096 is past the bound");
    assert!(
        PairSums::new_dense(&input).is_none(),
        "4096 is past the bound"
    );
    for strategy in [Strategy::Sparse, Strategy::Dense] {
        let got = fast::score_with(&input, Outputs::ALL, strategy);
        assert_eq!(got.common_landmarks.unwrap()[0][1], 4096);
        assert_eq!(got.consensus.unwrap()[0][1], 0.5 * 4096.0);
    }
}

// The CLI's worked example (crates/cli/tests/score_cli.rs): three robots, values that are exact
// binary fractions, so both exact kernels must give them bit for bit.
#[test]
fn worked_example_is_exact() {
    let r = |k: u32, q: u16| Recognition::new(LandmarkId(k), Quality(q));
    let q = Recognitions::new(
        3,
        2,
        vec![
            vec![r(0, 10_000), r(1, 5_000)],
            vec![r(1, 10_000)],
            vec![r(0, 5_000), r(1, 10_000)],
        ],
    )
    .unwrap();
    let (stakes, d) = (vec![1.0, 1.0, 2.0], vec![1.0, 0.5]);
    let alpha = Alpha::Dense(vec![
        vec![0.0, 1.0, 0.5],
        vec![0.2, 0.0, 0.0],
        vec![1.0, 1.0, 0.0],
    ]);
    let input = ScoreInput::new(&stakes, &d, &q, &alpha).unwrap();
    for strategy in [Strategy::Auto, Strategy::Sparse, Strategy::Dense] {
        let got = fast::score_with(&input, Outputs::ALL, strategy);
        assert_eq!(
            got.consensus.unwrap(),
            vec![
                vec![0.0, 0.0625, 0.1875],
                vec![0.0625, 0.0, 0.125],
                vec![0.375, 0.25, 0.0]
            ],
            "{strategy:?}"
        );
        assert_eq!(
            got.common_landmarks.unwrap(),
            vec![vec![0, 1, 2], vec![1, 0, 1], vec![2, 1, 0]]
        );
        for (x, y) in got.navigability.iter().zip([0.15625, 0.0125, 0.625]) {
            assert!(close(*x, y), "{strategy:?}: N {x} vs {y}");
        }
    }
}

// The exact pair list equals the exact matrices entry for entry (bit for bit), the float list
// within rounding, and is the same for every thread count.
#[test]
fn shared_pairs_are_exact_and_thread_independent() {
    let w = world(11, 350, 150, 0.08, true);
    let input = ScoreInput::new(&w.stakes, &w.d, &w.q, &w.alpha).unwrap();
    let sums = PairSums::new(&input).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| fast::shared_pairs(&input))
    };
    let one = run(1);
    let float = fast::shared_pairs_float(&input);
    let weights = input.stake_weight();
    let mut listed = 0;
    for (i, list) in one.iter().enumerate() {
        let expected: Vec<(usize, u32, u64)> = (0..350)
            .filter(|&j| j != i && sums.count(i, j) > 0)
            .map(|j| {
                let c = weights[i] * (sums.sum(i, j) as f64 / 1e12);
                (j, sums.count(i, j), c.to_bits())
            })
            .collect();
        let got: Vec<(usize, u32, u64)> = list
            .iter()
            .map(|p| (p.other.index(), p.common_landmarks, p.consensus.to_bits()))
            .collect();
        assert_eq!(got, expected, "row {i}");
        assert_eq!(list.len(), float[i].len());
        for (a, b) in list.iter().zip(&float[i]) {
            assert_eq!((a.other, a.common_landmarks), (b.other, b.common_landmarks));
            assert!(close(a.consensus, b.consensus), "row {i}");
        }
        listed += list.len();
    }
    assert!(listed > 5_000, "the world has pairs ({listed})");
    for threads in [2, 3, 5] {
        assert!(run(threads) == one, "{threads} threads differ from 1");
    }
}

// Degenerate worlds (no robot, one robot, no landmark, empty rows) go through the exact kernels
// and agree with the reference.
#[test]
fn degenerate_worlds() {
    let ones = Alpha::OffDiagonalOnes;
    let r = |k: u32| Recognition::new(LandmarkId(k), Quality(7_000));
    for (n, m, rows) in [
        (0, 3, vec![]),
        (1, 3, vec![vec![r(0), r(2)]]),
        (3, 0, vec![vec![], vec![], vec![]]),
        (3, 2, vec![vec![], vec![r(1)], vec![]]),
        (2, 2, vec![vec![r(0), r(1)], vec![r(0), r(1)]]),
    ] {
        let q = Recognitions::new(n, m, rows).unwrap();
        let stakes = vec![1.0; n];
        let d = vec![0.5; m];
        let input = ScoreInput::new(&stakes, &d, &q, &ones).unwrap();
        let sums = PairSums::new(&input).expect("exact");
        assert!(PairSums::new_dense(&input).unwrap() == sums, "{n} x {m}");
        let want = reference::score(&input);
        for strategy in [Strategy::Sparse, Strategy::Dense] {
            let got = fast::score_with(&input, Outputs::ALL, strategy);
            assert_eq!(got.common_landmarks, want.common_landmarks, "{n} x {m}");
            // Exact sums are correctly rounded; the reference's float sums may be an ulp off
            // (here 0.245 against 0.24499999999999997).
            let (g, w) = (got.consensus.unwrap(), want.consensus.clone().unwrap());
            assert_eq!(g.len(), w.len());
            for (a, b) in g.iter().flatten().zip(w.iter().flatten()) {
                assert!(close(*a, *b), "{n} x {m}: {a} vs {b}");
            }
        }
        assert_eq!(fast::shared_pairs(&input).len(), n);
        if n == 2 && m == 2 {
            // 0.5 * (0.5 * 0.7 * 0.7) * 2 landmarks, exactly rounded.
            assert_eq!(sums.sum(0, 1), 2 * 5_000 * 7_000 * 7_000);
            let c = fast::score(&input, Outputs::ALL).consensus.unwrap();
            assert_eq!(c[0][1], 0.245);
        }
    }
}
