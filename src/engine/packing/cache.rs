//! A bounded, in-memory memo of PVB packings, owned by the caller (an ensemble, a sweep, a
//! worker): runs that share a packing build it once.
//!
//! Why it is exact: `expansive::pack` is a pure function of its arguments (the domain's bounds
//! and area, its fixed obstacle disks, r_min, r_max, the porosity and the seed; it reads nothing
//! else and is deterministic, module header of `expansive.rs`). The key is the exact bit pattern
//! of every one of those arguments, obstacles included, compared in full (no hash is trusted
//! alone), so a hit returns the very packing the call would have built, and a run through the
//! cache is bit-identical to one without. Everything the packing does not depend on (effects,
//! adhesion, bond laws, masses, loading, displacement) is not in the key, so e.g. the
//! `calibrated` and `shared_nodes` cases of one crack layout and seed, or every candidate of a
//! diagnosis on one measurement and seed, share one packing; a different crack layout moves the
//! bumpy glass obstacles, so it is a different key.
//!
//! Bounded: at most `capacity` packings and [`MAX_DISKS`] disks in all are kept (least recently
//! used dropped first; a paper MTCT packing is about 2 800 disks, 24 bytes each). Concurrent callers of one key wait for the first
//! one's packing instead of building it twice; a cancelled packing is not stored (the next
//! caller builds it). No globals, no I/O: the engine stays pure.

use super::expansive::{self, Domain, Packing};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// Packings kept by [`PackingCache::default`]: the seeds x conditions x resolutions of a
/// diagnosis (3 model + 8 control seeds, 3 measurements, 2 resolutions = 66) fit.
pub const DEFAULT_CAPACITY: usize = 96;
/// Disks kept in all, whatever the capacity (2 M disks: 48 MB of positions and radii), so a
/// long-lived cache of large specimens stays bounded in memory.
pub const MAX_DISKS: usize = 2_000_000;

/// Every argument of `expansive::pack` as exact bits.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct Key {
    bounds: [u64; 5],
    obstacles: Vec<[u64; 3]>,
    radii: [u64; 2],
    porosity: u64,
    seed: u64,
}

impl Key {
    fn of(dom: &Domain, r_min: f64, r_max: f64, porosity: f64, seed: u64) -> Key {
        Key {
            bounds: [dom.x0, dom.x1, dom.y0, dom.y1, dom.area].map(f64::to_bits),
            obstacles: dom
                .obstacles
                .iter()
                .map(|&(x, y, r)| [x.to_bits(), y.to_bits(), r.to_bits()])
                .collect(),
            radii: [r_min.to_bits(), r_max.to_bits()],
            porosity: porosity.to_bits(),
            seed,
        }
    }
}

/// One key's packing, filled by the first caller (its lock held while it packs).
type Slot = Arc<Mutex<Option<Arc<Packing>>>>;

/// A bounded memo of packings; `capacity` 0 keeps none (every call packs).
pub struct PackingCache {
    capacity: usize,
    max_disks: usize,
    /// Slot, last use (a tick of `clock`) and disks held per key.
    slots: Mutex<HashMap<Key, (Slot, u64, usize)>>,
    clock: AtomicU64,
    built: AtomicU64,
    reused: AtomicU64,
}

impl Default for PackingCache {
    fn default() -> Self {
        PackingCache::new(DEFAULT_CAPACITY)
    }
}

impl PackingCache {
    /// A cache keeping at most `capacity` packings.
    pub fn new(capacity: usize) -> PackingCache {
        PackingCache {
            capacity,
            max_disks: MAX_DISKS,
            slots: Mutex::new(HashMap::new()),
            clock: AtomicU64::new(0),
            built: AtomicU64::new(0),
            reused: AtomicU64::new(0),
        }
    }

    /// The same cache holding at most `max_disks` disks in all (default [`MAX_DISKS`]).
    pub fn with_max_disks(mut self, max_disks: usize) -> PackingCache {
        self.max_disks = max_disks;
        self
    }

    /// No caching: every call packs (what `engine::run` uses).
    pub fn disabled() -> PackingCache {
        PackingCache::new(0)
    }

    /// Packings built through this cache so far (misses).
    pub fn built(&self) -> u64 {
        self.built.load(Ordering::Relaxed)
    }

    /// Calls answered with a stored packing (hits).
    pub fn reused(&self) -> u64 {
        self.reused.load(Ordering::Relaxed)
    }

