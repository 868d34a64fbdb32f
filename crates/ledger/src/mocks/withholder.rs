//! A committee member that proposes but keeps its votes to itself.

use crate::consensus::{Effect, Engine, Input, LedgerApp};
use crate::messages::Message;
use crate::simnet::Node;

/// Runs an honest engine and drops every vote it would send (also from its gossip bundles), so
/// its power is missing from every quorum.
pub struct Withholder {
    engine: Engine<LedgerApp>,
}

impl Withholder {
    pub fn new(engine: Engine<LedgerApp>) -> Withholder {
        Withholder { engine }
    }

    fn rewrite(&self, effects: Vec<Effect>) -> Vec<Effect> {
        let me = self.engine.id();
        effects
            .into_iter()
            .filter_map(|effect| match effect {
                Effect::Broadcast(Message::Vote(_)) => None,
                Effect::Send {
                    to,
                    message: Message::Gossip(mut gossip),
                } => {
                    gossip.votes.retain(|v| v.vote.voter != me);
                    Some(Effect::Send {
                        to,
                        message: Message::Gossip(gossip),
                    })
                }
                other => Some(other),
            })
            .collect()
    }
}

impl Node for Withholder {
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

    fn behaviour(&self) -> &'static str {
        "withholder"
    }
}
