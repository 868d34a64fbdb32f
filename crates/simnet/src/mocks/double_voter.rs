//! A committee member that signs two different votes for one (height, round, kind).

use crate::mocks::{Rewrite, Rewriting, split_send};
use navchain_consensus::Effect;
use navchain_consensus::EngineView;
use navchain_consensus::Message;
use navchain_core::Hash;
use navchain_ledger::votes::Vote;

/// Runs an honest engine, but each of its own votes goes out twice: the real one to one half of
/// the committee, and a conflicting one (nil for a block, a made-up block for nil) to the other.
pub type DoubleVoter = Rewriting<DoubleVote>;

/// The rewriting of [`DoubleVoter`]; counts the conflicting pairs sent.
#[derive(Debug, Default)]
pub struct DoubleVote {
    sent: u64,
}

impl Rewrite for DoubleVote {
    const NAME: &'static str = "double-voter";

    fn rewrite(&mut self, engine: &dyn EngineView, effects: Vec<Effect>) -> Vec<Effect> {
        let mut out = Vec::with_capacity(effects.len());
        for effect in effects {
            match effect {
                Effect::Broadcast(Message::Vote(signed)) if signed.vote.voter == engine.id() => {
                    let block = match signed.vote.block {
                        Some(_) => None,
                        None => Some(Hash::of(&signed.vote.round.to_le_bytes())),
                    };
                    let other = Vote {
                        block,
                        ..signed.vote
                    }
                    .sign(engine.keypair());
                    self.sent += 1;
                    split_send(
                        engine,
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

    fn equivocations_sent(&self) -> u64 {
        self.sent
    }
}
