//! Fast eqs. (2) and (3): pick the cheapest way to get exactly the outputs asked for.
//!
//! Write `S = Q D Q^T`, so `C(r_i, r_j) = W_i S_ij` and `N_i = W_i sum_{j != i} alpha_ij S_ij`.
//!
//! - **Column sums** (alpha = [`Alpha::OffDiagonalOnes`], navigability only): `sum_{j != i}
//!   S_ij = sum_k d_k q_ik (t_k - q_ik)` with `t_k = sum_j q_jk`. That is O(nnz) work, no pair
//!   is ever formed.
//! - **Sparse**: an inverted index landmark -> robots (flat CSR arrays). Row i of `S` is built
//!   by scattering, for each landmark robot i sees, the products with the robots after i that
//!   see it (symmetry: each pair once, then mirrored). Work is the number of (i, j, k)
//!   co-recognitions / 2, in parallel over blocks of rows. The pair matrices go landmark-major
//!   over a block of rows, so each viewer list is read once per block and its scatter targets
//!   stay in L2; the edge list and N go row by row in a breadth-first locality order. Memory
//!   traffic, not arithmetic, is what these layouts cut.
//! - **Dense**: `S = (Q D) Q^T` as a blocked matrix product over dense rows, computing each
//!   pair once (symmetry). Work n^2 m / 2, but at streaming speed; it wins when most entries of
//!   `Q` are non-zero. Common-landmark counts come from popcounts of row bitsets.
//!
//! The pair matrices (common counts and consensus) come from [`super::exact`] whenever the
//! input is in whole 1/10000 units (qualities always are; d is when it came from the ledger or
//! a world file with 4 decimals) and within its documented bound: both the sparse and the dense
//! path then sum in exact integers, and the float code below is their fallback
//! ([`Strategy::SparseFloat`], [`Strategy::DenseFloat`]). N alone (the ledger's call) stays on
//! the float paths: the exact kernels compute pairs, and N with a sparse alpha needs only the
//! listed partners.
//!
//! [`score`] chooses by alpha, the outputs and the density of `Q` ([`DENSE_DENSITY_MIN`],
//! [`DENSE_EXACT_DENSITY_MIN`]). Where the two paths could differ in the last bits (a float
//! path on either side), the choice depends only on the input; where both compute from the
//! exact pair sums (pair outputs asked for, values on the 1/10000 grid), they give the same
//! bits and the choice may also follow the CPU. Every path sums in a fixed order per row, so the result is
//! bit-identical for any thread count (see the module docs of `scoring`).

use rayon::prelude::*;

use super::{Alpha, Outputs, ScoreInput, Scores};
use crate::ids::RobotId;
use crate::recognition::Recognition;

/// Density of `Q` from which the dense path beats the sparse one for the pair matrices
/// (measured by `cargo bench -p navchain-core --bench scoring -- crossover`, see
/// docs/benchmarks/scoring.md: at 300 x 3000 with both exact kernels on SSE2, 2026-12-21,
/// dense/sparse CPU was 1.67 at density 0.424, 0.94 at 0.619 and 0.42 at 1.0; the float paths
/// cross at about the same place). Used whenever one of the two paths would not compute from
/// the exact sums (so they could differ in the last bits, and the choice must not depend on
/// the machine), and when the CPU lacks navchain-simd's AVX2 + FMA path.
pub const DENSE_DENSITY_MIN: f64 = 0.6;

/// The same crossover for the exact kernels on navchain-simd's AVX2 + FMA path (the same
/// bench, 2026-12-22: dense/sparse CPU 2.39 at density 0.157, 0.89 at 0.285, 0.39 at 0.424;
/// even near 0.28). Both paths then give the same bits, so only the speed follows this choice.
pub const DENSE_EXACT_DENSITY_MIN: f64 = 0.3;

/// The dense path keeps a full n x n matrix; above this many robots it is never chosen.
pub const DENSE_ROBOTS_MAX: usize = 8192;

/// How to compute; [`Strategy::Auto`] is what [`score`] uses. The others exist so tests and
/// benchmarks can pin a path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    Auto,
    ColumnSums,
    /// The sparse path; the pair matrices in exact integers ([`super::exact`]) when the input
    /// allows it, else in floating point.
    Sparse,
    /// The sparse path in floating point only (the path before the exact kernels; the fallback
    /// of [`Strategy::Sparse`]).
    SparseFloat,
    /// The dense path; exact integers ([`super::exact::dense`]) when the input allows it, else
    /// floating point.
    Dense,
    /// The dense path in floating point only (the fallback of [`Strategy::Dense`]).
    DenseFloat,
}

/// Eqs. (1)-(3) with the outputs asked for, by the cheapest path.
pub fn score(input: &ScoreInput<'_>, outputs: Outputs) -> Scores {
    score_with(input, outputs, Strategy::Auto)
}

