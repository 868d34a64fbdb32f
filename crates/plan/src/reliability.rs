//! Per-hop reliabilities for the `pos` planner, from the ledger's stake, alpha and the
//! consensus score's landmark weights.
//!
//! # The formula
//! A hop `r_i -> r_j` along landmark `l` succeeds when the helper `r_j` told the truth about
//! `l` and the navigator can home to `l`. The ledger holds three pieces of evidence for that:
//!
//! - **Stake**: `tau_j = s_j / max_k s_k = W(r_j) / max_k W(r_k)` (eq. 1). Stake stands for
//!   navigation reliability (paper, section III); liars lose it on contradicted claims, so
//!   `tau_j` falls towards 0 for them while honest helpers stay near 1. It is normalized by the
//!   largest stake, not the total, so that it does not shrink with the team size.
//! - **Landmarks**: the pair's landmark weights `w_k = d_k q_ik q_jk`, the summands of eq. (2).
//!   A plain hop depends on its one landmark, so its chance is `p_ij = max_k w_k`. A robust hop
//!   may fall back to any shared landmark, so its chance is `p_ij = 1 - prod_k (1 - w_k)`, the
//!   chance that at least one works. Both are in (0, 1], unlike the raw sum of eq. (2).
//! - **Cooperation**: `a_ij = ALPHA_FLOOR + (1 - ALPHA_FLOOR) alpha_ij` (alpha of eq. 3,
//!   DESIGN.md section 1): a helper that `r_i` has already relied on successfully counts in
//!   full, a stranger at `ALPHA_FLOOR`. The floor keeps strangers usable (alpha is 0 for every
//!   pair in a new team) while preferring proven helpers.
//!
//! The hop reliability is the product `rel_ij = tau_j * p_ij * a_ij`. In terms of the paper,
//! `tau_j * sum_k w_k = C(r_j, r_i) / max W` is the helper's consensus score with the
//! navigator, so `rel` is that consensus score read as a probability and weighted by alpha,
//! which is the navigability summand `alpha_ij C(.)` of eq. (3).
//!
//! The final step, `r_k` recognizing the goal `g`, has reliability `tau_k * d_g q_kg` (without
//! `tau` when `r_k` is the navigator itself, who trusts its own eyes).
//!
//! A route's reliability is the product over its hops, assuming hops fail independently.
//! Maximizing a product of numbers in (0, 1] is minimizing the sum of `-ln rel >= 0`, so the
//! planner is Dijkstra's algorithm on those costs, exact and with early exit.

use navchain_core::{Alpha, RobotId};

use crate::error::{PlanError, Result};
use crate::graph::LandmarkGraph;

/// The weight a stranger (alpha 0) gets in `a_ij`; see the module docs.
pub const ALPHA_FLOOR: f64 = 0.5;

/// The `-ln` costs of every edge and robot for one graph, stakes and alpha.
#[derive(Clone, Debug)]
pub struct Reliability {
    /// `-ln tau_j` per robot.
    trust_cost: Vec<f64>,
    /// `-ln rel_ij` per directed edge, plain hops.
    edge_cost: Vec<f64>,
    /// `-ln rel_ij` per directed edge, robust hops.
    edge_cost_robust: Vec<f64>,
}

impl Reliability {
    /// Equal stakes and alpha 1 everywhere: only the landmark weights matter.
    pub fn uniform(graph: &LandmarkGraph) -> Self {
        let stakes = vec![1.0; graph.robots()];
        Self::build(graph, &stakes, &Alpha::OffDiagonalOnes)
    }

    /// The costs for `stakes` (one per robot, finite, > 0) and `alpha` (n x n in [0, 1]).
    pub fn new(graph: &LandmarkGraph, stakes: &[f64], alpha: &Alpha) -> Result<Self> {
        if stakes.len() != graph.robots() {
            return Err(PlanError::LengthMismatch {
                field: "stakes",
                len: stakes.len(),
                expected: graph.robots(),
            });
        }
        navchain_core::stake_weight(stakes)?;
        alpha.validate(graph.robots())?;
        Ok(Self::build(graph, stakes, alpha))
    }

    fn build(graph: &LandmarkGraph, stakes: &[f64], alpha: &Alpha) -> Self {
        let s_max = stakes.iter().copied().fold(0.0_f64, f64::max);
        let trust_cost: Vec<f64> = stakes
            .iter()
            .map(|&s| if s_max > 0.0 { -(s / s_max).ln() } else { 0.0 })
            .collect();
        let mut edge_cost = Vec::with_capacity(graph.edges());
        let mut edge_cost_robust = Vec::with_capacity(graph.edges());
        for i in 0..graph.robots() {
            let base = graph.edge_base(i);
            for (t, &j) in graph.neighbors(i).iter().enumerate() {
                let e = base + t;
                let a = ALPHA_FLOOR + (1.0 - ALPHA_FLOOR) * alpha.get(i, j as usize);
                let common = trust_cost.get(j as usize).copied().unwrap_or(0.0) - a.ln();
                edge_cost.push(common - graph.edge_best(e).1.ln());
                edge_cost_robust.push(common - graph.edge_any_weight(e).ln());
            }
        }
        Reliability {
            trust_cost,
            edge_cost,
            edge_cost_robust,
        }
    }

    /// `-ln rel` of a directed edge (plain or robust hop).
    pub fn edge_cost(&self, edge: usize, robust: bool) -> f64 {
        let costs = if robust {
            &self.edge_cost_robust
        } else {
            &self.edge_cost
        };
        costs.get(edge).copied().unwrap_or(f64::INFINITY)
    }

    /// The per-edge costs as one slice, CSR order (what the Dijkstra loop reads).
    pub(crate) fn edge_costs(&self, robust: bool) -> &[f64] {
        if robust {
            &self.edge_cost_robust
        } else {
            &self.edge_cost
        }
    }

    /// `-ln tau` of a robot.
    pub fn trust_cost(&self, robot: RobotId) -> f64 {
        self.trust_cost
            .get(robot.index())
            .copied()
            .unwrap_or(f64::INFINITY)
    }

    /// The reliability of a whole chain (the product the planner maximizes), from the graph
    /// the chain was planned on.
    pub fn chain_reliability(&self, graph: &LandmarkGraph, chain: &crate::Chain) -> f64 {
        let robust = chain.is_robust();
        let mut cost = 0.0;
        for pair in chain.robots.windows(2) {
            if let [a, b] = pair {
                cost += graph
                    .edge(a.index(), b.index())
                    .map_or(f64::INFINITY, |e| self.edge_cost(e, robust));
            }
        }
        if let (Some(last), Some(goal)) = (chain.robots.last(), chain.landmarks.last()) {
            cost += self.goal_cost(graph, *last, goal.index(), chain.hops() > 0);
        }
        (-cost).exp()
    }

    /// `-ln` of the final step's reliability: `r_k` recognizing the goal.
    pub(crate) fn goal_cost(
        &self,
        graph: &LandmarkGraph,
        robot: RobotId,
        goal: usize,
        helper: bool,
    ) -> f64 {
        let w = graph.distinctiveness(goal) * graph.quality(robot.index(), goal);
        let trust = if helper { self.trust_cost(robot) } else { 0.0 };
        trust - w.ln()
    }
}
