//! `generate interior`: the lit hall is deterministic, has the requested size, is closed with
//! every face towards the room, keeps the floor's closed-form area, and is lit only by small
//! lamps on high-albedo materials.

use std::fs;

use glam::DVec3;

use radiosity::scene::{self, LoadOptions, Patch, Scene};
use radiosity::tools::generate::interior::{ARCADE_Z, COLUMN_SIDE, COLUMN_X, HALL};
use radiosity::tools::generate::{generate, SceneKind};

/// The hall at about `n` patches, written and loaded as every command reads it.
fn loaded(n: u64, seed: u64) -> Scene {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("hall.obj");
    generate(SceneKind::Interior, n, seed)
        .write_obj(&path, "hall")
        .expect("write");
    let s = scene::load(&path, &LoadOptions::default()).expect("loads");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    s
}

fn area_of(s: &Scene, object: impl Fn(&str) -> bool) -> f64 {
    s.patches
        .iter()
        .filter(|p| object(s.object_name(p)))
        .map(|p| p.area)
        .sum()
}

#[test]
fn the_same_patch_count_and_seed_write_the_same_bytes() {
    let dir = tempfile::tempdir().expect("tempdir");
    // One file name in three folders: the OBJ names its MTL.
    let write = |folder: &str, seed| {
        let path = dir.path().join(folder);
        fs::create_dir(&path).expect("mkdir");
        let path = path.join("hall.obj");
        generate(SceneKind::Interior, 3000, seed)
            .write_obj(&path, "hall")
            .expect("write");
        fs::read(path).expect("read")
    };
    let (a, b, other) = (write("a", 7), write("b", 7), write("c", 8));
    assert!(a == b, "two runs wrote different files");
    // The seed moves the clutter: another seed writes another file.
    assert!(a != other, "the seed changed nothing");
}

#[test]
fn the_patch_count_lands_within_ten_percent_of_the_request() {
    for n in [2_000u64, 20_000, 200_000] {
        let got = generate(SceneKind::Interior, n, 0).face_count() as f64;
        let off = got / n as f64 - 1.0;
        assert!((-0.1..0.1).contains(&off), "{n}: {got} patches");
    }
    assert_eq!(loaded(2_000, 0).patches.len(), {
        generate(SceneKind::Interior, 2_000, 0).face_count()
    });
}

#[test]
fn the_floor_is_the_footprint_minus_the_columns_at_any_split() {
    let [w, _, d] = HALL;
    let columns = COLUMN_X.len() * ARCADE_Z.len();
    let exact = f64::from(w) * f64::from(d) - columns as f64 * f64::from(COLUMN_SIDE).powi(2);
    for n in [1u64, 5_000] {
        let s = loaded(n, 0);
        let floor = area_of(&s, |o| o == "floor");
        assert!(
            (floor / exact - 1.0).abs() < 1e-5,
            "{n}: {floor} vs {exact}"
        );
        // No floor patch lies under a column.
        let half = f64::from(COLUMN_SIDE) / 2.0;
        for p in s.patches.iter().filter(|p| s.object_name(p) == "floor") {
            let c = p.centroid.as_dvec3();
            let under = COLUMN_X.iter().any(|&x| (c.x - f64::from(x)).abs() < half)
                && ARCADE_Z.iter().any(|&z| (c.z - f64::from(z)).abs() < half);
            assert!(!under, "floor patch at {c} is under a column");
        }
    }
}

#[test]
fn a_few_small_lamps_are_the_only_emitters_and_much_brighter_than_the_walls() {
    let s = loaded(2_000, 0);
    let floor = area_of(&s, |o| o == "floor");
    let lamps: Vec<&String> = s
        .objects
        .iter()
        .filter(|o| o.starts_with("lamp_"))
        .collect();
    let lamps: Vec<&&String> = lamps.iter().filter(|o| !o.contains("housing")).collect();
    assert!((2..=10).contains(&lamps.len()), "{} lamps", lamps.len());
    for lamp in &lamps {
        let a = area_of(&s, |o| o == lamp.as_str());
        assert!(
            a > 0.0 && a < 0.01 * floor,
            "{lamp}: {a} of a floor of {floor}"
        );
    }
    for p in &s.patches {
        let emits = p.emission.iter().any(|&e| e > 0.0);
        let name = s.object_name(p);
        let is_lamp = name.starts_with("lamp_") && !name.contains("housing");
        assert_eq!(emits, is_lamp, "{name} emits {:?}", p.emission);
    }
    // Power balance in a closed hall with uniform irradiance H: the lamps' power Φ is all
    // absorbed, Φ = H Σ A(1 − ρ), and a wall's radiosity is ρ H. A real interior's lamps are
    // 50–100 times brighter than its walls; the solved walls are darker than this even
    // spread (the lamps light the floor most), so the estimate sits at the low end.
    let lamp = s
        .patches
        .iter()
        .find(|p| p.emission[1] > 0.0)
        .expect("lamp");
    let exitance = std::f64::consts::PI * f64::from(lamp.emission[1]);
    let power = exitance * area_of(&s, |o| o.starts_with("lamp_") && !o.contains("housing"));
    let absorbing: f64 = s
        .patches
        .iter()
        .map(|p| p.area * (1.0 - f64::from(p.reflectance[1])))
        .sum();
    let wall = 0.70 * power / absorbing;
    let ratio = exitance / wall;
    assert!((40.0..100.0).contains(&ratio), "lamps / walls = {ratio}");
}

