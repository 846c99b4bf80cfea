//! Scenes whose every form factor, row sum and radiosity is known in closed form, computed
//! here (Howell's catalogue, the corner sum, shadow projection), never by the engine.
//!
//! **Shadow projection.** A source `S` in `z = 0` facing up, a blocker `K` in `z = h` and a
//! receiver `T` in `z = c > h`, both facing down, all axis-aligned. From a point `x` of `S`
//! the blocker hides the set `x + (c/h)(k − x)`, `k ∈ K`, of the receiver's plane; when that
//! shadow lies inside `T` for every `x`, the receiver loses exactly the blocker's projected
//! solid angle, `F_dx→T(occluded) = F_dx→T − F_dx→K`, so
//! `F_ST = F⁰_ST − F_SK` with both terms unoccluded parallel rectangles ([`parallel_offset`]),
//! and `F_TS = A_S F_ST / A_T` by reciprocity. The blocker's back faces the receiver, so the
//! pair (K, T) is culled both ways and `F_KT = F_TK = 0`.

use glam::Vec3;
use radiosity::scene::{Patch, Scene};
use radiosity::tools::stress::scenes::rect;

use super::howell::{
    parallel_offset, parallel_rectangles, perpendicular_rectangles, perpendicular_with_gap,
};

/// A scene with its exact form factors.
pub struct Exact {
    pub name: &'static str,
    pub scene: Scene,
    /// Exact `F_ij`, dense (0 for pairs that cannot see each other).
    pub f: Vec<Vec<f64>>,
    /// Pairs with geometry between them (their shaft is not empty): `projected` and `auto`
    /// sample these and are exact on every other pair.
    pub occluded: Vec<(usize, usize)>,
    /// Whether two patches share an edge at an angle: there the area estimator's kernel has
    /// an infinite second moment and its error bar does not hold (a known limitation).
    pub touching: bool,
}

impl Exact {
    /// Exact row sum `Σ_j F_ij`.
    pub fn row_sum(&self, i: usize) -> f64 {
        self.f[i].iter().sum()
    }

    /// Exact radiosity of channel 0: `(I − ρF) B = E` solved here by Gaussian elimination
    /// with partial pivoting (the scenes have at most six patches).
    pub fn radiosity(&self) -> Vec<f64> {
        let n = self.f.len();
        let p = &self.scene.patches;
        let mut a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let rho = p[i].reflectance[0] as f64;
                let mut row: Vec<f64> = (0..n)
                    .map(|j| f64::from(u8::from(i == j)) - rho * self.f[i][j])
                    .collect();
                row.push(std::f64::consts::PI * p[i].emission[0] as f64);
                row
            })
            .collect();
        for k in 0..n {
            let pivot = (k..n)
                .max_by(|&x, &y| a[x][k].abs().total_cmp(&a[y][k].abs()))
                .expect("rows");
            a.swap(k, pivot);
            let (top, rest) = a.split_at_mut(k + 1);
            let pivot_row = &top[k];
            for row in rest.iter_mut() {
                let m = row[k] / pivot_row[k];
                for (x, p) in row[k..=n].iter_mut().zip(&pivot_row[k..=n]) {
                    *x -= m * p;
                }
            }
        }
        let mut b = vec![0.0; n];
        for k in (0..n).rev() {
            let s: f64 = (k + 1..n).map(|c| a[k][c] * b[c]).sum();
            b[k] = (a[k][n] - s) / a[k][k];
        }
        b
    }
}

/// Reflectance of every patch but the emitter (high, so that bounces matter for B).
const RHO: f32 = 0.8;

/// Patch 0 emits radiance 1 with reflectance 0.5; the others reflect [`RHO`].
fn lit(name: &'static str, mut patches: Vec<Patch>) -> Scene {
    for (k, p) in patches.iter_mut().enumerate() {
        p.object = k as u32;
        let (rho, le) = if k == 0 { (0.5, 1.0) } else { (RHO, 0.0) };
        p.reflectance = [rho; 3];
        p.emission = [le; 3];
    }
    let objects = (0..patches.len()).map(|k| format!("p{k}")).collect();
    Scene::from_patches(name, objects, patches)
}

