//! Covered area: the part of each patch that lies inside other geometry, where it can neither
//! receive nor send light.
//!
//! A box resting on a floor, or two boxes pushed into each other, leave part of a patch
//! inside a closed object. `F_ij` is an average over the whole of patch `i`, so it counts the
//! covered part as receiving nothing, while everyone who gathers from `i` sees only its open
//! part: solved as it is, `B_i` is the average of a lit part and a dark part that no one can
//! see, and the open part is shown too dark (on `generate room-clutter`, 10 % of the patches
//! had rows summing to 0.6 in a closed room). [`covered_fractions`] measures each patch's
//! open fraction `α_i`; the bake divides row `i` by `α_i`, so `B_i` is the radiosity of the
//! open part, and energy is kept: `A_i α_i F_ij / α_i = A_j F_ji` still holds for the open
//! areas.
//!
//! A point is covered if most of the light it would gather comes from inside something:
//! of eight rays spread over its hemisphere by the cosine (two rings, 30° and 60° from the
//! normal, four headings each: one eighth of the gathered light each), at least
//! `INSIDE_RAYS` meet either the back of a face, or a face whose own normal ray meets a back
//! face (a floor under a box: a box without a bottom is closed by the floor, and the floor
//! there is itself covered). From inside a closed solid every ray does, whatever other
//! objects pierce it; from the open, rays meet fronts. Under a one-sided table top some
//! rays leave sideways: a 1 × 1 top 0.5 above the floor takes about half of its centre's
//! light, and is not cover. `SCOUT_POINTS` stratified points per patch are tested first; a
//! patch with none covered is open, else `POINTS` points measure its open fraction. The
//! fraction's sampling error (about a point's share where a boundary crosses the patch) is
//! not in the error bars, and a covered sliver smaller than a scout point's share can be
//! missed.

use glam::Vec3;
use rayon::prelude::*;

use crate::raytrace::Tracer;
use crate::sampling::{sobol4, stream_seed, PolygonSampler};
use crate::scene::{Patch, Scene};

/// Stratified points per patch that measure a covered patch's open fraction.
pub const POINTS: u32 = 256;

/// Points per patch that decide whether any of it is covered.
pub const SCOUT_POINTS: u32 = 64;

/// Of the eight rays from a point, how many must meet cover for the point to be covered.
const INSIDE_RAYS: usize = 6;

/// Per patch, the fraction of its area that is open (not inside other geometry), in
/// `[0, 1]`; rows in parallel, each a function of (scene, patch, seed) only.
pub fn covered_fractions(scene: &Scene, tracer: &Tracer, seed: u64) -> Vec<f64> {
    scene
        .patches
        .par_iter()
        .map(|p| open_fraction(scene, tracer, p, seed))
        .collect()
}

fn open_fraction(scene: &Scene, tracer: &Tracer, p: &Patch, seed: u64) -> f64 {
    let sampler = PolygonSampler::new(&p.vertices);
    let s = stream_seed(seed, u64::from(p.id), 0, 0x434f_5645);
    let dirs = directions(p);
    let covered_among = |points: std::ops::Range<u32>| {
        points
            .filter(|&k| {
                let u = sobol4(k, s);
                let x = sampler.sample([u[0], u[1]]);
                let origin = x + p.normal * tracer.offset(x);
                is_covered(scene, tracer, origin, &dirs)
            })
            .count()
    };
    // The scout points are the first of the full set (one Sobol sequence): the full count
    // goes on from them.
    let scouts = covered_among(0..SCOUT_POINTS);
    if scouts == 0 {
        return 1.0;
    }
    let covered = scouts + covered_among(SCOUT_POINTS..POINTS);
    1.0 - covered as f64 / f64::from(POINTS)
}

/// Whether the point `x` of patch `p` is covered (inside other geometry, by the test the
/// open fraction counts with).
pub fn point_covered(scene: &Scene, tracer: &Tracer, p: &Patch, x: Vec3) -> bool {
    let origin = x + p.normal * tracer.offset(x);
    is_covered(scene, tracer, origin, &directions(p))
}

/// At least [`INSIDE_RAYS`] of the rays from `origin` meet cover (see the module docs); stops
/// as soon as the answer is known.
fn is_covered(scene: &Scene, tracer: &Tracer, origin: Vec3, dirs: &[Vec3; 8]) -> bool {
    let (mut inside, mut outside) = (0, 0);
    for &d in dirs {
        if meets_cover(scene, tracer, origin, d) {
            inside += 1;
            if inside >= INSIDE_RAYS {
                return true;
            }
        } else {
            outside += 1;
            if outside > dirs.len() - INSIDE_RAYS {
                return false;
            }
        }
    }
    false
}

/// The ray meets the back of a face, or a face whose normal ray does.
fn meets_cover(scene: &Scene, tracer: &Tracer, origin: Vec3, dir: Vec3) -> bool {
    let Some(h) = tracer.first_hit(scene, origin, dir) else {
        return false;
    };
    let Some(q) = scene.patches.get(h.patch as usize) else {
        return false;
    };
    if q.normal.dot(dir) > 0.0 {
        return true;
    }
    let from = h.point + q.normal * tracer.offset(h.point);
    tracer
        .first_hit(scene, from, q.normal)
        .and_then(|g| scene.patches.get(g.patch as usize))
        .is_some_and(|r| r.normal.dot(q.normal) > 0.0)
}

