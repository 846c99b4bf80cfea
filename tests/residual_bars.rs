//! The hierarchy's residual pass on a coarse hierarchy, against an independent reference: the
//! bar it gives every leaf covers the leaf's actual error and is not much wider, and two
//! passes cut the faces' error and stay within their own bar.
//!
//! **Scene.** A closed unit room of reflectance 0.8, lit by a small lamp (1/16 of the
//! ceiling, `L_e = 10`), with a cube on the floor that casts shadows (`write_room`). Every
//! corner is a multiple of 1/16, so both the hierarchy's quadtree leaves and the reference's
//! patches are axis-aligned rectangles on the same dyadic grid, and a leaf's reference value
//! is the exact area-weighted mean of the reference patches it overlaps (`reference_over`).
//!
//! **Coarse hierarchy.** ε = 1 and elements not split below a quarter of the room
//! (`coarse`): 94 leaves, the median 11 % off the reference (the links' transport at that ε,
//! with 8.5–13.5 % on other seeds). Both tests bake it and the reference in under 2 s.
//!
//! **Reference.** The full matrix with the `auto` estimator (analytic form factors between
//! unoccluded patches, sampled ones with their own bars where the cube is in the way) at
//! patches of 1/8, half a leaf's side, with its per-patch error bar. Its own error, measured
//! against the same bake at patches of 1/16 (17 s, not run here) over these leaves: median
//! 0.15 %, at most 2.4 %, and never more than 1.3 times the two references' bars added;
//! the error of the two-pass bake is the same against either (2.7 %). The coarse bake is
//! checked to be wrong by more than three reference bars on most of its area, so the
//! reference is precise enough to judge it.

use std::fs;
use std::path::{Path, PathBuf};

use glam::Vec3;
use radiosity::bake::{bake, BakeConfig, BakeMethod, Baked, PatchSize};
use radiosity::formfactor::Method;
use radiosity::scene::Patch;

const RHO: f64 = 0.8;
const LE: f64 = 10.0;

/// The axis-aligned rectangle `lo..hi` (flat along one axis), wound so that its normal
/// points along `toward`.
fn rect(lo: Vec3, hi: Vec3, toward: Vec3) -> [Vec3; 4] {
    let flat = (0..3).find(|&a| lo[a] == hi[a]).expect("a flat rectangle");
    let (u, v) = ((flat + 1) % 3, (flat + 2) % 3);
    let corner = |a: f32, b: f32| {
        let mut p = lo;
        p[u] = a;
        p[v] = b;
        p
    };
    let mut q = [
        corner(lo[u], lo[v]),
        corner(hi[u], lo[v]),
        corner(hi[u], hi[v]),
        corner(lo[u], hi[v]),
    ];
    if (q[1] - q[0]).cross(q[2] - q[0]).dot(toward) < 0.0 {
        q.reverse();
    }
    q
}

/// The unit room, faces inward, its ceiling (y = 1) in nine pieces around the lamp
/// `[6/16, 10/16]²`, and a cube `[4/16, 8/16] × [0, 4/16] × [6/16, 10/16]` on the floor,
/// its five visible faces outward. Returns the OBJ's path.
fn write_room(dir: &Path) -> PathBuf {
    let mut quads: Vec<([Vec3; 4], bool)> = Vec::new();
    let centre = Vec3::splat(0.5);
    for axis in 0..3 {
        for side in [0.0f32, 1.0] {
            if axis == 1 && side == 1.0 {
                continue; // the ceiling, in pieces below
            }
            let (mut lo, mut hi) = (Vec3::ZERO, Vec3::ONE);
            lo[axis] = side;
            hi[axis] = side;
            quads.push((rect(lo, hi, centre - lo), false));
        }
    }
    let cuts = [0.0f32, 6.0 / 16.0, 10.0 / 16.0, 1.0];
    for i in 0..3 {
        for j in 0..3 {
            let lo = Vec3::new(cuts[i], 1.0, cuts[j]);
            let hi = Vec3::new(cuts[i + 1], 1.0, cuts[j + 1]);
            quads.push((rect(lo, hi, -Vec3::Y), i == 1 && j == 1));
        }
    }
    let (lo, hi) = (
        Vec3::new(4.0, 0.0, 6.0) / 16.0,
        Vec3::new(8.0, 4.0, 10.0) / 16.0,
    );
    let mid = 0.5 * (lo + hi);
    for axis in 0..3 {
        for side in [lo[axis], hi[axis]] {
            if axis == 1 && side == 0.0 {
                continue; // on the floor
            }
            let (mut a, mut b) = (lo, hi);
            a[axis] = side;
            b[axis] = side;
            quads.push((rect(a, b, a - mid), false));
        }
    }
    let mut obj = String::from("mtllib r.mtl\n");
    for (k, (q, lamp)) in quads.iter().enumerate() {
        obj += &format!("o f{k}\nusemtl {}\n", if *lamp { "lamp" } else { "wall" });
        for v in q {
            obj += &format!("v {} {} {}\n", v.x, v.y, v.z);
        }
        let i = 4 * k + 1;
        obj += &format!("f {} {} {} {}\n", i, i + 1, i + 2, i + 3);
    }
    let mtl =
        format!("newmtl wall\nKd {RHO} {RHO} {RHO}\nnewmtl lamp\nKd 0 0 0\nKe {LE} {LE} {LE}\n");
    fs::write(dir.join("r.mtl"), mtl).expect("mtl");
    let path = dir.join("r.obj");
    fs::write(&path, obj).expect("obj");
    path
}

