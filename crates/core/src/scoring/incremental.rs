//! Navigability kept up to date while robots change what they recognize.
//!
//! The scorer holds, for every robot, `U_i = sum_{j != i} sum_k alpha_ij d_k q_ik q_jk`, so
//! `N_i = W_i U_i` (eqs. 2 and 3). When robot c changes its recognition of landmark k, only
//! the terms with c and k change: the scorer subtracts the old ones and adds the new ones, for
//! every robot j that sees k, using an inverted index landmark -> robots. An update therefore
//! costs O(sum over changed entries of the robots that see that landmark), independent of the
//! rest of the team; unchanged entries of a changed row cost nothing. Viewers that have no
//! alpha with the changed robot in either direction are skipped after two loads (the changed
//! robot's alpha row and column are unpacked into dense scratch arrays once per row change).
//! With a sparse alpha (the ledger's), a row that changes in many entries (a robot that
//! teleports) is instead gathered against the rows of its partners, whichever reads fewer
//! entries.
//!
//! Exactness: each term is rounded once to a fixed-point integer (scale 2^-62, see
//! [`FIXED_SCALE`]) and the sums are `i128`. Integer sums are exact and order-free, so adding
//! and later removing a term leaves no drift, and after any sequence of updates `U` is
//! bit-identical to a scorer built fresh from the final recognitions. Against the
//! floating-point [`super::fast`] path it differs by at most 2^-62 per term (relative error
//! ~1e-18 for qualities near 1; terms below 2^-62 ~ 2e-19 vanish).

use rayon::prelude::*;

use super::{Alpha, ScoreInput, stake_weight};
use crate::error::{CoreError, Result};
use crate::fixed::Quality;
use crate::ids::{LandmarkId, RobotId};
use crate::recognition::{Recognition, Recognitions, normalize_row};

/// The inverted index landmark -> (robot, quality), each list sorted by robot.
fn by_landmark(rec: &Recognitions) -> Vec<Vec<(RobotId, Quality)>> {
    let mut index: Vec<Vec<(RobotId, Quality)>> = vec![Vec::new(); rec.landmarks()];
    for (i, row) in rec.rows().iter().enumerate() {
        for r in row {
            if let Some(list) = index.get_mut(r.landmark.index()) {
                list.push((RobotId(i as u32), r.quality));
            }
        }
    }
    index
}

/// Fixed-point scale of one term: `term_fixed = floor(term * 2^62)`. Terms are in [0, 1], so a
/// term fits an i64 and n m terms fit the i128 sums with a margin of 2^60.
pub const FIXED_SCALE: f64 = 4_611_686_018_427_387_904.0;

/// Keeps `N` current under row changes; see the module docs.
#[derive(Clone, Debug)]
pub struct IncrementalScorer {
    stake_weight: Vec<f64>,
    distinctiveness: Vec<f64>,
    alpha: Alpha,
    rows: Vec<Vec<Recognition>>,
    /// For each landmark, the robots that see it with their quality, sorted by robot. The
    /// quality stays fixed point (8 bytes an entry, half the float pair's): the scan of a list
    /// is the inner loop of an update, and most of its entries are skipped.
    index: Vec<Vec<(RobotId, Quality)>>,
    /// `U_i` in units of 2^-62.
    sums: Vec<i128>,
    navigability: Vec<f64>,
    /// Robots whose sum changed in the current update (cleared at its end); a flag per robot
    /// instead of a list to sort keeps the bookkeeping O(1) per touched entry.
    dirty: Vec<bool>,
    /// For a sparse alpha, its transpose: row j lists `(i, alpha_ij)`, so the robots that rely
    /// on a changed robot are found without a search. Empty for the other alpha shapes.
    alpha_in: Vec<Vec<(RobotId, f64)>>,
    /// Work space of one row change, all zero between changes: `alpha_cj` and `alpha_jc` by j
    /// for the changed robot c (so a viewer costs two loads instead of two binary searches),
    /// and its old and new qualities by landmark (for the gather path).
    scratch: Scratch,
}

/// One listed entry of a sparse alpha row (or of its transpose).
type AlphaEntry = (RobotId, f64);

#[derive(Clone, Debug, Default)]
struct Scratch {
    alpha_out: Vec<f64>,
    alpha_in: Vec<f64>,
    /// Bit j set when `alpha_cj` or `alpha_jc` is non-zero: one load from a bitset that stays
    /// in L1 (n / 8 bytes) tells a viewer to skip, instead of two loads from the float arrays.
    partner: Vec<u64>,
    q_old: Vec<f64>,
    q_new: Vec<f64>,
}