/// The path [`score`] takes for this input and these outputs.
pub fn choose(input: &ScoreInput<'_>, outputs: Outputs) -> Strategy {
    let pairs = outputs.common_landmarks || outputs.consensus;
    if !pairs && matches!(input.alpha(), Alpha::OffDiagonalOnes) {
        Strategy::ColumnSums
    } else if !pairs && matches!(input.alpha(), Alpha::Sparse(_)) {
        // N alone with the ledger's sparse alpha: the sparse path gathers over the listed
        // partners only, while the dense one would form all n^2 / 2 pairs.
        Strategy::Sparse
    } else if input.robots() <= DENSE_ROBOTS_MAX && dense_wins(input, pairs) {
        Strategy::Dense
    } else {
        Strategy::Sparse
    }
}

/// Whether the dense path is the faster: from [`DENSE_DENSITY_MIN`] on any input, and from
/// [`DENSE_EXACT_DENSITY_MIN`] when pair outputs are asked for, the sums are exact integers and
/// the CPU runs the AVX2 + FMA kernel. Only then do both paths compute everything from the
/// exact sums (the sparse path's N alone is a float sum), so only then may the CPU choose. The
/// exactness check is one pass over `Q`, made only in that band of densities.
fn dense_wins(input: &ScoreInput<'_>, pairs: bool) -> bool {
    let density = input.recognitions().density();
    density >= DENSE_DENSITY_MIN
        || (pairs
            && density >= DENSE_EXACT_DENSITY_MIN
            && navchain_simd::Path::best() == navchain_simd::Path::Avx2Fma
            && super::exact::is_exact(input))
}

/// Like [`score`] with a pinned path. [`Strategy::ColumnSums`] only applies to
/// [`Alpha::OffDiagonalOnes`] without pair outputs; otherwise it falls back to sparse.
pub fn score_with(input: &ScoreInput<'_>, outputs: Outputs, strategy: Strategy) -> Scores {
    let pairs = outputs.common_landmarks || outputs.consensus;
    let strategy = match strategy {
        Strategy::Auto => choose(input, outputs),
        Strategy::ColumnSums if pairs || !matches!(input.alpha(), Alpha::OffDiagonalOnes) => {
            Strategy::Sparse
        }
        other => other,
    };
    match strategy {
        Strategy::ColumnSums => Scores {
            stake_weight: input.stake_weight().to_vec(),
            common_landmarks: None,
            consensus: None,
            navigability: column_sums_navigability(input),
        },
        Strategy::Dense => super::exact::score(input, outputs, true)
            .unwrap_or_else(|| dense::score(input, outputs)),
        Strategy::DenseFloat => dense::score(input, outputs),
        Strategy::Sparse | Strategy::Auto => {
            let pairs = outputs.common_landmarks || outputs.consensus;
            pairs
                .then(|| super::exact::score(input, outputs, false))
                .flatten()
                .unwrap_or_else(|| sparse_score(input, outputs))
        }
        Strategy::SparseFloat => sparse_score(input, outputs),
    }
}

/// `N_i = W_i sum_k d_k q_ik (t_k - q_ik)`, for alpha = 1 off the diagonal.
fn column_sums_navigability(input: &ScoreInput<'_>) -> Vec<f64> {
    let rec = input.recognitions();
    // t_k summed over robots in robot order: one thread per landmark chunk would need the
    // transpose; a single pass in row order gives the same fixed order and is O(nnz).
    let mut totals = vec![0.0; rec.landmarks()];
    for row in rec.rows() {
        for (l, q) in row.iter().map(Recognition::pair) {
            if let Some(t) = totals.get_mut(l.index()) {
                *t += q;
            }
        }
    }
    let d = input.distinctiveness();
    rec.rows()
        .par_iter()
        .zip(input.stake_weight().par_iter())
        .map(|(row, &w)| {
            let mut sum = 0.0;
            for (l, q) in row.iter().map(Recognition::pair) {
                let k = l.index();
                let others = totals.get(k).copied().unwrap_or(0.0) - q;
                sum += d.get(k).copied().unwrap_or(0.0) * q * others;
            }
            w * sum
        })
        .collect()
}

/// Per-thread work space for one row of `S`: sums, counts, and which entries were touched.
struct Scratch {
    sum: Vec<f64>,
    count: Vec<u32>,
    touched: Vec<u32>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Scratch {
            sum: vec![0.0; n],
            count: vec![0; n],
            touched: Vec::new(),
        }
    }

    /// Adds one term `d_k q_ik q_jk` to `S_ij` and counts the common landmark.
    fn add(&mut self, j: u32, term: f64) {
        if let (Some(s), Some(c)) = (self.sum.get_mut(j as usize), self.count.get_mut(j as usize)) {
            if *c == 0 {
                self.touched.push(j);
            }
            *s += term;
            *c += 1;
        }
    }

    fn clear(&mut self) {
        for &j in &self.touched {
            if let (Some(s), Some(c)) =
                (self.sum.get_mut(j as usize), self.count.get_mut(j as usize))
            {
                *s = 0.0;
                *c = 0;
            }
        }
        self.touched.clear();
    }
}

