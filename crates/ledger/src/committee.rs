//! The committee that votes on a block: the top K robots by stake, each with its stake as voting
//! power, and what "more than 2/3 of the power" means.

use navchain_core::{RobotId, Stake};

use crate::crypto::PublicKey;

/// Largest committee the config may ask for.
pub const COMMITTEE_SIZE_MAX: u32 = 10_000;

/// A voting committee member.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Member {
    pub id: RobotId,
    pub key: PublicKey,
    pub power: u64,
}

/// The top K robots by stake (ties: lower id first), listed by id ascending. Only robots with a
/// positive stake are members.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Committee {
    pub members: Vec<Member>,
    pub total_power: u64,
}

impl Committee {
    /// The top `size` of `robots` (id, key, stake) by stake, ties to the lower id, listed by id;
    /// only robots with a positive stake are members.
    pub fn top_by_stake(
        robots: impl Iterator<Item = (RobotId, PublicKey, Stake)>,
        size: u32,
    ) -> Committee {
        let mut ranked: Vec<(RobotId, PublicKey, Stake)> =
            robots.filter(|(_, _, stake)| stake.0 > 0).collect();
        ranked.sort_by(|(ia, _, a), (ib, _, b)| b.cmp(a).then(ia.cmp(ib)));
        ranked.truncate(size as usize);
        ranked.sort_by_key(|(id, _, _)| *id);
        let members: Vec<Member> = ranked
            .into_iter()
            .map(|(id, key, stake)| Member {
                id,
                key,
                power: stake.0,
            })
            .collect();
        let total_power = members
            .iter()
            .fold(0u64, |sum, m| sum.saturating_add(m.power));
        Committee {
            members,
            total_power,
        }
    }

    pub fn member(&self, id: RobotId) -> Option<&Member> {
        self.members
            .binary_search_by_key(&id, |m| m.id)
            .ok()
            .and_then(|i| self.members.get(i))
    }

    pub fn is_member(&self, id: RobotId) -> bool {
        self.member(id).is_some()
    }

    /// Voting power of `id` (0 for non-members).
    pub fn power_of(&self, id: RobotId) -> u64 {
        self.member(id).map_or(0, |m| m.power)
    }

    /// The least power that is more than 2/3 of the total: `floor(2 total / 3) + 1`.
    pub fn quorum(&self) -> u64 {
        let two_thirds = u128::from(self.total_power) * 2 / 3;
        u64::try_from(two_thirds + 1).unwrap_or(u64::MAX)
    }

    /// True when `power` is more than 2/3 of the total.
    pub fn is_quorum(&self, power: u64) -> bool {
        is_quorum(power, self.total_power)
    }

    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }
}

/// More than 2/3 of the total power: `3 * power > 2 * total`. Written in u128 so that it cannot
/// overflow whatever the stakes.
pub fn is_quorum(power: u64, total_power: u64) -> bool {
    3 * u128::from(power) > 2 * u128::from(total_power)
}

/// More than 1/3 of the total power: at least one honest member is among them.
pub fn is_one_third(power: u64, total_power: u64) -> bool {
    3 * u128::from(power) > u128::from(total_power)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quorum_needs_strictly_more_than_two_thirds() {
        // Exactly 2/3 is not enough, one unit more is.
        assert!(!is_quorum(2, 3));
        assert!(is_quorum(3, 4));
        assert!(!is_quorum(66, 99));
        assert!(is_quorum(67, 99));
        assert!(!is_one_third(1, 3));
        assert!(is_one_third(2, 4));
        assert!(is_quorum(u64::MAX, u64::MAX));
    }
}
