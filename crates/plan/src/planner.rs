//! The planners `bfs`, `rsc` and `pos`, sharing one set of reusable scratch buffers.
//!
//! Every query marks the robots that see the goal landmark (from the graph's inverted index)
//! and then searches from the start robot until it reaches one of them. A [`Planner`] keeps its
//! arrays between queries and invalidates them with an epoch counter instead of clearing, so a
//! query costs only what it visits.
//!
//! # `bfs`: fewest hops
//! Plain breadth-first search; the first goal robot discovered is at the fewest hops. This is
//! the peer simulator's graph search (a BFS over robots sharing landmarks whose goal is a robot
//! that sees the goal landmark), so hop counts agree with it.
//!
//! # `rsc`: Randomly Shortened Chain over the ledger order
//! Our reading of the peer's method, in two steps:
//! 1. *A chain in ledger order*: a depth-first search from the start that always tries the
//!    neighbour that comes first in the ledger order (the order in which robots' latest
//!    observations were finalized; robot id order for a plain world), until it reaches a robot
//!    that sees the goal. This is the route a robot would find by walking the ledger rather
//!    than searching the whole graph: valid, but usually long.
//! 2. *Refinement*: `Nr` rounds (`rounds`) of `Ns` (`shortcuts`) random shortcut attempts.
//!    Each attempt draws positions `a < b` on the chain `c_0..c_k` (with `b = k + 1` standing
//!    for the goal itself). If `c_a` and `c_b` share a landmark, the robots between them are cut
//!    out; if `b` is the goal and `c_a` already sees it, the chain ends at `c_a`. Every cut keeps
//!    the chain valid, so the chain only gets shorter. A round that cuts nothing ends the
//!    refinement early (nothing left that the draws found).
//!
//! The draws come from ChaCha8 seeded with the seed, the start and the goal, so a query is
//! reproducible and two queries do not share their draws.
//!
//! # `pos`: most reliable
//! Dijkstra on `-ln` of the per-hop reliability; see [`crate::reliability`] for the formula.
//!
//! # Robust variants
//! The same search, but the chain keeps every common landmark of each hop (and `pos` weighs a
//! hop by the chance that at least one of them works), so execution can swap a blocked landmark
//! for another.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::str::FromStr;

use navchain_core::{LandmarkId, RobotId};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::chain::Chain;
use crate::error::{PlanError, Result};
use crate::graph::{LandmarkGraph, SharedLandmark};
use crate::reliability::Reliability;

/// Which planner to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PlannerKind {
    Bfs,
    Rsc,
    Pos,
}

impl PlannerKind {
    /// All planners, in report order.
    pub const ALL: [PlannerKind; 3] = [PlannerKind::Bfs, PlannerKind::Rsc, PlannerKind::Pos];

    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Bfs => "bfs",
            PlannerKind::Rsc => "rsc",
            PlannerKind::Pos => "pos",
        }
    }
}

impl FromStr for PlannerKind {
    type Err = PlanError;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "bfs" => Ok(PlannerKind::Bfs),
            "rsc" => Ok(PlannerKind::Rsc),
            "pos" => Ok(PlannerKind::Pos),
            _ => Err(PlanError::UnknownPlanner {
                name: s.to_string(),
            }),
        }
    }
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Largest `Ns` or `Nr` accepted; bounds the refinement loop.
pub const RSC_PARAMETER_MAX: u32 = 10_000;

/// The `rsc` refinement parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RscParams {
    /// Ns: shortcut attempts per round.
    pub shortcuts: u32,
    /// Nr: refinement rounds.
    pub rounds: u32,
    /// Seed of the draws.
    pub seed: u64,
}

impl Default for RscParams {
    fn default() -> Self {
        RscParams {
            shortcuts: 8,
            rounds: 4,
            seed: 0,
        }
    }
}

impl RscParams {
    /// Checks `Ns` and `Nr` against `1..=RSC_PARAMETER_MAX`.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [
            ("Ns (shortcuts)", self.shortcuts),
            ("Nr (rounds)", self.rounds),
        ] {
            if value == 0 || value > RSC_PARAMETER_MAX {
                return Err(PlanError::InvalidRscParameter {
                    name,
                    value,
                    max: RSC_PARAMETER_MAX,
                });
            }
        }
        Ok(())
    }
}

/// The ledger order of the robots: `rank[i]` is robot i's position in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LedgerOrder {
    rank: Vec<u32>,
    identity: bool,
}

impl LedgerOrder {
    /// Robot id order, as in a plain world file.
    pub fn identity(robots: usize) -> Self {
        LedgerOrder {
            rank: (0..robots as u32).collect(),
            identity: true,
        }
    }

