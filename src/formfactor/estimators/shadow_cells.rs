//! Adaptive cubature of the visible form factor over a receiver piece, with an error estimate
//! that sees every shadow entering a cell.
//!
//! The rule is the engine's ([`integrate_over_polygon`](crate::geometry::integrate_over_polygon):
//! Radon's degree-5 rule on a triangle against the same rule on its quarters, the worst cell
//! split first), but comparing two rules on the same cell cannot see a shadow that falls
//! between both rules' points: among many occluders (a city's ground under its buildings)
//! such shadows agreed by chance and left bars 10³× too narrow. So each cell also asks which
//! occluders can cast a shadow on the source from *some* point of it: exactly those that
//! meet the convex hull of the cell and the source's front part `J` (the union of the
//! segments from the cell to `J`). An occluder that does, yet casts a shadow from only some
//! or none of the cell's 28 points, is an event inside the cell (the edge of the region from
//! which it hides part of `J`), and the cell's estimate gains what that occluder could hide at
//! most: the cell's area times the largest form factor, over probe points of the cell, of the
//! occluder's part inside the hull (every shadow it casts from the cell is the projection of
//! that part, so it hides no more). Such cells are split until the events' bound is small;
//! as a cell shrinks onto an event line, the occluder's part in its hull shrinks with it.
//! Cells whose points all see the same occluders cast shadows keep the rules' comparison.

use std::cell::RefCell;
use std::collections::BinaryHeap;

use glam::DVec3;

use crate::geometry::clip::clip_polygon;
use crate::geometry::quadrature::{bisect, is_sliver, quarter, rule};
use crate::geometry::{point_to_polygon, visible_form_factor, QuadratureOptions, VisibleScratch};
use crate::raytrace::shaft::hull_faces;

/// The integrand of one pair: the receiver's normal, the source, the occluders, and what the
/// cell being evaluated has seen so far.
pub(crate) struct ShadowIntegrand<'a> {
    ni: DVec3,
    source: &'a [DVec3],
    nj: DVec3,
    occluders: &'a [Vec<DVec3>],
    /// The source clipped to the front of the receiver's plane (`J`, the same for every point
    /// of the receiver).
    front: Vec<DVec3>,
    state: RefCell<Tally>,
}

/// Per-thread buffers and the casting counts of the points evaluated since the last reset.
#[derive(Default)]
struct Tally {
    scratch: VisibleScratch,
    casting: Vec<u32>,
    points: u32,
}

impl<'a> ShadowIntegrand<'a> {
    /// The integrand for a receiver with normal `ni` through `on_receiver`, the source
    /// `source` (normal `nj`) and the pair's `occluders`.
    pub fn new(
        ni: DVec3,
        on_receiver: DVec3,
        source: &'a [DVec3],
        nj: DVec3,
        occluders: &'a [Vec<DVec3>],
    ) -> Self {
        let mut front = Vec::with_capacity(source.len() + 1);
        clip_polygon(source, |v| (v - on_receiver).dot(ni), &mut |v| {
            front.push(v)
        });
        ShadowIntegrand {
            ni,
            source,
            nj,
            occluders,
            front,
            state: RefCell::new(Tally {
                casting: vec![0; occluders.len()],
                ..Tally::default()
            }),
        }
    }

    /// `F_dx→visible` at `x`, counting which occluders cast a shadow there.
    fn value(&self, x: DVec3) -> f64 {
        let mut t = self.state.borrow_mut();
        let t = &mut *t;
        let v = visible_form_factor(
            x,
            self.ni,
            self.source,
            self.nj,
            self.occluders,
            &mut t.scratch,
        );
        for &k in t.scratch.casting() {
            t.casting[k] += 1;
        }
        t.points += 1;
        v
    }

    /// Starts a new cell's counts.
    fn reset(&self) {
        let mut t = self.state.borrow_mut();
        t.casting.iter_mut().for_each(|c| *c = 0);
        t.points = 0;
    }

    /// What the occluders casting from only some (or none) of the points counted since
    /// [`Self::reset`] could hide over the cell `t` at most (0 when the cell holds no event).
    fn event_bound(&self, t: &[DVec3; 3]) -> f64 {
        let counts = {
            let s = self.state.borrow();
            if s.casting.iter().all(|&c| c == s.points) || self.front.len() < 3 {
                return 0.0;
            }
            (s.casting.clone(), s.points)
        };
        let faces = hull_planes(t, &self.front);
        let area = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
        let probes = probes(t);
        let mut bound = 0.0;
        let (mut part, mut tmp) = (Vec::new(), Vec::new());
        for (k, occ) in self.occluders.iter().enumerate() {
            if counts.0[k] == counts.1 {
                continue;
            }
            part.clear();
            part.extend_from_slice(occ);
            for &(n, d) in &faces {
                tmp.clear();
                clip_polygon(&part, |v| d - n.dot(v), &mut |v| tmp.push(v));
                std::mem::swap(&mut part, &mut tmp);
                if part.len() < 3 {
                    break;
                }
            }
            if part.len() < 3 {
                continue;
            }
            let most = probes
                .iter()
                .map(|&x| point_to_polygon(x, self.ni, &part))
                .fold(0.0, f64::max);
            bound += area * most;
        }
        bound
    }
}

