//! Which robot recognizes which landmark, and how well.
//!
//! [`Recognition`] is one robot's recognition of one landmark, the one type every crate uses
//! (the ledger's `Observe`, the simulator's perception, the planners, the robot API).
//! [`Recognitions`] is the sparse matrix `Q` of DESIGN.md section 1: for each robot, the sorted
//! list of recognitions with quality in (0, 1]. A quality of 0 means "not recognized" and is
//! never stored, so `row(i)` lists exactly the landmarks robot i recognizes.
//!
//! Qualities are fixed point ([`Quality`], 1/10000 units): what the ledger signs is exactly what
//! every node scores, and a float quality from a world file is rounded to 1/10000 on entry.

use rayon::prelude::*;

use crate::error::{CoreError, Result};
use crate::fixed::Quality;
use crate::geometry::{Point, Wall, distance, line_of_sight};
use crate::ids::{LandmarkId, RobotId};

/// One robot's recognition of one landmark: the landmark and the match quality `q_ik` in
/// (0, 1] (fixed point).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Recognition {
    pub landmark: LandmarkId,
    pub quality: Quality,
}

impl Recognition {
    pub fn new(landmark: LandmarkId, quality: Quality) -> Recognition {
        Recognition { landmark, quality }
    }

    /// A recognition from a float quality, rounded to 1/10000; `None` when the quality is NaN
    /// or outside [0, 1].
    pub fn from_f64(landmark: LandmarkId, quality: f64) -> Option<Recognition> {
        Quality::from_f64(quality).map(|quality| Recognition { landmark, quality })
    }

    /// `q_ik` as a float, for the scoring equations.
    pub fn q(&self) -> f64 {
        self.quality.to_f64()
    }

    /// `(landmark, q_ik as a float)`, the form the scoring loops read.
    pub fn pair(&self) -> (LandmarkId, f64) {
        (self.landmark, self.q())
    }
}

/// The recognition matrix `Q`: n robots by m landmarks, stored as sorted rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Recognitions {
    landmarks: usize,
    rows: Vec<Vec<Recognition>>,
    nnz: usize,
}

/// Most cells per grid axis in [`Recognitions::by_range`]; bounds the grid's memory.
pub const GRID_AXIS_CELLS_MAX: usize = 1024;

