//! `S = Q D Q^T` in exact integer arithmetic, for the pair matrices and the pair list.
//!
//! Qualities are fixed point ([`crate::Quality`], 1/10000 units), and so is a distinctiveness
//! that came from the ledger (`Quality::to_f64`). In those units every term `d_k q_ik q_jk` is
//! an integer below 10^12 and `S_ij = sum_k d_k q_ik q_jk` is an integer ("units of 10^-12").
//! Integer sums are exact, so they come out the same in any order: the kernels here are free
//! to block, reorder and split the work across threads, and the result is still bit-identical
//! for every thread count and on every machine. The one rounding is the final conversion
//! `S_ij = S_int / 10^12` to a float: an IEEE division (correctly rounded) of `S_int as f64`,
//! which is exact below 2^53 and rounded to nearest above; the same bits everywhere.
//!
//! The sparse kernel packs the sum and the common count of a pair into one `u64`:
//! `S_int << shift | count`, with `shift` the bits of the longest row (a count never exceeds
//! it). Each term then costs one multiply, one add and one 8-byte read-modify-write (the float
//! path moves 16 bytes per term), and the accumulators of a block of rows take half the cache.
//! The dense kernel ([`dense`]) and the pair list ([`shared_pairs`]) give the same integers.
//!
//! **Bounds** (checked before any arithmetic, by [`PairSums::new`]): with `L` the longest row,
//! `shift = bits(L)`, and `T_i = sum_{k in row i} d_k q_ik max_j q_jk` (a bound on every
//! `S_ij` of row i), the packing is exact when `max_i T_i < 2^(64 - shift)`. With every value
//! at most 10000, that holds whenever each robot recognizes at most 4095 landmarks
//! (`T_i <= 4095 * 10^12 < 2^52`, 12 bits of count), and for longer rows when the values are
//! lower; the check uses the actual values. An input past the bound, or a distinctiveness that
//! is not a whole number of 1/10000 units, gets `None`, and [`super::fast`] then takes its
//! floating-point path (fixed summation order, also deterministic): never a silent wrap. The
//! wrapping operations in the kernels cannot wrap once the bound holds; they only keep the
//! overflow checks of the release profile out of the inner loop.

use rayon::prelude::*;

use super::{Alpha, Outputs, ScoreInput, Scores};
use crate::fixed::{QUALITY_ONE, Quality};
use crate::recognition::Recognitions;

/// `S_ij = S_int / SUM_SCALE`: three factors of 1/10000.
pub const SUM_SCALE: f64 = 1e12;

/// Bytes of packed accumulators per scatter task (a block of rows, 8 bytes per robot each):
/// half of this machine's 1 MiB L2 per core, so the block and the viewer lists it reads stay
/// there. Measured at 1000 x 10000 (load 6, CPU exact / float): 2^18 0.72, 2^19 0.71, 2^20
/// 0.80.
const SCATTER_BLOCK_BYTES: usize = 1 << 19;

/// Least landmarks per task of the parallel index build.
const INDEX_CHUNK: usize = 512;

/// `d_k` in 1/10000 units when every value is exactly `Quality(units).to_f64()` (as the
/// ledger's are), else `None`.
pub fn distinctiveness_units(d: &[f64]) -> Option<Vec<u16>> {
    d.iter()
        .map(|&v| {
            let units = (v * f64::from(QUALITY_ONE)).round();
            if !(0.0..=f64::from(QUALITY_ONE)).contains(&units) {
                return None;
            }
            // In range, so the cast is exact.
            let units = units as u16;
            (Quality(units).to_f64().to_bits() == v.to_bits()).then_some(units)
        })
        .collect()
}

/// The inverted index landmark -> robots in integer form (CSR of `Q^T`): the viewers of
/// landmark k are `robot[start[k]..start[k + 1]]`, sorted by robot, with their qualities in
/// 1/10000 units at the same positions (6 bytes per entry instead of 12).
struct Index {
    start: Vec<usize>,
    robot: Vec<u32>,
    quality: Vec<u16>,
}