/// One robot's N, consensus row and common-count row, as [`sparse_matrices`] builds them.
pub(super) type FullRow = (f64, Option<Vec<f64>>, Option<Vec<u32>>);

fn sparse_score(input: &ScoreInput<'_>, outputs: Outputs) -> Scores {
    if outputs.common_landmarks || outputs.consensus {
        sparse_matrices(input, outputs)
    } else {
        Scores {
            stake_weight: input.stake_weight().to_vec(),
            common_landmarks: None,
            consensus: None,
            navigability: sparse_navigability(input),
        }
    }
}

/// The inverted index landmark -> robots in compressed form (the CSR layout of `Q^T`): the
/// viewers of landmark k are `robot[start[k]..start[k + 1]]` with their qualities at the same
/// positions, sorted by robot. Flat arrays instead of one `Vec` per landmark, so that scanning
/// a viewer list streams 12 bytes per entry from one place (it is the inner loop of every
/// sparse path).
struct Viewers {
    start: Vec<usize>,
    robot: Vec<u32>,
    quality: Vec<f64>,
}

impl Viewers {
    /// Counting sort of the entries of `Q` by landmark, rows in robot order so that every
    /// list comes out sorted by robot. O(nnz), one sequential pass over the rows per step.
    fn new(rec: &crate::recognition::Recognitions) -> Self {
        let m = rec.landmarks();
        let mut start = vec![0usize; m + 1];
        for row in rec.rows() {
            for l in row.iter().map(|r| r.landmark) {
                if let Some(c) = start.get_mut(l.index() + 1) {
                    *c += 1;
                }
            }
        }
        let mut total = 0;
        for c in &mut start {
            total += *c;
            *c = total;
        }
        let mut next = start.clone();
        let mut robot = vec![0u32; total];
        let mut quality = vec![0.0; total];
        for (i, row) in rec.rows().iter().enumerate() {
            for (l, q) in row.iter().map(Recognition::pair) {
                if let Some(p) = next.get_mut(l.index()) {
                    if let (Some(r), Some(x)) = (robot.get_mut(*p), quality.get_mut(*p)) {
                        *r = i as u32;
                        *x = q;
                    }
                    *p += 1;
                }
            }
        }
        Viewers {
            start,
            robot,
            quality,
        }
    }

    /// The robots that see landmark k, and their qualities.
    fn of(&self, k: usize) -> (&[u32], &[f64]) {
        let lo = self.start.get(k).copied().unwrap_or(0);
        let hi = self.start.get(k + 1).copied().unwrap_or(lo);
        (
            self.robot.get(lo..hi).unwrap_or(&[]),
            self.quality.get(lo..hi).unwrap_or(&[]),
        )
    }

    /// The viewers of landmark k with a robot index above i.
    fn after(&self, k: usize, i: usize) -> (&[u32], &[f64]) {
        let (robots, qualities) = self.of(k);
        let p = robots.partition_point(|&r| r as usize <= i);
        (
            robots.get(p..).unwrap_or(&[]),
            qualities.get(p..).unwrap_or(&[]),
        )
    }

    /// Rows `lo..lo + block.len() / n` of the strict upper triangle of `S` (entries j > i)
    /// added into `block` (those rows, row-major), and the common counts into `count` when
    /// `COUNT`.
    ///
    /// Landmark-major: each viewer list is read once for the whole block of rows, and every
    /// robot i of the block that sees landmark k scatters the rest of that (now cached) list,
    /// the viewers after i. A row at a time would stream the whole inverted index from memory
    /// once per row instead of once per block, and that streaming is what bounds this loop.
    /// Each `S_ij` still gets its terms in ascending k, whatever block or thread computes it:
    /// a fixed summation order.
    fn scatter_upper_block<const COUNT: bool>(
        &self,
        d: &[f64],
        n: usize,
        lo: usize,
        block: &mut [f64],
        counted: &mut [[f64; 2]],
    ) {
        let hi = lo + if COUNT { counted.len() } else { block.len() } / n.max(1);
        for (k, &d_k) in d.iter().enumerate() {
            let (robots, qualities) = self.of(k);
            let first = robots.partition_point(|&r| (r as usize) < lo);
            let last = robots.partition_point(|&r| (r as usize) < hi);
            for p in first..last {
                let (Some(&i), Some(&qi)) = (robots.get(p), qualities.get(p)) else {
                    continue;
                };
                let r = i as usize - lo;
                let dq = d_k * qi;
                let rest = robots.get(p + 1..).unwrap_or(&[]);
                let rest_q = qualities.get(p + 1..).unwrap_or(&[]);
                if COUNT {
                    // Sum and count side by side: one address, one cache line per term. The
                    // count is a float (exact below 2^53) so both lanes add alike.
                    let acc = counted.get_mut(r * n..(r + 1) * n).unwrap_or(&mut []);
                    for (&j, &qj) in rest.iter().zip(rest_q) {
                        if let Some([s, c]) = acc.get_mut(j as usize) {
                            *s += dq * qj;
                            *c += 1.0;
                        }
                    }
                } else {
                    let sum = block.get_mut(r * n..(r + 1) * n).unwrap_or(&mut []);
                    for (&j, &qj) in rest.iter().zip(rest_q) {
                        if let Some(s) = sum.get_mut(j as usize) {
                            *s += dq * qj;
                        }
                    }
                }
            }
        }
    }
}

