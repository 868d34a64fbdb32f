//! `navchain score` end to end: the JSON agrees with the equations computed by hand here, and
//! every kind of bad input exits 2 with one line that names the file and the field.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn navchain(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_navchain"))
        .args(args)
        .output()
        .unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn score_json(path: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "score",
        "--world",
        path.to_str().unwrap(),
        "--format",
        "json",
    ];
    args.extend_from_slice(extra);
    let out = navchain(&args);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

/// A tiny deterministic random source (the CLI has no rand dependency).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

// A three-robot world worked out on paper gives exactly these numbers.
#[test]
fn worked_example() {
    // Stakes 1, 1, 2 -> W = 0.25, 0.25, 0.5 (eq. 1).
    // q: r0 = {l0: 1, l1: 0.5}, r1 = {l1: 1}, r2 = {l0: 0.5, l1: 1}; d = (1, 0.5).
    // S01 = d1*0.5*1 = 0.25; S02 = 1*1*0.5 + 0.5*0.5*1 = 0.75; S12 = 0.5*1*1 = 0.5.
    // C = W_i * S_ij: C01 = 0.0625, C02 = 0.1875, C10 = 0.0625, C12 = 0.125, C20 = 0.375,
    // C21 = 0.25. alpha = [[0, 1, 0.5], [0.2, 0, 0], [1, 1, 0]] (eq. 3):
    // N0 = 0.0625 + 0.5*0.1875 = 0.15625; N1 = 0.2*0.0625 = 0.0125; N2 = 0.375 + 0.25 = 0.625.
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "three.json",
        r#"{"robots": [[0, 0], [1, 0], [2, 0]], "landmarks": [[0, 1], [1, 1]], "walls": [],
            "stakes": [1, 1, 2], "distinctiveness": [1, 0.5],
            "recognitions": [[[0, 1], [1, 0.5]], [[1, 1]], [[0, 0.5], [1, 1]]],
            "alpha": [[0, 1, 0.5], [0.2, 0, 0], [1, 1, 0]]}"#,
    );
    let v = score_json(&path, &[]);
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), 6);
    assert_eq!(v["robots"], 3);
    assert_eq!(v["landmarks"], 2);
    assert_eq!(floats(&v["stake_weight"]), vec![0.25, 0.25, 0.5]);
    assert_eq!(
        v["common_landmarks"],
        serde_json::json!([[0, 1, 2], [1, 0, 1], [2, 1, 0]])
    );
    let c: Vec<Vec<f64>> = v["consensus"]
        .as_array()
        .unwrap()
        .iter()
        .map(floats)
        .collect();
    assert_eq!(
        c,
        vec![
            vec![0.0, 0.0625, 0.1875],
            vec![0.0625, 0.0, 0.125],
            vec![0.375, 0.25, 0.0]
        ]
    );
    let n = floats(&v["navigability"]);
    for (got, want) in n.iter().zip([0.15625, 0.0125, 0.625]) {
        assert!(close(*got, want), "{n:?}");
    }
}