impl Index {
    /// Built in parallel over ranges of landmarks. A first parallel pass over the rows finds
    /// where each (sorted) row crosses each range boundary, so that each range's task reads its
    /// part of every row from there, without a search; the lists come out sorted by robot and
    /// the result does not depend on how the work is split.
    fn new(rec: &Recognitions) -> Index {
        let m = rec.landmarks();
        let ranges = (rayon::current_num_threads() * 4)
            .min(m.div_ceil(INDEX_CHUNK))
            .max(1);
        let bound = |c: usize| c * m / ranges;
        let cuts: Vec<Vec<u32>> = rec
            .rows()
            .par_iter()
            .map(|row| {
                (0..=ranges)
                    .map(|c| row.partition_point(|r| r.landmark.index() < bound(c)) as u32)
                    .collect()
            })
            .collect();
        let parts: Vec<(Vec<usize>, Vec<u32>, Vec<u16>)> = (0..ranges)
            .into_par_iter()
            .map(|c| {
                let (k0, k1) = (bound(c), bound(c + 1));
                let part = |i: usize| {
                    let cut = cuts.get(i).map_or(&[][..], Vec::as_slice);
                    let a = cut.get(c).copied().unwrap_or(0) as usize;
                    let b = cut.get(c + 1).copied().unwrap_or(0) as usize;
                    rec.row(i).get(a..b).unwrap_or(&[])
                };
                let mut start = vec![0usize; k1 - k0 + 1];
                for i in 0..rec.robots() {
                    for r in part(i) {
                        if let Some(x) = start.get_mut(r.landmark.index() - k0 + 1) {
                            *x += 1;
                        }
                    }
                }
                let mut total = 0;
                for x in &mut start {
                    total += *x;
                    *x = total;
                }
                let mut next = start.clone();
                let mut robot = vec![0u32; total];
                let mut quality = vec![0u16; total];
                for i in 0..rec.robots() {
                    for r in part(i) {
                        if let Some(p) = next.get_mut(r.landmark.index() - k0) {
                            if let (Some(x), Some(y)) = (robot.get_mut(*p), quality.get_mut(*p)) {
                                *x = i as u32;
                                *y = r.quality.0;
                            }
                            *p += 1;
                        }
                    }
                }
                (start, robot, quality)
            })
            .collect();
        let total: usize = parts.iter().map(|p| p.1.len()).sum();
        let mut start = Vec::with_capacity(m + 1);
        let mut robot = Vec::with_capacity(total);
        let mut quality = Vec::with_capacity(total);
        start.push(0);
        for (s, r, q) in parts {
            let base = robot.len();
            start.extend(s.iter().skip(1).map(|x| base + x));
            robot.extend(r);
            quality.extend(q);
        }
        Index {
            start,
            robot,
            quality,
        }
    }

    /// For each landmark k (landmark-major, `blocks + 1` entries each), the position in its
    /// viewer list of the first robot of each block of `rows` robots: one streaming pass over
    /// the lists, in parallel over landmarks, instead of two binary searches (cache misses)
    /// per list and block in the scatter.
    fn block_cuts(&self, rows: usize, blocks: usize) -> Vec<u32> {
        let mut cuts = vec![0u32; self.start.len().saturating_sub(1) * (blocks + 1)];
        cuts.par_chunks_mut(blocks + 1)
            .enumerate()
            .for_each(|(k, cut)| {
                let robots = self.of(k).0;
                let mut p = 0;
                for (b, x) in cut.iter_mut().enumerate() {
                    while robots.get(p).is_some_and(|&r| (r as usize) < b * rows) {
                        p += 1;
                    }
                    *x = p as u32;
                }
            });
        cuts
    }

    /// The viewers of landmark k and their qualities.
    fn of(&self, k: usize) -> (&[u32], &[u16]) {
        let lo = self.start.get(k).copied().unwrap_or(0);
        let hi = self.start.get(k + 1).copied().unwrap_or(lo);
        (
            self.robot.get(lo..hi).unwrap_or(&[]),
            self.quality.get(lo..hi).unwrap_or(&[]),
        )
    }

