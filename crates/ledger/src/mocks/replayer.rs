//! A node that replays every finalized transaction.

use crate::consensus::{Effect, Engine, Input, LedgerApp};
use crate::messages::Message;
use crate::simnet::Node;

/// Runs an honest engine, and each time a block is final it broadcasts the block's transactions
/// again, as if they were new. Nonces make every replay invalid.
pub struct Replayer {
    engine: Engine<LedgerApp>,
}

impl Replayer {
    pub fn new(engine: Engine<LedgerApp>) -> Replayer {
        Replayer { engine }
    }

    fn rewrite(effects: Vec<Effect>) -> Vec<Effect> {
        let mut out = Vec::with_capacity(effects.len());
        for effect in effects {
            if let Effect::Finalized(certified) = &effect {
                for tx in &certified.block.txs {
                    out.push(Effect::Broadcast(Message::Tx(tx.clone())));
                }
            }
            out.push(effect);
        }
        out
    }
}

impl Node for Replayer {
    fn start(&mut self, now: u64) -> Vec<Effect> {
        Self::rewrite(self.engine.start(now))
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        Self::rewrite(self.engine.handle(input))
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
        "replayer"
    }
}
