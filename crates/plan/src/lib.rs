//! navchain-plan: the common-landmark graph and the route planners of WAVN (DESIGN.md
//! section 3).
//!
//! A robot that cannot see its goal landmark reaches it through a chain of teammates: each
//! consecutive pair shares a landmark, and the last one sees the goal.
//!
//! - [`LandmarkGraph`]: robots as nodes, an edge when two robots recognize a common landmark,
//!   in CSR form with per-edge summaries; every shared landmark with its qualities on demand.
//!   Built from [`navchain_core::Recognitions`] (a world, or the ledger's latest observations
//!   converted to recognitions).
//! - [`Planner`]: reusable scratch buffers and the planners [`PlannerKind::Bfs`] (fewest hops),
//!   [`PlannerKind::Rsc`] (Randomly Shortened Chain over the ledger order, parameters Ns and
//!   Nr) and [`PlannerKind::Pos`] (most reliable, from stake, alpha and the consensus score's
//!   landmark weights; the formula is in [`reliability`]). Each has a robust variant that keeps
//!   every common landmark of each hop.
//! - [`Chain`]: robots `[r_s, r_1, ..., r_k]` and landmarks `[l_0, ..., l_k]`; `r_i` and
//!   `r_{i+1}` both see `l_i`, and `r_k` sees `l_k`, the goal. [`Chain::validate`] checks that.
//! - [`ledger`]: the planners' inputs read from the ledger's finalized state ([`LedgerView`]),
//!   and [`LedgerRoutes`], the route queries a robot's node answers (with the reason when there
//!   is no route).
//!
//! # Example
//! ```
//! use navchain_core::{LandmarkId, Quality, Recognition, Recognitions, RobotId};
//! use navchain_plan::{LandmarkGraph, PlanInputs, Planner, PlannerKind};
//! // Robot 0 sees landmark 0, robot 1 sees 0 and 1, robot 2 sees 1 and the goal 2.
//! let sees = |l: u32| Recognition::new(LandmarkId(l), Quality::ONE);
//! let rows = vec![vec![sees(0)], vec![sees(0), sees(1)], vec![sees(1), sees(2)]];
//! let q = Recognitions::new(3, 3, rows).unwrap();
//! let graph = LandmarkGraph::from_recognitions(&q).unwrap();
//! let inputs = PlanInputs::uniform(&graph);
//! let mut planner = Planner::new(graph.robots());
//! let chain = planner
//!     .plan(&graph, &inputs, PlannerKind::Bfs, false, RobotId(0), LandmarkId(2))
//!     .unwrap()
//!     .unwrap();
//! assert_eq!(chain.robots, vec![RobotId(0), RobotId(1), RobotId(2)]);
//! assert_eq!(chain.landmarks, vec![LandmarkId(0), LandmarkId(1), LandmarkId(2)]);
//! ```

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod chain;
pub mod error;
pub mod graph;
pub mod ledger;
pub mod planner;
pub mod reliability;

pub use chain::Chain;
pub use error::{PlanError, Result};
pub use graph::{LandmarkGraph, SharedLandmark};
pub use ledger::{FirstHand, LedgerRoutes, LedgerView, NoRoute, Route, planning_digest};
pub use planner::{LedgerOrder, PlanInputs, Planner, PlannerKind, RscParams};
pub use reliability::{ALPHA_FLOOR, Reliability};
