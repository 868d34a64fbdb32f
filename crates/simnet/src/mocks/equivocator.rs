//! A leader that signs two different blocks for one (height, round).

use crate::mocks::{Rewrite, Rewriting, split_send};
use navchain_consensus::Effect;
use navchain_consensus::EngineView;
use navchain_consensus::Message;
use navchain_consensus::messages::Proposal;

/// Runs an honest engine, but each of its own proposals goes out twice: the real block to one
/// half of the committee, and a second valid block (same height, one tick later) to the other.
pub type Equivocator = Rewriting<Equivocate>;

/// The rewriting of [`Equivocator`]; counts the conflicting pairs sent.
#[derive(Debug, Default)]
pub struct Equivocate {
    sent: u64,
}

impl Rewrite for Equivocate {
    const NAME: &'static str = "equivocator";

    fn rewrite(&mut self, engine: &dyn EngineView, effects: Vec<Effect>) -> Vec<Effect> {
        let mut out = Vec::with_capacity(effects.len());
        for effect in effects {
            match effect {
                Effect::Broadcast(Message::Proposal(signed))
                    if signed.proposal.proposer == engine.id() =>
                {
                    let p = &signed.proposal;
                    let header = &p.block.header;
                    let other = engine.state().propose_block(
                        header.round,
                        header.proposer,
                        header.timestamp.saturating_add(1),
                        Vec::new(),
                    );
                    let twin = Proposal {
                        block: other.into_inner(),
                        ..p.clone()
                    }
                    .sign(engine.keypair());
                    self.sent += 1;
                    split_send(
                        engine,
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

    fn equivocations_sent(&self) -> u64 {
        self.sent
    }
}
