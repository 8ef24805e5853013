//! A set of keys stored as Morton codes in one open-addressing table.
//!
//! Batching inserts tens of millions of keys with heavy repetition (neighbouring rays cross the
//! same cells), so the set is a flat table of `u64` with linear probing and a multiplicative hash:
//! no allocation per key, and `clear` keeps the table for the next scan.

use crate::key::OcTreeKey;

/// Marks an empty slot; no Morton code of a 16-bit key reaches it (codes use 48 bits).
const EMPTY: u64 = u64::MAX;

/// The smallest table, in slots.
const MIN_SLOTS: usize = 1 << 10;

/// A set of Morton codes with linear probing, kept at most half full.
#[derive(Clone, Debug)]
pub struct MortonSet {
    slots: Vec<u64>,
    len: usize,
    shift: u32,
}

impl Default for MortonSet {
    fn default() -> Self {
        Self::new()
    }
}

impl MortonSet {
    /// An empty set with a small table.
    pub fn new() -> Self {
        Self {
            slots: vec![EMPTY; MIN_SLOTS],
            len: 0,
            shift: 64 - MIN_SLOTS.trailing_zeros(),
        }
    }

    /// The number of codes in the set.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the set holds no code.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Removes every code and keeps the table.
    pub fn clear(&mut self) {
        if self.len > 0 {
            self.slots.fill(EMPTY);
            self.len = 0;
        }
    }

    #[inline]
    fn home(&self, code: u64) -> usize {
        (code.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize
    }

    /// Inserts `code`; returns true when it was not in the set before.
    #[inline]
    pub fn insert(&mut self, code: u64) -> bool {
        debug_assert_ne!(code, EMPTY);
        if 2 * (self.len + 1) > self.slots.len() {
            self.grow();
        }
        let mask = self.slots.len() - 1;
        let mut i = self.home(code);
        loop {
            let slot = self.slots[i];
            if slot == code {
                return false;
            }
            if slot == EMPTY {
                self.slots[i] = code;
                self.len += 1;
                return true;
            }
            i = (i + 1) & mask;
        }
    }

    /// Inserts the Morton code of `key`; returns true when it was new.
    #[inline]
    pub fn insert_key(&mut self, key: OcTreeKey) -> bool {
        self.insert(key.morton())
    }

    /// True when `code` is in the set.
    #[inline]
    pub fn contains(&self, code: u64) -> bool {
        let mask = self.slots.len() - 1;
        let mut i = self.home(code);
        loop {
            let slot = self.slots[i];
            if slot == code {
                return true;
            }
            if slot == EMPTY {
                return false;
            }
            i = (i + 1) & mask;
        }
    }

    /// Every code in the set, in no particular order.
    pub fn iter(&self) -> impl Iterator<Item = u64> + '_ {
        self.slots.iter().copied().filter(|&c| c != EMPTY)
    }

    fn grow(&mut self) {
        let bigger = vec![EMPTY; 2 * self.slots.len()];
        let old = std::mem::replace(&mut self.slots, bigger);
        self.shift -= 1;
        self.len = 0;
        for code in old.into_iter().filter(|&c| c != EMPTY) {
            self.insert(code);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inserts_deduplicates_and_grows() {
        let mut s = MortonSet::new();
        for i in 0..10_000u64 {
            assert!(s.insert(i * 7));
            assert!(!s.insert(i * 7));
        }
        assert_eq!(s.len(), 10_000);
        assert!(s.contains(7 * 9_999));
        assert!(!s.contains(1));
        let mut all: Vec<u64> = s.iter().collect();
        all.sort_unstable();
        assert_eq!(all, (0..10_000u64).map(|i| i * 7).collect::<Vec<_>>());
        s.clear();
        assert!(s.is_empty() && !s.contains(0));
    }
}
