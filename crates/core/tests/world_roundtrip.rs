//! Regression tests found by fuzzing (docs/RELIABILITY.md, "Fuzzing", target `world`).
#![allow(clippy::unwrap_used)]

use navchain_core::worldfile::{parse_world, write_world};

#[test]
fn a_written_world_reads_back_to_the_same_world() {
    // Proves that write_world's numbers parse back exactly: the wall's intercept here,
    // 189.61832061068705, came back one unit in the last place off (serde_json's default float
    // parser is not exact; the world file needs its `float_roundtrip`).
    let text = r#"{
        "robots": [[33.4, 196.5], [137.1, 181.6]],
        "landmarks": [[55.2, 137.0], [192.3, 163.0]],
        "walls": [[130.0, 140.0, -1.0, 190.0]]
    }"#;
    let world = parse_world(text, "test.json").unwrap();
    let written = write_world(&world);
    let again = parse_world(&written, "written.json").unwrap();
    assert_eq!(again, world);
}
