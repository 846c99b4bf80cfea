//! The maximum of many values under frequent point updates, by blocks of about `√n`.
//!
//! Southwell changes a few dozen values per shot and then needs the largest. A binary tree
//! would pay a chain of cache misses per change; blocks make a change O(1) (a block maximum
//! only rises, except when its maximum itself falls, which costs one block rescan) and the
//! query O(n/B + B), contiguous and cheap.

/// Non-negative values with their block maxima. NaN values are ignored (callers detect
/// divergence themselves).
#[derive(Clone, Debug)]
pub(crate) struct BlockMax {
    values: Vec<f64>,
    block: usize,
    tops: Vec<f64>,
}

impl BlockMax {
    /// Blocks of `max(16, √n)` rounded up to a power of two.
    pub(crate) fn new(values: Vec<f64>) -> BlockMax {
        let block = ((values.len() as f64).sqrt() as usize)
            .max(16)
            .next_power_of_two();
        let tops = values.chunks(block).map(max_of).collect();
        BlockMax {
            values,
            block,
            tops,
        }
    }

    /// Sets value `i`.
    pub(crate) fn set(&mut self, i: usize, v: f64) {
        let old = std::mem::replace(&mut self.values[i], v);
        let k = i / self.block;
        if v >= self.tops[k] {
            self.tops[k] = v;
        } else if old == self.tops[k] {
            self.tops[k] = max_of(self.block_values(k));
        }
    }

    /// The largest value and its index; `(0, 0)` when empty.
    pub(crate) fn max(&self) -> (f64, usize) {
        let top = max_of(&self.tops);
        let Some(k) = self.tops.iter().position(|&t| t == top) else {
            return (0.0, 0);
        };
        let i = self.block_values(k).iter().position(|&v| v == top);
        (top, k * self.block + i.unwrap_or(0))
    }

    fn block_values(&self, k: usize) -> &[f64] {
        let from = k * self.block;
        &self.values[from..(from + self.block).min(self.values.len())]
    }
}

/// The maximum (−∞ for none), ignoring NaN; written to vectorise.
fn max_of(values: &[f64]) -> f64 {
    values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}