    /// Rows `lo..lo + block.len() / n` of the strict upper triangle of the packed sums, added
    /// into `block`. Landmark-major, as the float path does: each viewer list is read once
    /// for the whole block, and each robot i of the block that sees landmark k scatters the
    /// viewers after i. Integer adds, so the order is free; the loop is one multiply, one add
    /// and one read-modify-write of 8 bytes per term.
    ///
    /// `cuts` is [`Index::block_cuts`]: where each list enters and leaves this block (block `b`).
    fn scatter_upper_block(
        &self,
        d: &[u16],
        n: usize,
        (b, blocks, cuts): (usize, usize, &[u32]),
        lo: usize,
        block: &mut [u64],
        shift: u32,
    ) {
        for (k, &d_k) in d.iter().enumerate() {
            let (robots, qualities) = self.of(k);
            let cut = cuts
                .get(k * (blocks + 1)..(k + 1) * (blocks + 1))
                .unwrap_or(&[]);
            let first = cut.get(b).copied().unwrap_or(0) as usize;
            let last = cut.get(b + 1).copied().unwrap_or(0) as usize;
            let d_k = u64::from(d_k);
            // Two robots of the block at a time: the viewers after the second are read once
            // for both rows (the index loads are half the loop's loads).
            let term = |p: usize| -> Option<(usize, u64)> {
                let (&i, &qi) = (robots.get(p)?, qualities.get(p)?);
                // d_k q_ik <= 10^8, shifted into the sum's bits: below 2^64 by the bound.
                Some((i as usize - lo, (d_k * u64::from(qi)) << shift))
            };
            let mut p = first;
            while p < last {
                let Some((r1, dq1)) = term(p) else {
                    break;
                };
                let second = if p + 1 < last { term(p + 1) } else { None };
                if let Some((r2, dq2)) = second
                    && let Some((head, tail)) = block.split_at_mut_checked(r2 * n)
                {
                    let acc1 = head.get_mut(r1 * n..(r1 + 1) * n).unwrap_or(&mut []);
                    let acc2 = tail.get_mut(..n).unwrap_or(&mut []);
                    if let (Some(a), Some(&q2)) = (acc1.get_mut(r2 + lo), qualities.get(p + 1)) {
                        *a = a.wrapping_add(dq1.wrapping_mul(u64::from(q2)) | 1);
                    }
                    let rest = robots.get(p + 2..).unwrap_or(&[]);
                    let rest_q = qualities.get(p + 2..).unwrap_or(&[]);
                    for (&j, &qj) in rest.iter().zip(rest_q) {
                        let qj = u64::from(qj);
                        if let (Some(a), Some(b)) =
                            (acc1.get_mut(j as usize), acc2.get_mut(j as usize))
                        {
                            *a = a.wrapping_add(dq1.wrapping_mul(qj) | 1);
                            *b = b.wrapping_add(dq2.wrapping_mul(qj) | 1);
                        }
                    }
                    p += 2;
                } else {
                    let rest = robots.get(p + 1..).unwrap_or(&[]);
                    let rest_q = qualities.get(p + 1..).unwrap_or(&[]);
                    let acc = block.get_mut(r1 * n..(r1 + 1) * n).unwrap_or(&mut []);
                    for (&j, &qj) in rest.iter().zip(rest_q) {
                        if let Some(a) = acc.get_mut(j as usize) {
                            *a = a.wrapping_add(dq1.wrapping_mul(u64::from(qj)) | 1);
                        }
                    }
                    p += 1;
                }
            }
        }
    }
}

/// The exact pair sums of an input: `S_int` (units of 10^-12) and the common-landmark counts
/// for every pair, packed as `S_int << shift | count`, row-major n x n, symmetric, zero
/// diagonal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairSums {
    n: usize,
    shift: u32,
    packed: Vec<u64>,
}

impl PairSums {
    /// Computes the sums when the input is exact in integers (see the module docs for the
    /// bound); `None` otherwise. Parallel over blocks of rows; the result does not depend on
    /// the number of threads.
    pub fn new(input: &ScoreInput<'_>) -> Option<PairSums> {
        let d = distinctiveness_units(input.distinctiveness())?;
        let rec = input.recognitions();
        let n = rec.robots();
        let shift = packing_shift(rec, &d)?;
        let index = Index::new(rec);
        let mut packed = vec![0u64; n * n];
        if n > 0 {
            let rows = (SCATTER_BLOCK_BYTES / (8 * n)).max(8);
            let blocks = n.div_ceil(rows);
            let cuts = index.block_cuts(rows, blocks);
            packed
                .par_chunks_mut(rows * n)
                .enumerate()
                .for_each(|(b, block)| {
                    index.scatter_upper_block(&d, n, (b, blocks, &cuts), b * rows, block, shift)
                });
        }
        super::fast::mirror(&mut packed, n);
        Some(PairSums { n, shift, packed })
    }

