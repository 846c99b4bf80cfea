//! `--method exact-visibility` on obstructed pairs, against shadow-projection answers computed
//! here: View3D's square obstruction in closed form, and blockers partly in the shaft,
//! touching a face, and stacked, by Gauss–Legendre over cells on which the shadows' edges are
//! fixed linear functions of the receiver point (so the point values, Lambert's formula on
//! rectangles, are analytic there), independent of the estimator's clipping and cubature.

use glam::{DVec3, Vec3};
use radiosity::formfactor::{
    build_estimator_without_tracer, compute, Estimate, EstimatorSettings, Method, TargetError,
};
use radiosity::scene::{Patch, Scene};

use crate::support::exact::{deep_shadow, far_shadow, near_shadow};
use crate::support::howell::{parallel_offset, parallel_rectangles};
use crate::support::lambert::point_to_polygon;
use crate::support::run_cli;

/// An obstruction between the receiver `[0, 1]²` at `z = 0` (facing up) and the source
/// `[0, 1]²` at `z = 1` (facing down).
#[derive(Clone, Copy, Debug)]
enum Blocker {
    /// `[x0, x1] × [y0, y1]` at height `z`, facing up.
    Flat([f64; 4], f64),
    /// The plane `x = a`, `y ∈ [0, 1]`, from `z = bottom` up to the source.
    Hanging(f64, f64),
    /// The plane `x = a`, `y ∈ [0, 1]`, from the receiver up to `z = top`.
    Standing(f64, f64),
}

/// A rectangle `[x0, x1] × [y0, y1]` on the source's plane.
type Rect = [f64; 4];

/// A shadow edge `α + β p` as a function of the receiver point's coordinate `p`.
type Line = (f64, f64);

/// Clips `r` to the source square; `None` if nothing with area is left.
fn on_source(r: Rect) -> Option<Rect> {
    let c = [r[0].max(0.0), r[1].min(1.0), r[2].max(0.0), r[3].min(1.0)];
    (c[0] < c[1] && c[2] < c[3]).then_some(c)
}

impl Blocker {
    /// Its shadow on the source seen from `(px, py, 0)`: a point `p` at height `z` is seen at
    /// `x + (p − x)/z` on `z = 1`. The fins span `y ∈ [0, 1]`, whose shadow
    /// `[py − py/z, py + (1 − py)/z]` covers the source for every `z ≤ 1`.
    fn shadow(self, px: f64, py: f64) -> Option<Rect> {
        let at = |a: f64, p: f64, z: f64| p + (a - p) / z;
        match self {
            Blocker::Flat(r, z) => on_source([
                at(r[0], px, z),
                at(r[1], px, z),
                at(r[2], py, z),
                at(r[3], py, z),
            ]),
            Blocker::Hanging(a, bottom) => {
                let e = at(a, px, bottom);
                on_source([a.min(e), a.max(e), 0.0, 1.0])
            }
            Blocker::Standing(a, top) => {
                let e = at(a, px, top);
                if px < a {
                    on_source([e, 1.0, 0.0, 1.0])
                } else if px > a {
                    on_source([0.0, e, 0.0, 1.0])
                } else {
                    None
                }
            }
        }
    }

    /// The shadow's edges along x and along y as `α + β p` of the receiver point's coordinate
    /// `p`, and where the shadow jumps along x.
    fn edges(self) -> (Vec<Line>, Vec<Line>, Vec<f64>) {
        let line = |a: f64, z: f64| (a / z, 1.0 - 1.0 / z);
        match self {
            Blocker::Flat(r, z) => (
                vec![line(r[0], z), line(r[1], z)],
                vec![line(r[2], z), line(r[3], z)],
                vec![],
            ),
            Blocker::Hanging(a, bottom) => (vec![(a, 0.0), line(a, bottom)], vec![], vec![]),
            Blocker::Standing(a, top) => (vec![line(a, top)], vec![], vec![a]),
        }
    }