impl Recognitions {
    /// Builds and validates `Q` from one row per robot (`rows.len()` must be `robots`).
    ///
    /// Each quality must be finite and in [0, 1], each landmark index < `landmarks`, and a row
    /// may list a landmark only once. Rows need not be sorted; entries of quality 0 are dropped.
    pub fn new(robots: usize, landmarks: usize, rows: Vec<Vec<Recognition>>) -> Result<Self> {
        if rows.len() != robots {
            return Err(CoreError::LengthMismatch {
                field: "recognitions".to_string(),
                len: rows.len(),
                expected: robots,
            });
        }
        let rows = rows
            .into_iter()
            .enumerate()
            .map(|(robot, row)| normalize_row(robot, landmarks, row))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self::from_sorted_rows(landmarks, rows))
    }

    /// No robot recognizes anything.
    pub fn empty(robots: usize, landmarks: usize) -> Self {
        Self::from_sorted_rows(landmarks, vec![Vec::new(); robots])
    }

    /// Rows already validated and sorted.
    fn from_sorted_rows(landmarks: usize, rows: Vec<Vec<Recognition>>) -> Self {
        let nnz = rows.iter().map(Vec::len).sum();
        Recognitions {
            landmarks,
            rows,
            nnz,
        }
    }

    /// Recognition by distance: robot i recognizes landmark k with quality 1 when
    /// `distance(robot, landmark) <= range` and no wall crosses the sight line.
    ///
    /// Landmarks go into a uniform grid of cells about `range` wide, so each robot only looks at
    /// the cells its range disk touches; robots are processed in parallel (each row is computed
    /// by one thread, so the result does not depend on the thread count). A range that is not
    /// finite and >= 0, or a position that is not finite, recognizes nothing.
    pub fn by_range(robots: &[Point], landmarks: &[Point], walls: &[Wall], range: f64) -> Self {
        let ranges = vec![range; robots.len()];
        Self::by_ranges(robots, &ranges, landmarks, walls)
    }

    /// Like [`Recognitions::by_range`], with one range per robot (heterogeneous sensors).
    /// `ranges` shorter than `robots` gives the missing robots range 0.
    pub fn by_ranges(
        robots: &[Point],
        ranges: &[f64],
        landmarks: &[Point],
        walls: &[Wall],
    ) -> Self {
        let typical = ranges
            .iter()
            .copied()
            .filter(|r| r.is_finite() && *r > 0.0)
            .fold(0.0_f64, f64::max);
        let grid = Grid::new(landmarks, typical);
        let rows: Vec<Vec<Recognition>> = robots
            .par_iter()
            .enumerate()
            .map(|(i, &p)| {
                let range = ranges.get(i).copied().unwrap_or(0.0);
                grid.visible(p, range, landmarks, walls)
            })
            .collect();
        Self::from_sorted_rows(landmarks.len(), rows)
    }

    /// Number of robots (n).
    pub fn robots(&self) -> usize {
        self.rows.len()
    }

    /// Number of landmarks (m).
    pub fn landmarks(&self) -> usize {
        self.landmarks
    }

    /// Robot i's recognitions, sorted by landmark; empty for an index out of range.
    pub fn row(&self, robot: usize) -> &[Recognition] {
        self.rows.get(robot).map_or(&[], Vec::as_slice)
    }

    /// All rows, robot by robot.
    pub fn rows(&self) -> &[Vec<Recognition>] {
        &self.rows
    }

    /// Number of stored (non-zero) recognitions.
    pub fn nnz(&self) -> usize {
        self.nnz
    }

    /// Fraction of the n x m entries that are non-zero (0 for an empty matrix).
    pub fn density(&self) -> f64 {
        let cells = self.robots() as f64 * self.landmarks as f64;
        if cells == 0.0 {
            0.0
        } else {
            self.nnz as f64 / cells
        }
    }

    /// `q_ik`: robot i's quality for landmark k, 0 when not recognized.
    pub fn quality(&self, robot: usize, landmark: usize) -> f64 {
        let row = self.row(robot);
        match row.binary_search_by_key(&landmark, |r| r.landmark.index()) {
            Ok(pos) => row.get(pos).map_or(0.0, Recognition::q),
            Err(_) => 0.0,
        }
    }

    /// Replaces robot i's row, validated like [`Recognitions::new`].
    pub fn set_row(&mut self, robot: RobotId, row: Vec<Recognition>) -> Result<()> {
        let robots = self.robots();
        let i = robot.index();
        let row = normalize_row(i, self.landmarks, row)?;
        let slot = self
            .rows
            .get_mut(i)
            .ok_or(CoreError::RobotOutOfRange { robot: i, robots })?;
        self.nnz = self.nnz - slot.len() + row.len();
        *slot = row;
        Ok(())
    }

    /// The transpose: for each landmark, the robots that recognize it, sorted by robot.
    /// This is the inverted index of the sparse scoring path.
    pub fn by_landmark(&self) -> Vec<Vec<(RobotId, f64)>> {
        let mut counts = vec![0usize; self.landmarks];
        for row in &self.rows {
            for r in row {
                if let Some(c) = counts.get_mut(r.landmark.index()) {
                    *c += 1;
                }
            }
        }
        let mut index: Vec<Vec<(RobotId, f64)>> =
            counts.into_iter().map(Vec::with_capacity).collect();
        for (i, row) in self.rows.iter().enumerate() {
            for r in row {
                if let Some(list) = index.get_mut(r.landmark.index()) {
                    list.push((RobotId(i as u32), r.q()));
                }
            }
        }
        index
    }
}

/// Validates one row: qualities in [0, 1], indices in range, no repeats; drops zeros, sorts.
pub(crate) fn normalize_row(
    robot: usize,
    landmarks: usize,
    mut row: Vec<Recognition>,
) -> Result<Vec<Recognition>> {
    for r in &row {
        if r.landmark.index() >= landmarks {
            return Err(CoreError::LandmarkOutOfRange {
                robot,
                landmark: r.landmark.0,
                landmarks,
            });
        }
        if !r.quality.is_valid() {
            return Err(CoreError::InvalidQuality {
                robot,
                landmark: r.landmark.0,
                quality: r.q(),
            });
        }
    }
    row.sort_by_key(|r| r.landmark);
    if let Some(pair) = row
        .windows(2)
        .find(|w| matches!(w, [a, b] if a.landmark == b.landmark))
    {
        let landmark = pair.first().map_or(0, |r| r.landmark.0);
        return Err(CoreError::DuplicateLandmark { robot, landmark });
    }
    row.retain(|r| r.quality.0 > 0);
    Ok(row)
}

