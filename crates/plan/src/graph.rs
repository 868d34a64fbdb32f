//! The common-landmark graph: robots are nodes, and two robots are joined when they both
//! recognize at least one landmark (DESIGN.md section 3).
//!
//! # Layout
//! Everything is compressed sparse rows (CSR) of `u32` ids, so a query walks flat arrays:
//! - robot -> its recognitions `(landmark, q_ik)`, sorted by landmark (a copy of `Q`);
//! - landmark -> the robots that recognize it, with their quality (the inverted index);
//! - robot -> its neighbours, sorted by robot id, and per directed edge `i -> j` the summary
//!   the planners need: the number of shared landmarks, the best single landmark with its
//!   weight `max_k w_k`, and the chance that at least one shared landmark works,
//!   `1 - prod_k (1 - w_k)`, where `w_k = d_k q_ik q_jk` is the pair's weight of landmark k
//!   (DESIGN.md section 1, the summand of eq. 2).
//!
//! Every shared landmark of an edge, with both qualities, is available from
//! [`LandmarkGraph::shared_landmarks`]. It is computed on demand by merging the two sorted
//! recognition rows (O(|row_i| + |row_j|)) rather than stored: storing it costs
//! `sum_k deg(l_k)^2` entries (36 million at 10,000 robots and 100,000 landmarks, range 5),
//! while a chain only ever needs the lists of its own k hops.
//!
//! # Building
//! For each robot i, the landmarks of row i are walked through the inverted index; a stamp
//! array marks the robots j met so far, so each neighbour is summarized in one pass. The cost is
//! `sum_k deg(l_k)^2`, the size of the pair-landmark incidence, with no hashing.

use navchain_core::{LandmarkId, Recognitions, RobotId};

use crate::error::{PlanError, Result};

/// One shared landmark of an edge: the landmark, both robots' qualities, and the pair's weight
/// `w_k = d_k q_ik q_jk`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SharedLandmark {
    pub landmark: LandmarkId,
    pub quality_from: f64,
    pub quality_to: f64,
    pub weight: f64,
}

/// The common-landmark graph of one moment of a team, in CSR form. See the module docs.
#[derive(Clone, Debug)]
pub struct LandmarkGraph {
    robots: usize,
    landmarks: usize,
    distinctiveness: Vec<f64>,
    rec_start: Vec<usize>,
    rec_landmark: Vec<u32>,
    rec_quality: Vec<f64>,
    seen_start: Vec<usize>,
    seen_robot: Vec<u32>,
    seen_quality: Vec<f64>,
    adj_start: Vec<usize>,
    adj_robot: Vec<u32>,
    edge_shared: Vec<u32>,
    edge_best_landmark: Vec<u32>,
    edge_best_weight: Vec<f64>,
    edge_any_weight: Vec<f64>,
}

/// Ids are `u32`; an index array longer than this cannot be addressed by them.
const U32_ENTRIES_MAX: usize = u32::MAX as usize;

impl LandmarkGraph {
    /// The graph of `recognitions`, every landmark with distinctiveness 1.
    pub fn from_recognitions(recognitions: &Recognitions) -> Result<Self> {
        let ones = vec![1.0; recognitions.landmarks()];
        Self::with_distinctiveness(recognitions, &ones)
    }