    /// Packings held now.
    pub fn len(&self) -> usize {
        self.slots.lock().unwrap_or_else(|e| e.into_inner()).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `expansive::pack(dom, r_min, r_max, porosity, seed, cancelled)`, memoised; None when
    /// cancelled (nothing stored then).
    pub fn pack(
        &self,
        dom: &Domain,
        r_min: f64,
        r_max: f64,
        porosity: f64,
        seed: u64,
        cancelled: &dyn Fn() -> bool,
    ) -> Option<Arc<Packing>> {
        if self.capacity == 0 {
            self.built.fetch_add(1, Ordering::Relaxed);
            return expansive::pack(dom, r_min, r_max, porosity, seed, cancelled).map(Arc::new);
        }
        let key = Key::of(dom, r_min, r_max, porosity, seed);
        let slot = self.slot(key.clone());
        // a poisoned slot only means a packer panicked: its content is None or a whole packing
        let mut held = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = held.as_ref() {
            self.reused.fetch_add(1, Ordering::Relaxed);
            return Some(p.clone());
        }
        let p = Arc::new(expansive::pack(
            dom, r_min, r_max, porosity, seed, cancelled,
        )?);
        self.built.fetch_add(1, Ordering::Relaxed);
        *held = Some(p.clone());
        drop(held);
        self.account(&key, p.r.len());
        Some(p)
    }

    /// Record that `key` now holds `disks` disks and drop the least recently used other packings
    /// while the total is over the disk bound.
    fn account(&self, key: &Key, disks: usize) {
        let mut slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
        match slots.get_mut(key) {
            Some(e) => e.2 = disks,
            // dropped meanwhile by other callers' inserts: nothing to account
            None => return,
        }
        while slots.values().map(|e| e.2).sum::<usize>() > self.max_disks && slots.len() > 1 {
            let oldest = slots
                .iter()
                .filter(|(k, _)| *k != key)
                .min_by_key(|(_, e)| e.1)
                .map(|(k, _)| k.clone());
            match oldest {
                Some(k) => slots.remove(&k),
                None => break,
            };
        }
    }

    /// The slot of `key` (created empty if new), marked as just used; drops the least recently
    /// used slots beyond the capacity (a caller still holding one keeps its packing).
    fn slot(&self, key: Key) -> Slot {
        let tick = self.clock.fetch_add(1, Ordering::Relaxed);
        let mut slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((s, used, _)) = slots.get_mut(&key) {
            *used = tick;
            return s.clone();
        }
        while slots.len() >= self.capacity {
            let oldest = slots
                .iter()
                .min_by_key(|(_, e)| e.1)
                .map(|(k, _)| k.clone());
            match oldest {
                Some(k) => slots.remove(&k),
                None => break,
            };
        }
        let s: Slot = Arc::new(Mutex::new(None));
        slots.insert(key, (s.clone(), tick, 0));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dom(obstacles: &[(f64, f64, f64)]) -> Domain<'_> {
        Domain {
            x0: 0.0,
            x1: 3.0,
            y0: 0.0,
            y1: 1.0,
            area: 3.0,
            obstacles,
        }
    }

    #[test]
    fn a_hit_is_the_packing_a_fresh_call_builds() {
        let c = PackingCache::new(4);
        let a = c.pack(&dom(&[]), 0.1, 0.13, 0.2, 3, &|| false).unwrap();
        let b = c.pack(&dom(&[]), 0.1, 0.13, 0.2, 3, &|| false).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!((c.built(), c.reused()), (1, 1));
        let fresh = expansive::pack(&dom(&[]), 0.1, 0.13, 0.2, 3, &|| false).unwrap();
        assert_eq!((&a.x, &a.y, &a.r), (&fresh.x, &fresh.y, &fresh.r));
        // any argument, an obstacle included, is part of the key
        let ob = [(1.5, -0.05, 0.1)];
        let d = c.pack(&dom(&ob), 0.1, 0.13, 0.2, 3, &|| false).unwrap();
        let e = c.pack(&dom(&[]), 0.1, 0.13, 0.2, 4, &|| false).unwrap();
        assert_eq!(c.built(), 3);
        assert_ne!(a.x, d.x);
        assert_ne!(a.x, e.x);
    }

    #[test]
    fn keeps_at_most_its_capacity_and_never_stores_a_cancelled_packing() {
        let c = PackingCache::new(2);
        for seed in 1..=3 {
            c.pack(&dom(&[]), 0.1, 0.13, 0.2, seed, &|| false).unwrap();
        }
        assert_eq!(c.len(), 2);
        // seed 1 was the least recently used: it was dropped and is built again
        c.pack(&dom(&[]), 0.1, 0.13, 0.2, 1, &|| false).unwrap();
        assert_eq!((c.built(), c.reused()), (4, 0));
        assert!(c.pack(&dom(&[]), 0.1, 0.13, 0.2, 9, &|| true).is_none());
        let again = c.pack(&dom(&[]), 0.1, 0.13, 0.2, 9, &|| false);
        assert!(again.is_some());
        assert_eq!(c.built(), 5);
        // the disk bound: two packings of this domain do not fit in 1.5 packings' worth
        let one = c
            .pack(&dom(&[]), 0.1, 0.13, 0.2, 1, &|| false)
            .unwrap()
            .r
            .len();
        let small = PackingCache::new(8).with_max_disks(one + one / 2);
        for seed in 1..=3 {
            small
                .pack(&dom(&[]), 0.1, 0.13, 0.2, seed, &|| false)
                .unwrap();
            assert_eq!(small.len(), 1);
        }
        // the newest stayed
        small.pack(&dom(&[]), 0.1, 0.13, 0.2, 3, &|| false).unwrap();
        assert_eq!((small.built(), small.reused()), (3, 1));
        let off = PackingCache::disabled();
        off.pack(&dom(&[]), 0.1, 0.13, 0.2, 1, &|| false).unwrap();
        off.pack(&dom(&[]), 0.1, 0.13, 0.2, 1, &|| false).unwrap();
        assert_eq!((off.built(), off.len()), (2, 0));
    }
}
