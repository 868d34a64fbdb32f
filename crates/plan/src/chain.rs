//! Routes: a chain of robots and the landmarks that join them.

use navchain_core::{LandmarkId, RobotId};
use serde::Serialize;

use crate::error::{PlanError, Result};
use crate::graph::{LandmarkGraph, SharedLandmark};

/// A route to a goal landmark: robots `[r_s, r_1, ..., r_k]` and landmarks `[l_0, ..., l_k]`.
/// `r_i` and `r_{i+1}` both recognize `l_i`, and `r_k` recognizes `l_k`, the goal. When the
/// start already sees the goal, `robots = [r_s]` and `landmarks = [goal]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Chain {
    pub robots: Vec<RobotId>,
    pub landmarks: Vec<LandmarkId>,
    /// Robust routes only (empty otherwise): for each hop i < k every landmark `r_i` and
    /// `r_{i+1}` share, best weight first (so `hop_landmarks[i][0] == landmarks[i]`), and
    /// `[goal]` for the last entry. Execution falls back along these when a landmark is blocked.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub hop_landmarks: Vec<Vec<LandmarkId>>,
}

impl Chain {
    /// Number of robot-to-robot hops, k.
    pub fn hops(&self) -> usize {
        self.robots.len().saturating_sub(1)
    }

    /// Whether the route keeps every common landmark of each hop.
    pub fn is_robust(&self) -> bool {
        !self.hop_landmarks.is_empty()
    }

    /// The landmarks to try at hop i, best first: the hop's alternatives on a robust route, else
    /// just `landmarks[i]`.
    pub fn candidates(&self, hop: usize) -> &[LandmarkId] {
        match self.hop_landmarks.get(hop) {
            Some(list) => list,
            None => self.landmarks.get(hop..hop + 1).unwrap_or(&[]),
        }
    }

    /// Builds the chain of a robot path ending at a robot that sees `goal`. Each hop takes its
    /// best-weight shared landmark; a robust chain also keeps every other one.
    pub(crate) fn from_path(
        graph: &LandmarkGraph,
        path: &[u32],
        goal: LandmarkId,
        robust: bool,
        shared: &mut Vec<SharedLandmark>,
    ) -> Chain {
        let robots: Vec<RobotId> = path.iter().map(|&r| RobotId(r)).collect();
        let mut landmarks = Vec::with_capacity(path.len());
        let mut hop_landmarks = Vec::new();
        for pair in path.windows(2) {
            let (a, b) = match pair {
                [a, b] => (*a as usize, *b as usize),
                _ => continue,
            };
            if robust {
                graph.shared_landmarks_into(a, b, shared);
                let list: Vec<LandmarkId> = shared.iter().map(|s| s.landmark).collect();
                landmarks.push(list.first().copied().unwrap_or(goal));
                hop_landmarks.push(list);
            } else if let Some(e) = graph.edge(a, b) {
                landmarks.push(graph.edge_best(e).0);
            }
        }
        landmarks.push(goal);
        if robust {
            hop_landmarks.push(vec![goal]);
        }
        Chain {
            robots,
            landmarks,
            hop_landmarks,
        }
    }

    /// Checks the chain against a graph: it starts at `start`, each hop's landmark (and every
    /// alternative of a robust hop) is recognized by both robots, the last robot recognizes the
    /// goal, and no robot appears twice.
    pub fn validate(&self, graph: &LandmarkGraph, start: RobotId, goal: LandmarkId) -> Result<()> {
        let bad = |hop: usize, what: &'static str| Err(PlanError::InvalidChain { hop, what });
        if self.robots.first() != Some(&start) {
            return bad(0, "the chain does not begin at the start robot");
        }
        if self.landmarks.len() != self.robots.len() {
            return bad(0, "landmarks and robots differ in length");
        }
        if self.landmarks.last() != Some(&goal) {
            return bad(self.hops(), "the last landmark is not the goal");
        }
        let mut seen = std::collections::BTreeSet::new();
        for (hop, (r, l)) in self.robots.iter().zip(&self.landmarks).enumerate() {
            if !seen.insert(*r) {
                return bad(hop, "a robot appears twice");
            }
            if !graph.sees(r.index(), l.index()) {
                return bad(hop, "robot r_i does not recognize l_i");
            }
            if let Some(next) = self.robots.get(hop + 1)
                && !graph.sees(next.index(), l.index())
            {
                return bad(hop, "robot r_{i+1} does not recognize l_i");
            }
        }
        if self.is_robust() {
            if self.hop_landmarks.len() != self.landmarks.len() {
                return bad(0, "a robust chain needs one landmark list per hop");
            }
            for (hop, list) in self.hop_landmarks.iter().enumerate() {
                if list.first() != self.landmarks.get(hop) {
                    return bad(hop, "a robust hop's first landmark is not l_i");
                }
                let ends: Vec<&RobotId> = self.robots.iter().skip(hop).take(2).collect();
                if list
                    .iter()
                    .any(|l| ends.iter().any(|r| !graph.sees(r.index(), l.index())))
                {
                    return bad(
                        hop,
                        "a robust hop lists a landmark one of its robots does not see",
                    );
                }
            }
        }
        Ok(())
    }
}
