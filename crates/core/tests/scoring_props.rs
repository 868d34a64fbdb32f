//! Property tests: every fast path equals the literal loops of eqs. (2)-(3), and the
//! incremental scorer equals a full recompute, over random worlds and the edge cases.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_core::scoring::fast::{self, Strategy as Path};
use navchain_core::scoring::reference;
use navchain_core::{
    Alpha, CoreError, IncrementalScorer, LandmarkId, Outputs, Quality, Recognition, Recognitions,
    RobotId, ScoreInput, Scores,
};
use proptest::prelude::*;

const RELATIVE: f64 = 1e-9;

/// Float rows (as the generators draw them) as recognitions, rounded to 1/10000.
fn recs(rows: Vec<Vec<(LandmarkId, f64)>>) -> Vec<Vec<Recognition>> {
    rows.into_iter().map(recs_row).collect()
}

fn recs_row(row: Vec<(LandmarkId, f64)>) -> Vec<Recognition> {
    row.into_iter()
        .map(|(l, q)| Recognition::from_f64(l, q).unwrap())
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= RELATIVE * a.abs().max(b.abs())
}

fn assert_close_vec(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(close(*g, *w), "{what}[{i}]: got {g}, want {w}");
    }
}

fn assert_scores_match(got: &Scores, want: &Scores, outputs: Outputs) {
    assert_close_vec("stake_weight", &got.stake_weight, &want.stake_weight);
    assert_close_vec("navigability", &got.navigability, &want.navigability);
    if outputs.common_landmarks {
        assert_eq!(
            got.common_landmarks, want.common_landmarks,
            "common_landmarks"
        );
    } else {
        assert!(got.common_landmarks.is_none());
    }
    if outputs.consensus {
        let (g, w) = (
            got.consensus.as_ref().unwrap(),
            want.consensus.as_ref().unwrap(),
        );
        assert_eq!(g.len(), w.len());
        for (i, (gr, wr)) in g.iter().zip(w).enumerate() {
            assert_close_vec(&format!("consensus[{i}]"), gr, wr);
        }
    } else {
        assert!(got.consensus.is_none());
    }
}

/// A random scoring problem: stakes, distinctiveness, recognition rows and alpha.
#[derive(Clone, Debug)]
struct Problem {
    stakes: Vec<f64>,
    distinctiveness: Vec<f64>,
    rows: Vec<Vec<(LandmarkId, f64)>>,
    landmarks: usize,
    alpha: Alpha,
}

impl Problem {
    fn recognitions(&self) -> Recognitions {
        Recognitions::new(self.rows.len(), self.landmarks, recs(self.rows.clone())).unwrap()
    }
}

/// A quality: mostly in [0.01, 1], sometimes exactly 1 or 0 (0 = not recognized).
fn quality() -> impl Strategy<Value = f64> {
    prop_oneof![6 => 0.01f64..=1.0, 1 => Just(1.0), 2 => Just(0.0)]
}

fn row(landmarks: usize) -> impl Strategy<Value = Vec<(LandmarkId, f64)>> {
    // Each landmark independently present with probability ~1/2; some rows end up empty.
    proptest::collection::vec(proptest::option::weighted(0.5, quality()), landmarks).prop_map(
        |entries| {
            entries
                .into_iter()
                .enumerate()
                .filter_map(|(k, q)| q.map(|q| (LandmarkId(k as u32), q)))
                .collect()
        },
    )
}

fn alpha(n: usize) -> impl Strategy<Value = Alpha> {
    let value = prop_oneof![3 => 0.0f64..=1.0, 1 => Just(0.0), 1 => Just(1.0)];
    prop_oneof![
        Just(Alpha::OffDiagonalOnes),
        proptest::collection::vec(proptest::collection::vec(value.clone(), n), n)
            .prop_map(Alpha::Dense),
        Just(Alpha::Dense(vec![vec![0.0; n]; n])),
        proptest::collection::vec(proptest::collection::vec(proptest::option::of(value), n), n)
            .prop_map(move |rows| {
                let rows = rows
                    .into_iter()
                    .map(|r| {
                        r.into_iter()
                            .enumerate()
                            .filter_map(|(j, a)| a.map(|a| (RobotId(j as u32), a)))
                            .collect()
                    })
                    .collect();
                Alpha::sparse(rows, n).unwrap()
            }),
    ]
}

