//! A committee member that signs two different votes for one (height, round, kind).

use crate::consensus::{Effect, Engine, Input, LedgerApp};
use crate::crypto::Hash;
use crate::messages::{Message, Vote};
use crate::mocks::split_send;
use crate::simnet::Node;

/// Runs an honest engine, but each of its own votes goes out twice: the real one to one half of
/// the committee, and a conflicting one (nil for a block, a made-up block for nil) to the other.
pub struct DoubleVoter {
    engine: Engine<LedgerApp>,
    sent: u64,
}

impl DoubleVoter {
    pub fn new(engine: Engine<LedgerApp>) -> DoubleVoter {
        DoubleVoter { engine, sent: 0 }
    }

    fn rewrite(&mut self, effects: Vec<Effect>) -> Vec<Effect> {
        let mut out = Vec::with_capacity(effects.len());
        for effect in effects {
            match effect {
                Effect::Broadcast(Message::Vote(signed))
                    if signed.vote.voter == self.engine.id() =>
                {
                    let block = match signed.vote.block {
                        Some(_) => None,
                        None => Some(Hash::of(&signed.vote.round.to_le_bytes())),
                    };
                    let other = Vote {
                        block,
                        ..signed.vote
                    }
                    .sign(self.engine.keypair());
                    self.sent += 1;
                    split_send(
                        &self.engine,
                        Message::Vote(signed),
                        Message::Vote(other),
                        &mut out,
                    );
                }
                other => out.push(other),
            }
        }
        out
    }
}

impl Node for DoubleVoter {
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
        "double-voter"
    }
}