/// `[x1, x2] × [y1, y2]` in `z`, facing up (`up`) or down.
fn axis_rect(r: [f64; 4], z: f64, up: bool) -> Patch {
    let o = Vec3::new(r[0] as f32, r[2] as f32, z as f32);
    let u = Vec3::new((r[1] - r[0]) as f32, 0.0, 0.0);
    let v = Vec3::new(0.0, (r[3] - r[2]) as f32, 0.0);
    if up {
        rect(o, u, v, RHO, 0.0)
    } else {
        rect(o, v, u, RHO, 0.0)
    }
}

/// Directly opposed unit squares one apart (C-11).
pub fn parallel_squares() -> Exact {
    let f = parallel_rectangles(1.0, 1.0, 1.0);
    let sq = [0.0, 1.0, 0.0, 1.0];
    Exact {
        name: "parallel squares",
        scene: lit(
            "parallel",
            vec![axis_rect(sq, 0.0, true), axis_rect(sq, 1.0, false)],
        ),
        f: vec![vec![0.0, f], vec![f, 0.0]],
        occluded: vec![],
        touching: false,
    }
}

/// Unit squares at a right angle sharing an edge (C-14).
pub fn touching_squares() -> Exact {
    let f = perpendicular_rectangles(1.0, 1.0, 1.0);
    let floor = rect(Vec3::ZERO, Vec3::X, Vec3::Y, RHO, 0.0);
    let wall = rect(Vec3::ZERO, Vec3::Y, Vec3::Z, RHO, 0.0);
    Exact {
        name: "touching squares",
        scene: lit("touching", vec![floor, wall]),
        f: vec![vec![0.0, f], vec![f, 0.0]],
        occluded: vec![],
        touching: true,
    }
}

/// A unit floor and a unit wall at a right angle, the wall starting 0.25 above the floor's
/// edge (C-14 differences).
pub fn gapped_perpendicular() -> Exact {
    let (w, g, h, l) = (1.0, 0.25, 1.0, 1.0);
    let f01 = perpendicular_with_gap(w, g, h, l);
    let floor = rect(Vec3::ZERO, Vec3::X * w as f32, Vec3::Y * l as f32, RHO, 0.0);
    let wall = rect(
        Vec3::new(0.0, 0.0, g as f32),
        Vec3::Y * l as f32,
        Vec3::Z * h as f32,
        RHO,
        0.0,
    );
    Exact {
        name: "perpendicular, gap 0.25",
        scene: lit("gapped", vec![floor, wall]),
        f: vec![vec![0.0, f01], vec![f01 * w / h, 0.0]],
        occluded: vec![],
        touching: false,
    }
}

/// Source `src` in `z = 0`, blocker `blk` in `z = h`, receiver `rec` in `z = c` (patches 0,
/// 1, 2), exact by shadow projection (module doc).
///
/// # Panics
/// If the blocker's shadow from some point of the source leaves the receiver.
pub fn shadowed(
    name: &'static str,
    src: [f64; 4],
    blk: [f64; 4],
    h: f64,
    rec: [f64; 4],
    c: f64,
) -> Exact {
    // The shadow of k from x is (c/h) k − (c/h − 1) x: extreme at opposite corners.
    let s = c / h;
    let lo = |a: usize| s * blk[a] - (s - 1.0) * src[a + 1];
    let hi = |a: usize| s * blk[a + 1] - (s - 1.0) * src[a];
    assert!(
        lo(0) >= rec[0] && hi(0) <= rec[1] && lo(2) >= rec[2] && hi(2) <= rec[3],
        "{name}: the shadow must lie inside the receiver"
    );
    let area = |r: [f64; 4]| (r[1] - r[0]) * (r[3] - r[2]);
    let (a0, a1, a2) = (area(src), area(blk), area(rec));
    let f01 = parallel_offset(src, blk, h);
    let f02 = parallel_offset(src, rec, c) - f01;
    Exact {
        name,
        scene: lit(
            name,
            vec![
                axis_rect(src, 0.0, true),
                axis_rect(blk, h, false),
                axis_rect(rec, c, false),
            ],
        ),
        f: vec![
            vec![0.0, f01, f02],
            vec![a0 * f01 / a1, 0.0, 0.0],
            vec![a0 * f02 / a2, 0.0, 0.0],
        ],
        occluded: vec![(0, 2), (2, 0)],
        touching: false,
    }
}