/// A uniform grid over the landmarks: cell `c` holds `order[start[c]..start[c + 1]]`.
struct Grid {
    min: Point,
    cell_w: f64,
    cell_h: f64,
    nx: usize,
    ny: usize,
    start: Vec<usize>,
    order: Vec<u32>,
}

impl Grid {
    fn new(landmarks: &[Point], range: f64) -> Self {
        let finite = landmarks
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite());
        let (mut min, mut max) = (
            Point::new(f64::INFINITY, f64::INFINITY),
            Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in finite {
            min = Point::new(min.x.min(p.x), min.y.min(p.y));
            max = Point::new(max.x.max(p.x), max.y.max(p.y));
        }
        if min.x > max.x || min.x.is_nan() {
            min = Point::new(0.0, 0.0);
            max = min;
        }
        // About one cell per range width, but never more than ~4 cells per landmark.
        let axis_max =
            ((4.0 * landmarks.len() as f64).sqrt().ceil() as usize).clamp(1, GRID_AXIS_CELLS_MAX);
        let cells = |extent: f64| -> usize {
            if range > 0.0 && extent > 0.0 {
                ((extent / range).ceil() as usize).clamp(1, axis_max)
            } else {
                1
            }
        };
        let (nx, ny) = (cells(max.x - min.x), cells(max.y - min.y));
        let cell_w = ((max.x - min.x) / nx as f64).max(f64::MIN_POSITIVE);
        let cell_h = ((max.y - min.y) / ny as f64).max(f64::MIN_POSITIVE);
        let mut grid = Grid {
            min,
            cell_w,
            cell_h,
            nx,
            ny,
            start: vec![0; nx * ny + 1],
            order: Vec::new(),
        };
        let cell_of: Vec<Option<usize>> = landmarks.iter().map(|&p| grid.cell(p)).collect();
        for c in cell_of.iter().flatten() {
            if let Some(s) = grid.start.get_mut(c + 1) {
                *s += 1;
            }
        }
        for c in 0..grid.nx * grid.ny {
            let prev = grid.start.get(c).copied().unwrap_or(0);
            if let Some(s) = grid.start.get_mut(c + 1) {
                *s += prev;
            }
        }
        let mut fill = grid.start.clone();
        grid.order = vec![0; grid.start.last().copied().unwrap_or(0)];
        for (k, c) in cell_of.iter().enumerate() {
            if let Some(c) = c
                && let Some(f) = fill.get_mut(*c)
            {
                if let Some(slot) = grid.order.get_mut(*f) {
                    *slot = k as u32;
                }
                *f += 1;
            }
        }
        grid
    }

