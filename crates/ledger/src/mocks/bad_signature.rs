//! A node whose proposals and votes all carry broken signatures.

use crate::consensus::{Effect, Engine, Input, LedgerApp};
use crate::messages::Message;
use crate::simnet::Node;

/// Runs an honest engine and flips one bit of the signature of every proposal, vote and gossip
/// entry it sends; honest nodes must drop them all.
pub struct BadSignature {
    engine: Engine<LedgerApp>,
}

impl BadSignature {
    pub fn new(engine: Engine<LedgerApp>) -> BadSignature {
        BadSignature { engine }
    }
}

fn corrupt(message: Message) -> Message {
    match message {
        Message::Proposal(mut p) => {
            p.signature.0[0] ^= 1;
            Message::Proposal(p)
        }
        Message::Vote(mut v) => {
            v.signature.0[0] ^= 1;
            Message::Vote(v)
        }
        Message::Gossip(mut g) => {
            for v in &mut g.votes {
                v.signature.0[0] ^= 1;
            }
            for p in &mut g.proposals {
                p.signature.0[0] ^= 1;
            }
            Message::Gossip(g)
        }
        other => other,
    }
}

fn rewrite(effects: Vec<Effect>) -> Vec<Effect> {
    effects
        .into_iter()
        .map(|effect| match effect {
            Effect::Broadcast(message) => Effect::Broadcast(corrupt(message)),
            Effect::Send { to, message } => Effect::Send {
                to,
                message: corrupt(message),
            },
            other => other,
        })
        .collect()
}

impl Node for BadSignature {
    fn start(&mut self, now: u64) -> Vec<Effect> {
        rewrite(self.engine.start(now))
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        rewrite(self.engine.handle(input))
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
        "bad-signature"
    }
}