/// An inverted index landmark -> robots (sorted), as [`locality_order`] walks it.
pub(super) trait ViewerLists {
    /// The robots that see landmark k.
    fn robots_of(&self, k: usize) -> &[u32];
}

impl ViewerLists for Viewers {
    fn robots_of(&self, k: usize) -> &[u32] {
        self.of(k).0
    }
}

/// Landmarks of each visited robot whose viewers [`locality_order`] enqueues.
const LOCALITY_PROBES: usize = 2;

/// An order of the robots in which consecutive robots tend to see the same landmarks: a
/// breadth-first walk of the common-landmark graph, following from each robot only the viewers
/// of its first [`LOCALITY_PROBES`] landmarks (O(n) lists read). Rows processed in this order
/// find most viewer lists still in cache from the previous rows; in index order (random
/// positions) almost every list is a cache miss. The order only decides which row is computed
/// when, never how a row sums, so results are unchanged.
pub(super) fn locality_order(input: &ScoreInput<'_>, viewers: &dyn ViewerLists) -> Vec<usize> {
    let n = input.robots();
    let rec = input.recognitions();
    let mut seen = vec![false; n];
    let mut order: Vec<usize> = Vec::with_capacity(n);
    for start in 0..n {
        if seen.get(start).copied().unwrap_or(true) {
            continue;
        }
        if let Some(s) = seen.get_mut(start) {
            *s = true;
        }
        order.push(start);
        let mut head = order.len() - 1;
        while let Some(&i) = order.get(head) {
            head += 1;
            for l in rec.row(i).iter().take(LOCALITY_PROBES).map(|r| r.landmark) {
                for &j in viewers.robots_of(l.index()) {
                    if let Some(s) = seen.get_mut(j as usize)
                        && !*s
                    {
                        *s = true;
                        order.push(j as usize);
                    }
                }
            }
        }
    }
    order
}

/// `sum_{j != i} alpha_ij S_ij` over a full row of `S`, in ascending j. Entries with
/// `alpha_ij = 0` or `S_ij = 0` add nothing, so they are skipped (a sparse alpha visits only
/// its listed partners); skipping a `+0.0` leaves the sum bit-identical.
pub(super) fn alpha_row_sum(alpha: &Alpha, i: usize, row: &[f64]) -> f64 {
    let mut total = 0.0;
    match alpha {
        Alpha::OffDiagonalOnes => {
            for (j, &v) in row.iter().enumerate() {
                if j != i && v != 0.0 {
                    total += v;
                }
            }
        }
        Alpha::Dense(rows) => {
            let a = rows.get(i).map_or(&[][..], Vec::as_slice);
            for (j, (&v, &a)) in row.iter().zip(a).enumerate() {
                if j != i && v != 0.0 {
                    total += a * v;
                }
            }
        }
        Alpha::Sparse(rows) => {
            for &(j, a) in rows.get(i).map_or(&[][..], Vec::as_slice) {
                let v = row.get(j.index()).copied().unwrap_or(0.0);
                if j.index() != i && v != 0.0 {
                    total += a * v;
                }
            }
        }
    }
    total
}

/// Copies the strict upper triangle of an n x n row-major matrix onto its lower triangle
/// (`a_ij = a_ji` for i > j), in place. Rows go a block of [`MIRROR_ROWS`] at a time, so each
/// source row gives one contiguous slice for the whole block instead of one cache miss per
/// entry. Copies only: the values are exact.
pub(super) fn mirror<T: Copy>(a: &mut [T], n: usize) {
    const MIRROR_ROWS: usize = 8;
    if n == 0 || a.len() < n * n {
        return;
    }
    let mut lo = 0;
    while lo < n {
        let hi = (lo + MIRROR_ROWS).min(n);
        let (above, rest) = a.split_at_mut(lo * n);
        let block = rest.get_mut(..(hi - lo) * n).unwrap_or(&mut []);
        // Rows above the block: their entries in the block's columns.
        for (j, src) in above.chunks_exact(n).enumerate() {
            for (r, &v) in src.get(lo..hi).unwrap_or(&[]).iter().enumerate() {
                if let Some(x) = block.get_mut(r * n + j) {
                    *x = v;
                }
            }
        }
        // Inside the block: row r takes column r of the rows before it.
        for r in 1..hi - lo {
            for t in 0..r {
                let v = block.get(t * n + lo + r).copied();
                if let (Some(v), Some(x)) = (v, block.get_mut(r * n + lo + t)) {
                    *x = v;
                }
            }
        }
        lo = hi;
    }
}

