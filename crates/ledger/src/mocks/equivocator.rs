//! A leader that signs two different blocks for one (height, round).

use crate::consensus::{Effect, Engine, Input, LedgerApp};
use crate::messages::{Message, Proposal};
use crate::mocks::split_send;
use crate::simnet::Node;

/// Runs an honest engine, but each of its own proposals goes out twice: the real block to one
/// half of the committee, and a second valid block (same height, one tick later) to the other.
pub struct Equivocator {
    engine: Engine<LedgerApp>,
    sent: u64,
}

impl Equivocator {
    pub fn new(engine: Engine<LedgerApp>) -> Equivocator {
        Equivocator { engine, sent: 0 }
    }

    fn rewrite(&mut self, effects: Vec<Effect>) -> Vec<Effect> {
        let mut out = Vec::with_capacity(effects.len());
        for effect in effects {
            match effect {
                Effect::Broadcast(Message::Proposal(signed))
                    if signed.proposal.proposer == self.engine.id() =>
                {
                    let p = &signed.proposal;
                    let header = &p.block.header;
                    let other = self.engine.app().state().propose_block(
                        header.round,
                        header.proposer,
                        header.timestamp.saturating_add(1),
                        Vec::new(),
                    );
                    let twin = Proposal {
                        block: other,
                        ..p.clone()
                    }
                    .sign(self.engine.keypair());
                    self.sent += 1;
                    split_send(
                        &self.engine,
                        Message::Proposal(signed),
                        Message::Proposal(twin),
                        &mut out,
                    );
                }
                other => out.push(other),
            }
        }
        out
    }
}

impl Node for Equivocator {
    fn start(&mut self, now: u64) -> Vec<Effect> {
        let effects = self.engine.start(now);
        self.rewrite(effects)
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        let effects = self.engine.handle(input);
        self.rewrite(effects)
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

    fn equivocations_sent(&self) -> u64 {
        self.sent
    }

    fn behaviour(&self) -> &'static str {
        "equivocator"
    }
}