/// Corners, edge midpoints and centroid of `t`, nudged into it so no probe sits on an
/// occluder standing on the receiver's cut.
fn probes(t: &[DVec3; 3]) -> [DVec3; 7] {
    let c = (t[0] + t[1] + t[2]) / 3.0;
    let inside = |p: DVec3| p + (c - p) * 1e-6;
    [
        inside(t[0]),
        inside(t[1]),
        inside(t[2]),
        inside(0.5 * (t[0] + t[1])),
        inside(0.5 * (t[1] + t[2])),
        inside(0.5 * (t[2] + t[0])),
        c,
    ]
}

/// The outward planes `(n, d)` of the convex hull of `a` and `b` (the shaft's own, from
/// [`hull_faces`]), each pushed out by a tolerance of `1e-9 ×` their size so corners on a
/// plane stay inside.
fn hull_planes(a: &[DVec3], b: &[DVec3]) -> Vec<(DVec3, f64)> {
    let (lo, hi) = a.iter().chain(b).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    let tol = 1e-9 * (hi - lo).length();
    let mut faces = Vec::new();
    hull_faces(a, b, tol, &mut faces);
    faces.iter().map(|f| (f.n, f.d + tol)).collect()
}

/// A triangle with its refined pieces' values and its error estimate (the rules' difference
/// plus the events' bound).
struct Cell {
    err: f64,
    value: f64,
    pieces: Vec<([DVec3; 3], f64)>,
}

impl Cell {
    /// `t` with its rule value `q`, its quarters (or, for a sliver, its halves too) evaluated.
    fn new(t: &[DVec3; 3], q: f64, f: &ShadowIntegrand) -> Cell {
        f.reset();
        let value = |p: DVec3| f.value(p);
        let quarters: Vec<([DVec3; 3], f64)> =
            quarter(t).iter().map(|c| (*c, rule(c, &value))).collect();
        let q4: f64 = quarters.iter().map(|p| p.1).sum();
        let mut err = (q - q4).abs();
        let pieces = if is_sliver(t) {
            let halves: Vec<([DVec3; 3], f64)> =
                bisect(t).iter().map(|c| (*c, rule(c, &value))).collect();
            err = err.max((q - halves[0].1 - halves[1].1).abs());
            halves
        } else {
            quarters
        };
        err += f.event_bound(t);
        Cell {
            err,
            value: q4,
            pieces,
        }
    }
}

impl PartialEq for Cell {
    fn eq(&self, o: &Self) -> bool {
        self.err == o.err
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Cell {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.err.total_cmp(&o.err)
    }
}

/// `(∫_P F_dx→visible dA_x, error estimate)` over the convex receiver piece `corners`.
pub(crate) fn integrate_visible(
    corners: &[DVec3],
    opts: &QuadratureOptions,
    f: &ShadowIntegrand,
) -> (f64, f64) {
    let value = |p: DVec3| f.value(p);
    let mut heap = BinaryHeap::new();
    let mut area = 0.0;
    for k in 1..corners.len() - 1 {
        let t = [corners[0], corners[k], corners[k + 1]];
        area += 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
        let q = rule(&t, &value);
        heap.push(Cell::new(&t, q, f));
    }
    let total = |h: &BinaryHeap<Cell>| {
        h.iter()
            .fold((0.0, 0.0), |(v, e), c| (v + c.value, e + c.err))
    };
    let (mut value, mut err) = total(&heap);
    let mut splits = 0;
    while err > (opts.rel_tol * value.abs()).max(opts.abs_tol * area) && splits < opts.max_splits {
        let Some(cell) = heap.pop() else { break };
        value -= cell.value;
        err -= cell.err;
        for (t, q) in cell.pieces {
            let c = Cell::new(&t, q, f);
            value += c.value;
            err += c.err;
            heap.push(c);
        }
        splits += 1;
        if splits % 64 == 0 {
            (value, err) = total(&heap);
        }
    }
    if splits % 64 != 0 {
        (value, err) = total(&heap);
    }
    (value, err)
}
