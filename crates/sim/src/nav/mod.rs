//! Navigation in the simulator (DESIGN.md section 3): a robot that cannot see its goal plans a
//! route through teammates on the ledger's common-landmark graph and executes it by visual
//! homing; each outcome goes on the ledger as a `NavOutcome`, so stakes follow navigation.
//!
//! - [`exec`]: executing a route against the ground truth (absent and blocked landmarks,
//!   robust fallbacks, homing radius), pure and testable alone;
//! - [`hook`]: the navigation tasks of a run, as a `LoopHook` (the liars sweep behind
//!   `navchain experiment liars` is [`crate::experiment`]).

pub mod exec;
pub mod hook;

pub use exec::{ExecConfig, ExecResult, Execution, HOMING_RADIUS, execute};
pub use hook::{NavConfig, NavHook, TaskRecord};
