//! The hemicube rasteriser: convex polygons clipped, projected and z-buffered into one face.
//!
//! A face is a pinhole camera at the eye looking along its axis. Polygons arrive in the
//! face's camera coordinates `(sx, sy, depth)`; they are clipped against the near plane
//! `depth ≥ near` and (side faces) the hemicube's base `sy ≥ 0`, projected to pixel
//! coordinates, and scan-converted with pixel centres at +0.5 (a pixel belongs to a polygon
//! when its centre lies inside or on the boundary). Depth is perspective-correct: `1/depth`
//! is affine in screen space for a planar polygon, so it is evaluated exactly from the
//! polygon's plane at every pixel centre. The nearest polygon wins each pixel (ties go to
//! the first one drawn) and its item id is kept; back faces are drawn with [`NO_ITEM`] so
//! they block without receiving.

use glam::DVec3;

use crate::geometry::clip::clip_polygon;

/// Item id of a pixel that sees nothing (or a back face).
pub const NO_ITEM: u32 = u32::MAX;

/// Z-buffer and item buffer of one face, row-major from pixel row 0.
#[derive(Clone, Debug)]
pub struct FaceBuffer {
    pub width: u32,
    pub height: u32,
    /// `true` for a side face, whose screen `y` runs over `[0, 1]` (the base is `y = 0`).
    pub side: bool,
    /// `1/depth` of the nearest polygon so far (0 = nothing).
    inv_depth: Vec<f64>,
    pub item: Vec<u32>,
}

impl FaceBuffer {
    pub fn new(resolution: u32, side: bool) -> FaceBuffer {
        let height = if side { resolution / 2 } else { resolution };
        let n = (resolution * height) as usize;
        FaceBuffer {
            width: resolution,
            height,
            side,
            inv_depth: vec![0.0; n],
            item: vec![NO_ITEM; n],
        }
    }

    /// Empties the buffer.
    pub fn clear(&mut self) {
        self.inv_depth.fill(0.0);
        self.item.fill(NO_ITEM);
    }

    /// Draws the convex polygon `poly` (face camera coordinates) as `item`.
    pub fn draw(&mut self, poly: &[DVec3], item: u32, near: f64, scratch: &mut Scratch) {
        if outside_frustum(poly, self.side) {
            return;
        }
        clip(poly, &mut scratch.a, |q| q.z - near);
        if self.side {
            clip(&scratch.a, &mut scratch.b, |q| q.y);
            std::mem::swap(&mut scratch.a, &mut scratch.b);
        }
        if scratch.a.len() < 3 {
            return;
        }
        let Some(plane) = InvDepth::of(&scratch.a) else {
            return; // seen edge-on: covers no area
        };
        let half = self.width as f64 / 2.0;
        let y_shift = if self.side { 0.0 } else { 1.0 };
        scratch.p.clear();
        scratch.p.extend(
            scratch
                .a
                .iter()
                .map(|q| [(q.x / q.z + 1.0) * half, (q.y / q.z + y_shift) * half]),
        );
        let to_screen = |px: f64, py: f64| (px / half - 1.0, py / half - y_shift);
        self.scan(&scratch.p, |buf, idx, px, py| {
            let (x, y) = to_screen(px, py);
            let inv = plane.at(x, y);
            if inv > buf.inv_depth[idx] {
                buf.inv_depth[idx] = inv;
                buf.item[idx] = item;
            }
        });
    }

    /// Calls `visit` for every pixel whose centre lies in the convex polygon `p` (pixel
    /// coordinates), scanline by scanline.
    fn scan(&mut self, p: &[[f64; 2]], mut visit: impl FnMut(&mut Self, usize, f64, f64)) {
        let area2: f64 = (0..p.len())
            .map(|k| {
                let (a, b) = (p[k], p[(k + 1) % p.len()]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum();
        if area2 == 0.0 || !area2.is_finite() {
            return;
        }
        let s = area2.signum();
        let (ylo, yhi) = p
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q[1]), hi.max(q[1]))
            });
        let Some((y0, y1)) = centre_range(ylo, yhi, self.height) else {
            return;
        };
        for py in y0..=y1 {
            let yc = py as f64 + 0.5;
            let Some((xl, xr)) = span(p, s, yc) else {
                continue;
            };
            let Some((x0, x1)) = centre_range(xl, xr, self.width) else {
                continue;
            };
            for px in x0..=x1 {
                let idx = (py * self.width + px) as usize;
                visit(self, idx, px as f64 + 0.5, yc);
            }
        }
    }
}