    /// The same sums by the dense kernel ([`dense`]): `(Q D) Q^T` over dense rows, then the
    /// counts from row bitsets. Same bound, same result bit for bit as [`PairSums::new`]
    /// (both are exact); it wins only when most entries of `Q` are non-zero. Runs on the
    /// widest SIMD path of this CPU ([`navchain_simd::Path::best`]).
    pub fn new_dense(input: &ScoreInput<'_>) -> Option<PairSums> {
        PairSums::new_dense_on(input, navchain_simd::Path::best())
    }

    /// [`PairSums::new_dense`] on a given SIMD path (a path the CPU lacks runs as the
    /// baseline): the same result on every path.
    pub fn new_dense_on(input: &ScoreInput<'_>, path: navchain_simd::Path) -> Option<PairSums> {
        let d = distinctiveness_units(input.distinctiveness())?;
        let rec = input.recognitions();
        let shift = packing_shift(rec, &d)?;
        let n = rec.robots();
        let mut packed = dense::upper_sums(rec, &d, path);
        dense::add_counts(rec, &mut packed, shift, path);
        super::fast::mirror(&mut packed, n);
        Some(PairSums { n, shift, packed })
    }

    /// Number of robots.
    pub fn robots(&self) -> usize {
        self.n
    }

    /// `S_int` of pair (i, j): `sum_k d_k q_ik q_jk` in units of 10^-12; 0 out of range.
    pub fn sum(&self, i: usize, j: usize) -> u64 {
        self.entry(i, j) >> self.shift
    }

    /// Common landmarks of pair (i, j); 0 out of range.
    pub fn count(&self, i: usize, j: usize) -> u32 {
        // Below 2^shift <= the longest row, so it fits a u32.
        (self.entry(i, j) & ((1u64 << self.shift) - 1)) as u32
    }

    fn entry(&self, i: usize, j: usize) -> u64 {
        if i >= self.n || j >= self.n {
            return 0;
        }
        self.packed.get(i * self.n + j).copied().unwrap_or(0)
    }

    /// Row i, packed.
    fn row(&self, i: usize) -> &[u64] {
        self.packed.get(i * self.n..(i + 1) * self.n).unwrap_or(&[])
    }
}

impl super::fast::ViewerLists for Index {
    fn robots_of(&self, k: usize) -> &[u32] {
        self.of(k).0
    }
}

/// [`super::fast::shared_pairs`] in exact integers: the same per-row scatter over the robots
/// after i, in the same locality order, with packed `S_int << shift | count` accumulators
/// (8 bytes a robot) and the 6-byte index entries; `None` when the input is not exact (then
/// the float path runs). Rows are independent and sums exact, so the thread count changes
/// nothing.
pub fn shared_pairs(input: &ScoreInput<'_>) -> Option<Vec<Vec<super::fast::SharedPair>>> {
    let d = distinctiveness_units(input.distinctiveness())?;
    let rec = input.recognitions();
    let n = rec.robots();
    let shift = packing_shift(rec, &d)?;
    let mask = (1u64 << shift) - 1;
    let index = Index::new(rec);
    let (places, row_start) = list_places(rec);
    let order = super::fast::locality_order(input, &index);
    let computed: Vec<Vec<(u32, u32, f64)>> = order
        .par_iter()
        .map_init(
            || (vec![0u64; n], Vec::<u32>::new(), Vec::new()),
            |(acc, touched, spans), &i| {
                // First every landmark's list of the row (each a cache miss, and independent of
                // the others, so the loads overlap), then the scatter over them.
                spans.clear();
                let row_places = row_start
                    .get(i..i + 2)
                    .and_then(|s| places.get(s[0]..s[1]))
                    .unwrap_or(&[]);
                for (r, &place) in rec.row(i).iter().zip(row_places) {
                    let k = r.landmark.index();
                    let dq = (u64::from(d.get(k).copied().unwrap_or(0)) * u64::from(r.quality.0))
                        << shift;
                    let (robots, qualities) = index.of(k);
                    // The viewers after robot i: robot i is at `place` in the list.
                    let p = place as usize + 1;
                    let rest = robots.get(p..).unwrap_or(&[]);
                    let rest_q = qualities.get(p..).unwrap_or(&[]);
                    spans.push((rest, rest_q, dq));
                }
                for &(rest, rest_q, dq) in spans.iter() {
                    for (&j, &qj) in rest.iter().zip(rest_q) {
                        if let Some(a) = acc.get_mut(j as usize) {
                            if *a == 0 {
                                touched.push(j);
                            }
                            *a = a.wrapping_add(dq.wrapping_mul(u64::from(qj)) | 1);
                        }
                    }
                }
                touched.sort_unstable();
                let mut pairs = Vec::with_capacity(touched.len());
                for &j in touched.iter() {
                    if let Some(a) = acc.get_mut(j as usize) {
                        pairs.push((j, (*a & mask) as u32, (*a >> shift) as f64 / SUM_SCALE));
                        *a = 0;
                    }
                }
                touched.clear();
                pairs
            },
        )
        .collect();
    Some(super::fast::assemble_pairs(input, &order, computed))
}

