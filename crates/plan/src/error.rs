//! The one error type of navchain-plan.

use navchain_core::CoreError;

/// A planning request or graph input that breaks a rule. Each variant names the value at fault
/// and the bound it broke.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("start robot {robot} is out of range (the graph has {robots} robots)")]
    RobotOutOfRange { robot: u32, robots: usize },
    #[error("goal landmark {landmark} is out of range (the graph has {landmarks} landmarks)")]
    LandmarkOutOfRange { landmark: u32, landmarks: usize },
    #[error("{field} has {len} entries but the graph has {expected}")]
    LengthMismatch {
        field: &'static str,
        len: usize,
        expected: usize,
    },
    #[error("the graph would have {entries} {what}, more than the {max} a u32 index can address")]
    TooLarge {
        what: &'static str,
        entries: usize,
        max: usize,
    },
    #[error("unknown planner '{name}' (expected bfs, rsc or pos)")]
    UnknownPlanner { name: String },
    #[error("rsc parameter {name} = {value}: must be within 1..={max}")]
    InvalidRscParameter {
        name: &'static str,
        value: u32,
        max: u32,
    },
    #[error("chain hop {hop}: {what}")]
    InvalidChain { hop: usize, what: &'static str },
    #[error("ledger order: {what} (robot {robot})")]
    InvalidOrder { robot: u32, what: &'static str },
    #[error(transparent)]
    Core(#[from] CoreError),
}

/// Results of the planners.
pub type Result<T, E = PlanError> = std::result::Result<T, E>;