/// Whether the sight line p-l crosses wall (a, b) at one interior point.
fn crosses(p: (f64, f64), l: (f64, f64), a: (f64, f64), b: (f64, f64)) -> bool {
    let side = |o: (f64, f64), u: (f64, f64), v: (f64, f64)| {
        (u.0 - o.0) * (v.1 - o.1) - (u.1 - o.1) * (v.0 - o.0)
    };
    let (d1, d2) = (side(a, b, p), side(a, b, l));
    let (d3, d4) = (side(p, l, a), side(p, l, b));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

// On a random peer-format world (recognition by range, walls), the JSON equals eqs. (1)-(3)
// computed here from scratch: visibility, W, common counts, C and N with alpha = 1.
#[test]
fn random_world_matches_hand_computation() {
    let mut rng = Lcg(42);
    let (n, m, range) = (12usize, 40usize, 60.0);
    let mut pt = || (rng.next() * 200.0, rng.next() * 200.0);
    let robots: Vec<(f64, f64)> = (0..n).map(|_| pt()).collect();
    let landmarks: Vec<(f64, f64)> = (0..m).map(|_| pt()).collect();
    let walls: Vec<((f64, f64), (f64, f64))> = (0..3).map(|_| (pt(), pt())).collect();
    let stakes: Vec<f64> = (0..n).map(|_| 0.5 + rng.next() * 5.0).collect();
    let list = |ps: &[(f64, f64)]| {
        ps.iter()
            .map(|p| format!("[{:?}, {:?}]", p.0, p.1))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let wall_list = walls
        .iter()
        .map(|(a, b)| format!("[{:?}, {:?}, {:?}, {:?}, 0, 0]", a.0, a.1, b.0, b.1))
        .collect::<Vec<_>>()
        .join(", ");
    let stake_list = stakes
        .iter()
        .map(|s| format!("{s:?}"))
        .collect::<Vec<_>>()
        .join(", ");
    let text = format!(
        r#"{{"robots": [{}], "landmarks": [{}], "walls": [{wall_list}], "stakes": [{stake_list}]}}"#,
        list(&robots),
        list(&landmarks)
    );
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "random.json", &text);
    let v = score_json(&path, &["--range", "60"]);

    // Recognition: distance <= range and no wall crossing the sight line; quality 1.
    let sees = |i: usize, k: usize| {
        let (p, l) = (robots[i], landmarks[k]);
        let dist = ((p.0 - l.0).powi(2) + (p.1 - l.1).powi(2)).sqrt();
        dist <= range && !walls.iter().any(|&(a, b)| crosses(p, l, a, b))
    };
    // Eq. (1).
    let total: f64 = stakes.iter().sum();
    let w: Vec<f64> = stakes.iter().map(|s| s / total).collect();
    let got_w = floats(&v["stake_weight"]);
    assert!(w.iter().zip(&got_w).all(|(a, b)| close(*a, *b)));
    let common = v["common_landmarks"].as_array().unwrap();
    let consensus = v["consensus"].as_array().unwrap();
    let nav = floats(&v["navigability"]);
    let mut shared_any = 0;
    for i in 0..n {
        let mut n_i = 0.0;
        for j in 0..n {
            // I(l_k, r_i, r_j) summed over k, with w_k = 1 (quality 1, distinctiveness 1).
            let count = if i == j {
                0
            } else {
                (0..m).filter(|&k| sees(i, k) && sees(j, k)).count()
            };
            let c_ij = w[i] * count as f64; // eq. (2)
            n_i += c_ij; // eq. (3), alpha = 1 off the diagonal
            shared_any += usize::from(count > 0);
            assert_eq!(
                common[i][j].as_u64().unwrap() as usize,
                count,
                "common[{i}][{j}]"
            );
            assert!(
                close(consensus[i][j].as_f64().unwrap(), c_ij),
                "consensus[{i}][{j}]"
            );
        }
        assert!(close(nav[i], n_i), "navigability[{i}]: {} vs {n_i}", nav[i]);
    }
    assert!(
        shared_any > n,
        "the world should have shared landmarks to test anything"
    );
}

// The shipped example worlds score, and the table names the top robots.
#[test]
fn examples_score_and_table() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for name in ["examples/paper-world.json", "examples/ledger-world.json"] {
        let v = score_json(&root.join(name), &[]);
        assert_eq!(v["robots"], 10, "{name}");
        assert_eq!(v["landmarks"], 20, "{name}");
    }
    let path = root.join("examples/paper-world.json");
    let out = navchain(&[
        "score",
        "--world",
        path.to_str().unwrap(),
        "--format",
        "table",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("10 robots, 20 landmarks, 4 walls"), "{text}");
    assert!(text.contains("navigability: min"), "{text}");
    assert_eq!(
        text.lines()
            .filter(|l| l.trim_start().starts_with(char::is_numeric))
            .count(),
        10,
        "{text}"
    );
}

// Each bad input exits with code 2 and one stderr line naming the file, the field and the fault.
#[test]
fn bad_inputs_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = r#"{"robots": [[0, 0], [1, 1]], "landmarks": [[0, 1]]}"#;
    let cases: Vec<(&str, String, Vec<&str>, &str)> = vec![
        (
            "missing.json",
            String::new(),
            vec![],
            "cannot read the world file",
        ),
        (
            "syntax.json",
            "{\"robots\": [[0, 0]\n".to_string(),
            vec![],
            "invalid JSON at line 2",
        ),
        (
            "types.json",
            r#"{"robots": [[0, "x"]], "landmarks": []}"#.to_string(),
            vec![],
            "robots[0][1]: expected a number, got a string",
        ),
        (
            "stake.json",
            r#"{"robots": [[0, 0], [1, 1]], "landmarks": [], "stakes": [1, -3]}"#.to_string(),
            vec![],
            "stakes[1]: -3 is not > 0",
        ),
        (
            "quality.json",
            r#"{"robots": [[0, 0]], "landmarks": [[0, 1]], "recognitions": [[[0, 1.5]]]}"#
                .to_string(),
            vec![],
            "recognitions[0][0][1]: quality 1.5 is not in [0, 1]",
        ),
        (
            "index.json",
            r#"{"robots": [[0, 0]], "landmarks": [[0, 1]], "recognitions": [[[7, 1]]]}"#
                .to_string(),
            vec![],
            "landmark index 7 is out of range",
        ),
        (
            "lengths.json",
            r#"{"robots": [[0, 0]], "landmarks": [[0, 1]], "distinctiveness": [1, 1]}"#.to_string(),
            vec![],
            "distinctiveness: has 2 entries but there are 1 landmarks",
        ),
        (
            "alpha.json",
            r#"{"robots": [[0, 0], [1, 1]], "landmarks": [], "alpha": [[0, 1]]}"#.to_string(),
            vec![],
            "alpha: has 1 rows but there are 2 robots",
        ),
        (
            // A repeated key was silently the last one (issue 15).
            "duplicate.json",
            r#"{"robots": [[0, 0]], "landmarks": [], "robots": [[1, 1]]}"#.to_string(),
            vec![],
            "appears twice in one object",
        ),
        (
            "toplevel.json",
            "[]".to_string(),
            vec![],
            "expected an object",
        ),
        (
            "range.json",
            good.to_string(),
            vec!["--range", "-5"],
            "--range -5",
        ),
    ];
    for (name, text, extra, want) in cases {
        let path = dir.path().join(name);
        if name != "missing.json" {
            std::fs::write(&path, text).unwrap();
        }
        let mut args = vec!["score", "--world", path.to_str().unwrap()];
        args.extend(extra);
        let out = navchain(&args);
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(out.stdout.is_empty(), "{name}");
        assert_eq!(stderr.lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.starts_with("navchain: "), "{name}: {stderr}");
        assert!(stderr.contains(want), "{name}: {stderr}");
        if name != "range.json" {
            assert!(
                stderr.contains(name),
                "{name}: the file is not named: {stderr}"
            );
        }
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
}