/// A bake of the room with a token image (the radiosity is what is checked).
fn config(scene: &Path, dir: &Path, name: &str) -> BakeConfig {
    let mut config = BakeConfig::new(scene, dir.join(format!("{name}.exr")));
    config.camera.eye = Some(Vec3::new(0.5, 0.5, 0.95));
    config.camera.target = Some(Vec3::new(0.5, 0.4, 0.0));
    (config.camera.width, config.camera.height) = (Some(8), Some(6));
    config.render.spp = 1;
    config
}

/// The reference: the full matrix by `auto` at patches of 1/8 (the sizes just above 1/8
/// keep the exact multiples of 1/16 from rounding up to one more piece).
fn reference(scene: &Path, dir: &Path) -> Reference {
    let mut c = config(scene, dir, "reference");
    c.method = Some(BakeMethod::Matrix(Method::Auto));
    c.patch_size = PatchSize::Fixed(0.1251);
    c.layers.stderr = true;
    let baked = bake(&c, &()).expect("reference bake");
    let bar = baked
        .matrix()
        .expect("the full matrix ran")
        .stderr
        .clone()
        .expect("the reference's bar");
    Reference {
        patches: baked.scene.patches,
        b: baked.b,
        bar,
    }
}

struct Reference {
    patches: Vec<Patch>,
    b: Vec<[f64; 3]>,
    bar: Vec<[f64; 3]>,
}

/// The coarse hierarchy: ε = 1, elements not split below a quarter of the room, with the
/// residual pass (its bar asked through the `stderr` layer) and `passes` corrections.
fn coarse(scene: &Path, dir: &Path, passes: usize) -> Baked {
    let mut c = config(scene, dir, &format!("coarse{passes}"));
    c.method = Some(BakeMethod::Hierarchical);
    c.hierarchy.epsilon = 1.0;
    c.hierarchy.min_element = Some(0.25);
    c.hierarchy.residual.passes = passes;
    c.layers.stderr = true;
    bake(&c, &()).expect("hierarchical bake")
}

/// An axis-aligned flat patch: its flat axis, the coordinate there, and its extent along
/// the other two axes.
fn extent(p: &Patch) -> (usize, f32, [f32; 2], [f32; 2]) {
    let n = p.normal.abs();
    let flat = (0..3)
        .find(|&a| n[a] > 0.99)
        .expect("an axis-aligned patch");
    let (u, v) = ((flat + 1) % 3, (flat + 2) % 3);
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for q in &p.vertices {
        for (k, a) in [u, v].into_iter().enumerate() {
            lo[k] = lo[k].min(q[a]);
            hi[k] = hi[k].max(q[a]);
        }
    }
    (flat, p.vertices[0][flat], lo, hi)
}

/// Per cell (a leaf or an input face): the reference's area mean over it (channel 0: the
/// room is grey) and that mean's bar, the patches' bars added linearly (an upper estimate
/// whatever their correlation).
fn reference_over(cells: &[Patch], r: &Reference) -> Vec<(f64, f64)> {
    let ext: Vec<_> = r.patches.iter().map(extent).collect();
    cells
        .iter()
        .map(|cell| {
            let (flat, at, lo, hi) = extent(cell);
            let (mut sum, mut bar, mut area) = (0.0, 0.0, 0.0);
            for (k, &(f, a, plo, phi)) in ext.iter().enumerate() {
                if f != flat || a != at || r.patches[k].normal.dot(cell.normal) < 0.5 {
                    continue;
                }
                let w: f64 = (0..2)
                    .map(|i| f64::from((hi[i].min(phi[i]) - lo[i].max(plo[i])).max(0.0)))
                    .product();
                sum += w * r.b[k][0];
                bar += w * r.bar[k][0];
                area += w;
            }
            assert!(
                (area - cell.area).abs() < 1e-4 * cell.area,
                "cell of area {} covered by {area} of the reference",
                cell.area
            );
            (sum / area, bar / area)
        })
        .collect()
}

