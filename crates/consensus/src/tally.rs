//! Vote tallies for one height: who voted what in each round, and how much power stands behind
//! each value.
//!
//! The keeper is generic over the stored vote `V` (the engine stores signed votes, so that a
//! certificate or an equivocation proof can be cut straight out of the tally). Voters are
//! robot ids; the engine takes only verified votes of committee members.

use std::collections::BTreeMap;

use navchain_core::{Hash, RobotId};
use navchain_ledger::committee::is_quorum;
use navchain_ledger::votes::VoteKind;

/// A block hash, or `None` for a vote for nil.
pub type VoteValue = Option<Hash>;

/// Most distinct values one voter's votes are counted for in one (round, kind). An honest voter
/// has one; an equivocator's second vote still counts for its value (safe: two quorums for
/// different values then still share more than 1/3 of the power, so an honest voter), which
/// keeps a polka that an equivocator took part in provable to everyone. The bound keeps a
/// faulty voter from making us store unboundedly many votes.
pub const VOTER_VALUES_MAX: usize = 3;

/// What happened when a vote was added.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AddOutcome<V> {
    /// First vote of this voter for this (round, kind): counted.
    Counted,
    /// The same vote again (a duplicate delivery or a rebroadcast): ignored.
    Duplicate,
    /// The voter already voted for another value in this (round, kind). The new vote is
    /// counted for its value (up to [`VOTER_VALUES_MAX`] values) but not again in the
    /// voter's total; the first vote is handed back so that the caller can build an
    /// equivocation proof.
    Conflict(V),
}

/// The votes of one kind in one round.
#[derive(Debug, Clone)]
pub struct KindTally<V> {
    /// voter -> the values it voted for, first first, with the stored votes.
    by_voter: BTreeMap<RobotId, Vec<(VoteValue, V)>>,
    /// value -> power that voted for it.
    power_by_value: BTreeMap<VoteValue, u64>,
    /// power of the distinct voters of this kind, whatever the value.
    power_any: u64,
}

impl<V> Default for KindTally<V> {
    fn default() -> Self {
        KindTally {
            by_voter: BTreeMap::new(),
            power_by_value: BTreeMap::new(),
            power_any: 0,
        }
    }
}

impl<V: Clone> KindTally<V> {
    fn add(&mut self, voter: RobotId, power: u64, value: VoteValue, vote: V) -> AddOutcome<V> {
        let entry = self.by_voter.entry(voter).or_default();
        if entry.iter().any(|(v, _)| *v == value) {
            return AddOutcome::Duplicate;
        }
        let first = entry.first().map(|(_, vote)| vote.clone());
        if entry.len() >= VOTER_VALUES_MAX {
            return match first {
                Some(first) => AddOutcome::Conflict(first),
                None => AddOutcome::Duplicate,
            };
        }
        entry.push((value, vote));
        *self.power_by_value.entry(value).or_insert(0) += power;
        match first {
            Some(first) => AddOutcome::Conflict(first),
            None => {
                self.power_any += power;
                AddOutcome::Counted
            }
        }
    }

    /// Power that voted for exactly `value`.
    pub fn power_for(&self, value: &VoteValue) -> u64 {
        self.power_by_value.get(value).copied().unwrap_or(0)
    }

    /// Power of the distinct voters, whatever they voted for.
    pub fn power_any(&self) -> u64 {
        self.power_any
    }

    /// The block hash (not nil) that holds a quorum, if any. At most one can while faulty power
    /// is below 1/3, and a keeper that sees two takes the smallest, deterministically.
    pub fn quorum_block(&self, total_power: u64) -> Option<Hash> {
        self.power_by_value
            .iter()
            .find(|(value, power)| value.is_some() && is_quorum(**power, total_power))
            .and_then(|(value, _)| *value)
    }

    /// The stored votes for exactly `value`, in voter order (one per voter).
    pub fn votes_for(&self, value: &VoteValue) -> Vec<V> {
        self.by_voter
            .values()
            .filter_map(|votes| {
                votes
                    .iter()
                    .find(|(v, _)| v == value)
                    .map(|(_, vote)| vote.clone())
            })
            .collect()
    }

    /// Every stored vote of this kind, in voter order.
    pub fn all_votes(&self) -> Vec<V> {
        self.by_voter
            .values()
            .flat_map(|votes| votes.iter().map(|(_, vote)| vote.clone()))
            .collect()
    }

    /// Whether this voter's vote for `value` is held.
    pub fn holds(&self, voter: RobotId, value: &VoteValue) -> bool {
        self.by_voter
            .get(&voter)
            .is_some_and(|votes| votes.iter().any(|(v, _)| v == value))
    }

    /// Whether this voter has a vote here.
    pub fn has_voted(&self, voter: RobotId) -> bool {
        self.by_voter.contains_key(&voter)
    }
}

/// All votes of one round.
#[derive(Debug, Clone)]
pub struct RoundTally<V> {
    pub prevotes: KindTally<V>,
    pub precommits: KindTally<V>,
    /// voter -> power, for every author of a vote in this round (the round-skip rule).
    authors: BTreeMap<RobotId, u64>,
    author_power: u64,
}

impl<V> Default for RoundTally<V> {
    fn default() -> Self {
        RoundTally {
            prevotes: KindTally::default(),
            precommits: KindTally::default(),
            authors: BTreeMap::new(),
            author_power: 0,
        }
    }
}

