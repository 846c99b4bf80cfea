//! A closed, high-albedo hall lit by a few small lamps: the kind of interior where most of
//! the light on a surface has bounced several times.
//!
//! The hall is 24 × 9 × 14 m (x × y × z) with inward walls, floor and ceiling. Two arcades run
//! along x: six square columns each, carrying a wall pierced by five semicircular arches (each
//! arch's curve is [`ARC_SEGMENTS`] flat pieces), which divide a nave from two aisles. Benches
//! (a seat resting on two legs) stand in the nave and crates in the aisles, on the floor. Seven
//! lamps, each a 1.96 m² downward emitter under a small housing, hang in the nave and the
//! aisles: every lamp is 0.6 % of the floor, and the lamps are about 50–100 times brighter than
//! the walls they light (the ratio `π L_e / B` is set by the areas, about
//! `Σ A (1 − ρ) / (ρ A_lamps)` if the light were spread evenly; the solved walls are darker).
//! Every reflectance is within 0.5–0.8. The geometry is the same for every patch count; only
//! the splitting (in [`super::generate`]) changes with it. The seed moves the clutter.

use glam::Vec3;

use super::{box_shell, unit, CameraHint, Generated, Material, Object};

/// Hall width (x), height (y) and depth (z), in metres.
pub const HALL: [f32; 3] = [24.0, 9.0, 14.0];
/// Column centres along x (the same for both arcades).
pub const COLUMN_X: [f32; 6] = [3.0, 6.6, 10.2, 13.8, 17.4, 21.0];
/// Arcade centre lines along z.
pub const ARCADE_Z: [f32; 2] = [4.5, 9.5];
/// Column side and arcade wall thickness.
pub const COLUMN_SIDE: f32 = 0.6;
/// Height where the arches spring from the columns, and the arcade wall's top.
pub const SPRING: f32 = 3.5;
const ARCADE_TOP: f32 = 5.8;
/// Flat pieces approximating each semicircular arch.
pub const ARC_SEGMENTS: usize = 12;
/// Lamp centres (x, y of the emitting face, z); each lamp is `LAMP_SIDE` square.
const LAMPS: [[f32; 3]; 7] = [
    [6.0, 7.5, 7.0],
    [12.0, 7.5, 7.0],
    [18.0, 7.5, 7.0],
    [8.4, 3.0, 2.1],
    [15.6, 3.0, 2.1],
    [8.4, 3.0, 11.9],
    [15.6, 3.0, 11.9],
];
const LAMP_SIDE: f32 = 1.4;
const LAMP_RADIANCE: [f32; 3] = [20.0, 19.0, 16.0];

const PLASTER: usize = 0;
const STONE: usize = 1;
const SANDSTONE: usize = 2;
const OAK: usize = 3;
const PAINTED: usize = 4;
const LAMP: usize = 5;

/// The hall for `seed` (the seed places the benches and crates).
pub fn interior(seed: u64) -> Generated {
    let mut objects = shell();
    for (a, &z) in ARCADE_Z.iter().enumerate() {
        objects.push(Object {
            name: format!("arcade_{a}"),
            material: SANDSTONE,
            faces: arcade(z),
        });
        for (k, &x) in COLUMN_X.iter().enumerate() {
            objects.push(Object {
                name: format!("column_{a}_{k}"),
                material: SANDSTONE,
                faces: column(x, z),
            });
        }
    }
    objects.extend(lamps());
    objects.extend(benches(seed));
    objects.extend(crates(seed));
    Generated {
        materials: materials(),
        objects,
        camera: Some(CameraHint {
            eye: Vec3::new(1.2, 1.7, 1.4),
            target: Vec3::new(16.0, 4.0, 9.5),
            fov_deg: 70.0,
        }),
    }
}

fn materials() -> Vec<Material> {
    let m = |name, kd, ke| Material { name, kd, ke };
    vec![
        m("plaster", [0.72, 0.70, 0.66], [0.0; 3]),
        m("stone", [0.62, 0.60, 0.56], [0.0; 3]),
        m("sandstone", [0.76, 0.64, 0.50], [0.0; 3]),
        m("oak", [0.64, 0.55, 0.50], [0.0; 3]),
        m("painted", [0.55, 0.66, 0.60], [0.0; 3]),
        m("lamp", [0.0; 3], LAMP_RADIANCE),
    ]
}

/// `poly` with its corners ordered so that its normal points along `toward`.
fn facing(mut poly: Vec<Vec3>, toward: Vec3) -> Vec<Vec3> {
    let n = (1..poly.len() - 1).fold(Vec3::ZERO, |s, k| {
        s + (poly[k] - poly[0]).cross(poly[k + 1] - poly[0])
    });
    if n.dot(toward) < 0.0 {
        poly.reverse();
    }
    poly
}

