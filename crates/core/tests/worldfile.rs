//! World files: the peer format and our extensions read and write back unchanged, and every
//! kind of bad input is an error that names the source, the field and the problem.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_core::{
    CoreError, LandmarkId, Point, Recognition, World, parse_world, read_world, write_world,
};

fn rec(landmark: u32, quality: f64) -> Recognition {
    Recognition::from_f64(LandmarkId(landmark), quality).unwrap()
}

const PEER: &str = r#"{"robots": [[10, 20], [30.5, 40]], "landmarks": [[12, 22], [100, 100], [31, 41]],
 "walls": [[0, 0, 0, 50, 0, 0], [15, 40, 25, 20, -2, 70]]}"#;

fn error(text: &str) -> String {
    match parse_world(text, "w.json") {
        Ok(_) => panic!("expected an error for {text}"),
        Err(e) => e.to_string(),
    }
}

// A peer file loads with the defaults and writes back to the same world with no extra keys.
#[test]
fn peer_format_round_trips() {
    let w = parse_world(PEER, "peer.json").unwrap();
    assert_eq!(
        w.robots,
        vec![Point::new(10.0, 20.0), Point::new(30.5, 40.0)]
    );
    assert_eq!((w.walls[1].m, w.walls[1].c), (-2.0, 70.0));
    assert_eq!(
        (w.range, w.stakes.clone(), w.distinctiveness.len()),
        (50.0, vec![1.0; 2], 3)
    );
    assert!(w.recognitions.is_none() && w.alpha.is_none());
    let text = write_world(&w);
    for key in [
        "range",
        "stakes",
        "recognitions",
        "distinctiveness",
        "alpha",
    ] {
        assert!(
            !text.contains(key),
            "{key} written for a peer world:\n{text}"
        );
    }
    assert_eq!(parse_world(&text, "again").unwrap(), w);
    // Recognition by range: both robots are within 50 of landmarks 0 and 2, but wall 1
    // crosses the sight lines r0-l2 and r1-l0; landmark 1 is out of range.
    let q = w.recognitions();
    assert_eq!(q.row(0), &[rec(0, 1.0)]);
    assert_eq!(q.row(1), &[rec(2, 1.0)]);
    let mut open = w.clone();
    open.walls.clear();
    assert_eq!(open.recognitions().row(1), &[rec(0, 1.0), rec(2, 1.0)]);
}

// Every extension is read, and written back so that reading again gives the same world.
#[test]
fn extensions_round_trip() {
    let text = r#"{"robots": [[0, 0], [1, 1]], "landmarks": [[0, 1], [1, 0]], "walls": [[5, 5, 6, 6]],
      "range": 7.5, "stakes": [2, 0.5], "recognitions": [[[1, 0.5], [0, 1]], [[0, 0.25]]],
      "distinctiveness": [1, 0.5], "alpha": [[0, 0.3], [1, 0]], "comment": "ignored"}"#;
    let w = parse_world(text, "ext.json").unwrap();
    assert_eq!(w.range, 7.5);
    assert_eq!(w.stakes, vec![2.0, 0.5]);
    let q = w.recognitions.clone().unwrap();
    assert_eq!(q.row(0), &[rec(0, 1.0), rec(1, 0.5)]);
    assert_eq!(w.alpha, Some(vec![vec![0.0, 0.3], vec![1.0, 0.0]]));
    assert_eq!(w.walls[0].m, 1.0); // computed from 4 numbers
    let again: World = parse_world(&write_world(&w), "again").unwrap();
    assert_eq!(again, w);
}