    /// Its corners as a patch.
    fn polygon(self) -> Vec<Vec3> {
        let v = |x: f64, y: f64, z: f64| Vec3::new(x as f32, y as f32, z as f32);
        match self {
            Blocker::Flat(r, z) => vec![
                v(r[0], r[2], z),
                v(r[1], r[2], z),
                v(r[1], r[3], z),
                v(r[0], r[3], z),
            ],
            Blocker::Hanging(a, b) => {
                vec![v(a, 0.0, b), v(a, 1.0, b), v(a, 1.0, 1.0), v(a, 0.0, 1.0)]
            }
            Blocker::Standing(a, t) => {
                vec![v(a, 0.0, 0.0), v(a, 1.0, 0.0), v(a, 1.0, t), v(a, 0.0, t)]
            }
        }
    }
}

/// `F_dx→source` from `(px, py, 0)` past `blockers`: the whole source minus the union of the
/// shadows, by inclusion–exclusion over intersections of rectangles.
fn point_value(px: f64, py: f64, blockers: &[Blocker]) -> f64 {
    let x = DVec3::new(px, py, 0.0);
    let f = |r: Rect| {
        let poly = [
            DVec3::new(r[0], r[2], 1.0),
            DVec3::new(r[1], r[2], 1.0),
            DVec3::new(r[1], r[3], 1.0),
            DVec3::new(r[0], r[3], 1.0),
        ];
        point_to_polygon(x, DVec3::Z, &poly)
    };
    let shadows: Vec<Rect> = blockers.iter().filter_map(|b| b.shadow(px, py)).collect();
    let mut union = 0.0;
    for subset in 1..(1u32 << shadows.len()) {
        let mut r = [
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
        ];
        for (k, s) in shadows.iter().enumerate() {
            if subset & (1 << k) != 0 {
                r = [
                    r[0].max(s[0]),
                    r[1].min(s[1]),
                    r[2].max(s[2]),
                    r[3].min(s[3]),
                ];
            }
        }
        if r[0] < r[1] && r[2] < r[3] {
            let sign = if subset.count_ones() % 2 == 1 {
                1.0
            } else {
                -1.0
            };
            union += sign * f(r);
        }
    }
    f([0.0, 1.0, 0.0, 1.0]) - union
}

/// Where, in `(0, 1)`, two of the lines `α + β p` (with the source's edges 0 and 1) cross,
/// and the jumps: the receiver coordinates at which the point value is not analytic.
fn breakpoints(lines: &[Line], jumps: &[f64]) -> Vec<f64> {
    let mut all: Vec<Line> = vec![(0.0, 0.0), (1.0, 0.0)];
    all.extend_from_slice(lines);
    let mut t = vec![0.0, 1.0];
    t.extend_from_slice(jumps);
    for (k, a) in all.iter().enumerate() {
        for b in &all[k + 1..] {
            if (a.1 - b.1).abs() > 1e-12 {
                let p = (b.0 - a.0) / (a.1 - b.1);
                if p > 0.0 && p < 1.0 {
                    t.push(p);
                }
            }
        }
    }
    t.sort_by(f64::total_cmp);
    t.dedup_by(|a, b| (*a - *b).abs() < 1e-14);
    t
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on the Legendre recurrence).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|k| {
            let mut x = (std::f64::consts::PI * (k as f64 + 0.75) / (n as f64 + 0.5)).cos();
            loop {
                let (mut p0, mut p1) = (1.0, x);
                for m in 2..=n {
                    let p2 = ((2 * m - 1) as f64 * x * p1 - (m - 1) as f64 * p0) / m as f64;
                    (p0, p1) = (p1, p2);
                }
                let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    let (mut q0, mut q1) = (1.0, x);
                    for m in 2..=n {
                        let q2 = ((2 * m - 1) as f64 * x * q1 - (m - 1) as f64 * q0) / m as f64;
                        (q0, q1) = (q1, q2);
                    }
                    let dq = n as f64 * (x * q1 - q0) / (x * x - 1.0);
                    return (x, 2.0 / ((1.0 - x * x) * dq * dq));
                }
            }
        })
        .collect()
}