    /// An explicit order: each listed robot once, all below `robots`. Robots not listed (no
    /// observation on the ledger yet) come after the listed ones, by id.
    pub fn from_order(order: &[RobotId], robots: usize) -> Result<Self> {
        let mut rank = vec![u32::MAX; robots];
        for (pos, r) in order.iter().enumerate() {
            let slot = rank.get_mut(r.index()).ok_or(PlanError::InvalidOrder {
                robot: r.0,
                what: "robot out of range",
            })?;
            if *slot != u32::MAX {
                return Err(PlanError::InvalidOrder {
                    robot: r.0,
                    what: "robot listed twice",
                });
            }
            *slot = pos as u32;
        }
        let unlisted = rank.iter_mut().filter(|s| **s == u32::MAX);
        for (next, slot) in (order.len() as u32..).zip(unlisted) {
            *slot = next;
        }
        let identity = rank.iter().enumerate().all(|(i, &r)| r == i as u32);
        Ok(LedgerOrder { rank, identity })
    }

    fn rank(&self, robot: u32) -> u32 {
        self.rank.get(robot as usize).copied().unwrap_or(u32::MAX)
    }
}

/// What the planners read besides the graph: the `pos` costs, the ledger order for `rsc`, and
/// the `rsc` parameters. Built once per graph.
#[derive(Clone, Debug)]
pub struct PlanInputs {
    pub reliability: Reliability,
    pub order: LedgerOrder,
    pub rsc: RscParams,
}

impl PlanInputs {
    /// Equal stakes, alpha 1, robot id order, default `rsc` parameters.
    pub fn uniform(graph: &LandmarkGraph) -> Self {
        PlanInputs {
            reliability: Reliability::uniform(graph),
            order: LedgerOrder::identity(graph.robots()),
            rsc: RscParams::default(),
        }
    }
}

/// A heap entry for Dijkstra: smallest cost first, then lowest robot id (deterministic).
#[derive(Clone, Copy, Debug, PartialEq)]
struct HeapEntry {
    cost: f64,
    robot: u32,
}

impl Eq for HeapEntry {}

impl Ord for HeapEntry {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| other.robot.cmp(&self.robot))
    }
}

