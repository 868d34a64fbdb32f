//! The genesis: the robots (keys and initial stakes) and the landmarks of the world.
//!
//! Robot ids are positions in `robots`. The chain's identity is [`genesis_hash`], blake3 of the
//! genesis bytes followed by the config bytes; it is the `parent` of block 1, so two nodes with
//! different genesis or different rules can never accept each other's blocks.

use serde::{Deserialize, Serialize};

use crate::codec::{Decode, Encode, Reader, put_list, put_u32, put_version};
use crate::config::LedgerConfig;
use crate::crypto::PublicKey;
use crate::error::{DecodeError, LedgerError, Result};
use navchain_core::Hash;
use navchain_core::fixed::{Quality, Stake};

/// Most robots a genesis may list.
pub const ROBOTS_MAX: u32 = 65_536;
/// Most landmarks a world may have.
pub const LANDMARKS_MAX: u32 = 1 << 20;

/// One robot at genesis.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GenesisRobot {
    /// The robot's ed25519 public key, hex in JSON.
    #[serde(with = "hex_key")]
    pub key: PublicKey,
    /// Initial stake, micro-units.
    pub stake: Stake,
}

/// The genesis state.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Genesis {
    pub robots: Vec<GenesisRobot>,
    /// m: landmarks are numbered 0..landmark_count.
    pub landmark_count: u32,
    /// d_k per landmark in 1/10000 units; empty means every d_k = 1.
    #[serde(default)]
    pub distinctiveness_bps: Vec<u16>,
}

impl Genesis {
    /// Checks counts, keys, stakes and distinctiveness; names what is wrong.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason: String| Err(LedgerError::InvalidGenesis { reason });
        if self.robots.is_empty() || self.robots.len() > ROBOTS_MAX as usize {
            return bad(format!(
                "robots: {} listed, need 1..={ROBOTS_MAX}",
                self.robots.len()
            ));
        }
        if self.landmark_count > LANDMARKS_MAX {
            return bad(format!(
                "landmark_count {} exceeds {LANDMARKS_MAX}",
                self.landmark_count
            ));
        }
        let d = &self.distinctiveness_bps;
        if !d.is_empty() && d.len() != self.landmark_count as usize {
            return bad(format!(
                "distinctiveness_bps has {} entries, landmark_count is {}",
                d.len(),
                self.landmark_count
            ));
        }
        if let Some(k) = d.iter().position(|&v| v == 0 || !Quality(v).is_valid()) {
            return bad(format!(
                "distinctiveness_bps[{k}] = {} is outside 1..=10000",
                d[k]
            ));
        }
        let mut total = 0u64;
        let mut seen = std::collections::BTreeSet::new();
        for (i, robot) in self.robots.iter().enumerate() {
            robot
                .key
                .to_verifying_key()
                .map_err(|_| LedgerError::InvalidGenesis {
                    reason: format!("robots[{i}].key {} is not a valid ed25519 key", robot.key),
                })?;
            if !seen.insert(robot.key) {
                return bad(format!("robots[{i}].key {} is listed twice", robot.key));
            }
            total = total
                .checked_add(robot.stake.0)
                .ok_or(LedgerError::InvalidGenesis {
                    reason: format!("robots[{i}].stake: total stake overflows u64"),
                })?;
        }
        if total == 0 {
            return bad("total stake is 0".to_string());
        }
        Ok(())
    }

    /// d_k of landmark `k` (1 when the genesis lists none).
    pub fn distinctiveness(&self, k: u32) -> Quality {
        self.distinctiveness_bps
            .get(k as usize)
            .map_or(Quality::ONE, |&v| Quality(v))
    }
}

/// The hash that stands for height 0: blake3(genesis bytes || config bytes).
pub fn genesis_hash(genesis: &Genesis, config: &LedgerConfig) -> Hash {
    let mut bytes = genesis.to_bytes();
    config.encode(&mut bytes);
    Hash::of(&bytes)
}

impl Encode for GenesisRobot {
    fn encode(&self, out: &mut Vec<u8>) {
        self.key.encode(out);
        self.stake.encode(out);
    }
}

impl Decode for GenesisRobot {
    fn decode(r: &mut Reader<'_>) -> std::result::Result<Self, DecodeError> {
        Ok(GenesisRobot {
            key: PublicKey::decode(r)?,
            stake: Stake::decode(r)?,
        })
    }
}

impl Encode for Genesis {
    fn encode(&self, out: &mut Vec<u8>) {
        put_version(out);
        put_list(out, &self.robots);
        put_u32(out, self.landmark_count);
        put_list(out, &self.distinctiveness_bps);
    }
}

impl Decode for Genesis {
    fn decode(r: &mut Reader<'_>) -> std::result::Result<Self, DecodeError> {
        r.version("genesis")?;
        Ok(Genesis {
            robots: r.list(ROBOTS_MAX, "genesis robots")?,
            landmark_count: r.u32("landmark_count")?,
            distinctiveness_bps: r.list(LANDMARKS_MAX, "distinctiveness_bps")?,
        })
    }
}

/// Serde for a public key as 64 hex characters.
mod hex_key {
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    use crate::crypto::PublicKey;

    pub fn serialize<S: Serializer>(key: &PublicKey, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&key.to_hex())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<PublicKey, D::Error> {
        let text = String::deserialize(d)?;
        PublicKey::from_hex(&text)
            .ok_or_else(|| D::Error::custom(format!("key {text:?} is not 64 hex characters")))
    }
}