/// One cell's value and bar against the reference's.
struct Checked {
    area: f64,
    got: f64,
    bar: f64,
    want: f64,
    want_bar: f64,
}

impl Checked {
    fn error(&self) -> f64 {
        self.got - self.want
    }
}

/// The non-emitting cells of `cells` with their values `b` and bars `bar` (channel 0),
/// against the reference.
fn check(cells: &[Patch], b: &[[f64; 3]], bar: &[[f64; 3]], r: &Reference) -> Vec<Checked> {
    assert_eq!(cells.len(), b.len());
    assert_eq!(cells.len(), bar.len());
    reference_over(cells, r)
        .into_iter()
        .enumerate()
        .filter(|&(k, _)| cells[k].emission[0] == 0.0)
        .map(|(k, (want, want_bar))| Checked {
            area: cells[k].area,
            got: b[k][0],
            bar: bar[k][0],
            want,
            want_bar,
        })
        .collect()
}

/// The area share of `cells` whose error is within 3 of their bars scaled by `scale`, with
/// the reference's bar in quadrature.
fn coverage(cells: &[Checked], scale: f64) -> f64 {
    let total: f64 = cells.iter().map(|c| c.area).sum();
    let within: f64 = cells
        .iter()
        .filter(|c| c.error().abs() <= 3.0 * (scale * c.bar).hypot(c.want_bar))
        .map(|c| c.area)
        .sum();
    within / total
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The median over cells of bar / |error|.
fn median_ratio(cells: &[Checked]) -> f64 {
    median(cells.iter().map(|c| c.bar / c.error().abs()).collect())
}

/// `Σ A |error| / Σ A B_ref`, and the same of the bars.
fn mean_error_and_bar(cells: &[Checked]) -> (f64, f64) {
    let light: f64 = cells.iter().map(|c| c.area * c.want).sum();
    let error: f64 = cells.iter().map(|c| c.area * c.error().abs()).sum();
    let bar: f64 = cells.iter().map(|c| c.area * c.bar).sum();
    (error / light, bar / light)
}

/// The residual pass's leaf bar (passes = 0: it only measures) on the coarse hierarchy,
/// against the reference, leaf by leaf (93 leaves besides the lamp). Measured at seed 0, and
/// in brackets over seeds 1–6 (`BakeConfig::with_seed`, not run here):
///
/// - Not vacuous: on at least half the area the coarse leaves are off by more than three of
///   the reference's bars. Measured: 100 % (99–100 %); median |error| 11 % of B (9–14 %),
///   the reference's median bar 0.2 %.
/// - Not too narrow: the leaves whose |error| is within 3 bars (the reference's bar in
///   quadrature) hold at least 90 % of the area. Measured: 100 % (100 %). With the bar
///   halved 75 % (61–94 %), at a third 4 % (4–16 %): a bar 3× too narrow fails on every
///   seed, one 2× too narrow on this one.
/// - Not too wide: the median bar / |error| is at most 2. Measured 0.74 (0.72–0.84): the
///   bar is `√(d² + σ_d²)` with `d` the estimated error itself, so about 1 is what a bar
///   that measures the error gives; it reads a little low here because `d` propagates the
///   residual through the coarse links, which carry part of the very error it measures
///   (3 bars still cover every leaf). A bar 2.4× too wide fails on every seed.
#[test]
fn the_leaf_bar_of_a_coarse_hierarchy_covers_its_error_and_is_not_much_wider() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = write_room(dir.path());
    let r = reference(&scene, dir.path());
    let baked = coarse(&scene, dir.path(), 0);
    let run = baked.hierarchy().expect("the hierarchy ran");
    let bars = &run
        .residual
        .as_ref()
        .expect("the residual pass ran")
        .leaf_bar;
    let leaves = check(&run.leaves.patches, &run.leaf_b, bars, &r);
    let total: f64 = leaves.iter().map(|c| c.area).sum();
    let wrong: f64 = leaves
        .iter()
        .filter(|c| c.error().abs() > 3.0 * c.want_bar)
        .map(|c| c.area)
        .sum::<f64>()
        / total;
    let (error, bar) = mean_error_and_bar(&leaves);
    let rel = |f: fn(&Checked) -> f64| median(leaves.iter().map(|c| f(c) / c.want).collect());
    let covered = coverage(&leaves, 1.0);
    let ratio = median_ratio(&leaves);
    eprintln!(
        "{} leaves: median |error| {:.4} of B, median bar {:.4}, median reference bar {:.2e}; \
         area mean |error| {error:.4}, bar {bar:.4}; wrong by > 3 reference bars: {:.1} % of \
         the area; within 3 bars: {:.1} % (bar × 0.5: {:.1} %, × 1/3: {:.1} %); median bar / \
         |error| {ratio:.2}",
        leaves.len(),
        rel(|c| c.error().abs()),
        rel(|c| c.bar),
        rel(|c| c.want_bar),
        100.0 * wrong,
        100.0 * covered,
        100.0 * coverage(&leaves, 0.5),
        100.0 * coverage(&leaves, 1.0 / 3.0),
    );
    assert!(leaves.len() > 50, "only {} leaves", leaves.len());
    assert!(
        wrong >= 0.5,
        "the coarse bake is wrong beyond the reference's bar on only {:.1} % of the area",
        100.0 * wrong
    );
    assert!(
        covered >= 0.9,
        "only {:.1} % of the area within 3 bars",
        100.0 * covered
    );
    assert!(ratio <= 2.0, "the median bar is {ratio:.2} × the error");
}

