//! navchain-sim: world, robots, motion, recognition, Byzantine behaviours, the team running the
//! ledger on the deterministic simulated network, metrics, plots and reports.

pub mod nav;