fn problem() -> impl Strategy<Value = Problem> {
    (0usize..10, 0usize..14).prop_flat_map(|(n, m)| {
        let stakes = prop_oneof![
            proptest::collection::vec(0.1f64..10.0, n),
            Just(vec![3.0; n]), // equal stakes
        ];
        (
            stakes,
            proptest::collection::vec(prop_oneof![0.05f64..=1.0, Just(1.0)], m),
            proptest::collection::vec(row(m), n),
            alpha(n),
        )
            .prop_map(move |(stakes, distinctiveness, rows, alpha)| Problem {
                stakes,
                distinctiveness,
                rows,
                landmarks: m,
                alpha,
            })
    })
}

fn check_fast_equals_reference(p: &Problem) {
    let q = p.recognitions();
    let input = ScoreInput::new(&p.stakes, &p.distinctiveness, &q, &p.alpha).unwrap();
    let want = reference::score(&input);
    assert_close_vec(
        "reference::navigability",
        &reference::navigability(&input),
        &want.navigability,
    );
    for strategy in [Path::Auto, Path::ColumnSums, Path::Sparse, Path::Dense] {
        for outputs in [
            Outputs::NAVIGABILITY,
            Outputs::ALL,
            Outputs {
                common_landmarks: true,
                consensus: false,
            },
        ] {
            let got = fast::score_with(&input, outputs, strategy);
            assert_scores_match(&got, &want, outputs);
        }
    }
    // The sparse edge list holds exactly the non-zero entries of the matrices.
    let pairs = fast::shared_pairs(&input);
    let (common, consensus) = (want.common_landmarks.unwrap(), want.consensus.unwrap());
    for (i, list) in pairs.iter().enumerate() {
        let expected: Vec<usize> = (0..p.rows.len()).filter(|&j| common[i][j] > 0).collect();
        let listed: Vec<usize> = list.iter().map(|e| e.other.index()).collect();
        assert_eq!(listed, expected, "shared_pairs[{i}]");
        for e in list {
            assert_eq!(e.common_landmarks, common[i][e.other.index()]);
            assert!(close(e.consensus, consensus[i][e.other.index()]));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    // Every fast path and output selection agrees with the literal triple loops.
    #[test]
    fn fast_equals_reference(p in problem()) {
        check_fast_equals_reference(&p);
    }

    // After any sequence of row changes, the incremental scorer equals a full recompute
    // (within 1e-9) and is bit-identical to a scorer built fresh on the final rows.
    #[test]
    fn incremental_equals_full(
        p in problem(),
        changes in proptest::collection::vec((any::<prop::sample::Index>(), any::<prop::sample::Index>()), 0..12),
        stakes_change in any::<bool>(),
    ) {
        let n = p.rows.len();
        let q = p.recognitions();
        let input = ScoreInput::new(&p.stakes, &p.distinctiveness, &q, &p.alpha).unwrap();
        let mut scorer = IncrementalScorer::new(&input);
        let mut current = p.rows.clone();
        if n > 0 {
            for (who, from) in changes {
                // Robot `who` takes the row of robot `from` (or forgets everything).
                let (c, f) = (who.index(n), from.index(n + 1));
                let new_row = if f == n { Vec::new() } else { current[f].clone() };
                current[c] = new_row.clone();
                scorer.update(&[(RobotId(c as u32), recs_row(new_row))]).unwrap();
            }
        }
        let mut stakes = p.stakes.clone();
        if stakes_change {
            stakes.iter_mut().enumerate().for_each(|(i, s)| *s += i as f64);
            scorer.set_stakes(&stakes).unwrap();
        }
        let q2 = Recognitions::new(n, p.landmarks, recs(current)).unwrap();
        let input2 = ScoreInput::new(&stakes, &p.distinctiveness, &q2, &p.alpha).unwrap();
        let full = reference::navigability(&input2);
        assert_close_vec("incremental", scorer.navigability(), &full);
        for i in 0..n {
            for j in 0..n {
                let want = if i == j { 0.0 } else { reference::consensus_score_pair(&input2, i, j) };
                prop_assert!(close(scorer.consensus(i, j), want), "consensus({}, {})", i, j);
            }
        }
        let fresh = IncrementalScorer::new(&input2);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(scorer.navigability()), bits(fresh.navigability()));
    }
}

fn input_parts(rows: Vec<Vec<(LandmarkId, f64)>>, m: usize) -> (Vec<f64>, Vec<f64>, Recognitions) {
    let n = rows.len();
    (
        vec![1.0; n],
        vec![1.0; m],
        Recognitions::new(n, m, recs(rows)).unwrap(),
    )
}

// A robot that sees nothing has zero consensus with everyone and zero navigability.
#[test]
fn robot_that_sees_nothing() {
    let l = LandmarkId;
    let (s, d, q) = input_parts(
        vec![vec![(l(0), 0.5), (l(1), 1.0)], vec![], vec![(l(1), 0.5)]],
        2,
    );
    let alpha = Alpha::OffDiagonalOnes;
    let input = ScoreInput::new(&s, &d, &q, &alpha).unwrap();
    let scores = fast::score(&input, Outputs::ALL);
    assert_eq!(scores.navigability[1], 0.0);
    assert_eq!(scores.consensus.as_ref().unwrap()[1], vec![0.0; 3]);
    // Robot 0 and 2 share landmark 1: S = 1 * 0.5, W = 1/3.
    assert!(close(scores.navigability[0], 0.5 / 3.0));
    assert_eq!(scores.common_landmarks.unwrap()[0], vec![0, 0, 1]);
}

// One robot has no partner: W = 1 and N = 0 on every path.
#[test]
fn one_robot() {
    let (s, d, q) = input_parts(vec![vec![(LandmarkId(0), 1.0)]], 1);
    let alpha = Alpha::OffDiagonalOnes;
    let input = ScoreInput::new(&s, &d, &q, &alpha).unwrap();
    for strategy in [Path::ColumnSums, Path::Sparse, Path::Dense] {
        let scores = fast::score_with(&input, Outputs::ALL, strategy);
        assert_eq!(scores.stake_weight, vec![1.0]);
        assert_eq!(scores.navigability, vec![0.0]);
        assert_eq!(scores.consensus, Some(vec![vec![0.0]]));
    }
}

// Without landmarks nothing is shared: all scores are exactly 0.
#[test]
fn no_landmarks() {
    let (s, d, q) = input_parts(vec![vec![], vec![], vec![]], 0);
    let alpha = Alpha::OffDiagonalOnes;
    let input = ScoreInput::new(&s, &d, &q, &alpha).unwrap();
    for strategy in [Path::ColumnSums, Path::Sparse, Path::Dense] {
        let scores = fast::score_with(&input, Outputs::ALL, strategy);
        assert_eq!(scores.navigability, vec![0.0; 3]);
        assert_eq!(scores.common_landmarks, Some(vec![vec![0; 3]; 3]));
    }
}

// Equal stakes give W = 1/n, and with everything seen by everyone N = (n-1) m / n.
#[test]
fn equal_stakes() {
    let l = LandmarkId;
    let full = vec![(l(0), 1.0), (l(1), 1.0)];
    let (s, d, q) = input_parts(vec![full.clone(), full.clone(), full.clone(), full], 2);
    let alpha = Alpha::OffDiagonalOnes;
    let input = ScoreInput::new(&s, &d, &q, &alpha).unwrap();
    for strategy in [Path::ColumnSums, Path::Sparse, Path::Dense] {
        let scores = fast::score_with(&input, Outputs::NAVIGABILITY, strategy);
        assert_eq!(scores.stake_weight, vec![0.25; 4]);
        assert_close_vec("N", &scores.navigability, &[1.5; 4]);
    }
}

// Zero alpha zeroes navigability but leaves the consensus scores alone.
#[test]
fn zero_alpha() {
    let l = LandmarkId;
    let (s, d, q) = input_parts(vec![vec![(l(0), 1.0)], vec![(l(0), 0.5)]], 1);
    let alpha = Alpha::Dense(vec![vec![0.0; 2]; 2]);
    let input = ScoreInput::new(&s, &d, &q, &alpha).unwrap();
    let mut scorer = IncrementalScorer::new(&input);
    assert_eq!(scorer.navigability(), &[0.0, 0.0]);
    scorer
        .update(&[(RobotId(1), recs_row(vec![(l(0), 1.0)]))])
        .unwrap();
    assert_eq!(scorer.navigability(), &[0.0, 0.0]);
    for strategy in [Path::Sparse, Path::Dense] {
        let scores = fast::score_with(&input, Outputs::ALL, strategy);
        assert_eq!(scores.navigability, vec![0.0, 0.0]);
        assert_eq!(
            scores.consensus,
            Some(vec![vec![0.0, 0.25], vec![0.25, 0.0]])
        );
    }
}

// Bad stakes, distinctiveness, alpha and lengths are typed errors, never panics.
#[test]
fn bad_inputs_are_typed_errors() {
    let (s, d, q) = input_parts(vec![vec![], vec![]], 1);
    let ones = Alpha::OffDiagonalOnes;
    for stake in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let stakes = [1.0, stake];
        assert!(matches!(
            ScoreInput::new(&stakes, &d, &q, &ones),
            Err(CoreError::InvalidStake { robot: 1, .. })
        ));
    }
    assert!(matches!(
        ScoreInput::new(&[1.0], &d, &q, &ones),
        Err(CoreError::LengthMismatch {
            len: 1,
            expected: 2,
            ..
        })
    ));
    assert!(matches!(
        ScoreInput::new(&s, &[0.0], &q, &ones),
        Err(CoreError::InvalidDistinctiveness { landmark: 0, .. })
    ));
    let bad = Alpha::Dense(vec![vec![0.0, 2.0], vec![0.0, 0.0]]);
    assert!(matches!(
        ScoreInput::new(&s, &d, &q, &bad),
        Err(CoreError::InvalidAlpha {
            robot: 0,
            other: 1,
            ..
        })
    ));
    let short = Alpha::Dense(vec![vec![0.0, 1.0]]);
    assert!(matches!(
        ScoreInput::new(&s, &d, &q, &short),
        Err(CoreError::LengthMismatch { .. })
    ));
    let unsorted = Alpha::Sparse(vec![vec![(RobotId(1), 0.5), (RobotId(1), 0.5)], vec![]]);
    assert!(matches!(
        ScoreInput::new(&s, &d, &q, &unsorted),
        Err(CoreError::UnsortedAlpha { robot: 0, other: 1 })
    ));
    let input = ScoreInput::new(&s, &d, &q, &ones).unwrap();
    let mut scorer = IncrementalScorer::new(&input);
    assert!(matches!(
        scorer.update(&[(RobotId(5), vec![])]),
        Err(CoreError::RobotOutOfRange {
            robot: 5,
            robots: 2
        })
    ));
    assert!(matches!(
        scorer.update(&[(
            RobotId(0),
            vec![Recognition::new(LandmarkId(0), Quality(15_000))]
        )]),
        Err(CoreError::InvalidQuality { .. })
    ));
    assert!(matches!(
        scorer.set_stakes(&[1.0, -2.0]),
        Err(CoreError::InvalidStake { .. })
    ));
}

