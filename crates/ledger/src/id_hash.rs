//! Hash maps and sets keyed by values that are already uniform (blake3 ids) or small dense
//! integers (robot ids), with a fixed, keyless hasher: no random source, so a replay makes the
//! same calls, and no order is ever read from them. Used by the mempool's indexes and the
//! signature cache (`verify`), so it depends on nothing else of the crate.

use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// A fast keyless hasher for values that are already uniform (blake3 ids) or small dense
/// integers (robot ids): each 8-byte word is folded in with a multiply (the Fx scheme).
#[derive(Clone, Copy, Debug, Default)]
pub struct IdHasher(u64);

impl IdHasher {
    const K: u64 = 0x517c_c1b7_2722_0a95;

    fn add(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(Self::K);
    }
}

impl Hasher for IdHasher {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for chunk in &mut chunks {
            let mut word = [0u8; 8];
            word.copy_from_slice(chunk);
            self.add(u64::from_le_bytes(word));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut word = [0u8; 8];
            word[..rest.len()].copy_from_slice(rest);
            self.add(u64::from_le_bytes(word));
        }
    }

    fn write_u32(&mut self, value: u32) {
        self.add(u64::from(value));
    }

    fn write_u64(&mut self, value: u64) {
        self.add(value);
    }

    fn write_usize(&mut self, value: usize) {
        self.add(value as u64);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// A hash map with the keyless [`IdHasher`] (for ids and robot ids; no order is read from it).
pub type IdMap<K, V> = HashMap<K, V, BuildHasherDefault<IdHasher>>;

/// A hash set with the keyless [`IdHasher`] (for ids; no order is read from it).
pub type IdSet<K> = HashSet<K, BuildHasherDefault<IdHasher>>;