/// The axis-aligned rectangle `[x0, x1] × [z0, z1]` at height `y`, facing `±y`.
fn horizontal(x: [f32; 2], z: [f32; 2], y: f32, up: bool) -> Vec<Vec3> {
    let p = |a, b| Vec3::new(a, y, b);
    let sign = if up { 1.0 } else { -1.0 };
    facing(
        vec![p(x[0], z[0]), p(x[1], z[0]), p(x[1], z[1]), p(x[0], z[1])],
        Vec3::Y * sign,
    )
}

/// Floor (around the columns' footprints), ceiling and the four walls, all facing inward.
fn shell() -> Vec<Object> {
    let [w, h, d] = HALL;
    let half = COLUMN_SIDE / 2.0;
    let mut xs = vec![0.0];
    xs.extend(COLUMN_X.iter().flat_map(|&x| [x - half, x + half]));
    xs.push(w);
    let mut zs = vec![0.0];
    zs.extend(ARCADE_Z.iter().flat_map(|&z| [z - half, z + half]));
    zs.push(d);
    // Cells with odd indices in both directions are the columns' footprints.
    let mut floor = Vec::new();
    for i in 0..xs.len() - 1 {
        for j in 0..zs.len() - 1 {
            if i % 2 == 1 && j % 2 == 1 {
                continue;
            }
            floor.push(horizontal(
                [xs[i], xs[i + 1]],
                [zs[j], zs[j + 1]],
                0.0,
                true,
            ));
        }
    }
    let p = Vec3::new;
    let walls = vec![
        facing(
            vec![
                p(0.0, 0.0, 0.0),
                p(w, 0.0, 0.0),
                p(w, h, 0.0),
                p(0.0, h, 0.0),
            ],
            Vec3::Z,
        ),
        facing(
            vec![p(0.0, 0.0, d), p(w, 0.0, d), p(w, h, d), p(0.0, h, d)],
            -Vec3::Z,
        ),
        facing(
            vec![
                p(0.0, 0.0, 0.0),
                p(0.0, h, 0.0),
                p(0.0, h, d),
                p(0.0, 0.0, d),
            ],
            Vec3::X,
        ),
        facing(
            vec![p(w, 0.0, 0.0), p(w, h, 0.0), p(w, h, d), p(w, 0.0, d)],
            -Vec3::X,
        ),
    ];
    vec![
        Object {
            name: "floor".into(),
            material: STONE,
            faces: floor,
        },
        Object {
            name: "ceiling".into(),
            material: PLASTER,
            faces: vec![horizontal([0.0, w], [0.0, d], h, false)],
        },
        Object {
            name: "walls".into(),
            material: PLASTER,
            faces: walls,
        },
    ]
}

/// A column's four sides, from the floor to the springing of the arches (its foot stands on
/// the floor, its head carries the arcade wall: neither has a face).
fn column(x: f32, z: f32) -> Vec<Vec<Vec3>> {
    let half = COLUMN_SIDE / 2.0;
    let mut sides = box_shell(
        Vec3::new(x - half, 0.0, z - half),
        Vec3::new(x + half, SPRING, z + half),
    );
    sides.truncate(4);
    sides
}

/// The arcade wall on the columns along `z`: a front and a back face around each arch (one
/// trapezoid per arc piece, a rectangle over each column), the arches' soffits, the top and
/// the two ends.
fn arcade(z: f32) -> Vec<Vec<Vec3>> {
    let half = COLUMN_SIDE / 2.0;
    let (zf, zb) = (z - half, z + half);
    let (x0, x1) = (COLUMN_X[0] - half, COLUMN_X[COLUMN_X.len() - 1] + half);
    let (top, spring) = (ARCADE_TOP, SPRING);
    let p = Vec3::new;
    let mut faces = Vec::new();
    // Both faces of the wall: `zf` faces −z, `zb` faces +z.
    let both = |faces: &mut Vec<Vec<Vec3>>, corners: [[f32; 2]; 4]| {
        for (zz, dir) in [(zf, -Vec3::Z), (zb, Vec3::Z)] {
            let poly = corners.iter().map(|&[x, y]| p(x, y, zz)).collect();
            faces.push(facing(poly, dir));
        }
    };
    for &x in &COLUMN_X {
        let (a, b) = (x - half, x + half);
        both(&mut faces, [[a, spring], [b, spring], [b, top], [a, top]]);
    }
    for pair in COLUMN_X.windows(2) {
        let (a, b) = (pair[0] + half, pair[1] - half);
        let (centre, radius) = (0.5 * (a + b), 0.5 * (b - a));
        let angle = |k: usize| core::f32::consts::PI * (1.0 - k as f32 / ARC_SEGMENTS as f32);
        let arc = |k: usize| {
            let t = angle(k);
            // The ends land exactly on the columns' faces and the springing line.
            match k {
                0 => [a, spring],
                k if k == ARC_SEGMENTS => [b, spring],
                _ => [
                    centre + radius * libm::cosf(t),
                    spring + radius * libm::sinf(t),
                ],
            }
        };
        for k in 0..ARC_SEGMENTS {
            let ([xa, ya], [xb, yb]) = (arc(k), arc(k + 1));
            both(&mut faces, [[xa, ya], [xb, yb], [xb, top], [xa, top]]);
            let mid = 0.5 * (angle(k) + angle(k + 1));
            let inward = -Vec3::new(libm::cosf(mid), libm::sinf(mid), 0.0);
            faces.push(facing(
                vec![p(xa, ya, zf), p(xb, yb, zf), p(xb, yb, zb), p(xa, ya, zb)],
                inward,
            ));
        }
    }
    faces.push(horizontal([x0, x1], [zf, zb], top, true));
    for (x, dir) in [(x0, -Vec3::X), (x1, Vec3::X)] {
        faces.push(facing(
            vec![
                p(x, spring, zf),
                p(x, top, zf),
                p(x, top, zb),
                p(x, spring, zb),
            ],
            dir,
        ));
    }
    faces
}

