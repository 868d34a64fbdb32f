//! Twins: two nodes that hold one key and each run an honest engine.

use crate::consensus::{Effect, Engine, Input, LedgerApp};
use crate::simnet::Node;

/// One of two twins. Each twin alone follows the protocol, but the two of them sign whatever
/// their own view makes them sign, so they propose and vote in conflict: one faulty robot.
pub struct Twin {
    engine: Engine<LedgerApp>,
}

impl Twin {
    pub fn new(engine: Engine<LedgerApp>) -> Twin {
        Twin { engine }
    }
}

impl Node for Twin {
    fn start(&mut self, now: u64) -> Vec<Effect> {
        self.engine.start(now)
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        self.engine.handle(input)
    }

    fn engine(&self) -> &Engine<LedgerApp> {
        &self.engine
    }

    fn engine_mut(&mut self) -> &mut Engine<LedgerApp> {
        &mut self.engine
    }

    fn is_honest(&self) -> bool {
        false
    }

    fn behaviour(&self) -> &'static str {
        "twin"
    }
}