/// For every entry of `Q` (row-major, flat), its place in its landmark's viewer list (the
/// number of robots before this one that see the landmark, as [`Index`] sorts the lists), and
/// where each row's entries begin (n + 1 offsets). One pass over `Q` with a counter per
/// landmark: it replaces a binary search per entry in [`shared_pairs`] (a third of its time).
fn list_places(rec: &Recognitions) -> (Vec<u32>, Vec<usize>) {
    let mut seen = vec![0u32; rec.landmarks()];
    let mut places = Vec::with_capacity(rec.rows().iter().map(Vec::len).sum());
    let mut row_start = Vec::with_capacity(rec.robots() + 1);
    row_start.push(0);
    for row in rec.rows() {
        for r in row {
            // Every landmark is in range (`Recognitions` checks it); were one not, its place
            // would be past every list, and the rows would stay aligned.
            places.push(seen.get_mut(r.landmark.index()).map_or(u32::MAX, |c| {
                *c += 1;
                *c - 1
            }));
        }
        row_start.push(places.len());
    }
    (places, row_start)
}

/// Whether [`PairSums::new`] computes this input's sums (every value on the 1/10000 grid, and
/// within the bound of the module docs).
pub fn is_exact(input: &ScoreInput<'_>) -> bool {
    distinctiveness_units(input.distinctiveness())
        .and_then(|d| packing_shift(input.recognitions(), &d))
        .is_some()
}

/// The bits of the count in the packing, when every pair's `S_int << shift | count` fits a
/// `u64` (the bound of the module docs, with the actual values); `None` otherwise.
fn packing_shift(rec: &Recognitions, d: &[u16]) -> Option<u32> {
    let longest = rec.rows().iter().map(Vec::len).max().unwrap_or(0);
    let shift = usize::BITS - longest.leading_zeros();
    if shift >= 64 {
        return None;
    }
    // max_j q_jk per landmark (2 bytes each, so the table stays in cache), then T_i per robot.
    // A term is below 2^48; the sum saturates, and a saturated sum is past the limit (at most
    // 2^63), so no overflow can pass the check.
    let mut qmax = vec![0u16; rec.landmarks()];
    for r in rec.rows().iter().flatten() {
        if let Some(x) = qmax.get_mut(r.landmark.index()) {
            *x = (*x).max(r.quality.0);
        }
    }
    let limit = u64::MAX >> shift;
    let fits = rec.rows().par_iter().all(|row| {
        let bound = row.iter().fold(0u64, |sum, r| {
            let k = r.landmark.index();
            let term = u64::from(d.get(k).copied().unwrap_or(0))
                * u64::from(r.quality.0)
                * u64::from(qmax.get(k).copied().unwrap_or(0));
            sum.saturating_add(term)
        });
        bound <= limit
    });
    fits.then_some(shift)
}