/// Bytes of accumulators per scatter task (a block of rows, 16 bytes per robot each): the
/// block stays in L2 (2 MB per core here) while each viewer list is reused by its rows.
/// Measured at 1000 x 10000: 16 rows 0.24 s, 32 rows 0.21 s, 64 rows 0.20 s CPU.
const SCATTER_BLOCK_BYTES: usize = 1 << 20;

/// Rows per scatter task for n robots: [`SCATTER_BLOCK_BYTES`] of accumulators, at least 8.
fn scatter_rows(n: usize) -> usize {
    (SCATTER_BLOCK_BYTES / (16 * n.max(1))).max(8)
}

/// The pair matrices. First the strict upper triangle `U` of `S` (and of the counts), row by
/// row in parallel, each row scattered straight into its slice of one flat n x n array over
/// the robots after i only (symmetry halves the work). `U` is zero on and below the diagonal,
/// so `S = U + U^T` entry by entry with one of the two terms exactly 0: the full rows are
/// exact copies. N is then summed along each full row in robot order.
fn sparse_matrices(input: &ScoreInput<'_>, outputs: Outputs) -> Scores {
    let n = input.robots();
    let viewers = Viewers::new(input.recognitions());
    let counts = outputs.common_landmarks;
    let mut upper = vec![0.0; if counts { 0 } else { n * n }];
    let mut upper_count = vec![[0.0; 2]; if counts { n * n } else { 0 }];
    let d = input.distinctiveness();
    if n > 0 {
        let rows = scatter_rows(n);
        if counts {
            upper_count
                .par_chunks_mut(rows * n)
                .enumerate()
                .for_each(|(b, counted)| {
                    viewers.scatter_upper_block::<true>(d, n, b * rows, &mut [], counted)
                });
        } else {
            upper
                .par_chunks_mut(rows * n)
                .enumerate()
                .for_each(|(b, sum)| {
                    viewers.scatter_upper_block::<false>(d, n, b * rows, sum, &mut [])
                });
        }
    }
    mirror(&mut upper, n);
    mirror(&mut upper_count, n);
    let (full, full_count) = (upper, upper_count);
    let w = input.stake_weight();
    let alpha = input.alpha();
    let rows: Vec<FullRow> = (0..n)
        .into_par_iter()
        .map(|i| {
            let wi = w.get(i).copied().unwrap_or(0.0);
            let counted = full_count.get(i * n..(i + 1) * n).unwrap_or(&[]);
            let split: Vec<f64>;
            let row = if counts {
                split = counted.iter().map(|e| e[0]).collect();
                &split
            } else {
                full.get(i * n..(i + 1) * n).unwrap_or(&[])
            };
            let total = alpha_row_sum(alpha, i, row);
            let consensus = outputs
                .consensus
                .then(|| row.iter().map(|v| wi * v).collect());
            // Counts are whole numbers below 2^32 (at most m), so the cast is exact.
            let common = counts.then(|| counted.iter().map(|e| e[1] as u32).collect());
            (wi * total, consensus, common)
        })
        .collect();
    assemble(w, rows, outputs)
}

/// The scores from per-robot rows `(N(r_i), consensus row, common-landmark row)`, in robot
/// order; the rows hold what `outputs` asked for.
pub(super) fn assemble(w: &[f64], rows: Vec<FullRow>, outputs: Outputs) -> Scores {
    let n = rows.len();
    let mut navigability = Vec::with_capacity(n);
    let mut consensus = outputs.consensus.then(|| Vec::with_capacity(n));
    let mut common = outputs.common_landmarks.then(|| Vec::with_capacity(n));
    for (nav, c, k) in rows {
        navigability.push(nav);
        if let (Some(all), Some(row)) = (consensus.as_mut(), c) {
            all.push(row);
        }
        if let (Some(all), Some(row)) = (common.as_mut(), k) {
            all.push(row);
        }
    }
    Scores {
        stake_weight: w.to_vec(),
        common_landmarks: common,
        consensus,
        navigability,
    }
}

/// Per-task work space of [`sparse_navigability`].
struct NavScratch {
    /// Row i of `S` while scattering.
    scatter: Scratch,
    /// `d_k q_ik` by landmark while gathering; allocated on the first gather only.
    marker: Vec<f64>,
}

