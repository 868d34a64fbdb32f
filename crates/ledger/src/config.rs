//! Ledger rules every node must share: committee size, the Proof-of-Navigation mix `beta`,
//! bounds (mempool, block size), the alpha window, and the stake rules.
//!
//! Every field is an integer (fixed-point where it is a fraction), because the config is hashed
//! into the genesis hash (`genesis::genesis_hash`): two nodes with different rules are on
//! different chains. The stake rules are explained in docs/PROTOCOL.md (section "State and stake rules").

use serde::{Deserialize, Serialize};

use crate::block::BLOCK_TXS_MAX;
use crate::codec::{Decode, Encode, Reader, put_u16, put_u32, put_u64, put_version};
use crate::committee::COMMITTEE_SIZE_MAX;
use crate::error::{DecodeError, LedgerError, Result};
use navchain_core::fixed::{QUALITY_ONE, Quality, Stake};

/// Largest mempool the config may ask for.
pub const MEMPOOL_CAPACITY_MAX: u32 = 1_000_000;
/// Longest alpha window the config may ask for, in blocks.
pub const ALPHA_WINDOW_BLOCKS_MAX: u64 = 100_000;
/// Longest outcome window the config may ask for, in blocks.
pub const OUTCOME_WINDOW_BLOCKS_MAX: u64 = 100_000;
/// Longest unbonding delay the config may ask for, in blocks.
pub const UNBOND_DELAY_BLOCKS_MAX: u64 = 1_000_000;
/// The cap on the Assist count in alpha: `alpha_ij = min(count, ALPHA_LEVELS) / ALPHA_LEVELS`.
pub const ALPHA_LEVELS: u32 = 10;

/// The shared ledger rules. Defaults follow DESIGN.md and issue #3.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LedgerConfig {
    /// K: only the top K robots by stake vote (ties broken by lower robot id).
    pub committee_size: u32,
    /// beta in `weight_i = (1-beta) W(r_i) + beta N(r_i)/sum N`, in units of 1/10000.
    pub beta_bps: u16,
    /// Most transactions a mempool holds.
    pub mempool_capacity: u32,
    /// B: most transactions in one block; a block is proposed when the mempool holds B.
    #[serde(alias = "block_max_txs")]
    pub block_txs_max: u32,
    /// T: a block is proposed after this many ticks even when fewer than B transactions wait.
    pub block_interval_ticks: u64,
    /// Alpha counts confirmed Assist transactions in the last this-many blocks.
    pub alpha_window_blocks: u64,
    /// Stake gained by each helper on a chain whose NavOutcome is `Reached`, micro-units.
    pub reward_helper_micro: u64,
    /// Stake lost by the robot whose landmark claim a failed NavOutcome contradicts.
    pub penalty_contradicted_micro: u64,
    /// Fraction of the offender's stake slashed by one piece of evidence, 1/10000 units.
    pub slash_bps: u16,
    /// W: the window of the outcome rules, in blocks. A reporter's false-claim report counts
    /// against a claimant at most once in any W consecutive blocks.
    pub outcome_window_blocks: u64,
    /// Least stake a navigator must hold for its reports of false claims to count (its bond);
    /// a robot with less moves no one's stake by reporting.
    pub report_bond_micro: u64,
    /// b: a counted report takes `b * s_c * s_r / S` from the claimant (s_c its stake, s_r the
    /// reporter's, S the team's total), at most `penalty_contradicted_micro`; 1/10000 units.
    /// Reporters holding a stake fraction f so take at most `b * f` of a robot's stake in any
    /// W blocks (docs/PROTOCOL.md, "Outcome rules").
    pub blame_bps: u16,
    /// Least bond a `Member` join must move to the new identity (micro-units, at least 1):
    /// an identity never exists without stake (docs/PROTOCOL.md, "Membership").
    pub join_bond_micro: u64,
    /// Blocks a leaving robot's stake stays unbonding, and slashable, before `Unbond` may take
    /// it out.
    pub unbond_delay_blocks: u64,
    /// Conviction: when the distinct reporters counted against a claimant within the window
    /// come to hold more than 1/3 of the stake (so at least one of them is honest while the
    /// faulty stake is under 1/3), the claimant loses this fraction of its stake, 1/10000
    /// units (docs/PROTOCOL.md, "Outcome rules", rule 6). 0 turns conviction off.
    pub convict_bps: u16,
}

impl Default for LedgerConfig {
    fn default() -> Self {
        LedgerConfig {
            committee_size: 100,
            beta_bps: 5_000,
            mempool_capacity: 10_000,
            block_txs_max: 1_000,
            block_interval_ticks: 10,
            alpha_window_blocks: 100,
            reward_helper_micro: 10_000,
            penalty_contradicted_micro: 50_000,
            slash_bps: 5_000,
            outcome_window_blocks: 50,
            report_bond_micro: 1_000_000,
            blame_bps: 1_500,
            join_bond_micro: 1_000_000,
            unbond_delay_blocks: 100,
            convict_bps: 9_000,
        }
    }
}