    /// The cell of a finite point inside the grid's box (clamped to the border cells).
    fn cell(&self, p: Point) -> Option<usize> {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return None;
        }
        let cx = (((p.x - self.min.x) / self.cell_w) as usize).min(self.nx - 1);
        let cy = (((p.y - self.min.y) / self.cell_h) as usize).min(self.ny - 1);
        Some(cy * self.nx + cx)
    }

    /// Cell index range along one axis covering [lo, hi], or None when it misses the grid.
    fn axis_span(lo: f64, hi: f64, min: f64, cell: f64, n: usize) -> Option<(usize, usize)> {
        let a = (lo - min) / cell;
        let b = (hi - min) / cell;
        if b < 0.0 || a >= n as f64 || a.is_nan() || b.is_nan() {
            return None;
        }
        let first = if a <= 0.0 { 0 } else { a as usize };
        let last = if b >= (n - 1) as f64 {
            n - 1
        } else {
            b as usize
        };
        Some((first, last))
    }

    /// Landmarks robot at `p` recognizes with `range`, sorted by landmark, quality 1.
    fn visible(
        &self,
        p: Point,
        range: f64,
        landmarks: &[Point],
        walls: &[Wall],
    ) -> Vec<Recognition> {
        if !(range.is_finite() && range >= 0.0 && p.x.is_finite() && p.y.is_finite()) {
            return Vec::new();
        }
        // Borders are inclusive, with a little slack so rounding cannot drop a landmark that
        // lies exactly at distance `range`; the exact test below decides.
        let slack = range * 1e-9 + 1e-9;
        let (Some((x0, x1)), Some((y0, y1))) = (
            Self::axis_span(
                p.x - range - slack,
                p.x + range + slack,
                self.min.x,
                self.cell_w,
                self.nx,
            ),
            Self::axis_span(
                p.y - range - slack,
                p.y + range + slack,
                self.min.y,
                self.cell_h,
                self.ny,
            ),
        ) else {
            return Vec::new();
        };
        // Only walls whose box meets the range box can block a sight line.
        let near: Vec<Wall> = walls
            .iter()
            .filter(|w| {
                w.a.x.max(w.b.x) >= p.x - range
                    && w.a.x.min(w.b.x) <= p.x + range
                    && w.a.y.max(w.b.y) >= p.y - range
                    && w.a.y.min(w.b.y) <= p.y + range
            })
            .copied()
            .collect();
        let mut seen = Vec::new();
        for cy in y0..=y1 {
            let (Some(&lo), Some(&hi)) = (
                self.start.get(cy * self.nx + x0),
                self.start.get(cy * self.nx + x1 + 1),
            ) else {
                continue;
            };
            for &k in self.order.get(lo..hi).unwrap_or(&[]) {
                let Some(&l) = landmarks.get(k as usize) else {
                    continue;
                };
                if distance(p, l) <= range && line_of_sight(p, l, &near) {
                    seen.push(Recognition::new(LandmarkId(k), Quality::ONE));
                }
            }
        }
        seen.sort_unstable_by_key(|r| r.landmark);
        seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(landmark: u32, quality: f64) -> Recognition {
        Recognition::new(LandmarkId(landmark), Quality::from_f64(quality).unwrap())
    }

    // Validation rejects each kind of bad entry and normalizes good rows.
    #[test]
    fn new_validates_rows() {
        let l = rec;
        let ok =
            Recognitions::new(2, 3, vec![vec![l(2, 0.5), l(0, 1.0), l(1, 0.0)], vec![]]).unwrap();
        assert_eq!(ok.row(0), &[l(0, 1.0), l(2, 0.5)]);
        assert_eq!(ok.nnz(), 2);
        assert_eq!(ok.quality(0, 2), 0.5);
        assert_eq!(ok.quality(0, 1), 0.0);
        assert!(matches!(
            Recognitions::new(1, 3, vec![vec![l(3, 0.5)]]),
            Err(CoreError::LandmarkOutOfRange {
                robot: 0,
                landmark: 3,
                landmarks: 3
            })
        ));
        let too_good = Recognition::new(LandmarkId(1), Quality(10_001));
        assert!(matches!(
            Recognitions::new(1, 3, vec![vec![too_good]]),
            Err(CoreError::InvalidQuality { .. })
        ));
        assert!(matches!(
            Recognitions::new(1, 3, vec![vec![l(1, 0.5), l(1, 0.0)]]),
            Err(CoreError::DuplicateLandmark {
                robot: 0,
                landmark: 1
            })
        ));
        assert!(matches!(
            Recognitions::new(2, 3, vec![vec![]]),
            Err(CoreError::LengthMismatch { .. })
        ));
    }

    // The grid search finds exactly what a brute-force scan over all pairs finds.
    #[test]
    fn by_range_matches_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut pt = || Point::new(rng.gen_range(0.0..200.0), rng.gen_range(0.0..200.0));
        let robots: Vec<Point> = (0..40).map(|_| pt()).collect();
        let landmarks: Vec<Point> = (0..300).map(|_| pt()).collect();
        let walls: Vec<Wall> = (0..5).map(|_| Wall::new(pt(), pt())).collect();
        for range in [0.0, 3.0, 17.5, 50.0, 400.0] {
            let fast = Recognitions::by_range(&robots, &landmarks, &walls, range);
            for (i, &p) in robots.iter().enumerate() {
                let brute: Vec<Recognition> = landmarks
                    .iter()
                    .enumerate()
                    .filter(|(_, l)| distance(p, **l) <= range && line_of_sight(p, **l, &walls))
                    .map(|(k, _)| Recognition::new(LandmarkId(k as u32), Quality::ONE))
                    .collect();
                assert_eq!(fast.row(i), brute.as_slice(), "robot {i} range {range}");
            }
        }
        assert_eq!(
            Recognitions::by_range(&robots, &landmarks, &walls, f64::NAN).nnz(),
            0
        );
        assert_eq!(Recognitions::by_range(&robots, &[], &walls, 50.0).nnz(), 0);
    }

    // The transpose lists each landmark's viewers in robot order.
    #[test]
    fn by_landmark_is_the_transpose() {
        let l = rec;
        let q =
            Recognitions::new(2, 2, vec![vec![l(1, 0.5)], vec![l(0, 0.25), l(1, 1.0)]]).unwrap();
        let t = q.by_landmark();
        assert_eq!(t[0], vec![(RobotId(1), 0.25)]);
        assert_eq!(t[1], vec![(RobotId(0), 0.5), (RobotId(1), 1.0)]);
    }
}