/// N for a general alpha without the matrices. Per row, the cheaper of two exact ways:
/// - gather: for each partner j with `alpha_ij > 0`, `S_ij = sum_{k in row j} (d_k q_ik) q_jk`
///   against a dense marker of row i; cost `sum_j |row j|` over the partners;
/// - scatter: row i of `S` through the inverted index; cost `sum_{k in row i} |viewers k|`.
///
/// Which one runs depends only on the input, so the result is still deterministic. Rows go in
/// [`locality_order`] so that scattered viewer lists are reused from cache.
fn sparse_navigability(input: &ScoreInput<'_>) -> Vec<f64> {
    let n = input.robots();
    let m = input.landmarks();
    let rec = input.recognitions();
    let viewers = Viewers::new(rec);
    let d = input.distinctiveness();
    let alpha = input.alpha();
    let w = input.stake_weight();
    // alpha_ij > 0 for j != i, in ascending j, without allocating.
    let for_partners = |i: usize, f: &mut dyn FnMut(usize, f64)| match alpha {
        Alpha::Sparse(rows) => {
            for &(j, a) in rows.get(i).map_or(&[][..], Vec::as_slice) {
                if j.index() != i && a > 0.0 {
                    f(j.index(), a);
                }
            }
        }
        Alpha::Dense(rows) => {
            for (j, &a) in rows
                .get(i)
                .map_or(&[][..], Vec::as_slice)
                .iter()
                .enumerate()
            {
                if j != i && a > 0.0 {
                    f(j, a);
                }
            }
        }
        Alpha::OffDiagonalOnes => {
            for j in (0..n).filter(|&j| j != i) {
                f(j, 1.0);
            }
        }
    };
    let order = locality_order(input, &viewers);
    let computed: Vec<f64> = order
        .par_iter()
        .map_init(
            || NavScratch {
                scatter: Scratch::new(n),
                marker: Vec::new(),
            },
            |scratch, &i| {
                let row_i = rec.row(i);
                let mut gather_cost = 0usize;
                for_partners(i, &mut |j, _| gather_cost += rec.row(j).len());
                let scatter_cost: usize = row_i
                    .iter()
                    .map(|r| r.landmark)
                    .map(|l| viewers.of(l.index()).0.len())
                    .sum();
                let mut total = 0.0;
                if gather_cost <= scatter_cost {
                    if scratch.marker.len() != m {
                        scratch.marker = vec![0.0; m];
                    }
                    let marker = &mut scratch.marker;
                    for (l, q) in row_i.iter().map(Recognition::pair) {
                        let k = l.index();
                        if let Some(x) = marker.get_mut(k) {
                            *x = d.get(k).copied().unwrap_or(0.0) * q;
                        }
                    }
                    for_partners(i, &mut |j, a| {
                        let mut s = 0.0;
                        for (l, qj) in rec.row(j).iter().map(Recognition::pair) {
                            s += marker.get(l.index()).copied().unwrap_or(0.0) * qj;
                        }
                        total += a * s;
                    });
                    for l in row_i.iter().map(|r| r.landmark) {
                        if let Some(x) = marker.get_mut(l.index()) {
                            *x = 0.0;
                        }
                    }
                } else {
                    let sc = &mut scratch.scatter;
                    for (l, qi) in row_i.iter().map(Recognition::pair) {
                        let k = l.index();
                        let dq = d.get(k).copied().unwrap_or(0.0) * qi;
                        let (robots, qualities) = viewers.of(k);
                        for (&j, &qj) in robots.iter().zip(qualities) {
                            if j as usize != i {
                                sc.add(j, dq * qj);
                            }
                        }
                    }
                    for_partners(i, &mut |j, a| {
                        total += a * sc.sum.get(j).copied().unwrap_or(0.0);
                    });
                    sc.clear();
                }
                w.get(i).copied().unwrap_or(0.0) * total
            },
        )
        .collect();
    let mut navigability = vec![0.0; n];
    for (&i, v) in order.iter().zip(computed) {
        if let Some(x) = navigability.get_mut(i) {
            *x = v;
        }
    }
    navigability
}

/// One robot's partners on the common-landmark graph: robot j, the number of common
/// landmarks, and `C(r_i, r_j)` (eq. 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SharedPair {
    pub other: RobotId,
    pub common_landmarks: u32,
    pub consensus: f64,
}

/// For each robot, the robots it shares at least one landmark with, sorted by robot, with
/// the pair's common count and consensus score. Memory O(pairs), unlike the n x n matrices;
/// this is the edge list of the common-landmark graph.
///
/// Symmetry halves the work: each row scatters only over the robots after it (in parallel,
/// one scratch per task), and the pairs before it are copied from the earlier rows' lists,
/// in robot order. Every `S_ij` is summed once, in ascending k, so the result does not depend
/// on the thread count.
pub fn shared_pairs(input: &ScoreInput<'_>) -> Vec<Vec<SharedPair>> {
    super::exact::shared_pairs(input).unwrap_or_else(|| shared_pairs_float(input))
}

/// [`shared_pairs`] in floating point (each `S_ij` summed in ascending k): the path when the
/// input is not exact in integers ([`super::exact`]).
pub fn shared_pairs_float(input: &ScoreInput<'_>) -> Vec<Vec<SharedPair>> {
    let n = input.robots();
    let viewers = Viewers::new(input.recognitions());
    let d = input.distinctiveness();
    // Row i's pairs (j, common, S_ij) with j > i, sorted by j; rows in locality order, then
    // put back in robot order.
    let order = locality_order(input, &viewers);
    let computed: Vec<Vec<(u32, u32, f64)>> = order
        .par_iter()
        .map_init(
            || Scratch::new(n),
            |scratch, &i| {
                for (l, qi) in input.recognitions().row(i).iter().map(Recognition::pair) {
                    let k = l.index();
                    let dq = d.get(k).copied().unwrap_or(0.0) * qi;
                    let (robots, qualities) = viewers.after(k, i);
                    for (&j, &qj) in robots.iter().zip(qualities) {
                        scratch.add(j, dq * qj);
                    }
                }
                scratch.touched.sort_unstable();
                let pairs = scratch
                    .touched
                    .iter()
                    .map(|&j| {
                        let j_ = j as usize;
                        (
                            j,
                            scratch.count.get(j_).copied().unwrap_or(0),
                            scratch.sum.get(j_).copied().unwrap_or(0.0),
                        )
                    })
                    .collect();
                scratch.clear();
                pairs
            },
        )
        .collect();
    assemble_pairs(input, &order, computed)
}