/// Eight directions, each carrying an eighth of the cosine-weighted hemisphere: rings at
/// `sin²θ = ¼` and `¾` (30° and 60°), four headings each, the rings turned 45° apart.
fn directions(p: &Patch) -> [Vec3; 8] {
    let n = p.normal;
    let t = (p.vertices[1] - p.vertices[0]).normalize_or_zero();
    let b = n.cross(t);
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let ring = |sin: f32, headings: [(f32, f32); 4]| {
        let cos = (1.0 - sin * sin).sqrt();
        headings.map(|(c, s)| (n * cos + (t * c + b * s) * sin).normalize())
    };
    let inner = ring(0.5, [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]);
    let outer = ring(0.75f32.sqrt(), [(h, h), (-h, h), (-h, -h), (h, -h)]);
    [
        inner[0], inner[1], inner[2], inner[3], outer[0], outer[1], outer[2], outer[3],
    ]
}

/// The factor each row is multiplied by: `1/α_i` for a partly covered patch, but never so
/// much that the row sums above 1 (a patch with a sliver open has a noisy row, and no
/// patch can send more than all its light); `1` for an open patch and for one covered
/// wholly (no one sees it).
pub fn row_factors(open: &[f64], row_sums: &[f64]) -> Vec<f64> {
    open.iter()
        .zip(row_sums)
        .map(|(&a, &s)| {
            if a > 0.0 && a < 1.0 {
                let most = if s > 0.0 { 1.0 / s } else { f64::INFINITY };
                (1.0 / a).min(most).max(1.0)
            } else {
                1.0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quad of object 0 for the first patch, object 1 for the others.
    fn quad(id: u32, v: [[f32; 3]; 4]) -> Patch {
        let v = v.iter().map(|&c| Vec3::from_array(c)).collect();
        Patch::new(id, id.min(1), id, v, [0.5; 3], [0.0; 3]).expect("a quad")
    }

    /// A 2×2 floor at z = 0 facing up, and a closed unit cube (outward faces) resting on it
    /// over the floor's quarter `[0, 1]²`.
    fn floor_and_cube(bottom: bool) -> Scene {
        let mut p = vec![quad(
            0,
            [[0., 0., 0.], [2., 0., 0.], [2., 2., 0.], [0., 2., 0.]],
        )];
        let faces = [
            [[0., 0., 1.], [1., 0., 1.], [1., 1., 1.], [0., 1., 1.]], // top
            [[0., 0., 0.], [1., 0., 0.], [1., 0., 1.], [0., 0., 1.]], // y = 0
            [[1., 0., 0.], [1., 1., 0.], [1., 1., 1.], [1., 0., 1.]], // x = 1
            [[1., 1., 0.], [0., 1., 0.], [0., 1., 1.], [1., 1., 1.]], // y = 1
            [[0., 1., 0.], [0., 0., 0.], [0., 0., 1.], [0., 1., 1.]], // x = 0
        ];
        for f in faces {
            p.push(quad(p.len() as u32, f));
        }
        if bottom {
            p.push(quad(
                p.len() as u32,
                [[0., 0., 0.], [0., 1., 0.], [1., 1., 0.], [1., 0., 0.]],
            ));
        }
        Scene::from_patches("cube", vec!["floor".into(), "cube".into()], p)
    }

    #[test]
    fn a_cube_on_a_floor_covers_a_quarter_of_it_with_or_without_its_bottom() {
        for bottom in [false, true] {
            let scene = floor_and_cube(bottom);
            let tracer = Tracer::new(&scene).expect("tracer");
            let open = covered_fractions(&scene, &tracer, 0);
            // Stratified points: the quarter is found to within a point or two.
            assert!(
                (open[0] - 0.75).abs() <= 2.0 / f64::from(POINTS),
                "{open:?}"
            );
            // The cube's sides stand on the floor and are open; so is its top.
            assert!(open[1..6].iter().all(|&a| a == 1.0), "{open:?}");
        }
    }

    #[test]
    fn a_one_sided_table_top_does_not_cover_the_floor_below() {
        // The top at height 0.5 faces up, its back towards the floor; light still reaches
        // the floor from the sides, so nothing is covered.
        let p = vec![
            quad(0, [[0., 0., 0.], [2., 0., 0.], [2., 2., 0.], [0., 2., 0.]]),
            quad(
                1,
                [
                    [0.5, 0.5, 0.5],
                    [1.5, 0.5, 0.5],
                    [1.5, 1.5, 0.5],
                    [0.5, 1.5, 0.5],
                ],
            ),
        ];
        let scene = Scene::from_patches("table", vec!["floor".into(), "top".into()], p);
        let tracer = Tracer::new(&scene).expect("tracer");
        assert_eq!(covered_fractions(&scene, &tracer, 0), vec![1.0, 1.0]);
    }
}