/// `F_12` past `blockers`: 20-point Gauss–Legendre in x and y on every cell between
/// breakpoints (the receiver's area is 1).
fn reference(blockers: &[Blocker]) -> f64 {
    let (mut xs, mut ys, mut jumps) = (Vec::new(), Vec::new(), Vec::new());
    for b in blockers {
        let (x, y, j) = b.edges();
        xs.extend(x);
        ys.extend(y);
        jumps.extend(j);
    }
    let (bx, by) = (breakpoints(&xs, &jumps), breakpoints(&ys, &[]));
    let gl = gauss_legendre(20);
    let mut sum = 0.0;
    for cx in bx.windows(2) {
        let (mx, rx) = (0.5 * (cx[0] + cx[1]), 0.5 * (cx[1] - cx[0]));
        for cy in by.windows(2) {
            let (my, ry) = (0.5 * (cy[0] + cy[1]), 0.5 * (cy[1] - cy[0]));
            for &(u, wu) in &gl {
                for &(v, wv) in &gl {
                    sum += wu * wv * rx * ry * point_value(mx + rx * u, my + ry * v, blockers);
                }
            }
        }
    }
    sum
}

/// Receiver 0, source 1, then the blockers.
fn scene(blockers: &[Blocker]) -> Scene {
    scene_of(blockers.iter().map(|b| b.polygon()).collect())
}

