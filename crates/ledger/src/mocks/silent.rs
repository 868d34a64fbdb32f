//! A node that never sends anything (crashed, or switched off).

use crate::consensus::{Effect, Engine, Input, LedgerApp};
use crate::simnet::Node;

/// Holds an engine (so the host can read its state) but neither feeds it nor lets anything out.
pub struct Silent {
    engine: Engine<LedgerApp>,
}

impl Silent {
    pub fn new(engine: Engine<LedgerApp>) -> Silent {
        Silent { engine }
    }
}

impl Node for Silent {
    fn start(&mut self, _now: u64) -> Vec<Effect> {
        Vec::new()
    }

    fn handle(&mut self, _input: Input) -> Vec<Effect> {
        Vec::new()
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
        "silent"
    }
}