impl<V: Clone> RoundTally<V> {
    pub fn kind(&self, kind: VoteKind) -> &KindTally<V> {
        match kind {
            VoteKind::Prevote => &self.prevotes,
            VoteKind::Precommit => &self.precommits,
        }
    }

    /// Power of the distinct authors of any message in this round.
    pub fn author_power(&self) -> u64 {
        self.author_power
    }

    fn note_author(&mut self, voter: RobotId, power: u64) {
        if self.authors.insert(voter, power).is_none() {
            self.author_power += power;
        }
    }
}

/// Votes of every round of one height. Rounds are bounded by the engine (it drops votes for
/// rounds too far ahead, see `consensus::ROUNDS_AHEAD_MAX`).
#[derive(Debug, Clone)]
pub struct VoteKeeper<V> {
    rounds: BTreeMap<u32, RoundTally<V>>,
}

impl<V> Default for VoteKeeper<V> {
    fn default() -> Self {
        VoteKeeper {
            rounds: BTreeMap::new(),
        }
    }
}

impl<V: Clone> VoteKeeper<V> {
    /// Add one (already signature-checked) vote.
    pub fn add(
        &mut self,
        round: u32,
        kind: VoteKind,
        voter: RobotId,
        power: u64,
        value: VoteValue,
        vote: V,
    ) -> AddOutcome<V> {
        let tally = self.rounds.entry(round).or_default();
        let outcome = match kind {
            VoteKind::Prevote => tally.prevotes.add(voter, power, value, vote),
            VoteKind::Precommit => tally.precommits.add(voter, power, value, vote),
        };
        if matches!(outcome, AddOutcome::Counted) {
            tally.note_author(voter, power);
        }
        outcome
    }

    /// Record that `voter` sent some message (a proposal) in `round`, for the round-skip rule.
    pub fn note_author(&mut self, round: u32, voter: RobotId, power: u64) {
        self.rounds
            .entry(round)
            .or_default()
            .note_author(voter, power);
    }

    pub fn round(&self, round: u32) -> Option<&RoundTally<V>> {
        self.rounds.get(&round)
    }

    /// Rounds that hold any message, in increasing order.
    pub fn rounds(&self) -> impl Iterator<Item = (&u32, &RoundTally<V>)> {
        self.rounds.iter()
    }

    /// Power that voted `kind` for `value` in `round`.
    pub fn power_for(&self, round: u32, kind: VoteKind, value: &VoteValue) -> u64 {
        self.rounds
            .get(&round)
            .map(|t| t.kind(kind).power_for(value))
            .unwrap_or(0)
    }

    /// Power that voted `kind` in `round`, whatever for.
    pub fn power_any(&self, round: u32, kind: VoteKind) -> u64 {
        self.rounds
            .get(&round)
            .map(|t| t.kind(kind).power_any())
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_conflict_hands_back_the_first_vote() {
        // A second, different vote of one voter is reported as a conflict with the first vote.
        let mut keeper: VoteKeeper<&'static str> = VoteKeeper::default();
        let a = Some(Hash([1u8; 32]));
        let b = Some(Hash([2u8; 32]));
        assert_eq!(
            keeper.add(0, VoteKind::Prevote, RobotId(7), 10, a, "first"),
            AddOutcome::Counted
        );
        assert_eq!(
            keeper.add(0, VoteKind::Prevote, RobotId(7), 10, a, "again"),
            AddOutcome::Duplicate
        );
        assert_eq!(
            keeper.add(0, VoteKind::Prevote, RobotId(7), 10, b, "second"),
            AddOutcome::Conflict("first")
        );
        // The conflicting vote counts for its own value, but the voter only once in total.
        assert_eq!(keeper.power_for(0, VoteKind::Prevote, &a), 10);
        assert_eq!(keeper.power_for(0, VoteKind::Prevote, &b), 10);
        assert_eq!(keeper.power_any(0, VoteKind::Prevote), 10);
        // A precommit of the same voter is a different kind, not a conflict.
        assert_eq!(
            keeper.add(0, VoteKind::Precommit, RobotId(7), 10, b, "pc"),
            AddOutcome::Counted
        );
        assert_eq!(keeper.round(0).map(|r| r.author_power()), Some(10));
    }

    #[test]
    fn quorum_block_ignores_nil() {
        // A nil quorum is not a block quorum.
        let mut keeper: VoteKeeper<()> = VoteKeeper::default();
        for voter in 0..3 {
            keeper.add(1, VoteKind::Precommit, RobotId(voter), 1, None, ());
        }
        let round = keeper.round(1).map(|r| r.precommits.quorum_block(4));
        assert_eq!(round, Some(None));
        keeper.add(1, VoteKind::Prevote, RobotId(0), 1, Some(Hash([9; 32])), ());
        keeper.add(1, VoteKind::Prevote, RobotId(1), 1, Some(Hash([9; 32])), ());
        keeper.add(1, VoteKind::Prevote, RobotId(2), 1, Some(Hash([9; 32])), ());
        assert_eq!(
            keeper.round(1).and_then(|r| r.prevotes.quorum_block(4)),
            Some(Hash([9; 32]))
        );
    }
}