/// Reusable polygon storage for clipping and projection.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    a: Vec<DVec3>,
    b: Vec<DVec3>,
    p: Vec<[f64; 2]>,
}

/// True if the polygon lies wholly outside one side of the face's view volume.
fn outside_frustum(poly: &[DVec3], side: bool) -> bool {
    let all = |f: &dyn Fn(&DVec3) -> bool| poly.iter().all(f);
    all(&|q| q.z <= 0.0)
        || all(&|q| q.x > q.z)
        || all(&|q| q.x < -q.z)
        || all(&|q| q.y > q.z)
        || if side {
            all(&|q| q.y < 0.0)
        } else {
            all(&|q| q.y < -q.z)
        }
}

/// The part of `poly` where `f ≥ 0`, into `out` (the engine's one clipper).
fn clip(poly: &[DVec3], out: &mut Vec<DVec3>, f: impl Fn(DVec3) -> f64) {
    out.clear();
    clip_polygon(poly, f, &mut |v| out.push(v));
}

/// `1/depth` at screen point `(x, y)` of the plane through a polygon: for `q = depth (x, y, 1)`
/// on the plane `m · q = h`, `1/depth = (m · (x, y, 1)) / h`.
#[derive(Clone, Copy, Debug)]
struct InvDepth {
    m: DVec3,
    h: f64,
}

impl InvDepth {
    /// The plane of a clipped polygon (Newell normal), `None` if it passes through the eye.
    fn of(poly: &[DVec3]) -> Option<InvDepth> {
        let c = poly.iter().copied().sum::<DVec3>() / poly.len() as f64;
        let m = (0..poly.len())
            .map(|k| (poly[k] - c).cross(poly[(k + 1) % poly.len()] - c))
            .sum::<DVec3>();
        let len = m.length();
        let h = m.dot(c);
        (len > 0.0 && h.abs() > 1e-12 * len * c.length()).then_some(InvDepth { m, h })
    }

    #[inline]
    fn at(&self, x: f64, y: f64) -> f64 {
        (self.m.x * x + self.m.y * y + self.m.z) / self.h
    }
}

/// Pixel indices `k` in `0..n` whose centres `k + 0.5` lie in `[lo, hi]`.
fn centre_range(lo: f64, hi: f64, n: u32) -> Option<(u32, u32)> {
    let first = (lo - 0.5).ceil().max(0.0);
    let last = (hi - 0.5).floor().min(n as f64 - 1.0);
    (first <= last).then_some((first as u32, last as u32))
}

/// The `x` interval of the convex polygon `p` (orientation sign `s`) on the line `y = yc`.
fn span(p: &[[f64; 2]], s: f64, yc: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..p.len() {
        let (a, b) = (p[k], p[(k + 1) % p.len()]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        // Inside: s · (ex (yc − a.y) − ey (x − a.x)) ≥ 0, i.e. ca · x + cb ≥ 0.
        let ca = -s * ey;
        let cb = s * (ex * (yc - a[1]) + ey * a[0]);
        if ca > 0.0 {
            lo = lo.max(-cb / ca);
        } else if ca < 0.0 {
            hi = hi.min(-cb / ca);
        } else if cb < 0.0 {
            return None;
        }
    }
    (lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_covers_the_pixels_whose_centres_it_contains() {
        // Top face R = 8: pixel side 2/8 in screen units; the square [−0.5, 0.5]² at depth 1
        // covers pixel centres 2.5..5.5 in each axis: 4 × 4 pixels.
        let mut f = FaceBuffer::new(8, false);
        let sq = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]
            .map(|(x, y)| DVec3::new(x, y, 1.0));
        f.draw(&sq, 7, 1e-6, &mut Scratch::default());
        assert_eq!(f.item.iter().filter(|&&i| i == 7).count(), 16);
        // A nearer square in front of part of it wins those pixels.
        let near = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
            .map(|(x, y)| DVec3::new(x * 0.5, y * 0.5, 0.5));
        f.draw(&near, 3, 1e-6, &mut Scratch::default());
        assert_eq!(f.item.iter().filter(|&&i| i == 3).count(), 16);
        assert_eq!(f.item.iter().filter(|&&i| i == 7).count(), 12);
    }
}
