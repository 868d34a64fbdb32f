//! navchain-simnet: the deterministic host. Many consensus engines in one process on one seeded
//! logical clock, with message loss, duplication, reordering, partitions and crash-restarts
//! ([`net`]); the Byzantine behaviours that attack the protocol, each beside it as a short
//! rewrite of an honest engine's effects ([`mocks`]); the seeded fault campaigns that check
//! safety, liveness after healing and accountability ([`campaign`]); and the verdicts and the
//! pool of waiting transactions the engines of one process share ([`shared`], [`pool`]).
//!
//! The simulator, `navchain check` and the tests host engines here; a real node never does
//! (navchain-node hosts one engine on a real clock and network).

pub mod campaign;
pub mod mocks;
pub mod net;
pub mod pool;
pub mod rng;
pub mod shared;

pub use net::{
    BlockStat, NetConfig, Node, Partition, SafetyViolation, SimApp, SimEngine, Simnet, SimnetSetup,
    team_key, team_setup,
};
pub use pool::{PoolView, SharedPool};
pub use rng::SplitMix64;
pub use shared::SharedVerdicts;
