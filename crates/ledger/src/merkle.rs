//! The blake3 merkle root over a block's transactions (header field `tx_root`).
//!
//! Leaves are transaction ids (`SignedTx::id`). With domain bytes so that a leaf can never be
//! mistaken for an inner node:
//! - leaf node  = blake3(0x00 || id)
//! - inner node = blake3(0x01 || left || right)
//! - a level with an odd count carries its last node up unchanged (no duplication, so two
//!   different transaction lists never share a root);
//! - the root of no transactions is 32 zero bytes ([`Hash::ZERO`]).

use navchain_core::Hash;

const LEAF_DOMAIN: u8 = 0;
const NODE_DOMAIN: u8 = 1;

/// The hash of one leaf.
pub fn leaf_hash(id: &Hash) -> Hash {
    let mut hasher = blake3::Hasher::new();
    hasher.update(&[LEAF_DOMAIN]);
    hasher.update(&id.0);
    Hash(*hasher.finalize().as_bytes())
}

/// The hash of an inner node.
pub fn node_hash(left: &Hash, right: &Hash) -> Hash {
    let mut hasher = blake3::Hasher::new();
    hasher.update(&[NODE_DOMAIN]);
    hasher.update(&left.0);
    hasher.update(&right.0);
    Hash(*hasher.finalize().as_bytes())
}

/// The merkle root of `ids` in order.
pub fn merkle_root(ids: &[Hash]) -> Hash {
    if ids.is_empty() {
        return Hash::ZERO;
    }
    let mut level: Vec<Hash> = ids.iter().map(leaf_hash).collect();
    while level.len() > 1 {
        level = level
            .chunks(2)
            .map(|pair| match pair {
                [left, right] => node_hash(left, right),
                [single] => *single,
                _ => Hash::ZERO, // chunks(2) yields only 1 or 2 items
            })
            .collect();
    }
    level[0]
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    // Proves the root follows the documented construction for 0, 1 and 3 leaves.
    #[test]
    fn documented_construction() {
        let a = Hash::of(b"a");
        let b = Hash::of(b"b");
        let c = Hash::of(b"c");
        assert_eq!(merkle_root(&[]), Hash::ZERO);
        assert_eq!(merkle_root(&[a]), leaf_hash(&a));
        let ab = node_hash(&leaf_hash(&a), &leaf_hash(&b));
        assert_eq!(merkle_root(&[a, b, c]), node_hash(&ab, &leaf_hash(&c)));
    }

    // Proves order and an appended duplicate both change the root.
    #[test]
    fn order_and_duplicates_matter() {
        let a = Hash::of(b"a");
        let b = Hash::of(b"b");
        let c = Hash::of(b"c");
        assert_ne!(merkle_root(&[a, b]), merkle_root(&[b, a]));
        assert_ne!(merkle_root(&[a, b, c]), merkle_root(&[a, b, c, c]));
    }
}
