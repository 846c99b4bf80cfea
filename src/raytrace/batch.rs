//! Occlusion rays in packets of 16: weighted visibility sums without per-ray call overhead.
//!
//! Estimators push (segment, weight, slot) triples; every 16 the batch casts one
//! `rtcOccluded16` packet and adds the weights of the unoccluded segments into `sums[slot]`.
//! Rays of one patch pair are coherent, and `bench` measures packets about twice as fast as
//! single rays on the form factor pass's own rays (README, Performance).

use glam::Vec3;

use super::{Segment, Tracer};

const WIDTH: usize = 16;

/// A packet of pending occlusion rays with the weight each adds when unoccluded.
pub struct VisibilityBatch<'t> {
    tracer: &'t Tracer,
    segments: [Segment; WIDTH],
    weights: [f64; WIDTH],
    slots: [u16; WIDTH],
    len: usize,
    rays: u64,
}

impl<'t> VisibilityBatch<'t> {
    pub fn new(tracer: &'t Tracer) -> Self {
        let empty = Segment {
            origin: Vec3::ZERO,
            dir: Vec3::Z,
            tnear: 0.0,
            tfar: 0.0,
        };
        VisibilityBatch {
            tracer,
            segments: [empty; WIDTH],
            weights: [0.0; WIDTH],
            slots: [0; WIDTH],
            len: 0,
            rays: 0,
        }
    }

    /// Queues the segment between surface points `x` and `y`; if nothing blocks it,
    /// `weight` is added to `sums[slot]` (at the latest by [`VisibilityBatch::finish`]).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        x: Vec3,
        nx: Vec3,
        y: Vec3,
        ny: Vec3,
        weight: f64,
        slot: usize,
        sums: &mut [f64],
    ) {
        self.push_segment(self.tracer.segment(x, nx, y, ny), weight, slot, sums);
    }

    /// Queues a segment made by [`Tracer::segment`]; as [`VisibilityBatch::push`].
    #[inline]
    pub fn push_segment(&mut self, segment: Segment, weight: f64, slot: usize, sums: &mut [f64]) {
        self.segments[self.len] = segment;
        self.weights[self.len] = weight;
        self.slots[self.len] = slot as u16;
        self.len += 1;
        if self.len == WIDTH {
            self.flush(sums);
        }
    }

    fn flush(&mut self, sums: &mut [f64]) {
        if self.len == 0 {
            return;
        }
        let mut blocked = [false; WIDTH];
        self.tracer
            .ray_scene()
            .occluded16(&self.segments[..self.len], &mut blocked);
        for k in 0..self.len {
            if !blocked[k] {
                sums[self.slots[k] as usize] += self.weights[k];
            }
        }
        self.rays += self.len as u64;
        self.len = 0;
    }

    /// Casts what is left and returns the number of rays cast since creation.
    pub fn finish(&mut self, sums: &mut [f64]) -> u64 {
        self.flush(sums);
        self.rays
    }
}