#[test]
fn reflectances_are_high_and_some_are_coloured() {
    let s = loaded(1, 0);
    let mut coloured = 0;
    for p in s.patches.iter().filter(|p| p.emission == [0.0; 3]) {
        let r = p.reflectance;
        assert!(r.iter().all(|&c| (0.5..=0.8).contains(&c)), "{r:?}");
        if r.iter().fold(0.0f32, |m, &c| m.max(c)) - r.iter().fold(1.0f32, |m, &c| m.min(c)) > 0.1 {
            coloured += 1;
        }
    }
    assert!(coloured > 0, "no coloured material");
    // Walls and ceiling are plaster at ρ ≈ 0.7; the area-weighted mean is near it.
    let mean = s
        .patches
        .iter()
        .map(|p| p.area * p.reflectance.iter().map(|&c| f64::from(c)).sum::<f64>() / 3.0)
        .sum::<f64>()
        / s.patches.iter().map(|p| p.area).sum::<f64>();
    assert!((0.6..0.75).contains(&mean), "mean ρ {mean}");
    for p in s.patches.iter().filter(|p| s.object_name(p) == "walls") {
        let m = p.reflectance.iter().sum::<f32>() / 3.0;
        assert!((m - 0.7).abs() < 0.02, "plaster {:?}", p.reflectance);
    }
}

/// The nearest patch (other than `from`) that the ray `o + t d`, `t > 0`, crosses.
fn first_hit(s: &Scene, from: u32, o: DVec3, d: DVec3) -> Option<&Patch> {
    let mut best: Option<(f64, &Patch)> = None;
    for p in s.patches.iter().filter(|p| p.id != from) {
        let n = p.normal.as_dvec3();
        let v: Vec<DVec3> = p.vertices.iter().map(|v| v.as_dvec3()).collect();
        let denom = d.dot(n);
        if denom.abs() < 1e-12 {
            continue;
        }
        let t = (v[0] - o).dot(n) / denom;
        if t <= 1e-9 || best.is_some_and(|(b, _)| t >= b) {
            continue;
        }
        let q = o + t * d;
        let inside = (0..v.len()).all(|k| {
            let (a, b) = (v[k], v[(k + 1) % v.len()]);
            (b - a).cross(q - a).dot(n) >= -1e-9
        });
        if inside {
            best = Some((t, p));
        }
    }
    best.map(|(_, p)| p)
}

#[test]
fn every_face_looks_into_the_closed_hall() {
    let s = loaded(2_000, 0);
    // Clutter is boxes: a point inside one's bounds is inside the object.
    let solids: Vec<(DVec3, DVec3)> = s
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.starts_with("bench_") || o.starts_with("crate_"))
        .map(|(k, _)| {
            s.patches.iter().filter(|p| p.object as usize == k).fold(
                (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
                |(lo, hi), p| {
                    p.vertices.iter().fold((lo, hi), |(lo, hi), v| {
                        (lo.min(v.as_dvec3()), hi.max(v.as_dvec3()))
                    })
                },
            )
        })
        .collect();
    let mut covered = 0;
    for p in &s.patches {
        let n = p.normal.as_dvec3();
        let o = p.centroid.as_dvec3() + 1e-4 * n;
        let hit = first_hit(&s, p.id, o, n);
        // Closed: the ray meets the hall before it could leave it.
        let hit =
            hit.unwrap_or_else(|| panic!("{} at {}: its ray leaves the hall", s.object_name(p), o));
        // Into the room: a ray through free space meets every face from its front, except
        // where the face is covered by clutter standing on it (the floor under a crate).
        let inside = solids
            .iter()
            .any(|(lo, hi)| o.cmpge(*lo).all() && o.cmple(*hi).all());
        if inside {
            covered += 1;
            continue;
        }
        assert!(
            hit.normal.as_dvec3().dot(n) < 0.0,
            "{} at {}: meets the back of {}",
            s.object_name(p),
            o,
            s.object_name(hit)
        );
    }
    // Only the contacts are covered: a few floor patches, not a whole object.
    assert!(covered < s.patches.len() / 20, "{covered} covered");
}
