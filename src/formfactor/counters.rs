//! Counts estimators keep across a pass (pairs solved without rays, target error met, …).

use std::sync::atomic::{AtomicU64, Ordering};

/// What an estimator counted over the pairs it estimated (all zero unless it says otherwise).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counters {
    /// Pairs whose shaft holds no other geometry, given their exact value without rays.
    pub unoccluded_without_rays: u64,
    /// `--method analytic` only: pairs whose shaft holds other geometry but were still
    /// treated as unoccluded (their value may be too large).
    pub assumed_unoccluded: u64,
    /// `auto` only: pairs with geometry in their shaft but far apart for their size, given
    /// to the area estimator (bounded kernel) instead of projected sampling.
    pub area_sampled: u64,
    /// Pairs refined toward a target error.
    pub target_pairs: u64,
    /// Of those, pairs whose error bar met it.
    pub target_met: u64,
    /// Largest error bar of any pair estimated.
    pub largest_stderr_left: f64,
}

/// Thread-safe cells behind [`Counters`] (order-independent sums and maxima, so the counts
/// do not depend on the thread count).
#[derive(Debug, Default)]
pub(crate) struct CounterCells {
    unoccluded: AtomicU64,
    assumed: AtomicU64,
    area: AtomicU64,
    target_pairs: AtomicU64,
    target_met: AtomicU64,
    largest: AtomicU64,
}

impl CounterCells {
    pub fn unoccluded(&self) {
        self.unoccluded.fetch_add(1, Ordering::Relaxed);
    }
    pub fn assumed(&self) {
        self.assumed.fetch_add(1, Ordering::Relaxed);
    }
    pub fn area(&self) {
        self.area.fetch_add(1, Ordering::Relaxed);
    }
    pub fn target(&self, met: bool) {
        self.target_pairs.fetch_add(1, Ordering::Relaxed);
        if met {
            self.target_met.fetch_add(1, Ordering::Relaxed);
        }
    }
    /// Takes back one pair counted as meeting the target (its bar was raised afterwards).
    pub fn unmet(&self) {
        self.target_met.fetch_sub(1, Ordering::Relaxed);
    }
    /// Records an error bar (non-negative f64 bits order like the values; NaN is skipped).
    pub fn stderr(&self, s: f64) {
        if s >= 0.0 {
            self.largest.fetch_max(s.to_bits(), Ordering::Relaxed);
        }
    }
    pub fn get(&self) -> Counters {
        Counters {
            unoccluded_without_rays: self.unoccluded.load(Ordering::Relaxed),
            assumed_unoccluded: self.assumed.load(Ordering::Relaxed),
            area_sampled: self.area.load(Ordering::Relaxed),
            target_pairs: self.target_pairs.load(Ordering::Relaxed),
            target_met: self.target_met.load(Ordering::Relaxed),
            largest_stderr_left: f64::from_bits(self.largest.load(Ordering::Relaxed)),
        }
    }
}
