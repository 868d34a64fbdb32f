//! Both paths of each kernel give the same bits, equal to exact integer sums.

use navchain_simd::{COLS, Path, ROWS, and_count, outer_sums};
use proptest::prelude::*;

/// The tile in `u128` integers, the literal definition.
fn exact(a: &[[f64; ROWS]], b: &[[f64; COLS]]) -> [[u128; ROWS]; COLS] {
    let mut acc = [[0u128; ROWS]; COLS];
    for (x, y) in a.iter().zip(b) {
        for c in 0..COLS {
            for r in 0..ROWS {
                acc[c][r] += x[r] as u128 * y[c] as u128;
            }
        }
    }
    acc
}

fn paths() -> Vec<Path> {
    [Path::Baseline, Path::Avx2Fma]
        .into_iter()
        .filter_map(Path::available)
        .collect()
}

fn check_tile(a: &[[f64; ROWS]], b: &[[f64; COLS]]) {
    let want = exact(a, b);
    for path in paths() {
        let got = outer_sums(path, a, b);
        for c in 0..COLS {
            for r in 0..ROWS {
                assert_eq!(got[c][r] as u128, want[c][r], "{path:?} at [{c}][{r}]");
                assert_eq!(got[c][r], want[c][r] as f64, "{path:?} at [{c}][{r}]");
            }
        }
    }
}

/// `a` holds `d q` (at most 10^8), `b` a quality (at most 10^4): navchain-core's units.
fn tile_input(len: usize) -> impl Strategy<Value = (Vec<[f64; ROWS]>, Vec<[f64; COLS]>)> {
    (
        prop::collection::vec(prop::array::uniform8(0u32..=100_000_000), len),
        prop::collection::vec(prop::array::uniform4(0u32..=10_000), len),
    )
        .prop_map(|(a, b)| {
            (
                a.into_iter().map(|x| x.map(f64::from)).collect(),
                b.into_iter().map(|y| y.map(f64::from)).collect(),
            )
        })
}

proptest! {
    #[test]
    fn tiles_are_exact_on_every_path((a, b) in (0usize..600).prop_flat_map(tile_input)) {
        check_tile(&a, &b);
    }

    #[test]
    fn counts_agree_on_every_path(
        a in prop::collection::vec(any::<u64>(), 0..300),
        b in prop::collection::vec(any::<u64>(), 0..300),
    ) {
        let want: u64 = a.iter().zip(&b).map(|(x, y)| u64::from((x & y).count_ones())).sum();
        for path in paths() {
            prop_assert_eq!(and_count(path, &a, &b), want, "{:?}", path);
        }
    }
}

/// 512 terms of 10^12 each: the largest block navchain-core sums (5.12 * 10^14 < 2^53), and
/// a length that is no multiple of any lane count on either side of it.
#[test]
fn the_largest_block_is_exact() {
    for len in [1, 3, 511, 512] {
        let a = vec![[1e8; ROWS]; len];
        let b = vec![[1e4; COLS]; len];
        check_tile(&a, &b);
        let got = outer_sums(Path::best(), &a, &b);
        assert_eq!(got[COLS - 1][ROWS - 1], len as f64 * 1e12);
    }
}

/// Unequal lengths stop at the shorter one, as `zip` does.
#[test]
fn the_shorter_input_bounds_the_sum() {
    let a = vec![[2.0; ROWS]; 10];
    let b = vec![[3.0; COLS]; 4];
    for path in paths() {
        assert_eq!(outer_sums(path, &a, &b), [[24.0; ROWS]; COLS]);
        assert_eq!(and_count(path, &[u64::MAX; 3], &[u64::MAX; 2]), 128);
    }
}

/// `Path::best` is the widest path the CPU runs: AVX2 + FMA where the standard library finds
/// all three of its features (asked here directly, not through the crate), the baseline
/// elsewhere. So on a machine that has them, the benchmark's figures are of that path.
#[test]
fn best_is_the_widest_available() {
    #[cfg(target_arch = "x86_64")]
    let wide = std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
        && std::is_x86_feature_detected!("popcnt");
    #[cfg(not(target_arch = "x86_64"))]
    let wide = false;
    let want = if wide { Path::Avx2Fma } else { Path::Baseline };
    assert_eq!(Path::best(), want);
    assert_eq!(Path::available(Path::Avx2Fma).is_some(), wide);
    assert_eq!(Path::available(Path::Baseline), Some(Path::Baseline));
}
