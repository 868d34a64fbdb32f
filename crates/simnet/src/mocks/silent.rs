//! A node that never sends anything (crashed, or switched off).

use crate::net::{Node, SimEngine};
use navchain_consensus::{Effect, Input, VerifiedRecord};

/// Holds an engine (so the host can read its state) but neither feeds it nor lets anything out.
pub struct Silent {
    engine: SimEngine,
}

impl Silent {
    pub fn new(engine: SimEngine) -> Silent {
        Silent { engine }
    }
}

impl Node for Silent {
    fn start(&mut self, _now: u64, _restored: Option<VerifiedRecord>) -> Vec<Effect> {
        Vec::new()
    }

    fn handle(&mut self, _input: Input) -> Vec<Effect> {
        Vec::new()
    }

    fn engine(&self) -> &SimEngine {
        &self.engine
    }

    fn is_honest(&self) -> bool {
        false
    }

    fn behaviour(&self) -> &'static str {
        "silent"
    }
}