/// Puts the rows of upper-triangle pairs `(j, common, S_ij)` (j > i, sorted by j; `computed[t]`
/// is row `order[t]`) back in robot order, adds each pair's mirror to row j (rows visited in
/// order, so ascending i), and scales by `W_i` (eq. 2). Copies only, so exact.
pub(super) fn assemble_pairs(
    input: &ScoreInput<'_>,
    order: &[usize],
    computed: Vec<Vec<(u32, u32, f64)>>,
) -> Vec<Vec<SharedPair>> {
    let n = input.robots();
    let mut upper: Vec<Vec<(u32, u32, f64)>> = vec![Vec::new(); n];
    for (&i, pairs) in order.iter().zip(computed) {
        if let Some(slot) = upper.get_mut(i) {
            *slot = pairs;
        }
    }
    // Row j's pairs with i < j, in ascending i because rows are visited in order.
    let mut lower_len = vec![0usize; n];
    for row in &upper {
        for &(j, _, _) in row {
            if let Some(c) = lower_len.get_mut(j as usize) {
                *c += 1;
            }
        }
    }
    let mut lower: Vec<Vec<(u32, u32, f64)>> =
        lower_len.into_iter().map(Vec::with_capacity).collect();
    for (i, row) in upper.iter().enumerate() {
        for &(j, c, v) in row {
            if let Some(list) = lower.get_mut(j as usize) {
                list.push((i as u32, c, v));
            }
        }
    }
    let w = input.stake_weight();
    lower
        .into_par_iter()
        .zip(upper.into_par_iter())
        .enumerate()
        .map(|(i, (before, after))| {
            let wi = w.get(i).copied().unwrap_or(0.0);
            before
                .into_iter()
                .chain(after)
                .map(|(j, c, v)| SharedPair {
                    other: RobotId(j),
                    common_landmarks: c,
                    consensus: wi * v,
                })
                .collect()
        })
        .collect()
}

mod dense {
    //! `S = (Q D) Q^T` over dense rows, upper triangle only, mirrored.

    use rayon::prelude::*;

    use super::super::{Outputs, ScoreInput, Scores};

    /// Landmarks per k-block: a block of 4 rows of `Q D` and one row of `Q` stay in L1.
    const K_BLOCK: usize = 512;
    /// Rows of `Q D` computed together against each row of `Q`.
    const I_BLOCK: usize = 4;
    /// Independent accumulators per dot product, so the loop vectorizes without reordering
    /// a sum at run time: lane l always adds entries k = l mod LANES, then lanes are added in
    /// order. Fixed order, hence deterministic.
    const LANES: usize = 4;