    /// The graph of `recognitions` with `d_k` per landmark (`distinctiveness.len()` must be
    /// the landmark count; each value in (0, 1], as the world validates it).
    pub fn with_distinctiveness(
        recognitions: &Recognitions,
        distinctiveness: &[f64],
    ) -> Result<Self> {
        let (n, m) = (recognitions.robots(), recognitions.landmarks());
        if distinctiveness.len() != m {
            return Err(PlanError::LengthMismatch {
                field: "distinctiveness",
                len: distinctiveness.len(),
                expected: m,
            });
        }
        if n > U32_ENTRIES_MAX || m > U32_ENTRIES_MAX {
            return Err(PlanError::TooLarge {
                what: "robots or landmarks",
                entries: n.max(m),
                max: U32_ENTRIES_MAX,
            });
        }
        let mut graph = LandmarkGraph {
            robots: n,
            landmarks: m,
            distinctiveness: distinctiveness.to_vec(),
            rec_start: Vec::with_capacity(n + 1),
            rec_landmark: Vec::with_capacity(recognitions.nnz()),
            rec_quality: Vec::with_capacity(recognitions.nnz()),
            seen_start: vec![0; m + 1],
            seen_robot: vec![0; recognitions.nnz()],
            seen_quality: vec![0.0; recognitions.nnz()],
            adj_start: Vec::with_capacity(n + 1),
            adj_robot: Vec::new(),
            edge_shared: Vec::new(),
            edge_best_landmark: Vec::new(),
            edge_best_weight: Vec::new(),
            edge_any_weight: Vec::new(),
        };
        graph.fill_recognitions(recognitions);
        graph.fill_edges()?;
        Ok(graph)
    }

    /// Copies `Q` into the robot CSR and builds the landmark -> robots index (sorted by robot,
    /// because robots are visited in order).
    fn fill_recognitions(&mut self, recognitions: &Recognitions) {
        self.rec_start.push(0);
        for row in recognitions.rows() {
            for (l, q) in row.iter().map(navchain_core::Recognition::pair) {
                self.rec_landmark.push(l.0);
                self.rec_quality.push(q);
                self.seen_start[l.index() + 1] += 1;
            }
            self.rec_start.push(self.rec_landmark.len());
        }
        for k in 0..self.landmarks {
            self.seen_start[k + 1] += self.seen_start[k];
        }
        let mut fill = self.seen_start.clone();
        for i in 0..self.robots {
            for e in self.rec_start[i]..self.rec_start[i + 1] {
                let k = self.rec_landmark[e] as usize;
                self.seen_robot[fill[k]] = i as u32;
                self.seen_quality[fill[k]] = self.rec_quality[e];
                fill[k] += 1;
            }
        }
    }

    /// Builds the adjacency and the per-edge summaries (see the module docs).
    fn fill_edges(&mut self) -> Result<()> {
        let n = self.robots;
        let mut stamp = vec![u32::MAX; n];
        let mut shared = vec![0u32; n];
        let mut best_landmark = vec![0u32; n];
        let mut best_weight = vec![0.0f64; n];
        let mut miss = vec![1.0f64; n];
        let mut touched: Vec<u32> = Vec::new();
        self.adj_start.push(0);
        for i in 0..n {
            touched.clear();
            for e in self.rec_start[i]..self.rec_start[i + 1] {
                let k = self.rec_landmark[e] as usize;
                let dq = self.distinctiveness[k] * self.rec_quality[e];
                for s in self.seen_start[k]..self.seen_start[k + 1] {
                    let j = self.seen_robot[s] as usize;
                    if j == i {
                        continue;
                    }
                    let w = dq * self.seen_quality[s];
                    if stamp[j] != i as u32 {
                        stamp[j] = i as u32;
                        touched.push(j as u32);
                        shared[j] = 1;
                        best_landmark[j] = k as u32;
                        best_weight[j] = w;
                        miss[j] = 1.0 - w;
                    } else {
                        shared[j] += 1;
                        // Strictly greater: on a tie the lower landmark id (seen first) stays.
                        if w > best_weight[j] {
                            best_weight[j] = w;
                            best_landmark[j] = k as u32;
                        }
                        miss[j] *= 1.0 - w;
                    }
                }
            }
            touched.sort_unstable();
            for &j in &touched {
                let j = j as usize;
                self.adj_robot.push(j as u32);
                self.edge_shared.push(shared[j]);
                self.edge_best_landmark.push(best_landmark[j]);
                self.edge_best_weight.push(best_weight[j]);
                self.edge_any_weight.push(1.0 - miss[j]);
            }
            if self.adj_robot.len() > U32_ENTRIES_MAX {
                return Err(PlanError::TooLarge {
                    what: "directed edges",
                    entries: self.adj_robot.len(),
                    max: U32_ENTRIES_MAX,
                });
            }
            self.adj_start.push(self.adj_robot.len());
        }
        Ok(())
    }

