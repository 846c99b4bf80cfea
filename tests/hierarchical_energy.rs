//! Hierarchical radiosity keeps the light of lamp-lit closed rooms: the furnace at ρ = 0.999,
//! energy conservation with a small bright lamp, and the full matrix's answer per face.

use glam::Vec3;

use radiosity::formfactor::Method;
use radiosity::hierarchical::{solve_scene, GatherOperator, Settings};
use radiosity::raytrace::Tracer;
use radiosity::scene::{Patch, Scene};
use radiosity::solve::{solve_rgb, GaussSeidel, Operator, SolveParams};

use crate::support::method_form_factors;

/// An axis-aligned box's six faces from `lo` to `hi`, facing inwards (`inward`) or out,
/// ids from `first`.
fn box_faces(first: u32, lo: Vec3, hi: Vec3, inward: bool, rho: f32, le: f32) -> Vec<Patch> {
    let c = 0.5 * (lo + hi);
    let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let (a, b) = (lo, hi);
    let quads = [
        [
            p(a.x, a.y, a.z),
            p(b.x, a.y, a.z),
            p(b.x, b.y, a.z),
            p(a.x, b.y, a.z),
        ],
        [
            p(a.x, a.y, b.z),
            p(b.x, a.y, b.z),
            p(b.x, b.y, b.z),
            p(a.x, b.y, b.z),
        ],
        [
            p(a.x, a.y, a.z),
            p(b.x, a.y, a.z),
            p(b.x, a.y, b.z),
            p(a.x, a.y, b.z),
        ],
        [
            p(a.x, b.y, a.z),
            p(b.x, b.y, a.z),
            p(b.x, b.y, b.z),
            p(a.x, b.y, b.z),
        ],
        [
            p(a.x, a.y, a.z),
            p(a.x, b.y, a.z),
            p(a.x, b.y, b.z),
            p(a.x, a.y, b.z),
        ],
        [
            p(b.x, a.y, a.z),
            p(b.x, b.y, a.z),
            p(b.x, b.y, b.z),
            p(b.x, a.y, b.z),
        ],
    ];
    quads
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let id = first + k as u32;
            let q = Patch::new(id, id, 0, v.to_vec(), [rho; 3], [le; 3]).expect("quad");
            let towards_centre = (c - q.centroid).dot(q.normal) > 0.0;
            if towards_centre == inward {
                q
            } else {
                let r: Vec<Vec3> = v.iter().rev().copied().collect();
                Patch::new(id, id, 0, r, [rho; 3], [le; 3]).expect("quad")
            }
        })
        .collect()
}

fn scene_of(patches: Vec<Patch>) -> Scene {
    let names = (0..patches.len()).map(|k| format!("f{k}")).collect();
    Scene::from_patches("room", names, patches)
}

/// Every leaf's form factors (its links and its ancestors') applied to radiosity 1.
fn leaf_row_sums(sol: &radiosity::hierarchical::Solution) -> Vec<f64> {
    let op = GatherOperator {
        links: &sol.links,
        elements: &sol.elements,
        clusters: &sol.clusters,
        faces: &sol.faces,
    };
    let mut out = vec![0.0; op.n()];
    op.apply(&vec![1.0; op.n()], &mut out);
    sol.leaves().iter().map(|&e| out[3 * e]).collect()
}

/// The closed unit box, every face ρ = 0.999 and emitting alike: `B = E / (1 − ρ)` exactly,
/// a thousand times `E`. Jacobi on links summing above 1 diverged here; below 1 by 10⁻³
/// they halve `B`. Within 0.5 %, and no leaf gathers more than all its light.
#[test]
fn furnace_at_rho_0_999_gives_e_over_one_minus_rho() {
    let rho = 0.999f32;
    let le = 1e-3f32;
    let scene = scene_of(box_faces(0, Vec3::ZERO, Vec3::ONE, true, rho, le));
    let tracer = Tracer::new(&scene).expect("embree");
    let settings = Settings {
        epsilon: 0.3,
        min_element: 0.25,
        ..Settings::for_scene(&scene)
    };
    let sol = solve_scene(&scene, Some(&tracer), &settings).expect("converges");
    let want = std::f64::consts::PI * f64::from(le) / (1.0 - f64::from(rho));
    for &e in &sol.leaves() {
        let b = sol.b.elements[e][0];
        assert!((b / want - 1.0).abs() < 5e-3, "leaf {e}: B {b} vs {want}");
    }
    let most = leaf_row_sums(&sol).into_iter().fold(0.0, f64::max);
    assert!(most <= 1.0 + 1e-9, "a leaf's links sum to {most}");
}