/// Each lamp: a downward emitting square under a shallow housing (its sides and top).
fn lamps() -> Vec<Object> {
    let half = LAMP_SIDE / 2.0;
    LAMPS
        .iter()
        .enumerate()
        .flat_map(|(k, &[x, y, z])| {
            let housing = box_shell(
                Vec3::new(x - half, y, z - half),
                Vec3::new(x + half, y + 0.15, z + half),
            );
            [
                Object {
                    name: format!("lamp_{k}"),
                    material: LAMP,
                    faces: vec![horizontal(
                        [x - half, x + half],
                        [z - half, z + half],
                        y,
                        false,
                    )],
                },
                Object {
                    name: format!("lamp_housing_{k}"),
                    material: PLASTER,
                    faces: housing,
                },
            ]
        })
        .collect()
}

/// Two rows of six benches in the nave, each a closed seat resting on two legs that stand
/// on the floor; the seed shifts each bench a little.
fn benches(seed: u64) -> Vec<Object> {
    let (length, depth, seat_y, seat_t, leg_t) = (2.0f32, 0.4f32, 0.42f32, 0.05f32, 0.06f32);
    let mut out = Vec::new();
    for row in 0..2u64 {
        for k in 0..6u64 {
            let id = row * 6 + k;
            let x = 4.0 + 2.9 * k as f32 + 0.4 * (unit(seed, id, 10) - 0.5);
            let z = 6.0 + 2.0 * row as f32 + 0.3 * (unit(seed, id, 11) - 0.5);
            let lo = Vec3::new(x - length / 2.0, seat_y, z - depth / 2.0);
            let hi = Vec3::new(x + length / 2.0, seat_y + seat_t, z + depth / 2.0);
            let mut seat = box_shell(lo, hi);
            seat.push(horizontal([lo.x, hi.x], [lo.z, hi.z], seat_y, false));
            out.push(Object {
                name: format!("bench_seat_{id}"),
                material: OAK,
                faces: seat,
            });
            for (end, lx) in [lo.x + 0.1, hi.x - 0.1 - leg_t].into_iter().enumerate() {
                let mut leg = box_shell(
                    Vec3::new(lx, 0.0, lo.z + 0.02),
                    Vec3::new(lx + leg_t, seat_y, hi.z - 0.02),
                );
                leg.truncate(4);
                out.push(Object {
                    name: format!("bench_leg_{id}_{end}"),
                    material: OAK,
                    faces: leg,
                });
            }
        }
    }
    out
}

/// Six crates in each aisle, one per bay between columns, standing on the floor; the seed
/// sets their sizes and places them in their bays.
fn crates(seed: u64) -> Vec<Object> {
    let mut out = Vec::new();
    for (aisle, (z0, z1)) in [(0.3f32, 3.9f32), (10.1, 13.7)].into_iter().enumerate() {
        for bay in 0..6u64 {
            let id = aisle as u64 * 6 + bay;
            let s = Vec3::new(
                0.5 + 0.6 * unit(seed, id, 20),
                0.4 + 0.8 * unit(seed, id, 21),
                0.5 + 0.6 * unit(seed, id, 22),
            );
            let x0 = 0.4 + 3.8 * bay as f32 + (2.6 - s.x) * unit(seed, id, 23);
            let zz = z0 + (z1 - z0 - s.z) * unit(seed, id, 24);
            let lo = Vec3::new(x0, 0.0, zz);
            out.push(Object {
                name: format!("crate_{id}"),
                material: if bay % 2 == 0 { PAINTED } else { OAK },
                faces: box_shell(lo, lo + s),
            });
        }
    }
    out
}