    /// Number of robots (nodes).
    pub fn robots(&self) -> usize {
        self.robots
    }

    /// Number of landmarks.
    pub fn landmarks(&self) -> usize {
        self.landmarks
    }

    /// Number of directed edges (twice the number of robot pairs that share a landmark).
    pub fn edges(&self) -> usize {
        self.adj_robot.len()
    }

    /// `d_k` of a landmark (1 for an index out of range).
    pub fn distinctiveness(&self, landmark: usize) -> f64 {
        self.distinctiveness.get(landmark).copied().unwrap_or(1.0)
    }

    /// The neighbours of robot i, sorted by id, and the range of their edge indices.
    pub fn neighbors(&self, robot: usize) -> &[u32] {
        match (self.adj_start.get(robot), self.adj_start.get(robot + 1)) {
            (Some(&a), Some(&b)) => self.adj_robot.get(a..b).unwrap_or(&[]),
            _ => &[],
        }
    }

    /// Index of the first edge out of robot i; edge `edge_base(i) + t` goes to
    /// `neighbors(i)[t]`.
    pub fn edge_base(&self, robot: usize) -> usize {
        self.adj_start.get(robot).copied().unwrap_or(0)
    }

    /// The edge index of `from -> to`, when they share a landmark.
    pub fn edge(&self, from: usize, to: usize) -> Option<usize> {
        let to = u32::try_from(to).ok()?;
        let pos = self.neighbors(from).binary_search(&to).ok()?;
        Some(self.edge_base(from) + pos)
    }

    /// Number of landmarks the two ends of an edge share.
    pub fn edge_shared(&self, edge: usize) -> u32 {
        self.edge_shared.get(edge).copied().unwrap_or(0)
    }

    /// The shared landmark with the highest weight `w_k` (lowest id on a tie), and that weight.
    pub fn edge_best(&self, edge: usize) -> (LandmarkId, f64) {
        (
            LandmarkId(self.edge_best_landmark.get(edge).copied().unwrap_or(0)),
            self.edge_best_weight.get(edge).copied().unwrap_or(0.0),
        )
    }

    /// `1 - prod_k (1 - w_k)` over the shared landmarks of an edge: the chance that at least
    /// one of them works when each works independently with chance `w_k`.
    pub fn edge_any_weight(&self, edge: usize) -> f64 {
        self.edge_any_weight.get(edge).copied().unwrap_or(0.0)
    }

    /// Robot i's recognitions, as parallel slices (landmarks sorted, qualities).
    pub fn recognitions(&self, robot: usize) -> (&[u32], &[f64]) {
        match (self.rec_start.get(robot), self.rec_start.get(robot + 1)) {
            (Some(&a), Some(&b)) => (
                self.rec_landmark.get(a..b).unwrap_or(&[]),
                self.rec_quality.get(a..b).unwrap_or(&[]),
            ),
            _ => (&[], &[]),
        }
    }

    /// The robots that recognize landmark k (sorted) and their qualities.
    pub fn seen_by(&self, landmark: usize) -> (&[u32], &[f64]) {
        match (
            self.seen_start.get(landmark),
            self.seen_start.get(landmark + 1),
        ) {
            (Some(&a), Some(&b)) => (
                self.seen_robot.get(a..b).unwrap_or(&[]),
                self.seen_quality.get(a..b).unwrap_or(&[]),
            ),
            _ => (&[], &[]),
        }
    }

    /// `q_ik`, 0 when robot i does not recognize landmark k.
    pub fn quality(&self, robot: usize, landmark: usize) -> f64 {
        let (ls, qs) = self.recognitions(robot);
        let Ok(k) = u32::try_from(landmark) else {
            return 0.0;
        };
        match ls.binary_search(&k) {
            Ok(p) => qs.get(p).copied().unwrap_or(0.0),
            Err(_) => 0.0,
        }
    }

    /// Whether robot i recognizes landmark k.
    pub fn sees(&self, robot: usize, landmark: usize) -> bool {
        self.quality(robot, landmark) > 0.0
    }