// Each bad input names the field and what is wrong.
#[test]
fn bad_values_name_the_field() {
    let cases: &[(&str, &str)] = &[
        (r#"[1, 2]"#, "(top level): expected an object, got an array"),
        (r#"{"landmarks": []}"#, "robots: missing"),
        (
            r#"{"robots": {}, "landmarks": []}"#,
            "robots: expected an array, got an object",
        ),
        (
            r#"{"robots": [[1, "a"]], "landmarks": []}"#,
            "robots[0][1]: expected a number, got a string",
        ),
        (
            r#"{"robots": [[1, 2, 3]], "landmarks": []}"#,
            "robots[0]: expected [x, y], got an array of 3",
        ),
        (
            r#"{"robots": [], "landmarks": [], "walls": [[1, 2]]}"#,
            "walls[0]: expected [x1, y1, x2, y2, m, c]",
        ),
        (
            r#"{"robots": [], "landmarks": [], "range": -1}"#,
            "range: -1 is negative",
        ),
        (
            r#"{"robots": [], "landmarks": [], "range": "far"}"#,
            "range: expected a number, got a string",
        ),
        (
            r#"{"robots": [[0, 0]], "landmarks": [], "stakes": [1, 2]}"#,
            "stakes: has 2 entries but there are 1 robots",
        ),
        (
            r#"{"robots": [[0, 0], [1, 1]], "landmarks": [], "stakes": [1, 0]}"#,
            "stakes[1]: 0 is not > 0",
        ),
        (
            r#"{"robots": [[0, 0]], "landmarks": [], "stakes": [null]}"#,
            "stakes[0]: expected a number, got null",
        ),
        (
            r#"{"robots": [], "landmarks": [[0, 0]], "distinctiveness": [1.5]}"#,
            "distinctiveness[0]: 1.5 is not in (0, 1]",
        ),
        (
            r#"{"robots": [[0, 0]], "landmarks": [[0, 0]], "recognitions": [[[3, 1]]]}"#,
            "recognitions[0][0][0]: landmark index 3 is out of range",
        ),
        (
            r#"{"robots": [[0, 0]], "landmarks": [[0, 0]], "recognitions": [[[0.5, 1]]]}"#,
            "recognitions[0][0][0]: expected a landmark index",
        ),
        (
            r#"{"robots": [[0, 0]], "landmarks": [[0, 0]], "recognitions": [[[0, 2]]]}"#,
            "recognitions[0][0][1]: quality 2 is not in [0, 1]",
        ),
        (
            r#"{"robots": [[0, 0]], "landmarks": [[0, 0]], "recognitions": [[[0, 1], [0, 0.5]]]}"#,
            "recognitions[0][1]: landmark 0 is listed twice",
        ),
        (
            r#"{"robots": [[0, 0]], "landmarks": [[0, 0]], "recognitions": [[[0]]]}"#,
            "recognitions[0][0]: expected [landmark_index, quality]",
        ),
        (
            r#"{"robots": [[0, 0]], "landmarks": [], "recognitions": []}"#,
            "recognitions: has 0 rows but there are 1 robots",
        ),
        (
            r#"{"robots": [[0, 0], [1, 1]], "landmarks": [], "alpha": [[0, 1], [2, 0]]}"#,
            "alpha[1][0]: 2 is not in [0, 1]",
        ),
        (
            r#"{"robots": [[0, 0], [1, 1]], "landmarks": [], "alpha": [[0, 1], [1]]}"#,
            "alpha[1]: has 1 entries but there are 2 robots",
        ),
    ];
    for (text, want) in cases {
        let got = error(text);
        assert!(got.starts_with("w.json: "), "{got}");
        assert!(got.contains(want), "for {text}\n got: {got}\nwant: {want}");
        assert!(!got.contains('\n'), "{got}");
    }
}

// Invalid JSON reports line and column; an unreadable file reports its path.
#[test]
fn syntax_and_io_errors() {
    let err = parse_world("{\n  \"robots\": [[1, 2],\n}", "bad.json").unwrap_err();
    match &err {
        CoreError::InvalidJson { line, column, .. } => assert_eq!((*line, *column), (3, 1)),
        other => panic!("{other:?}"),
    }
    assert!(
        err.to_string()
            .starts_with("bad.json: invalid JSON at line 3, column 1: "),
        "{err}"
    );
    let missing = std::path::Path::new("/nonexistent/world.json");
    let err = read_world(missing).unwrap_err().to_string();
    assert!(
        err.starts_with("/nonexistent/world.json: cannot read the world file: "),
        "{err}"
    );
}
