//! SIMD kernels for navchain-core's exact scoring, on the widest units the CPU has.
//!
//! The workspace builds for baseline x86-64, whose only vector unit is SSE2 (2 f64 lanes, no
//! fused multiply-add, no `popcnt`). Most x86-64 machines a robot carries have AVX2 and FMA
//! (4 f64 lanes, two fused multiply-adds a cycle), four times the multiply-add rate. Each
//! kernel here is one safe function that asks the CPU once ([`Path::best`]) and runs either
//! the AVX2 + FMA form or the baseline form of the same loop.
//!
//! **Same bits on either path.** The kernels are for exact integer arithmetic held in `f64`:
//! the caller promises that every product and every partial sum is an integer below 2^53.
//! Then each multiply and add is exact, a fused multiply-add (exact before its one rounding)
//! too, and the sums do not depend on the order or on the instructions: both paths give the
//! same bits, on every machine (tests/paths.rs checks it against `u128` sums). The popcount
//! kernel is integer arithmetic throughout.
//!
//! **Why `unsafe`.** A `#[target_feature(enable = "avx2,fma,popcnt")]` function may only be
//! called where those features are known to be present; Rust marks that call `unsafe` because
//! running the instructions on a CPU without them is undefined. The one `unsafe` block per
//! kernel is that call, made only after `is_x86_feature_detected!` reported all three
//! features ([`Path::best`], cached by the standard library). The kernels themselves are safe
//! Rust: slices, iterators and plain arithmetic that the compiler vectorizes for the enabled
//! features. The crate denies `unsafe_code`; each allowed site carries its `SAFETY` note.
//! Everything else in the workspace forbids `unsafe`.

/// Rows of `a` in one [`outer_sums`] tile: two 4-lane registers.
pub const ROWS: usize = 8;
/// Rows of `b` in one [`outer_sums`] tile: four broadcasts, eight accumulators with `ROWS`.
pub const COLS: usize = 4;

/// The sums of one tile: `acc[c][r] = sum_k a[k][r] * b[k][c]`.
pub type Tile = [[f64; ROWS]; COLS];

/// Which form of a kernel runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    /// Baseline x86-64 (or any other target): what the compiler makes of the plain loop.
    Baseline,
    /// x86-64 with AVX2, FMA and POPCNT, found at run time.
    Avx2Fma,
}

impl Path {
    /// The widest path this CPU runs. The standard library caches the CPU's answer, so this
    /// is a load and a test after the first call.
    pub fn best() -> Path {
        if avx2_fma_present() {
            Path::Avx2Fma
        } else {
            Path::Baseline
        }
    }

    /// `path` if this CPU runs it, else `None` (benchmarks and tests pin a path with it).
    pub fn available(path: Path) -> Option<Path> {
        match path {
            Path::Baseline => Some(Path::Baseline),
            Path::Avx2Fma => avx2_fma_present().then_some(Path::Avx2Fma),
        }
    }