/// A closed 4 × 3 × 4 room, a 0.3 × 0.3 lamp (`L_e` = 50) under the ceiling, a box floating
/// in it, every surface ρ = 0.7 (the lamp too): in a closed scene every watt that leaves a
/// face lands on one, so `Σ A B = Σ A E / (1 − ρ)` whatever the occlusion. And per face the
/// hierarchy agrees with the full matrix on the same faces (area-weighted within 2 %; with ε
/// a fraction of the lamp's radiosity it lost 40 % of the walls' light).
#[test]
fn a_lamp_lit_room_keeps_its_energy_and_matches_the_full_matrix() {
    let rho = 0.7f32;
    let mut patches = box_faces(0, Vec3::ZERO, Vec3::new(4.0, 3.0, 4.0), true, rho, 0.0);
    patches.remove(3); // the ceiling, made below of the lamp and four pieces around it
    let ceiling = |id: u32, (x0, x1): (f32, f32), (z0, z1): (f32, f32), le: f32| {
        let v = vec![
            Vec3::new(x0, 3.0, z0),
            Vec3::new(x1, 3.0, z0),
            Vec3::new(x1, 3.0, z1),
            Vec3::new(x0, 3.0, z1),
        ];
        Patch::new(id, id, 0, v, [rho; 3], [le; 3]).expect("ceiling piece")
    };
    patches.push(ceiling(5, (1.8, 2.2), (1.8, 2.2), 50.0));
    patches.push(ceiling(6, (0.0, 4.0), (0.0, 1.8), 0.0));
    patches.push(ceiling(7, (0.0, 4.0), (2.2, 4.0), 0.0));
    patches.push(ceiling(8, (0.0, 1.8), (1.8, 2.2), 0.0));
    patches.push(ceiling(9, (2.2, 4.0), (1.8, 2.2), 0.0));
    for p in &patches[5..] {
        assert!(p.normal.y < -0.99, "the ceiling faces down");
    }
    patches.extend(box_faces(
        10,
        Vec3::new(1.5, 0.8, 1.5),
        Vec3::new(2.5, 1.6, 2.5),
        false,
        rho,
        0.0,
    ));
    let patches: Vec<Patch> = patches
        .into_iter()
        .enumerate()
        .map(|(k, mut p)| {
            p.id = k as u32;
            p
        })
        .collect();
    let scene = scene_of(patches);
    let tracer = Tracer::new(&scene).expect("embree");
    let settings = Settings {
        epsilon: 0.1,
        min_element: 1e9,
        rays: 64,
        rel_tol: 1e-9,
        ..Settings::for_scene(&scene)
    };
    let sol = solve_scene(&scene, Some(&tracer), &settings).expect("runs");
    let hb = sol.face_radiosity();
    let area = scene.areas();
    let e = scene.emitted_radiosity();
    let total = |b: &[[f64; 3]]| -> f64 { b.iter().zip(&area).map(|(b, a)| a * b[0]).sum() };
    let want = total(&e) / (1.0 - f64::from(rho));
    let got = total(&hb);
    assert!((got / want - 1.0).abs() < 1e-2, "Σ A B {got} vs {want}");

    let (f, _) = method_form_factors(&scene, Method::Auto, 256, 1);
    let params = SolveParams {
        abs_tol: 1e-9,
        rel_tol: 0.0,
        ..SolveParams::default()
    };
    let full = solve_rgb(
        &f,
        &area,
        &scene.reflectances(),
        &e,
        &GaussSeidel,
        &params,
        &mut |_, _| {},
    )
    .expect("full solve")
    .b;
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..area.len() {
        if e[k][0] > 0.0 {
            continue;
        }
        num += area[k] * (hb[k][0] - full[k][0]).abs();
        den += area[k] * full[k][0];
    }
    assert!(num / den < 0.02, "area-weighted difference {}", num / den);
}
