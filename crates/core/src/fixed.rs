//! Fixed-point numbers for everything that is hashed, signed or must agree bit for bit on every
//! robot: no float ever reaches a hash.
//!
//! - [`Quality`]: a match quality or a fraction in [0, 1], as a `u16` in units of 1/10000
//!   ("basis points"), so 0..=10000.
//! - [`Stake`]: a stake amount as a `u64` in micro-units (1 stake = 1_000_000).
//!
//! Floats appear only where a value enters the scoring equations (`to_f64`), and the scoring
//! result is quantized back to integers before it decides anything on the ledger.

/// Units of [`Quality`] in 1.0.
pub const QUALITY_ONE: u16 = 10_000;
/// Micro-units of [`Stake`] in one stake unit.
pub const STAKE_UNIT: u64 = 1_000_000;

/// A quality or fraction in [0, 1], in units of 1/10000. Values above 10000 can be held (a
/// decoder is structural) but every validation refuses them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Quality(pub u16);

impl Quality {
    pub const ZERO: Quality = Quality(0);
    pub const ONE: Quality = Quality(QUALITY_ONE);

    /// Rounds a float in [0, 1] to the nearest unit; `None` for NaN or out of range.
    pub fn from_f64(value: f64) -> Option<Quality> {
        if !(0.0..=1.0).contains(&value) {
            return None;
        }
        // In range, so the product is within 0..=10000 and the cast is exact after rounding.
        Some(Quality((value * f64::from(QUALITY_ONE)).round() as u16))
    }

    /// The quality as a float: `units / 10000`, exactly the float a caller gets by rounding a
    /// float quality to 1/10000 and dividing (so both paths score the same bits).
    pub fn to_f64(self) -> f64 {
        f64::from(self.0) / f64::from(QUALITY_ONE)
    }

    /// True when within 0..=10000.
    pub fn is_valid(self) -> bool {
        self.0 <= QUALITY_ONE
    }

    /// `amount * self` rounded down, for fractions of stake (slashing).
    pub fn of_stake(self, amount: Stake) -> Stake {
        let product = u128::from(amount.0) * u128::from(self.0.min(QUALITY_ONE));
        // product / 10000 <= amount, so it fits in u64.
        Stake(u64::try_from(product / u128::from(QUALITY_ONE)).unwrap_or(u64::MAX))
    }
}

/// A stake amount in micro-units.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct Stake(pub u64);

impl Stake {
    pub const ZERO: Stake = Stake(0);

    /// Whole stake units to micro-units (saturating).
    pub fn from_units(units: u64) -> Stake {
        Stake(units.saturating_mul(STAKE_UNIT))
    }

    /// The stake in whole units, as a float (for reports and the planners).
    pub fn to_f64(self) -> f64 {
        self.0 as f64 / STAKE_UNIT as f64
    }

    pub fn saturating_add(self, other: Stake) -> Stake {
        Stake(self.0.saturating_add(other.0))
    }

    pub fn saturating_sub(self, other: Stake) -> Stake {
        Stake(self.0.saturating_sub(other.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Proves float conversion rounds to the nearest unit and refuses out-of-range input.
    #[test]
    fn quality_conversions() {
        assert_eq!(Quality::from_f64(0.5), Some(Quality(5000)));
        assert_eq!(Quality::from_f64(0.123_456), Some(Quality(1235)));
        assert_eq!(Quality::from_f64(1.0), Some(Quality::ONE));
        assert_eq!(Quality::from_f64(1.01), None);
        assert_eq!(Quality::from_f64(f64::NAN), None);
        assert!((Quality(2500).to_f64() - 0.25).abs() < 1e-12);
        assert!(!Quality(10_001).is_valid());
    }

    // Proves a fraction of stake rounds down and never exceeds the stake.
    #[test]
    fn fraction_of_stake() {
        assert_eq!(Quality(5000).of_stake(Stake(3)), Stake(1));
        assert_eq!(Quality::ONE.of_stake(Stake(u64::MAX)), Stake(u64::MAX));
        assert_eq!(Quality(60_000).of_stake(Stake(7)), Stake(7));
    }
}