/// Two residual passes on the same coarse hierarchy, per input face (the area mean of its
/// leaves, what `--patches-out` writes; 18 faces besides the lamp). Measured at seed 0, and
/// in brackets over seeds 1–6:
///
/// - the area mean |error| against the reference is at least 2× below that with no pass:
///   11.2 % → 2.7 %, 4.2× (4.2–10.8×; the second correction's contraction 0.04–0.13);
/// - within the passes' own bar: the area mean |error| at most 3 area mean bars (2.7 % vs
///   a bar of 3.4 %), and at least 90 % of the area on faces within 3 of their bars (the
///   reference's in quadrature): 100 % (100 %; with the bar halved 93 %, 92–99 %);
/// - not too wide: the median bar / |error| at most 4. Measured 0.78 (1.1–2.5): after the
///   passes the bar is mostly the last correction's sampling part, and a face's bar is the
///   plain area mean of its leaves' (their noise is independent, so the face's is smaller):
///   an upper estimate, tested as one.
#[test]
fn two_residual_passes_cut_a_coarse_hierarchys_face_error_within_their_bar() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = write_room(dir.path());
    let r = reference(&scene, dir.path());
    let faces = |passes: usize| {
        let baked = coarse(&scene, dir.path(), passes);
        let run = baked.hierarchy().expect("the hierarchy ran");
        let residual = run.residual.as_ref().expect("the residual pass ran");
        let contraction = residual.contraction;
        (
            check(&baked.scene.patches, &baked.b, &residual.face_bar, &r),
            contraction,
        )
    };
    let ((none, _), (two, contraction)) = (faces(0), faces(2));
    let ((e0, b0), (e2, b2)) = (mean_error_and_bar(&none), mean_error_and_bar(&two));
    let covered = coverage(&two, 1.0);
    let ratio = median_ratio(&two);
    eprintln!(
        "{} faces: area mean |error| {e0:.4} of B with no pass (bar {b0:.4}), {e2:.4} with two \
         (bar {b2:.4}, contraction {contraction:.3}): {:.1}× smaller; within 3 bars after \
         two: {:.1} % of the area (bar × 0.5: {:.1} %); median bar / |error| {ratio:.2}",
        two.len(),
        e0 / e2,
        100.0 * covered,
        100.0 * coverage(&two, 0.5),
    );
    assert!(two.len() > 10, "only {} faces", two.len());
    assert!(
        e2 <= 0.5 * e0,
        "two passes: area mean |error| {e2:.4}, no pass {e0:.4}"
    );
    assert!(e2 <= 3.0 * b2, "two passes: |error| {e2:.4} vs bar {b2:.4}");
    assert!(
        covered >= 0.9,
        "two passes: only {:.1} % of the area within 3 bars",
        100.0 * covered
    );
    assert!(
        ratio <= 4.0,
        "two passes: the median bar is {ratio:.2} × the error"
    );
}
