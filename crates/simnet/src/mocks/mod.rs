//! Byzantine behaviours that attack the consensus protocol, each a [`Node`] around an honest
//! engine that rewrites (or drops) what the engine sends:
//! - [`equivocator::Equivocator`]: as leader, signs two different blocks for one round and
//!   sends one to each half of the committee;
//! - [`double_voter::DoubleVoter`]: signs two different votes for one round and kind;
//! - [`silent::Silent`]: sends nothing at all (a crashed node);
//! - [`withholder::Withholder`]: proposes but never lets its votes out;
//! - [`bad_signature::BadSignature`]: every proposal and vote it sends has a broken signature;
//! - [`replayer::Replayer`]: re-sends every finalized transaction (replays);
//! - [`twins::Twin`]: one of two nodes that run honest engines with one key.
//!
//! None of them is honest: the safety check holds only the others to agreement, and their
//! stake is what the tests keep below 1/3.

pub mod bad_signature;
pub mod double_voter;
pub mod equivocator;
pub mod replayer;
pub mod silent;
pub mod twins;
pub mod withholder;

use navchain_consensus::{Effect, EffectRewrite, EngineView, Input, Message, VerifiedRecord};
use navchain_core::RobotId;

use crate::net::{Node, SimEngine};

pub use bad_signature::BadSignature;
pub use double_voter::DoubleVoter;
pub use equivocator::Equivocator;
pub use replayer::Replayer;
pub use silent::Silent;
pub use twins::Twin;
pub use withholder::Withholder;

/// What a message-rewriting mock does to the effects of the honest engine it wraps.
pub trait Rewrite: Default {
    /// The behaviour's name in reports.
    const NAME: &'static str;
    /// The effects that actually go out, given what the honest engine asked for.
    fn rewrite(&mut self, engine: &dyn EngineView, effects: Vec<Effect>) -> Vec<Effect>;
    /// Conflicting pairs of signed messages sent so far.
    fn equivocations_sent(&self) -> u64 {
        0
    }
}

/// A Byzantine node: an honest engine whose every batch of effects (from `start` and from each
/// input) is passed through `R` before the host sees it. Never honest.
pub struct Rewriting<R: Rewrite> {
    engine: SimEngine,
    rewriter: R,
}

impl<R: Rewrite> Rewriting<R> {
    pub fn new(engine: SimEngine) -> Rewriting<R> {
        Rewriting {
            engine,
            rewriter: R::default(),
        }
    }
}

impl<R: Rewrite> Node for Rewriting<R> {
    fn start(&mut self, now: u64, restored: Option<VerifiedRecord>) -> Vec<Effect> {
        let effects = self.engine.start(now, restored);
        self.rewriter.rewrite(&self.engine, effects)
    }

    fn handle(&mut self, input: Input) -> Vec<Effect> {
        let effects = self.engine.handle(input);
        self.rewriter.rewrite(&self.engine, effects)
    }

    fn engine(&self) -> &SimEngine {
        &self.engine
    }

    fn is_honest(&self) -> bool {
        false
    }

    fn equivocations_sent(&self) -> u64 {
        self.rewriter.equivocations_sent()
    }

    fn behaviour(&self) -> &'static str {
        R::NAME
    }
}

/// The committee without `me`, split in two halves by position.
pub(crate) fn halves(engine: &dyn EngineView) -> (Vec<RobotId>, Vec<RobotId>) {
    let me = engine.id();
    let others: Vec<RobotId> = engine
        .committee()
        .members
        .iter()
        .map(|m| m.id)
        .filter(|id| *id != me)
        .collect();
    let mid = others.len().div_ceil(2);
    (others[..mid].to_vec(), others[mid..].to_vec())
}

/// Sends `a` to the first half of the committee and `b` to the second.
pub(crate) fn split_send(engine: &dyn EngineView, a: Message, b: Message, out: &mut Vec<Effect>) {
    let (first, second) = halves(engine);
    for to in first {
        out.push(Effect::Send {
            to,
            message: a.clone(),
        });
    }
    for to in second {
        out.push(Effect::Send {
            to,
            message: b.clone(),
        });
    }
}

/// Builds a mock by name (for the check command and scenarios): `equivocator`,
/// `double-voter`, `silent`, `withholder`, `bad-signature`, `replayer`.
pub fn by_name(name: &str, engine: SimEngine) -> Option<Box<dyn Node>> {
    Some(match name {
        "equivocator" => Box::new(Equivocator::new(engine)),
        "double-voter" => Box::new(DoubleVoter::new(engine)),
        "silent" => Box::new(Silent::new(engine)),
        "withholder" => Box::new(Withholder::new(engine)),
        "bad-signature" => Box::new(BadSignature::new(engine)),
        "replayer" => Box::new(Replayer::new(engine)),
        _ => return None,
    })
}

/// A message-rewriting behaviour as the real node takes it (`navchain node --byzantine NAME`,
/// for testnets): the same rewriting the simulated network's mock runs.
struct NodeRewrite<R: Rewrite>(R);

impl<R: Rewrite + Send> EffectRewrite for NodeRewrite<R> {
    fn name(&self) -> &'static str {
        R::NAME
    }

    fn rewrite(&mut self, engine: &dyn EngineView, effects: Vec<Effect>) -> Vec<Effect> {
        self.0.rewrite(engine, effects)
    }
}

/// The rewriting behaviours a real node can run, by name: `equivocator`, `double-voter`,
/// `withholder`, `bad-signature` (the others are not rewritings of an honest engine's
/// effects: a silent robot is a node that does not run).
pub fn rewriter_by_name(name: &str) -> Option<Box<dyn EffectRewrite>> {
    Some(match name {
        "equivocator" => Box::new(NodeRewrite(equivocator::Equivocate::default())),
        "double-voter" => Box::new(NodeRewrite(double_voter::DoubleVote::default())),
        "withholder" => Box::new(NodeRewrite(withholder::Withhold)),
        "bad-signature" => Box::new(NodeRewrite(bad_signature::CorruptSignatures)),
        _ => return None,
    })
}

/// The names [`rewriter_by_name`] knows.
pub const NODE_BEHAVIOURS: [&str; 4] =
    ["equivocator", "double-voter", "withholder", "bad-signature"];

/// The names [`by_name`] knows.
pub const BEHAVIOURS: [&str; 6] = [
    "equivocator",
    "double-voter",
    "silent",
    "withholder",
    "bad-signature",
    "replayer",
];