/// Receiver 0, source 1, then the polygons `extra`.
fn scene_of(extra: Vec<Vec<Vec3>>) -> Scene {
    let square = |z: f32, up: bool| {
        let mut v = vec![
            Vec3::new(0.0, 0.0, z),
            Vec3::new(1.0, 0.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(0.0, 1.0, z),
        ];
        if !up {
            v.reverse();
        }
        v
    };
    let mut polys = vec![square(0.0, true), square(1.0, false)];
    polys.extend(extra);
    let patches: Vec<Patch> = polys
        .into_iter()
        .enumerate()
        .map(|(k, v)| Patch::new(k as u32, k as u32, 0, v, [0.5; 3], [0.0; 3]).expect("patch"))
        .collect();
    let names = (0..patches.len()).map(|k| format!("p{k}")).collect();
    Scene::from_patches("obstructed", names, patches)
}

/// `F_ij` by exact visibility to the absolute `target`.
fn exact_visibility(scene: &Scene, i: usize, j: usize, target: f64) -> Estimate {
    let mut settings = EstimatorSettings::new(64, 0);
    settings.budget.target = Some(TargetError::Absolute(target));
    let est = build_estimator_without_tracer(Method::ExactVisibility, scene, &settings)
        .expect("exact visibility needs no tracer");
    est.estimate(i, j)
}

/// Asserts that `e` is within its error bar of `exact`, that the error is below `accuracy`,
/// and that the bar is not wider than the quadrature's `target` plus what rounding the
/// corners to f32 may move a form factor by (one f32 epsilon relative per unit of the
/// largest coordinate over the patches' size, here 1): the bar fails both ways.
fn assert_exact(what: &str, e: &Estimate, exact: f64, target: f64, accuracy: f64, coord: f64) {
    let err = (e.value - exact).abs();
    assert!(
        err <= e.stderr,
        "{what}: {} vs {exact}: error {err:.2e} outside its bar {:.2e}",
        e.value,
        e.stderr
    );
    let corners = f64::from(f32::EPSILON) * exact * coord;
    assert!(
        e.stderr <= target + corners,
        "{what}: bar {:.2e} above the target {target:.0e} and the corners' {corners:.1e}",
        e.stderr
    );
    assert!(
        err <= accuracy,
        "{what}: error {err:.2e} above {accuracy:.0e}"
    );
    assert_eq!(e.rays, 0, "{what}: no rays");
}

#[test]
fn view3ds_square_obstruction_is_three_quarters_of_the_open_value_to_1e9() {
    // View3D's case: the blocker [0, ½]² at z = ½ between unit squares 1 apart. From
    // x = (x0, y0, 0) it throws 2p − x = [−x0, 1 − x0] × [−y0, 1 − y0] on z = 1, so the hidden
    // part of the source is [0, 1 − x0] × [0, 1 − y0]: the point pairs (x, y) with
    // x0 + y0' ≤ 1 and y0 + y1' ≤ 1 (y = (y0', y1')). The kernel depends on y − x only, and
    // (x0, y0') ↦ (1 − y0', 1 − x0) keeps y0' − x0 while swapping x0 + y0' ≤ 1 with its
    // complement: each condition holds on exactly half of the kernel's weight, and applied to
    // one coordinate with the other fixed, so both hold on a quarter. F₁₂ = ¾ F⁰₁₂.
    let blocker = Blocker::Flat([0.0, 0.5, 0.0, 0.5], 0.5);
    let exact = 0.75 * parallel_rectangles(1.0, 1.0, 1.0);
    assert!((exact - 0.149_868_671_773_790_6).abs() < 1e-15);
    // The independent cell quadrature agrees with the closed form.
    assert!((reference(&[blocker]) - exact).abs() < 1e-13);
    let s = scene(&[blocker]);
    let e = exact_visibility(&s, 0, 1, 1e-10);
    assert_exact("F12", &e, exact, 1e-10, 1e-9, 1.0);
    // The other way round (equal areas: F21 = F12), through the other receiver.
    let e = exact_visibility(&s, 1, 0, 1e-10);
    assert_exact("F21", &e, exact, 1e-10, 1e-9, 1.0);
    // The blocker's front sees the source past nothing: the exact unoccluded value.
    let e = exact_visibility(&s, 2, 1, 1e-10);
    let open = parallel_offset([0.0, 0.5, 0.0, 0.5], [0.0, 1.0, 0.0, 1.0], 0.5);
    assert_exact("F31", &e, open, 1e-10, 1e-10, 2.0);
}

#[test]
fn a_blocker_partly_inside_the_shaft_matches_its_shadow_to_1e7() {
    let blockers = [Blocker::Flat([0.5, 1.5, 0.25, 0.75], 0.5)];
    let exact = reference(&blockers);
    let e = exact_visibility(&scene(&blockers), 0, 1, 1e-8);
    assert_exact("partly inside", &e, exact, 1e-8, 1e-7, 1.5);
}

#[test]
fn blockers_touching_either_face_match_their_shadows_to_1e7() {
    // A fin hanging from the source and one standing on the receiver, each seen from both
    // sides. The standing fin's shadow jumps where it stands (the receiver is cut there; not
    // cut, the pair takes 60× as long and misses the target), and it stands off the dyadic
    // grid the cubature's cells fall on, so no cell edge finds the jump by luck.
    for (what, b) in [
        ("hanging", Blocker::Hanging(0.375, 0.5)),
        ("standing", Blocker::Standing(f64::from(0.6f32), 0.375)),
    ] {
        let exact = reference(&[b]);
        let e = exact_visibility(&scene(&[b]), 0, 1, 1e-8);
        assert_exact(what, &e, exact, 1e-8, 1e-7, 1.0);
    }
}

#[test]
fn fins_through_either_face_block_only_between_them() {
    // The touching fins carried on through the source's plane and through the receiver's,
    // facing the other way: the parts beyond the pair's planes hide nothing.
    let fin = |a: f32, z0: f32, z1: f32| {
        vec![
            Vec3::new(a, 1.0, z0),
            Vec3::new(a, 0.0, z0),
            Vec3::new(a, 0.0, z1),
            Vec3::new(a, 1.0, z1),
        ]
    };
    for (what, poly, b) in [
        (
            "through the source",
            fin(0.375, 0.5, 1.5),
            Blocker::Hanging(0.375, 0.5),
        ),
        (
            "through the receiver",
            fin(0.625, -0.5, 0.375),
            Blocker::Standing(0.625, 0.375),
        ),
    ] {
        let exact = reference(&[b]);
        let e = exact_visibility(&scene_of(vec![poly]), 0, 1, 1e-8);
        assert_exact(what, &e, exact, 1e-8, 1e-7, 1.5);
    }
}

#[test]
fn a_low_blocker_between_the_first_cells_points_is_inside_its_bar() {
    // A small blocker just above the receiver hides the source only from points within
    // about 0.06 of it, and it sits where the first cells' 70 cubature points leave a hole
    // of radius 0.125 (around (0.34, 0.34)): both rules miss it and agree. Without the
    // cells' occluder check the entry was 0.199826 ± 4.4e-5 against 0.198899, 21 bars off.
    let b = Blocker::Flat([0.3125, 0.375, 0.3125, 0.375], 0.03125);
    let exact = reference(&[b]);
    let open = parallel_rectangles(1.0, 1.0, 1.0);
    assert!(
        open - exact > 5e-4,
        "the blocker hides {:.1e}",
        open - exact
    );
    let e = exact_visibility(&scene(&[b]), 0, 1, 1e-4);
    assert_exact("low blocker", &e, exact, 1e-4, 1e-5, 1.0);
}

#[test]
fn stacked_blockers_with_overlapping_shadows_match_to_1e7() {
    let blockers = [
        Blocker::Flat([0.25, 0.625, 0.125, 0.5], 0.25),
        Blocker::Flat([0.375, 0.75, 0.25, 0.75], 0.625),
    ];
    let exact = reference(&blockers);
    // Counted once: well above the open value minus both shadows taken apart.
    let apart =
        reference(&blockers[..1]) + reference(&blockers[1..]) - parallel_rectangles(1.0, 1.0, 1.0);
    assert!(exact > apart + 1e-3, "{exact} vs {apart}");
    let e = exact_visibility(&scene(&blockers), 0, 1, 5e-8);
    assert_exact("stacked", &e, exact, 5e-8, 1e-7, 1.0);
}

#[test]
fn shadowed_scenes_are_exact_in_every_entry_without_a_tracer() {
    // Shadow projection (tests/support/exact.rs): each scene's whole matrix, through the pass.
    for case in [near_shadow(), deep_shadow(), far_shadow()] {
        let mut settings = EstimatorSettings::new(64, 0);
        settings.budget.target = Some(TargetError::Absolute(1e-8));
        let est = build_estimator_without_tracer(Method::ExactVisibility, &case.scene, &settings)
            .expect("estimator");
        let (m, stats) = compute(&case.scene, est.as_ref(), &|| {});
        assert_eq!(stats.rays, 0);
        for (i, row) in case.f.iter().enumerate() {
            for (j, &want) in row.iter().enumerate() {
                let e = m.entry(i, j);
                let (v, s) = e.map_or((0.0, 0.0), |e| (f64::from(e.value), f64::from(e.stderr)));
                // f32 storage: half an f32 ulp of the value on top of the bar.
                let err = (v - want).abs();
                let stored = 0.5 * f64::from(f32::EPSILON) * want;
                assert!(
                    err <= s + stored && err <= 1e-7,
                    "{} F{i}{j}: {v} vs {want} (error {err:.2e}, bar {s:.2e})",
                    case.name
                );
            }
        }
    }
}

#[test]
fn the_cli_runs_exact_visibility_and_a_closed_wall_leaks_nothing() {
    // Two unit squares 2 apart, a 2 × 2 blocker halfway: F between the squares is exactly 0.
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("ff.json");
    let scene = crate::support::scene_path("blocked-squares");
    let out = run_cli(
        &[
            "formfactors",
            scene.to_str().expect("path"),
            "--method",
            "exact-visibility",
            "--json",
            json.to_str().expect("path"),
            "--quiet",
        ],
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&json).expect("json");
    let doc: serde_json::Value = serde_json::from_str(&text).expect("parse");
    assert_eq!(doc["method"], "exact-visibility");
    let entries = doc["form_factors"].as_array().expect("entries");
    let get = |i: u64, j: u64| {
        entries
            .iter()
            .find(|e| e["i"] == i && e["j"] == j)
            .map(|e| e["value"].as_f64().expect("value"))
    };
    // Bottom (0) and top (2) see only the blocker (1), which hides them from each other.
    assert_eq!(get(0, 2).unwrap_or(0.0), 0.0);
    assert_eq!(get(2, 0).unwrap_or(0.0), 0.0);
    let open = parallel_offset([0.0, 1.0, 0.0, 1.0], [-0.5, 1.5, -0.5, 1.5], 1.0);
    let f01 = get(0, 1).expect("F01");
    assert!((f01 - open).abs() < 1e-6, "{f01} vs {open}");
}

/// The pass of `auto` over `scene` with the absolute `target` (64 to 4,096 samples for the
/// pairs it samples): the entry (0, 1) and the rays the pass cast.
fn auto_pass(scene: &Scene, target: f64) -> (Estimate, u64) {
    let tracer = radiosity::raytrace::Tracer::new(scene).expect("embree scene");
    let mut settings = EstimatorSettings::new(64, 0);
    settings.budget.target = Some(TargetError::Absolute(target));
    settings.budget.max_samples = 4096;
    let est = radiosity::formfactor::build_estimator(Method::Auto, scene, &tracer, &settings)
        .expect("estimator");
    let (m, stats) = compute(scene, est.as_ref(), &|| {});
    let e = m.entry(0, 1).expect("F01");
    let e = Estimate {
        value: f64::from(e.value),
        stderr: f64::from(e.stderr),
        rays: stats.rays,
        replicates: None,
    };
    (e, stats.rays)
}

#[test]
fn auto_takes_exact_visibility_for_few_occluders_under_a_tight_target_only() {
    use radiosity::formfactor::estimators::{EXACT_LOOSEST_ABSOLUTE, EXACT_MOST_OCCLUDERS};
    let blocker = Blocker::Flat([0.0, 0.5, 0.0, 0.5], 0.5);
    let exact = 0.75 * parallel_rectangles(1.0, 1.0, 1.0);
    let s = scene(&[blocker]);
    // 1e-6: no rays at all (every other pair's shaft is empty), and the exact answer.
    let (e, rays) = auto_pass(&s, 1e-6);
    assert_eq!(rays, 0, "auto cast rays under a 1e-6 target");
    let stored = 0.5 * f64::from(f32::EPSILON) * exact;
    assert!(
        (e.value - exact).abs() <= e.stderr + stored && e.stderr <= 1e-6 + 2e-8,
        "{} ± {:.1e} vs {exact}",
        e.value,
        e.stderr
    );
    // A loose target: projected sampling, rays cast, the value within its sampled bar.
    let (e, rays) = auto_pass(&s, 10.0 * EXACT_LOOSEST_ABSOLUTE);
    assert!(rays > 0, "auto cast no rays under a 1e-3 target");
    assert!(
        (e.value - exact).abs() <= 4.0 * e.stderr,
        "{e:?} vs {exact}"
    );
    // More occluders than the rule allows (small blockers in a row): sampled again.
    let many: Vec<Blocker> = (0..=EXACT_MOST_OCCLUDERS)
        .map(|k| {
            let x = 0.1 + 0.16 * k as f64;
            Blocker::Flat([x, x + 0.08, 0.45, 0.55], 0.5)
        })
        .collect();
    let (_, rays) = auto_pass(&scene(&many), 1e-6);
    assert!(
        rays > 0,
        "auto took {} occluders to exact visibility",
        many.len()
    );
}
