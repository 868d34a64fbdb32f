//! A committee member that proposes but keeps its votes to itself.

use crate::mocks::{Rewrite, Rewriting};
use navchain_consensus::Effect;
use navchain_consensus::EngineView;
use navchain_consensus::Message;

/// Runs an honest engine and drops every vote it would send (also from its gossip bundles), so
/// its power is missing from every quorum.
pub type Withholder = Rewriting<Withhold>;

/// The rewriting of [`Withholder`].
#[derive(Debug, Default)]
pub struct Withhold;

impl Rewrite for Withhold {
    const NAME: &'static str = "withholder";

    fn rewrite(&mut self, engine: &dyn EngineView, effects: Vec<Effect>) -> Vec<Effect> {
        let me = engine.id();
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