const UNIT: [f64; 4] = [-0.5, 0.5, -0.5, 0.5];

/// A unit source, an off-centre blocker halfway to a 2 × 2 receiver one above (hides 11 %):
/// `auto` sends the pair to projected sampling.
pub fn near_shadow() -> Exact {
    let rec = [-1.0, 1.0, -1.0, 1.0];
    shadowed("near shadow", UNIT, [0.0, 0.25, -0.25, 0.2], 0.5, rec, 1.0)
}

/// A 0.9 × 0.9 blocker halfway to a 2.8 × 2.8 receiver one above (hides 64 %).
pub fn deep_shadow() -> Exact {
    let rec = [-1.4, 1.4, -1.4, 1.4];
    shadowed(
        "deep shadow",
        UNIT,
        [-0.45, 0.45, -0.45, 0.45],
        0.5,
        rec,
        1.0,
    )
}

/// The near shadow five times as far (hides 25 %): the pair is well separated, so `auto`
/// gives it to area sampling.
pub fn far_shadow() -> Exact {
    let rec = [-1.0, 1.0, -1.0, 1.0];
    shadowed(
        "far shadow",
        UNIT,
        [-0.25, 0.25, -0.25, 0.25],
        2.5,
        rec,
        5.0,
    )
}

/// A unit source and, one above and off to its side, four 0.5 × 0.5 tiles of a unit square
/// facing down (corner sums): the tiles' form factors rise and fall together as a point moves
/// over the source, so a row that shares its points has correlated entries.
pub fn side_tiles() -> Exact {
    let tiles = [
        [1.0, 1.5, -0.5, 0.0],
        [1.5, 2.0, -0.5, 0.0],
        [1.0, 1.5, 0.0, 0.5],
        [1.5, 2.0, 0.0, 0.5],
    ];
    let mut patches = vec![axis_rect(UNIT, 0.0, true)];
    patches.extend(tiles.iter().map(|&t| axis_rect(t, 1.0, false)));
    let n = patches.len();
    let mut f = vec![vec![0.0; n]; n];
    for (k, &t) in tiles.iter().enumerate() {
        f[0][k + 1] = parallel_offset(UNIT, t, 1.0);
        f[k + 1][0] = f[0][k + 1] / 0.25;
    }
    Exact {
        name: "side tiles",
        scene: lit("tiles", patches),
        f,
        occluded: vec![],
        touching: false,
    }
}

/// The closed unit cube seen from inside, the floor emitting: opposite faces C-11, adjacent
/// faces C-14, every row sums to 1.
pub fn unit_box() -> Exact {
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    let faces = vec![
        rect(Vec3::ZERO, x, y, RHO, 0.0),
        rect(z, y, x, RHO, 0.0),
        rect(Vec3::ZERO, y, z, RHO, 0.0),
        rect(x, z, y, RHO, 0.0),
        rect(Vec3::ZERO, z, x, RHO, 0.0),
        rect(y, x, z, RHO, 0.0),
    ];
    let (opposed, adjacent) = (
        parallel_rectangles(1.0, 1.0, 1.0),
        perpendicular_rectangles(1.0, 1.0, 1.0),
    );
    let f = (0..6)
        .map(|i| {
            (0..6)
                .map(
                    |j| match (faces[i].normal.dot(faces[j].normal)).round() as i32 {
                        _ if i == j => 0.0,
                        -1 => opposed,
                        0 => adjacent,
                        d => panic!("faces {i} and {j}: normals' dot product {d}"),
                    },
                )
                .collect()
        })
        .collect();
    Exact {
        name: "unit box",
        scene: lit("box", faces),
        f,
        occluded: vec![],
        touching: true,
    }
}

/// Every scene above.
pub fn all() -> Vec<Exact> {
    vec![
        parallel_squares(),
        touching_squares(),
        gapped_perpendicular(),
        near_shadow(),
        deep_shadow(),
        far_shadow(),
        side_tiles(),
        unit_box(),
    ]
}