/// One term `alpha_ij d_k q_ik q_jk` in fixed point. The same (i, j, k, q) always gives the
/// same integer, which is what makes removal exact.
fn term(alpha_ij: f64, d_k: f64, q_ik: f64, q_jk: f64) -> i128 {
    i128::from((alpha_ij * (d_k * (q_ik * q_jk)) * FIXED_SCALE) as i64)
}

fn to_float(sum: i128) -> f64 {
    sum as f64 / FIXED_SCALE
}

impl IncrementalScorer {
    /// Builds the sums from scratch: O(sum_k (robots seeing k)^2).
    pub fn new(input: &ScoreInput<'_>) -> Self {
        let n = input.robots();
        let mut scorer = IncrementalScorer {
            stake_weight: input.stake_weight().to_vec(),
            distinctiveness: input.distinctiveness().to_vec(),
            alpha: input.alpha().clone(),
            rows: input.recognitions().rows().to_vec(),
            index: by_landmark(input.recognitions()),
            sums: vec![0; n],
            navigability: vec![0.0; n],
            dirty: vec![false; n],
            alpha_in: Vec::new(),
            scratch: Scratch {
                alpha_out: vec![0.0; n],
                alpha_in: vec![0.0; n],
                partner: vec![0; n.div_ceil(64)],
                q_old: vec![0.0; input.landmarks()],
                q_new: vec![0.0; input.landmarks()],
            },
        };
        if let Alpha::Sparse(rows) = &scorer.alpha {
            let mut t: Vec<Vec<(RobotId, f64)>> = vec![Vec::new(); n];
            for (i, row) in rows.iter().enumerate() {
                for &(j, a) in row {
                    if let Some(list) = t.get_mut(j.index()) {
                        list.push((RobotId(i as u32), a));
                    }
                }
            }
            scorer.alpha_in = t;
        }
        // Each robot's sum is independent; integer sums make the thread split irrelevant.
        let sums: Vec<i128> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut sum = 0;
                for (l, qi) in scorer
                    .rows
                    .get(i)
                    .map_or(&[][..], Vec::as_slice)
                    .iter()
                    .map(Recognition::pair)
                {
                    let k = l.index();
                    let d = scorer.distinctiveness.get(k).copied().unwrap_or(0.0);
                    for &(j, qj) in scorer.index.get(k).map_or(&[][..], Vec::as_slice) {
                        if j.index() != i {
                            sum += term(scorer.alpha.get(i, j.index()), d, qi, qj.to_f64());
                        }
                    }
                }
                sum
            })
            .collect();
        scorer.sums = sums;
        scorer.refresh_all();
        scorer
    }

    /// Eq. (3), `N(r_i)`, for the current recognitions and stakes.
    pub fn navigability(&self) -> &[f64] {
        &self.navigability
    }

    /// Eq. (1) for the current stakes.
    pub fn stake_weight(&self) -> &[f64] {
        &self.stake_weight
    }

    /// Robot i's current row.
    pub fn row(&self, robot: usize) -> &[Recognition] {
        self.rows.get(robot).map_or(&[], Vec::as_slice)
    }

    /// Eq. (2) for one pair at the current rows, `C(r_i, r_j) = W_i sum_k d_k q_ik q_jk`, by
    /// merging the two sorted rows: O(|row i| + |row j|), so pair scores are available
    /// without keeping an n x n matrix up to date. 0 on the diagonal.
    pub fn consensus(&self, i: usize, j: usize) -> f64 {
        if i == j {
            return 0.0;
        }
        let (a, b) = (self.row(i), self.row(j));
        let (mut x, mut y, mut sum) = (0, 0, 0.0);
        while let (Some((la, qa)), Some((lb, qb))) = (
            a.get(x).map(Recognition::pair),
            b.get(y).map(Recognition::pair),
        ) {
            match la.cmp(&lb) {
                std::cmp::Ordering::Less => x += 1,
                std::cmp::Ordering::Greater => y += 1,
                std::cmp::Ordering::Equal => {
                    sum += self.distinctiveness.get(la.index()).copied().unwrap_or(0.0) * qa * qb;
                    x += 1;
                    y += 1;
                }
            }
        }
        self.stake_weight.get(i).copied().unwrap_or(0.0) * sum
    }

    /// New stakes: W changes for everyone, so N is rescaled in O(n).
    pub fn set_stakes(&mut self, stakes: &[f64]) -> Result<()> {
        if stakes.len() != self.rows.len() {
            return Err(CoreError::LengthMismatch {
                field: "stakes".to_string(),
                len: stakes.len(),
                expected: self.rows.len(),
            });
        }
        self.stake_weight = stake_weight(stakes)?;
        self.refresh_all();
        Ok(())
    }

    /// Replaces the rows of the listed robots (validated first: on an error nothing changes)
    /// and updates N. A robot listed twice gets its last row.
    pub fn update(&mut self, changed: &[(RobotId, Vec<Recognition>)]) -> Result<()> {
        let robots = self.rows.len();
        let landmarks = self.index.len();
        let mut rows = Vec::with_capacity(changed.len());
        for (robot, row) in changed {
            if robot.index() >= robots {
                return Err(CoreError::RobotOutOfRange {
                    robot: robot.index(),
                    robots,
                });
            }
            rows.push((
                *robot,
                normalize_row(robot.index(), landmarks, row.clone())?,
            ));
        }
        let mut touched = Vec::new();
        for (robot, row) in rows {
            self.replace_row(robot, row, &mut touched);
        }
        for i in touched {
            self.refresh(i);
            if let Some(flag) = self.dirty.get_mut(i) {
                *flag = false;
            }
        }
        Ok(())
    }

    /// Applies one validated, sorted row: walks old and new rows together by landmark and
    /// moves only the entries whose quality changed, by the cheaper of two exact ways:
    /// - per changed entry, every robot that sees that landmark ([`Self::change_entry`]);
    ///   cost: the viewers of the changed landmarks;
    /// - per partner, robot c's old and new rows against the partner's row
    ///   ([`Self::gather_row`]); cost: the rows of the robots c relies on and that rely on c.
    ///
    /// Both add the same fixed-point terms, so which one runs changes nothing in the result.
    fn replace_row(&mut self, robot: RobotId, new: Vec<Recognition>, touched: &mut Vec<usize>) {
        let c = robot.index();
        // Taken, not cloned: the slot gets `new` at the end, and nothing below reads row c
        // through `self.rows` (the gather path reads the partners' rows, never c's).
        let old = self.rows.get_mut(c).map(std::mem::take).unwrap_or_default();
        self.mark(c, touched);
        let mut changes: Vec<(LandmarkId, f64, f64)> = Vec::new();
        let (mut a, mut b) = (0, 0);
        loop {
            let (o, n) = (
                old.get(a).map(Recognition::pair),
                new.get(b).map(Recognition::pair),
            );
            let (k, q_old, q_new) = match (o, n) {
                (None, None) => break,
                (Some((lo, qo)), Some((ln, qn))) if lo == ln => {
                    a += 1;
                    b += 1;
                    (lo, qo, qn)
                }
                (Some((lo, qo)), Some((ln, _))) if lo < ln => {
                    a += 1;
                    (lo, qo, 0.0)
                }
                (Some((lo, qo)), None) => {
                    a += 1;
                    (lo, qo, 0.0)
                }
                (_, Some((ln, qn))) => {
                    b += 1;
                    (ln, 0.0, qn)
                }
            };
            if q_old.to_bits() != q_new.to_bits() {
                changes.push((k, q_old, q_new));
            }
        }
        if changes.is_empty() {
            if let Some(slot) = self.rows.get_mut(c) {
                *slot = new;
            }
            return;
        }
        let by_viewers: usize = changes
            .iter()
            .map(|(k, _, _)| self.index.get(k.index()).map_or(0, Vec::len))
            .sum();
        let gather = self.partner_cost_below(c, by_viewers);
        if gather {
            self.gather_row(c, &old, &new, touched);
        } else {
            self.load_alpha(c, true);
        }
        for &(k, q_old, q_new) in &changes {
            if !gather {
                self.change_entry(robot, k, q_old, q_new, touched);
            }
            // q_new came from a Quality, so the rounding back is exact.
            self.move_viewer(robot, k, Quality::from_f64(q_new).unwrap_or(Quality::ZERO));
        }
        if !gather {
            self.load_alpha(c, false);
        }
        if let Some(slot) = self.rows.get_mut(c) {
            *slot = new;
        }
    }

    fn mark(&mut self, i: usize, touched: &mut Vec<usize>) {
        if let Some(flag) = self.dirty.get_mut(i)
            && !*flag
        {
            *flag = true;
            touched.push(i);
        }
    }

    /// The robots robot c relies on (`alpha_cj > 0`) and that rely on it (`alpha_jc > 0`),
    /// each j != c once per list. Only a sparse alpha has short lists; for the other shapes
    /// the viewer path is always at least as cheap, so there is no list.
    fn partners(&self, c: usize) -> Option<(&[AlphaEntry], &[AlphaEntry])> {
        match &self.alpha {
            Alpha::Sparse(rows) => Some((
                rows.get(c).map_or(&[][..], Vec::as_slice),
                self.alpha_in.get(c).map_or(&[][..], Vec::as_slice),
            )),
            _ => None,
        }
    }

    /// Whether the gather path for robot c reads fewer than `limit` entries. Stops adding
    /// partners' row lengths as soon as the sum reaches `limit`: for a small move that is after
    /// a few partners, and each partner looked at is a likely cache miss.
    fn partner_cost_below(&self, c: usize, limit: usize) -> bool {
        let Some((out, inn)) = self.partners(c) else {
            return false;
        };
        let mut cost = 0usize;
        for (j, _) in out.iter().chain(inn) {
            cost += self.rows.get(j.index()).map_or(0, Vec::len);
            if cost >= limit {
                return false;
            }
        }
        true
    }

    /// Writes (`load`) or clears alpha row and column of robot c into the scratch arrays.
    fn load_alpha(&mut self, c: usize, load: bool) {
        let n = self.rows.len();
        let Scratch {
            alpha_out,
            alpha_in,
            partner,
            ..
        } = &mut self.scratch;
        let mut flag = |j: usize| {
            if let Some(word) = partner.get_mut(j / 64) {
                if load && j != c {
                    *word |= 1 << (j % 64);
                } else {
                    *word &= !(1 << (j % 64));
                }
            }
        };
        match &self.alpha {
            Alpha::OffDiagonalOnes => {}
            Alpha::Dense(rows) => {
                let row_c = rows.get(c).map_or(&[][..], Vec::as_slice);
                for j in 0..n {
                    let (a_cj, a_jc) = if load && j != c {
                        (
                            row_c.get(j).copied().unwrap_or(0.0),
                            rows.get(j).and_then(|r| r.get(c)).copied().unwrap_or(0.0),
                        )
                    } else {
                        (0.0, 0.0)
                    };
                    if let (Some(x), Some(y)) = (alpha_out.get_mut(j), alpha_in.get_mut(j)) {
                        *x = a_cj;
                        *y = a_jc;
                    }
                    if a_cj != 0.0 || a_jc != 0.0 || !load {
                        flag(j);
                    }
                }
            }
            Alpha::Sparse(rows) => {
                for &(j, a) in rows.get(c).map_or(&[][..], Vec::as_slice) {
                    if let Some(x) = alpha_out.get_mut(j.index()) {
                        *x = if load && j.index() != c { a } else { 0.0 };
                    }
                    flag(j.index());
                }
                for &(j, a) in self.alpha_in.get(c).map_or(&[][..], Vec::as_slice) {
                    if let Some(x) = alpha_in.get_mut(j.index()) {
                        *x = if load && j.index() != c { a } else { 0.0 };
                    }
                    flag(j.index());
                }
            }
        }
    }

    /// Robot c's quality for landmark k goes from `q_old` to `q_new` (0 = not seen): the
    /// terms of c with every other viewer of k, both directions. Robots c has no alpha with
    /// either way get exactly 0 and are skipped.
    fn change_entry(
        &mut self,
        robot: RobotId,
        landmark: LandmarkId,
        q_old: f64,
        q_new: f64,
        touched: &mut Vec<usize>,
    ) {
        let c = robot.index();
        let k = landmark.index();
        let d = self.distinctiveness.get(k).copied().unwrap_or(0.0);
        let Some(viewers) = self.index.get(k) else {
            return;
        };
        let mut delta_c: i128 = 0;
        let ones = matches!(self.alpha, Alpha::OffDiagonalOnes);
        for &(j, qj) in viewers {
            let jx = j.index();
            let partner = self
                .scratch
                .partner
                .get(jx / 64)
                .is_some_and(|w| w & (1 << (jx % 64)) != 0);
            if jx == c || !(ones || partner) {
                continue;
            }
            let qj = qj.to_f64();
            let (a_cj, a_jc) = match self.alpha {
                Alpha::OffDiagonalOnes => (1.0, 1.0),
                _ => (
                    self.scratch.alpha_out.get(jx).copied().unwrap_or(0.0),
                    self.scratch.alpha_in.get(jx).copied().unwrap_or(0.0),
                ),
            };
            if a_cj == 0.0 && a_jc == 0.0 {
                continue;
            }
            let mut delta_j: i128 = 0;
            if q_old > 0.0 {
                delta_c -= term(a_cj, d, q_old, qj);
                delta_j -= term(a_jc, d, qj, q_old);
            }
            if q_new > 0.0 {
                delta_c += term(a_cj, d, q_new, qj);
                delta_j += term(a_jc, d, qj, q_new);
            }
            if let Some(s) = self.sums.get_mut(jx) {
                *s += delta_j;
            }
            if let Some(flag) = self.dirty.get_mut(jx)
                && !*flag
            {
                *flag = true;
                touched.push(jx);
            }
        }
        if let Some(s) = self.sums.get_mut(c) {
            *s += delta_c;
        }
    }

    /// Keeps the inverted index in step: robot c now sees landmark k with `q_new` (0 = not).
    fn move_viewer(&mut self, robot: RobotId, landmark: LandmarkId, q_new: Quality) {
        let Some(viewers) = self.index.get_mut(landmark.index()) else {
            return;
        };
        match viewers.binary_search_by_key(&robot, |(r, _)| *r) {
            Ok(pos) if q_new.0 > 0 => {
                if let Some(e) = viewers.get_mut(pos) {
                    e.1 = q_new;
                }
            }
            Ok(pos) => {
                viewers.remove(pos);
            }
            Err(pos) if q_new.0 > 0 => viewers.insert(pos, (robot, q_new)),
            Err(_) => {}
        }
    }

    /// The gather path for robot c: against the row of each robot j it relies on, the change
    /// of `sum_k term(alpha_cj, d_k, q_ck, q_jk)`, and for each robot j relying on it, of
    /// `sum_k term(alpha_jc, d_k, q_jk, q_ck)`, reading c's old and new qualities from dense
    /// scratch arrays by landmark. The same terms the viewer path adds, so the same integers.
    fn gather_row(
        &mut self,
        c: usize,
        old: &[Recognition],
        new: &[Recognition],
        touched: &mut Vec<usize>,
    ) {
        for (l, q) in old.iter().map(Recognition::pair) {
            if let Some(x) = self.scratch.q_old.get_mut(l.index()) {
                *x = q;
            }
        }
        for (l, q) in new.iter().map(Recognition::pair) {
            if let Some(x) = self.scratch.q_new.get_mut(l.index()) {
                *x = q;
            }
        }
        let mut deltas: Vec<(usize, i128)> = Vec::new();
        let mut delta_c: i128 = 0;
        if let Some((out, inn)) = self.partners(c) {
            let d = &self.distinctiveness;
            let (q_old, q_new) = (&self.scratch.q_old, &self.scratch.q_new);
            // `outgoing` picks the argument order of each term as the viewer path has it.
            let change = |j: usize, a: f64, outgoing: bool| -> i128 {
                let mut delta = 0;
                for (l, qj) in self
                    .rows
                    .get(j)
                    .map_or(&[][..], Vec::as_slice)
                    .iter()
                    .map(Recognition::pair)
                {
                    let k = l.index();
                    let (qo, qn) = (
                        q_old.get(k).copied().unwrap_or(0.0),
                        q_new.get(k).copied().unwrap_or(0.0),
                    );
                    if qo.to_bits() == qn.to_bits() {
                        continue;
                    }
                    let dk = d.get(k).copied().unwrap_or(0.0);
                    let t = |q: f64| {
                        if q > 0.0 {
                            if outgoing {
                                term(a, dk, q, qj)
                            } else {
                                term(a, dk, qj, q)
                            }
                        } else {
                            0
                        }
                    };
                    delta += t(qn) - t(qo);
                }
                delta
            };
            for &(j, a) in out {
                if j.index() != c {
                    delta_c += change(j.index(), a, true);
                }
            }
            for &(j, a) in inn {
                if j.index() != c {
                    deltas.push((j.index(), change(j.index(), a, false)));
                }
            }
        }
        if let Some(s) = self.sums.get_mut(c) {
            *s += delta_c;
        }
        for (j, delta) in deltas {
            if let Some(s) = self.sums.get_mut(j) {
                *s += delta;
            }
            self.mark(j, touched);
        }
        for l in old.iter().chain(new).map(|r| r.landmark) {
            if let (Some(x), Some(y)) = (
                self.scratch.q_old.get_mut(l.index()),
                self.scratch.q_new.get_mut(l.index()),
            ) {
                *x = 0.0;
                *y = 0.0;
            }
        }
    }

    fn refresh(&mut self, i: usize) {
        let w = self.stake_weight.get(i).copied().unwrap_or(0.0);
        let u = self.sums.get(i).copied().unwrap_or(0);
        if let Some(n) = self.navigability.get_mut(i) {
            *n = w * to_float(u);
        }
    }

    fn refresh_all(&mut self) {
        for i in 0..self.navigability.len() {
            self.refresh(i);
        }
    }
}