impl LedgerConfig {
    pub fn beta(&self) -> Quality {
        Quality(self.beta_bps)
    }

    pub fn slash_fraction(&self) -> Quality {
        Quality(self.slash_bps)
    }

    pub fn reward_helper(&self) -> Stake {
        Stake(self.reward_helper_micro)
    }

    pub fn penalty_contradicted(&self) -> Stake {
        Stake(self.penalty_contradicted_micro)
    }

    pub fn report_bond(&self) -> Stake {
        Stake(self.report_bond_micro)
    }

    /// Checks every bound; names the first field that is wrong.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason| Err(LedgerError::InvalidConfig { field, reason });
        if self.committee_size == 0 || self.committee_size > COMMITTEE_SIZE_MAX {
            return bad("committee_size", "must be within 1..=10000");
        }
        if self.beta_bps > QUALITY_ONE {
            return bad("beta_bps", "must be within 0..=10000");
        }
        if self.slash_bps > QUALITY_ONE {
            return bad("slash_bps", "must be within 0..=10000");
        }
        if self.mempool_capacity == 0 || self.mempool_capacity > MEMPOOL_CAPACITY_MAX {
            return bad("mempool_capacity", "must be within 1..=1000000");
        }
        if self.block_txs_max == 0 || self.block_txs_max > BLOCK_TXS_MAX {
            return bad("block_txs_max", "must be within 1..=65536");
        }
        if self.block_interval_ticks == 0 {
            return bad("block_interval_ticks", "must be at least 1");
        }
        if self.alpha_window_blocks == 0 || self.alpha_window_blocks > ALPHA_WINDOW_BLOCKS_MAX {
            return bad("alpha_window_blocks", "must be within 1..=100000");
        }
        if self.outcome_window_blocks == 0 || self.outcome_window_blocks > OUTCOME_WINDOW_BLOCKS_MAX
        {
            return bad("outcome_window_blocks", "must be within 1..=100000");
        }
        if self.convict_bps > QUALITY_ONE {
            return bad("convict_bps", "must be within 0..=10000");
        }
        if self.blame_bps > QUALITY_ONE {
            return bad("blame_bps", "must be within 0..=10000");
        }
        if self.join_bond_micro == 0 {
            return bad("join_bond_micro", "must be at least 1");
        }
        if self.unbond_delay_blocks == 0 || self.unbond_delay_blocks > UNBOND_DELAY_BLOCKS_MAX {
            return bad("unbond_delay_blocks", "must be within 1..=1000000");
        }
        Ok(())
    }
}

impl Encode for LedgerConfig {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_u32(out, self.committee_size);
        put_u16(out, self.beta_bps);
        put_u32(out, self.mempool_capacity);
        put_u32(out, self.block_txs_max);
        put_u64(out, self.block_interval_ticks);
        put_u64(out, self.alpha_window_blocks);
        put_u64(out, self.reward_helper_micro);
        put_u64(out, self.penalty_contradicted_micro);
        put_u16(out, self.slash_bps);
        put_u64(out, self.outcome_window_blocks);
        put_u64(out, self.report_bond_micro);
        put_u16(out, self.blame_bps);
        put_u64(out, self.join_bond_micro);
        put_u64(out, self.unbond_delay_blocks);
        put_u16(out, self.convict_bps);
    }
}

impl Decode for LedgerConfig {
    fn decode(r: &mut Reader<'_>) -> std::result::Result<Self, DecodeError> {
        r.version("ledger config")?;
        Ok(LedgerConfig {
            committee_size: r.u32("committee_size")?,
            beta_bps: r.u16("beta_bps")?,
            mempool_capacity: r.u32("mempool_capacity")?,
            block_txs_max: r.u32("block_txs_max")?,
            block_interval_ticks: r.u64("block_interval_ticks")?,
            alpha_window_blocks: r.u64("alpha_window_blocks")?,
            reward_helper_micro: r.u64("reward_helper_micro")?,
            penalty_contradicted_micro: r.u64("penalty_contradicted_micro")?,
            slash_bps: r.u16("slash_bps")?,
            outcome_window_blocks: r.u64("outcome_window_blocks")?,
            report_bond_micro: r.u64("report_bond_micro")?,
            blame_bps: r.u16("blame_bps")?,
            join_bond_micro: r.u64("join_bond_micro")?,
            unbond_delay_blocks: r.u64("unbond_delay_blocks")?,
            convict_bps: r.u16("convict_bps")?,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::codec::from_bytes;

    // Proves the defaults are valid and a bad field is named.
    #[test]
    fn defaults_valid_and_bad_field_named() {
        let config = LedgerConfig::default();
        config.validate().unwrap();
        assert_eq!(
            from_bytes::<LedgerConfig>(&config.to_bytes()).unwrap(),
            config
        );
        let bad = LedgerConfig {
            beta_bps: 10_001,
            ..LedgerConfig::default()
        };
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.contains("beta_bps"), "{err}");
    }
}
