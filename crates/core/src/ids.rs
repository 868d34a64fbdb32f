//! The identities every crate shares: robots, landmarks and digests.
//!
//! [`RobotId`] and [`LandmarkId`] are 0-based positions in file order (the world file and the
//! genesis list robots and landmarks as arrays; the index of an entry is its id). [`Hash`] is a
//! blake3-256 digest: block, transaction and state ids, and the team id.

use serde::{Deserialize, Serialize};

/// A robot, by its 0-based position in the world's robot list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct RobotId(pub u32);

/// A landmark, by its 0-based position in the world's landmark list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct LandmarkId(pub u32);

impl RobotId {
    /// The id as a slice index.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl LandmarkId {
    /// The id as a slice index.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl std::fmt::Display for RobotId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "r{}", self.0)
    }
}

impl std::fmt::Display for LandmarkId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "l{}", self.0)
    }
}

impl From<u32> for RobotId {
    fn from(value: u32) -> RobotId {
        RobotId(value)
    }
}

impl From<u32> for LandmarkId {
    fn from(value: u32) -> LandmarkId {
        LandmarkId(value)
    }
}

/// Length of a blake3 digest in bytes.
pub const HASH_LEN: usize = 32;

/// Lower-case hex of `bytes`, as `hex::encode` writes it, from a table of the 256 byte pairs
/// into one buffer (`hex::encode` collects a `String` one `char` at a time, which was most of
/// writing a large run's chain.jsonl).
pub fn to_hex(bytes: &[u8]) -> String {
    let mut out = Vec::with_capacity(bytes.len() * 2);
    push_hex(&mut out, bytes);
    // Only ASCII digits were pushed.
    String::from_utf8(out).unwrap_or_default()
}

/// Appends the lowercase hex digits of `bytes` to `out` (ASCII only).
pub fn push_hex(out: &mut Vec<u8>, bytes: &[u8]) {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    out.reserve(bytes.len() * 2);
    for b in bytes {
        out.push(DIGITS[usize::from(b >> 4)]);
        out.push(DIGITS[usize::from(b & 0x0f)]);
    }
}

/// A blake3-256 digest.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Hash(pub [u8; HASH_LEN]);

impl Hash {
    /// All zeroes: the root of an empty merkle tree.
    pub const ZERO: Hash = Hash([0; HASH_LEN]);

    /// blake3 of `bytes`.
    pub fn of(bytes: &[u8]) -> Hash {
        Hash(*blake3::hash(bytes).as_bytes())
    }

    /// Lower-case hex, 64 characters.
    pub fn to_hex(&self) -> String {
        to_hex(&self.0)
    }

    /// Parses 64 hex characters.
    pub fn from_hex(text: &str) -> Option<Hash> {
        let mut out = [0u8; HASH_LEN];
        hex::decode_to_slice(text, &mut out).ok()?;
        Some(Hash(out))
    }
}

impl std::fmt::Display for Hash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.to_hex())
    }
}

impl std::fmt::Debug for Hash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let hex = self.to_hex();
        write!(f, "Hash({})", hex.get(..16).unwrap_or(&hex))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    // The table encoder writes exactly what `hex::encode` writes: every byte value, and lengths
    // 0 to 64.
    #[test]
    fn to_hex_writes_what_hex_encode_writes() {
        let every: Vec<u8> = (0..=255u8).collect();
        assert_eq!(super::to_hex(&every), hex::encode(&every));
        for len in 0..=64usize {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 37 + len) as u8).collect();
            assert_eq!(super::to_hex(&bytes), hex::encode(&bytes));
        }
    }
}
