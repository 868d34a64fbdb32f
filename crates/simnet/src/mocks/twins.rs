//! Twins: two nodes that hold one key and each run an honest engine.

use crate::net::{Node, SimEngine};
use navchain_consensus::{Effect, Input, VerifiedRecord};

/// One of two twins. Each twin alone follows the protocol, but the two of them sign whatever
/// their own view makes them sign, so they propose and vote in conflict: one faulty robot.
pub struct Twin {
    engine: SimEngine,
}

impl Twin {
    pub fn new(engine: SimEngine) -> Twin {
        Twin { engine }
    }
}

impl Node for Twin {
    fn start(&mut self, now: u64, restored: Option<VerifiedRecord>) -> Vec<Effect> {
        self.engine.start(now, restored)
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        self.engine.handle(input)
    }

    fn engine(&self) -> &SimEngine {
        &self.engine
    }

    fn is_honest(&self) -> bool {
        false
    }

    fn behaviour(&self) -> &'static str {
        "twin"
    }
}