impl PartialOrd for HeapEntry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Reusable planning state for graphs of up to `capacity` robots (it grows when a bigger graph
/// comes). Not shared between threads: give each thread its own.
#[derive(Debug, Default)]
pub struct Planner {
    epoch: u32,
    visited: Vec<u32>,
    goal_mark: Vec<u32>,
    parent: Vec<u32>,
    dist: Vec<f64>,
    queue: Vec<u32>,
    stack: Vec<(u32, u32)>,
    order_buf: Vec<u32>,
    heap: BinaryHeap<HeapEntry>,
    path: Vec<u32>,
    shared: Vec<SharedLandmark>,
    /// Robots the next queries must not route through ([`Planner::set_avoided`]).
    avoided: Vec<u32>,
}

impl Planner {
    /// A planner with buffers sized for `robots`.
    pub fn new(robots: usize) -> Self {
        let mut planner = Planner::default();
        planner.ensure(robots);
        planner
    }

    fn ensure(&mut self, robots: usize) {
        if self.visited.len() < robots {
            self.visited.resize(robots, 0);
            self.goal_mark.resize(robots, 0);
            self.parent.resize(robots, 0);
            self.dist.resize(robots, 0.0);
        }
    }

    /// Robots the following queries never route through, as a helper or as the last robot
    /// (the start itself is never avoided): what a navigator learned first hand, such as the
    /// robots it caught in a lie. Replaces the previous set; an empty slice clears it.
    pub fn set_avoided(&mut self, robots: &[RobotId]) {
        self.avoided.clear();
        self.avoided.extend(robots.iter().map(|r| r.0));
    }

    /// Starts a query: a fresh epoch (resetting the marks on wrap-around), the goal robots
    /// marked, and the avoided robots marked as already visited (no search enters them) and
    /// not as goal robots. Returns whether the start itself sees the goal.
    fn begin(&mut self, graph: &LandmarkGraph, start: RobotId, goal: LandmarkId) -> Result<bool> {
        graph.check_query(start, goal)?;
        self.ensure(graph.robots());
        if self.epoch == u32::MAX {
            self.visited.fill(0);
            self.goal_mark.fill(0);
            self.epoch = 0;
        }
        self.epoch += 1;
        let epoch = self.epoch;
        for &r in graph.seen_by(goal.index()).0 {
            self.goal_mark[r as usize] = epoch;
        }
        for &r in &self.avoided {
            let ri = r as usize;
            if r != start.0 && ri < graph.robots() {
                self.visited[ri] = epoch;
                self.goal_mark[ri] = 0;
                // Dijkstra relaxes a visited robot only to a lower cost: none is lower.
                self.dist[ri] = f64::NEG_INFINITY;
            }
        }
        self.path.clear();
        Ok(self.goal_mark[start.index()] == epoch)
    }

    /// Writes the path from the start to `end` (following `parent`) into `self.path`.
    fn trace(&mut self, start: u32, end: u32) {
        self.path.clear();
        let mut v = end;
        self.path.push(v);
        while v != start {
            v = self.parent[v as usize];
            self.path.push(v);
        }
        self.path.reverse();
    }

    fn finish(&mut self, graph: &LandmarkGraph, goal: LandmarkId, robust: bool) -> Chain {
        Chain::from_path(graph, &self.path, goal, robust, &mut self.shared)
    }

    /// Runs the planner `kind`. `Ok(None)` means no route exists.
    pub fn plan(
        &mut self,
        graph: &LandmarkGraph,
        inputs: &PlanInputs,
        kind: PlannerKind,
        robust: bool,
        start: RobotId,
        goal: LandmarkId,
    ) -> Result<Option<Chain>> {
        match kind {
            PlannerKind::Bfs => self.bfs(graph, start, goal, robust),
            PlannerKind::Rsc => self.rsc(graph, &inputs.order, inputs.rsc, start, goal, robust),
            PlannerKind::Pos => self.pos(graph, &inputs.reliability, start, goal, robust),
        }
    }

    /// Fewest hops, or `None` when no robot reachable from `start` sees `goal`.
    pub fn bfs(
        &mut self,
        graph: &LandmarkGraph,
        start: RobotId,
        goal: LandmarkId,
        robust: bool,
    ) -> Result<Option<Chain>> {
        match self.bfs_end(graph, start, goal)? {
            Some(end) => {
                self.trace(start.0, end);
                Ok(Some(self.finish(graph, goal, robust)))
            }
            None => Ok(None),
        }
    }

    /// Hop count of the fewest-hops route (0 when the start sees the goal), without building
    /// the chain.
    pub fn bfs_hops(
        &mut self,
        graph: &LandmarkGraph,
        start: RobotId,
        goal: LandmarkId,
    ) -> Result<Option<usize>> {
        Ok(self.bfs_end(graph, start, goal)?.map(|end| {
            let (mut v, mut hops) = (end, 0);
            while v != start.0 {
                v = self.parent[v as usize];
                hops += 1;
            }
            hops
        }))
    }

    /// BFS to the first goal robot; returns that robot (with `parent` filled on the way).
    fn bfs_end(
        &mut self,
        graph: &LandmarkGraph,
        start: RobotId,
        goal: LandmarkId,
    ) -> Result<Option<u32>> {
        if self.begin(graph, start, goal)? {
            return Ok(Some(start.0));
        }
        let epoch = self.epoch;
        self.queue.clear();
        self.queue.push(start.0);
        self.visited[start.index()] = epoch;
        let mut head = 0;
        while let Some(&u) = self.queue.get(head) {
            head += 1;
            for &v in graph.neighbors(u as usize) {
                let vi = v as usize;
                if self.visited[vi] == epoch {
                    continue;
                }
                self.visited[vi] = epoch;
                self.parent[vi] = u;
                // Checked on discovery: BFS discovers robots in order of hop count.
                if self.goal_mark[vi] == epoch {
                    return Ok(Some(v));
                }
                self.queue.push(v);
            }
        }
        Ok(None)
    }

    /// Randomly Shortened Chain (see the module docs).
    pub fn rsc(
        &mut self,
        graph: &LandmarkGraph,
        order: &LedgerOrder,
        params: RscParams,
        start: RobotId,
        goal: LandmarkId,
        robust: bool,
    ) -> Result<Option<Chain>> {
        params.validate()?;
        if order.rank.len() != graph.robots() {
            return Err(PlanError::LengthMismatch {
                field: "ledger order",
                len: order.rank.len(),
                expected: graph.robots(),
            });
        }
        let Some(end) = self.ledger_order_dfs(graph, order, start, goal)? else {
            return Ok(None);
        };
        self.trace(start.0, end);
        self.shorten(graph, params, start, goal);
        Ok(Some(self.finish(graph, goal, robust)))
    }

    /// Depth-first search trying neighbours in ledger order; returns the first goal robot.
    fn ledger_order_dfs(
        &mut self,
        graph: &LandmarkGraph,
        order: &LedgerOrder,
        start: RobotId,
        goal: LandmarkId,
    ) -> Result<Option<u32>> {
        if self.begin(graph, start, goal)? {
            return Ok(Some(start.0));
        }
        let epoch = self.epoch;
        self.stack.clear();
        self.stack.push((start.0, start.0));
        while let Some((v, from)) = self.stack.pop() {
            let vi = v as usize;
            if self.visited[vi] == epoch {
                continue;
            }
            self.visited[vi] = epoch;
            self.parent[vi] = from;
            if self.goal_mark[vi] == epoch {
                return Ok(Some(v));
            }
            // Push the unvisited neighbours so that the first in ledger order pops first.
            self.order_buf.clear();
            self.order_buf.extend(
                graph
                    .neighbors(vi)
                    .iter()
                    .filter(|&&w| self.visited[w as usize] != epoch),
            );
            if !order.identity {
                self.order_buf.sort_unstable_by_key(|&w| order.rank(w));
            }
            self.stack
                .extend(self.order_buf.iter().rev().map(|&w| (w, v)));
        }
        Ok(None)
    }

    /// The `Nr` x `Ns` shortcut rounds on `self.path`.
    fn shorten(
        &mut self,
        graph: &LandmarkGraph,
        params: RscParams,
        start: RobotId,
        goal: LandmarkId,
    ) {
        let seed = params.seed
            ^ (u64::from(start.0) << 32 | u64::from(goal.0)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let epoch = self.epoch;
        for _ in 0..params.rounds {
            let mut cut = false;
            for _ in 0..params.shortcuts {
                let k = self.path.len() - 1;
                if k == 0 {
                    return;
                }
                let a = rng.gen_range(0..k);
                let b = rng.gen_range(a + 1..=k + 1);
                let ca = self.path[a];
                if b == k + 1 {
                    if self.goal_mark[ca as usize] == epoch {
                        self.path.truncate(a + 1);
                        cut = true;
                    }
                } else if b >= a + 2 && graph.edge(ca as usize, self.path[b] as usize).is_some() {
                    self.path.drain(a + 1..b);
                    cut = true;
                }
            }
            if !cut {
                return;
            }
        }
    }

    /// Most reliable route: Dijkstra on `-ln` reliability with early exit.
    pub fn pos(
        &mut self,
        graph: &LandmarkGraph,
        reliability: &Reliability,
        start: RobotId,
        goal: LandmarkId,
        robust: bool,
    ) -> Result<Option<Chain>> {
        let costs = reliability.edge_costs(robust);
        if costs.len() != graph.edges() {
            return Err(PlanError::LengthMismatch {
                field: "reliability edge costs",
                len: costs.len(),
                expected: graph.edges(),
            });
        }
        self.begin(graph, start, goal)?;
        let epoch = self.epoch;
        let g = goal.index();
        self.heap.clear();
        self.visited[start.index()] = epoch;
        self.dist[start.index()] = 0.0;
        self.heap.push(HeapEntry {
            cost: 0.0,
            robot: start.0,
        });
        let mut best: Option<(f64, u32)> = None;
        while let Some(HeapEntry { cost, robot: u }) = self.heap.pop() {
            let ui = u as usize;
            if cost > self.dist[ui] {
                continue; // stale entry
            }
            if best.is_some_and(|(b, _)| cost >= b) {
                break; // every remaining route costs at least this much
            }
            if self.goal_mark[ui] == epoch {
                let total = cost + reliability.goal_cost(graph, RobotId(u), g, u != start.0);
                if best.is_none_or(|(b, _)| total < b) {
                    best = Some((total, u));
                }
            }
            let base = graph.edge_base(ui);
            let neighbors = graph.neighbors(ui);
            let edge_costs = costs.get(base..base + neighbors.len()).unwrap_or(&[]);
            for (&v, &c) in neighbors.iter().zip(edge_costs) {
                let vi = v as usize;
                let next = cost + c;
                if self.visited[vi] != epoch || next < self.dist[vi] {
                    self.visited[vi] = epoch;
                    self.dist[vi] = next;
                    self.parent[vi] = u;
                    self.heap.push(HeapEntry {
                        cost: next,
                        robot: v,
                    });
                }
            }
        }
        match best {
            Some((_, end)) => {
                self.trace(start.0, end);
                Ok(Some(self.finish(graph, goal, robust)))
            }
            None => Ok(None),
        }
    }
}
