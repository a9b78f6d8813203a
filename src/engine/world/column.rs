//! One per-particle array of the structure of arrays (`Particles`, the Verlet references),
//! placed so that the columns do not all start at the same offset within a 4 KiB page.
//!
//! Why: glibc serves allocations above its mmap threshold (128 KiB, about 16 000 f64) from fresh
//! pages, so every array of a large world starts at byte 16 of a page, and element k of all of
//! them has the same address modulo 4096. The integrator streams about ten such arrays at the
//! same k, and the bond pass four at i and four at j: lines at equal page offsets fall into one
//! set of the 8-way L1 data cache (64 sets of 64 B), more streams than ways then evict each
//! other, and loads that follow stores at an equal page offset wait on the false store-to-load
//! dependency ("4K aliasing"). Smaller worlds (heap allocations) are spread by chance.
//!
//! `Column::place(slot)` copies the data into a buffer with room for a page of padding and
//! starts element 0 at page offset `slot * SLOT_BYTES`, so the columns of a world occupy
//! distinct cache sets. Placement changes addresses only: every value and every operation on
//! it is the same, so results are bit-identical. A column that grows past its capacity later
//! is still correct (its placement is then the allocator's again).

use std::ops::{Deref, DerefMut};

/// Page size the placement spreads over, bytes.
const PAGE_BYTES: usize = 4096;
/// Distance between the page offsets of consecutive slots, bytes: three cache lines, so that 21
/// slots fit in a page and the streams of neighbouring slots do not share a line's set.
pub const SLOT_BYTES: usize = 192;
const F64_BYTES: usize = std::mem::size_of::<f64>();

/// A `Vec<f64>` behind a fixed number of padding elements; reads and writes as a `[f64]`.
#[derive(Default)]
pub struct Column {
    buf: Vec<f64>,
    /// Padding elements before element 0.
    off: usize,
    /// Slot of the last `place` (kept so that `clone` places the copy the same way).
    slot: Option<usize>,
}

impl Column {
    /// An empty, unplaced column.
    pub fn new() -> Self {
        Column::default()
    }

    pub fn push(&mut self, v: f64) {
        self.buf.push(v);
    }

    /// Remove every element (the capacity and the placement stay).
    pub fn clear(&mut self) {
        self.buf.truncate(self.off);
    }

    pub fn extend_from_slice(&mut self, s: &[f64]) {
        self.buf.extend_from_slice(s);
    }

    /// Resize to `n` elements, new ones `v`.
    pub fn resize(&mut self, n: usize, v: f64) {
        self.buf.resize(self.off + n, v);
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.buf[self.off..]
    }

    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.buf[self.off..]
    }

    /// Page offset of element 0, bytes (for tests and diagnostics).
    pub fn page_offset(&self) -> usize {
        self.as_slice().as_ptr() as usize % PAGE_BYTES
    }

    /// Copy the elements into a new buffer whose element 0 sits at page offset
    /// `(slot * SLOT_BYTES) % 4096` (same values; spare room for a page, so clearing and
    /// refilling to the same length keeps the placement).
    pub fn place(&mut self, slot: usize) {
        let n = self.len();
        let pad = PAGE_BYTES / F64_BYTES;
        let mut buf: Vec<f64> = Vec::with_capacity(n + 2 * pad);
        let base = buf.as_ptr() as usize % PAGE_BYTES;
        let want = (slot * SLOT_BYTES) % PAGE_BYTES;
        // both are multiples of the f64 alignment, so the padding is a whole number of elements
        let off = (want + PAGE_BYTES - base) % PAGE_BYTES / F64_BYTES;
        buf.resize(off, 0.0);
        buf.extend_from_slice(self.as_slice());
        *self = Column {
            buf,
            off,
            slot: Some(slot),
        };
    }
}

impl Deref for Column {
    type Target = [f64];
    #[inline(always)]
    fn deref(&self) -> &[f64] {
        // `off <= buf.len()` always holds: only `place` sets `off`, with the padding pushed
        // first, and `clear`/`resize` never cut below it
        &self.buf[self.off..]
    }
}

impl DerefMut for Column {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.buf[self.off..]
    }
}

impl Clone for Column {
    /// The same values, placed like the original.
    fn clone(&self) -> Self {
        let mut c = Column {
            buf: self.as_slice().to_vec(),
            off: 0,
            slot: None,
        };
        if let Some(s) = self.slot {
            c.place(s);
        }
        c
    }
}

impl std::fmt::Debug for Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_slice().fmt(f)
    }
}

impl PartialEq for Column {
    fn eq(&self, o: &Self) -> bool {
        self.as_slice() == o.as_slice()
    }
}

impl From<Vec<f64>> for Column {
    fn from(buf: Vec<f64>) -> Self {
        Column {
            buf,
            off: 0,
            slot: None,
        }
    }
}

impl<'a> IntoIterator for &'a Column {
    type Item = &'a f64;
    type IntoIter = std::slice::Iter<'a, f64>;
    fn into_iter(self) -> Self::IntoIter {
        self.as_slice().iter()
    }
}

impl<'a> IntoIterator for &'a mut Column {
    type Item = &'a mut f64;
    type IntoIter = std::slice::IterMut<'a, f64>;
    fn into_iter(self) -> Self::IntoIter {
        self.as_mut_slice().iter_mut()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placed_columns_start_at_distinct_page_offsets_and_keep_their_values() {
        // large enough for glibc's mmap path, where every unplaced array starts at one offset
        let n = 40_000;
        let vals: Vec<f64> = (0..n).map(|k| k as f64 * 0.5 - 3.0).collect();
        let mut cols: Vec<Column> = (0..18).map(|_| Column::from(vals.clone())).collect();
        for (s, c) in cols.iter_mut().enumerate() {
            c.place(s);
            assert_eq!(c.page_offset(), s * SLOT_BYTES);
            assert_eq!(c.as_slice(), &vals[..]);
        }
        // clearing and refilling to the same length keeps the placement; clone places alike
        let c = &mut cols[5];
        c.clear();
        assert!(c.is_empty());
        c.extend_from_slice(&vals);
        assert_eq!(c.page_offset(), 5 * SLOT_BYTES);
        let d = c.clone();
        assert_eq!((d.page_offset(), &d), (5 * SLOT_BYTES, &*c));
        c.resize(3, 1.0);
        assert_eq!(c.as_slice(), &vals[..3]);
        c.resize(5, 1.0);
        assert_eq!(&c[3..], &[1.0, 1.0]);
    }
}
