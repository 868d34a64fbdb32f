//! A node whose proposals and votes all carry broken signatures.

use crate::mocks::{Rewrite, Rewriting};
use navchain_consensus::Effect;
use navchain_consensus::EngineView;
use navchain_consensus::Message;

/// Runs an honest engine and flips one bit of the signature of every proposal, vote and gossip
/// entry it sends; honest nodes must drop them all.
pub type BadSignature = Rewriting<CorruptSignatures>;

/// The rewriting of [`BadSignature`].
#[derive(Debug, Default)]
pub struct CorruptSignatures;

impl Rewrite for CorruptSignatures {
    const NAME: &'static str = "bad-signature";

    fn rewrite(&mut self, _engine: &dyn EngineView, effects: Vec<Effect>) -> Vec<Effect> {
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