    pub(super) fn score(input: &ScoreInput<'_>, outputs: Outputs) -> Scores {
        let n = input.robots();
        let m = input.landmarks();
        let rec = input.recognitions();
        let d = input.distinctiveness();
        // Rows padded to a multiple of LANES so the kernel has no tail.
        let stride = m.div_ceil(LANES) * LANES;
        let mut q = vec![0.0; n * stride];
        let mut qd = vec![0.0; n * stride];
        for (i, row) in rec.rows().iter().enumerate() {
            for (l, v) in row.iter().map(crate::Recognition::pair) {
                let k = l.index();
                if let (Some(a), Some(b)) = (q.get_mut(i * stride + k), qd.get_mut(i * stride + k))
                {
                    *a = v;
                    *b = d.get(k).copied().unwrap_or(0.0) * v;
                }
            }
        }
        // Upper triangle S_ij, j > i, one block of I_BLOCK rows per task.
        let blocks: Vec<Vec<Vec<f64>>> = (0..n.div_ceil(I_BLOCK))
            .into_par_iter()
            .map(|b| upper_rows(&qd, &q, stride, n, b * I_BLOCK, ((b + 1) * I_BLOCK).min(n)))
            .collect();
        let mut s = vec![0.0; n * n];
        for (b, block) in blocks.into_iter().enumerate() {
            for (r, row) in block.into_iter().enumerate() {
                let i = b * I_BLOCK + r;
                for (offset, v) in row.into_iter().enumerate() {
                    let j = i + 1 + offset;
                    if let Some(x) = s.get_mut(i * n + j) {
                        *x = v;
                    }
                    if let Some(x) = s.get_mut(j * n + i) {
                        *x = v;
                    }
                }
            }
        }
        let w = input.stake_weight();
        let alpha = input.alpha();
        let navigability: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| {
                let row = s.get(i * n..(i + 1) * n).unwrap_or(&[]);
                let mut total = 0.0;
                for (j, &v) in row.iter().enumerate() {
                    if j != i && v != 0.0 {
                        total += alpha.get(i, j) * v;
                    }
                }
                w.get(i).copied().unwrap_or(0.0) * total
            })
            .collect();
        let consensus = outputs.consensus.then(|| {
            (0..n)
                .map(|i| {
                    let wi = w.get(i).copied().unwrap_or(0.0);
                    s.get(i * n..(i + 1) * n)
                        .unwrap_or(&[])
                        .iter()
                        .map(|v| wi * v)
                        .collect()
                })
                .collect()
        });
        let common_landmarks = outputs.common_landmarks.then(|| common_counts(input));
        Scores {
            stake_weight: w.to_vec(),
            common_landmarks,
            consensus,
            navigability,
        }
    }

    /// Rows `lo..hi` of the strict upper triangle: for each i, `S_ij` for j in i+1..n.
    fn upper_rows(
        qd: &[f64],
        q: &[f64],
        stride: usize,
        n: usize,
        lo: usize,
        hi: usize,
    ) -> Vec<Vec<f64>> {
        let mut out: Vec<Vec<f64>> = (lo..hi).map(|i| vec![0.0; n - i - 1]).collect();
        let mut k0 = 0;
        while k0 < stride {
            let k1 = (k0 + K_BLOCK).min(stride);
            let rows: Vec<&[f64]> = (lo..hi)
                .map(|i| qd.get(i * stride + k0..i * stride + k1).unwrap_or(&[]))
                .collect();
            for j in lo + 1..n {
                let qj = q.get(j * stride + k0..j * stride + k1).unwrap_or(&[]);
                if let ([a0, a1, a2, a3], true) = (rows.as_slice(), j >= hi) {
                    // All four rows are above the diagonal here: one pass over q_j.
                    let d4 = dot4([a0, a1, a2, a3], qj);
                    for (r, v) in d4.into_iter().enumerate() {
                        let i = lo + r;
                        if let Some(slot) = out.get_mut(r).and_then(|row| row.get_mut(j - i - 1)) {
                            *slot += v;
                        }
                    }
                    continue;
                }
                for (r, i) in (lo..hi.min(j)).enumerate() {
                    let a = rows.get(r).copied().unwrap_or(&[]);
                    if let Some(slot) = out.get_mut(r).and_then(|row| row.get_mut(j - i - 1)) {
                        *slot += dot(a, qj);
                    }
                }
            }
            k0 = k1;
        }
        out
    }

    /// Dot product with LANES fixed accumulators (slices have a length multiple of LANES).
    fn dot(a: &[f64], b: &[f64]) -> f64 {
        let mut acc = [0.0; LANES];
        for (ca, cb) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
            for l in 0..LANES {
                acc[l] += ca[l] * cb[l];
            }
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    /// Four dot products against one row `b`, each lane by lane exactly as [`dot`] does, so
    /// the result is bit-identical to four calls of `dot`; `b` is loaded once.
    fn dot4(a: [&[f64]; 4], b: &[f64]) -> [f64; 4] {
        let mut acc = [[0.0; LANES]; 4];
        let [a0, a1, a2, a3] = a;
        let chunks = a0
            .chunks_exact(LANES)
            .zip(a1.chunks_exact(LANES))
            .zip(a2.chunks_exact(LANES))
            .zip(a3.chunks_exact(LANES))
            .zip(b.chunks_exact(LANES));
        for ((((c0, c1), c2), c3), cb) in chunks {
            for l in 0..LANES {
                acc[0][l] += c0[l] * cb[l];
                acc[1][l] += c1[l] * cb[l];
                acc[2][l] += c2[l] * cb[l];
                acc[3][l] += c3[l] * cb[l];
            }
        }
        acc.map(|x| (x[0] + x[1]) + (x[2] + x[3]))
    }

    /// Common-landmark counts from row bitsets: popcount of the AND of two rows.
    fn common_counts(input: &ScoreInput<'_>) -> Vec<Vec<u32>> {
        let n = input.robots();
        let words = input.landmarks().div_ceil(64);
        let mut bits = vec![0u64; n * words];
        for (i, row) in input.recognitions().rows().iter().enumerate() {
            for l in row.iter().map(|r| r.landmark) {
                let k = l.index();
                if let Some(w) = bits.get_mut(i * words + k / 64) {
                    *w |= 1 << (k % 64);
                }
            }
        }
        (0..n)
            .into_par_iter()
            .map(|i| {
                let bi = bits.get(i * words..(i + 1) * words).unwrap_or(&[]);
                (0..n)
                    .map(|j| {
                        if i == j {
                            return 0;
                        }
                        let bj = bits.get(j * words..(j + 1) * words).unwrap_or(&[]);
                        bi.iter().zip(bj).map(|(x, y)| (x & y).count_ones()).sum()
                    })
                    .collect()
            })
            .collect()
    }
}