    /// Every landmark both robots recognize, best weight first (lowest id on a tie).
    pub fn shared_landmarks(&self, from: usize, to: usize) -> Vec<SharedLandmark> {
        let mut out = Vec::new();
        self.shared_landmarks_into(from, to, &mut out);
        out
    }

    /// [`LandmarkGraph::shared_landmarks`] into a reused buffer (cleared first).
    pub fn shared_landmarks_into(&self, from: usize, to: usize, out: &mut Vec<SharedLandmark>) {
        out.clear();
        let (la, qa) = self.recognitions(from);
        let (lb, qb) = self.recognitions(to);
        let (mut a, mut b) = (0, 0);
        while let (Some(&ka), Some(&kb)) = (la.get(a), lb.get(b)) {
            match ka.cmp(&kb) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    let (q_from, q_to) = (
                        qa.get(a).copied().unwrap_or(0.0),
                        qb.get(b).copied().unwrap_or(0.0),
                    );
                    out.push(SharedLandmark {
                        landmark: LandmarkId(ka),
                        quality_from: q_from,
                        quality_to: q_to,
                        weight: self.distinctiveness(ka as usize) * q_from * q_to,
                    });
                    a += 1;
                    b += 1;
                }
            }
        }
        // Stable sort on weight keeps ascending ids among equal weights.
        out.sort_by(|x, y| y.weight.total_cmp(&x.weight));
    }

    /// Checks that a robot and a landmark id are in range for a query.
    pub(crate) fn check_query(&self, start: RobotId, goal: LandmarkId) -> Result<()> {
        if start.index() >= self.robots {
            return Err(PlanError::RobotOutOfRange {
                robot: start.0,
                robots: self.robots,
            });
        }
        if goal.index() >= self.landmarks {
            return Err(PlanError::LandmarkOutOfRange {
                landmark: goal.0,
                landmarks: self.landmarks,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn rec(rows: Vec<Vec<(u32, f64)>>, m: usize) -> Recognitions {
        let n = rows.len();
        let rows = rows
            .into_iter()
            .map(|r| {
                r.into_iter()
                    .map(|(l, q)| navchain_core::Recognition::from_f64(LandmarkId(l), q).unwrap())
                    .collect()
            })
            .collect();
        Recognitions::new(n, m, rows).unwrap()
    }

    // Edges appear exactly for pairs with a common landmark, with the right summaries.
    #[test]
    fn edges_and_summaries() {
        let q = rec(
            vec![
                vec![(0, 1.0), (1, 0.5)],
                vec![(0, 0.5), (1, 1.0), (2, 1.0)],
                vec![(3, 1.0)],
            ],
            4,
        );
        let g = LandmarkGraph::from_recognitions(&q).unwrap();
        assert_eq!(g.edges(), 2);
        assert_eq!(g.neighbors(0), &[1]);
        assert_eq!(g.neighbors(1), &[0]);
        assert!(g.neighbors(2).is_empty());
        let e = g.edge(0, 1).unwrap();
        assert_eq!(g.edge_shared(e), 2);
        // Both landmarks weigh 0.5; the tie goes to the lower id.
        assert_eq!(g.edge_best(e), (LandmarkId(0), 0.5));
        assert!((g.edge_any_weight(e) - 0.75).abs() < 1e-12);
        let shared = g.shared_landmarks(1, 0);
        assert_eq!(shared.len(), 2);
        assert_eq!(shared[0].landmark, LandmarkId(0));
        assert_eq!(shared[0].quality_from, 0.5);
        assert_eq!(shared[0].quality_to, 1.0);
        assert_eq!(g.seen_by(0).0, &[0, 1]);
        assert!(g.sees(2, 3) && !g.sees(2, 0));
    }

    // A distinctiveness list of the wrong length is refused, naming the field.
    #[test]
    fn distinctiveness_length_checked() {
        let q = rec(vec![vec![(0, 1.0)]], 2);
        let err = LandmarkGraph::with_distinctiveness(&q, &[1.0]).unwrap_err();
        assert_eq!(
            err,
            PlanError::LengthMismatch {
                field: "distinctiveness",
                len: 1,
                expected: 2
            }
        );
    }
}
