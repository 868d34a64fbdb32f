//! A node that replays every finalized transaction.

use crate::net::{Node, SimEngine};
use navchain_consensus::Message;
use navchain_consensus::{Effect, Input, VerifiedRecord};

/// Runs an honest engine, and each time a block is final it broadcasts the block's transactions
/// again, as if they were new. Nonces make every replay invalid.
pub struct Replayer {
    engine: SimEngine,
}

impl Replayer {
    pub fn new(engine: SimEngine) -> Replayer {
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
    fn start(&mut self, now: u64, restored: Option<VerifiedRecord>) -> Vec<Effect> {
        Self::rewrite(self.engine.start(now, restored))
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        Self::rewrite(self.engine.handle(input))
    }

    fn engine(&self) -> &SimEngine {
        &self.engine
    }

    fn is_honest(&self) -> bool {
        false
    }

    fn behaviour(&self) -> &'static str {
        "replayer"
    }
}
