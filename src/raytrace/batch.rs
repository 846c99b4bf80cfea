//! Occlusion rays in packets of 16: weighted visibility sums without per-ray call overhead.
//!
//! Estimators push (ray, weight, slot) triples; every 16 the batch casts one `rtcOccluded16`
//! packet and adds the weights of the unoccluded rays into `sums[slot]`. Rays are written
//! straight into the packet's structure of arrays, so a cast copies nothing. Rays of one
//! patch pair are coherent, and `bench` measures packets about twice as fast as single rays
//! on the form factor pass's own rays (docs/performance.md).

use glam::Vec3;

use super::{Packet16, RayPacket, Segment, Tracer, PACKET_WIDTH};

/// A packet of pending occlusion rays with the weight each adds when unoccluded.
pub struct VisibilityBatch<'t> {
    tracer: &'t Tracer,
    packet: Packet16,
    weights: [f64; PACKET_WIDTH],
    slots: [u16; PACKET_WIDTH],
    rays: u64,
    visible: u64,
}

impl<'t> VisibilityBatch<'t> {
    pub fn new(tracer: &'t Tracer) -> Self {
        VisibilityBatch {
            tracer,
            packet: Packet16::new(),
            weights: [0.0; PACKET_WIDTH],
            slots: [0; PACKET_WIDTH],
            rays: 0,
            visible: 0,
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
    pub fn push_segment(&mut self, s: Segment, weight: f64, slot: usize, sums: &mut [f64]) {
        self.push_ray(s.origin, s.dir, s.tnear, s.tfar, weight, slot, sums);
    }

    /// Queues the ray `origin + t·dir`, `tnear < t < tfar`; as [`VisibilityBatch::push`].
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn push_ray(
        &mut self,
        origin: Vec3,
        dir: Vec3,
        tnear: f32,
        tfar: f32,
        weight: f64,
        slot: usize,
        sums: &mut [f64],
    ) {
        let k = self.packet.len();
        self.weights[k] = weight;
        self.slots[k] = slot as u16;
        self.packet.push(origin, dir, tnear, tfar);
        if self.packet.is_full() {
            self.flush(sums);
        }
    }

    fn flush(&mut self, sums: &mut [f64]) {
        let len = self.packet.len();
        if len == 0 {
            return;
        }
        let blocked = self.tracer.ray_scene().occluded_packet(&mut self.packet);
        for k in 0..len {
            if blocked & (1 << k) == 0 {
                sums[self.slots[k] as usize] += self.weights[k];
                self.visible += 1;
            }
        }
        self.rays += len as u64;
        self.packet.clear();
    }

    /// Casts what is left and returns the number of rays cast since creation.
    pub fn finish(&mut self, sums: &mut [f64]) -> u64 {
        self.flush(sums);
        self.rays
    }

    /// Rays cast so far that nothing blocked.
    pub fn visible(&self) -> u64 {
        self.visible
    }
}