/// The pair matrices (and N) from exact sums; `None` when the input is not exact in integers.
/// `dense` picks the dense kernel.
pub(super) fn score(input: &ScoreInput<'_>, outputs: Outputs, dense: bool) -> Option<Scores> {
    let sums = if dense {
        PairSums::new_dense(input)?
    } else {
        PairSums::new(input)?
    };
    let n = sums.n;
    let shift = sums.shift;
    let mask = (1u64 << shift) - 1;
    let w = input.stake_weight();
    let alpha: &Alpha = input.alpha();
    type Row = (f64, Option<Vec<f64>>, Option<Vec<u32>>);
    let rows: Vec<Row> = (0..n)
        .into_par_iter()
        .map(|i| {
            let wi = w.get(i).copied().unwrap_or(0.0);
            let packed = sums.row(i);
            // S_int < 2^(64 - shift); exact as a float below 2^53, correctly rounded above.
            let s: Vec<f64> = packed
                .iter()
                .map(|&p| (p >> shift) as f64 / SUM_SCALE)
                .collect();
            let total = super::fast::alpha_row_sum(alpha, i, &s);
            let common = outputs
                .common_landmarks
                .then(|| packed.iter().map(|&p| (p & mask) as u32).collect());
            let consensus = outputs
                .consensus
                .then(|| s.iter().map(|v| wi * v).collect());
            (wi * total, consensus, common)
        })
        .collect();
    Some(super::fast::assemble(w, rows, outputs))
}

pub mod dense {
    //! The dense exact kernel: `S_int = (Q D) Q^T` with every entry an integer held in an
    //! `f64`. A product `(d_k q_ik) q_jk <= 10^12 < 2^53` is exact, and so is any sum of up to
    //! [`K_BLOCK`] of them (`512 * 10^12 < 2^53`) in any order: each k-block is summed in
    //! floating point (a register tile of [`ROWS`] x [`COLS`] pairs, [`navchain_simd::outer_sums`])
    //! and then added into a `u64` as an exact integer. So the kernel is free to tile, to use
    //! fused multiply-adds and to split the work across threads, and it still gives the sparse
    //! kernel's sums bit for bit, on either of navchain-simd's paths (AVX2 + FMA where the CPU
    //! has them, found at run time; the baseline's SSE2 otherwise).
    //!
    //! `Q D` is packed in groups of [`ROWS`] rows and `Q` in groups of [`COLS`] rows, both
    //! landmark-major (`[k][row of the group]`), so the tile is an outer product per landmark:
    //! two 4-lane loads of `Q D`, one broadcast per row of `Q`, 8 fused multiply-adds for 32
    //! multiply-adds. (Row-major tiles made the vectorizer pack lanes across the tile's
    //! columns, with a shuffle per multiply.)

    use navchain_simd::{COLS, Path, ROWS};
    use rayon::prelude::*;

    use crate::recognition::Recognitions;

    /// Landmarks per k-block: the exact-sum bound above; a group's panel of `Q D` is then
    /// 32 KiB and one of `Q` 16 KiB, and the panels of one k-block (8 MiB at 1000 robots) stay
    /// in this machine's L3.
    pub const K_BLOCK: usize = 512;
    /// Rows per parallel task: the task's panels of `Q D` (128 KiB) stay in L2 while every
    /// panel of `Q` streams past them once.
    const I_BLOCK: usize = 32;
    const _: () = assert!(I_BLOCK.is_multiple_of(ROWS) && I_BLOCK.is_multiple_of(COLS));

    /// The strict upper triangle of `S_int` (row-major n x n, zero elsewhere), unpacked, by
    /// the tiles of `path`. One k-block at a time: its panels are packed (in parallel over
    /// groups), then every task adds the block's tiles into its rows of the result.
    pub fn upper_sums(rec: &Recognitions, d: &[u16], path: Path) -> Vec<u64> {
        let n = rec.robots();
        let mut out = vec![0u64; n * n];
        if n == 0 {
            return out;
        }
        let mut qd = Panels::<ROWS>::new(n);
        let mut q = Panels::<COLS>::new(n);
        for k0 in (0..rec.landmarks()).step_by(K_BLOCK) {
            qd.pack(rec, k0, |k, q| {
                f64::from(u32::from(d.get(k).copied().unwrap_or(0)) * u32::from(q))
            });
            q.pack(rec, k0, |_, q| f64::from(q));
            out.par_chunks_mut(I_BLOCK * n)
                .enumerate()
                .for_each(|(b, block)| {
                    add_tiles(path, (&qd.panels, &q.panels), n, b * I_BLOCK, block)
                });
        }
        out
    }

    /// One matrix's panels for the current k-block: group g holds rows `W g..W g + W` (zero
    /// past n), [`K_BLOCK`] entries of `[f64; W]`, one per landmark.
    struct Panels<const W: usize> {
        panels: Vec<[f64; W]>,
        /// Per row, where its entries of the next k-block begin. Rows are sorted by landmark
        /// and the k-blocks come in order, so each row is read once, front to back, over all
        /// the k-blocks (a binary search per block and row, tried first, cost 7 % in cache
        /// misses).
        next: Vec<usize>,
    }