    /// `baseline` or `avx2+fma`, as benchmarks print it.
    pub fn name(self) -> &'static str {
        match self {
            Path::Baseline => "baseline",
            Path::Avx2Fma => "avx2+fma",
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn avx2_fma_present() -> bool {
    std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
        && std::is_x86_feature_detected!("popcnt")
}

#[cfg(not(target_arch = "x86_64"))]
fn avx2_fma_present() -> bool {
    false
}

/// The tile `acc[c][r] = sum_k a[k][r] * b[k][c]` over `k < min(a.len(), b.len())`: an outer
/// product per `k`. Exact, and the same bits on every path, when every product and partial sum
/// is an integer below 2^53 (module docs). `path` is normally [`Path::best`]; a path the CPU
/// lacks runs as [`Path::Baseline`].
#[allow(unsafe_code)]
pub fn outer_sums(path: Path, a: &[[f64; ROWS]], b: &[[f64; COLS]]) -> Tile {
    match path {
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma if avx2_fma_present() => {
            // SAFETY: avx2_fma_present() has just reported AVX2, FMA and POPCNT on this CPU,
            // the features avx2::outer_sums is compiled for; it is otherwise safe code.
            unsafe { avx2::outer_sums(a, b) }
        }
        _ => baseline::outer_sums(a, b),
    }
}

/// `sum_w popcount(a[w] & b[w])` over `w < min(a.len(), b.len())`: the common bits of two
/// bitsets. `path` as for [`outer_sums`].
#[allow(unsafe_code)]
pub fn and_count(path: Path, a: &[u64], b: &[u64]) -> u64 {
    match path {
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma if avx2_fma_present() => {
            // SAFETY: as in outer_sums: the features of avx2::and_count were just detected.
            unsafe { avx2::and_count(a, b) }
        }
        _ => baseline::and_count(a, b),
    }
}

/// The loops, written once; each path instantiates them in a function compiled for its
/// features (`#[inline(always)]` puts the loop inside that function).
mod kernel {
    use super::{COLS, ROWS, Tile};

    /// The tile, `HALF` rows of `a` at a time: `ROWS / HALF` passes over `b`. With 4-lane
    /// registers one pass (`HALF = ROWS`) keeps 8 accumulators and 2 loads of `a` in
    /// registers; SSE2's 2-lane registers hold only half as many values, so the baseline makes
    /// two passes of 4 rows (one pass of 8 spills: measured 4.7 against 7.6 GMAC/s).
    #[inline(always)]
    pub(super) fn outer_sums<const HALF: usize>(
        a: &[[f64; ROWS]],
        b: &[[f64; COLS]],
        fused: bool,
    ) -> Tile {
        let mut acc = [[0.0; ROWS]; COLS];
        for h in (0..ROWS).step_by(HALF) {
            let mut part = [[0.0; HALF]; COLS];
            for (x, y) in a.iter().zip(b) {
                let x = x.get(h..h + HALF).unwrap_or(&[]);
                for (part_c, &y_c) in part.iter_mut().zip(y) {
                    for (s, &x_r) in part_c.iter_mut().zip(x) {
                        // Both forms are exact on the caller's integers (module docs).
                        *s = if fused {
                            x_r.mul_add(y_c, *s)
                        } else {
                            *s + x_r * y_c
                        };
                    }
                }
            }
            for (acc_c, part_c) in acc.iter_mut().zip(&part) {
                if let Some(dst) = acc_c.get_mut(h..h + HALF) {
                    dst.copy_from_slice(part_c);
                }
            }
        }
        acc
    }

    /// A wrapping sum: the release profile's overflow checks would keep the loop scalar, and
    /// a sum of `64 * len` bits cannot wrap.
    #[inline(always)]
    pub(super) fn and_count(a: &[u64], b: &[u64]) -> u64 {
        a.iter().zip(b).fold(0u64, |sum, (x, y)| {
            sum.wrapping_add(u64::from((x & y).count_ones()))
        })
    }
}

mod baseline {
    use super::{COLS, ROWS, Tile, kernel};

    pub(super) fn outer_sums(a: &[[f64; ROWS]], b: &[[f64; COLS]]) -> Tile {
        // No FMA here: `mul_add` would be a library call.
        kernel::outer_sums::<{ ROWS / 2 }>(a, b, false)
    }

    pub(super) fn and_count(a: &[u64], b: &[u64]) -> u64 {
        kernel::and_count(a, b)
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{COLS, ROWS, Tile, kernel};

    #[target_feature(enable = "avx2,fma,popcnt")]
    pub(super) fn outer_sums(a: &[[f64; ROWS]], b: &[[f64; COLS]]) -> Tile {
        kernel::outer_sums::<ROWS>(a, b, true)
    }

    #[target_feature(enable = "avx2,fma,popcnt")]
    pub(super) fn and_count(a: &[u64], b: &[u64]) -> u64 {
        kernel::and_count(a, b)
    }
}