// Results are bit-identical with 1 and 3 threads, on every path (the ledger needs this).
#[test]
fn thread_count_does_not_change_bits() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (n, m) = (60, 300);
    let rows: Vec<Vec<(LandmarkId, f64)>> = (0..n)
        .map(|_| {
            let mut row = Vec::new();
            for k in 0..m {
                if rng.gen_bool(0.4) {
                    row.push((LandmarkId(k as u32), rng.gen_range(0.5..1.0)));
                }
            }
            row
        })
        .collect();
    let stakes: Vec<f64> = (0..n).map(|_| rng.gen_range(0.5..2.0)).collect();
    let d: Vec<f64> = (0..m).map(|_| rng.gen_range(0.1..1.0)).collect();
    let q = Recognitions::new(n, m, recs(rows)).unwrap();
    let alpha = Alpha::Dense(
        (0..n)
            .map(|_| (0..n).map(|_| rng.gen_range(0.0..1.0)).collect())
            .collect(),
    );
    let input = ScoreInput::new(&stakes, &d, &q, &alpha).unwrap();
    let run = |threads: usize, strategy: Path| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| fast::score_with(&input, Outputs::ALL, strategy))
    };
    for strategy in [Path::Sparse, Path::Dense] {
        let (a, b) = (run(1, strategy), run(3, strategy));
        let bits = |s: &Scores| {
            s.navigability
                .iter()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b), "{strategy:?}");
        assert_eq!(a, b);
    }
}