    impl<const W: usize> Panels<W> {
        fn new(n: usize) -> Panels<W> {
            Panels {
                panels: vec![[0.0; W]; n.div_ceil(W) * K_BLOCK],
                next: vec![0; n.div_ceil(W) * W],
            }
        }

        /// Packs the k-block from k0 (the one after the last packed); `value(k, q)` is the
        /// entry of a recognition of landmark k with quality q (in units).
        fn pack(
            &mut self,
            rec: &Recognitions,
            k0: usize,
            value: impl Fn(usize, u16) -> f64 + Sync,
        ) {
            self.panels
                .par_chunks_mut(K_BLOCK)
                .zip(self.next.par_chunks_mut(W))
                .enumerate()
                .for_each(|(g, (panel, next))| {
                    panel.fill([0.0; W]);
                    for (r, next) in next.iter_mut().enumerate() {
                        let row = rec.row(g * W + r);
                        for e in row.get(*next..).unwrap_or(&[]) {
                            let k = e.landmark.index();
                            match panel.get_mut(k.wrapping_sub(k0)) {
                                Some(x) => x[r] = value(k, e.quality.0),
                                None => break,
                            }
                            *next += 1;
                        }
                    }
                });
        }
    }

    /// One task's share of a k-block: the tiles of rows `i0..i0 + I_BLOCK` against every
    /// group of `Q` from row i0 on, added into `block` (those rows of the result). Pairs on or
    /// below the diagonal are computed with their tile and dropped.
    fn add_tiles(
        path: Path,
        (qd, q): (&[[f64; ROWS]], &[[f64; COLS]]),
        n: usize,
        i0: usize,
        block: &mut [u64],
    ) {
        let i1 = (i0 + I_BLOCK).min(n);
        for gj in i0 / COLS..n.div_ceil(COLS) {
            let bj = panel(q, gj);
            // Groups of Q D up to the last one with a row above the Q group's last.
            let last = (gj * COLS + COLS - 1).min(i1 - 1);
            for gi in i0 / ROWS..=last / ROWS {
                let sums = navchain_simd::outer_sums(path, panel(qd, gi), bj);
                for (c, sums_c) in sums.iter().enumerate() {
                    let j = gj * COLS + c;
                    for (r, &v) in sums_c.iter().enumerate() {
                        let i = gi * ROWS + r;
                        // An exact integer below 2^53, so the cast through i64 (one instruction;
                        // u64 takes several) is exact, and the bound keeps the sum from
                        // wrapping (module docs).
                        if i < i1
                            && j > i
                            && j < n
                            && let Some(x) = block.get_mut((i - i0) * n + j)
                        {
                            *x = x.wrapping_add(v as i64 as u64);
                        }
                    }
                }
            }
        }
    }

    /// Group g's panel.
    fn panel<const W: usize>(panels: &[[f64; W]], g: usize) -> &[[f64; W]] {
        panels.get(g * K_BLOCK..(g + 1) * K_BLOCK).unwrap_or(&[])
    }

    /// Packs `S_int << shift | count` in place over the strict upper triangle, the counts from
    /// popcounts of row bitsets (the AND of two rows), on `path`.
    pub fn add_counts(rec: &Recognitions, packed: &mut [u64], shift: u32, path: Path) {
        let n = rec.robots();
        let words = rec.landmarks().div_ceil(64);
        let mut bits = vec![0u64; n * words];
        for (i, row) in rec.rows().iter().enumerate() {
            for r in row {
                let k = r.landmark.index();
                if let Some(w) = bits.get_mut(i * words + k / 64) {
                    *w |= 1 << (k % 64);
                }
            }
        }
        if n == 0 {
            return;
        }
        packed.par_chunks_mut(n).enumerate().for_each(|(i, out)| {
            let bi = bits.get(i * words..(i + 1) * words).unwrap_or(&[]);
            for (j, x) in out.iter_mut().enumerate().skip(i + 1) {
                let bj = bits.get(j * words..(j + 1) * words).unwrap_or(&[]);
                *x = (*x << shift) | navchain_simd::and_count(path, bi, bj);
            }
        });
    }
}
