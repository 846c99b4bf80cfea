//! The path tracer against closed forms (furnace, direct light from a square), its one-sided
//! faces, its determinism across thread counts, and `verify` against known differences.
//!
//! Error bars are checked both ways: every statistic of `z = (value − exact) / stderr` must
//! look like a unit normal's, so an error bar that is too wide fails as surely as one that is
//! too narrow.

use glam::{DVec3, Vec3};

use radiosity::pathtrace::{self, PathTraced, TraceOptions, STDERR_LAYER};
use radiosity::raytrace::Tracer;
use radiosity::render::{Camera, Frame};
use radiosity::scene::{Patch, Scene};
use radiosity::tools::verify::{self, Image, VerifyError, VerifyOptions};

use crate::support::{lambert, run_cli, scene_path};

/// A quad with reflectance `rho` and emitted radiance `le`, turned so its front faces `toward`.
fn quad(v: [Vec3; 4], toward: Vec3, rho: f32, le: f32) -> Patch {
    let mut p = Patch::new(0, 0, 0, v.to_vec(), [rho; 3], [le; 3]).expect("valid quad");
    if p.normal.dot(toward - p.centroid) < 0.0 {
        let mut r = v.to_vec();
        r.reverse();
        p = Patch::new(0, 0, 0, r, [rho; 3], [le; 3]).expect("valid quad");
    }
    p
}

/// A horizontal square of half side `h` centred on `(0, y, 0)`, facing `+y` if `up`.
fn square(h: f32, y: f32, up: bool, rho: f32, le: f32) -> Patch {
    let v = [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(x, z)| Vec3::new(x, y, z));
    let toward = Vec3::new(0.0, y + if up { 1.0 } else { -1.0 }, 0.0);
    quad(v, toward, rho, le)
}

fn scene(patches: Vec<Patch>) -> (Scene, Tracer) {
    let s = Scene::from_patches("test", vec!["all".into()], patches);
    let t = Tracer::new(&s).expect("Embree scene");
    (s, t)
}

fn trace(s: &(Scene, Tracer), camera: &Camera, spp: u32, seed: u64) -> PathTraced {
    let opts = TraceOptions {
        spp,
        seed,
        max_depth: None,
    };
    pathtrace::render(&s.0, &s.1, camera, &opts).expect("traced")
}

fn layers(f: &Frame) -> (&[[f32; 3]], &[[f32; 3]]) {
    (&f.layers[0].1, f.layer(STDERR_LAYER).expect("stderr layer"))
}

/// Checks pixel channels against `exact`: every one within 5σ, at least 98 % within 3σ, and
/// the RMS of z in [0.8, 1.25]. Returns the RMS.
///
/// Pixels need about a thousand samples for this: with few, a pixel whose rare bright samples
/// did not come has both a low mean and a low sample variance, and its z is far below −3
/// (the mean stays unbiased; it is the error bar of that one pixel that is off).
fn check_z(frame: &Frame, exact: &dyn Fn(usize) -> f64) -> f64 {
    let (value, stderr) = layers(frame);
    let (mut n, mut within, mut z2) = (0usize, 0usize, 0.0f64);
    for (k, (v, s)) in value.iter().zip(stderr).enumerate() {
        let e = exact(k);
        for c in 0..3 {
            let s = f64::from(s[c]);
            assert!(s > 0.0, "pixel {k}: no error bar");
            let z = (f64::from(v[c]) - e) / s;
            assert!(
                z.abs() < 5.0,
                "pixel {k}: {} against {e} (σ {s}): z = {z}",
                v[c]
            );
            n += 1;
            within += usize::from(z.abs() <= 3.0);
            z2 += z * z;
        }
    }
    let rms = (z2 / n as f64).sqrt();
    let frac = within as f64 / n as f64;
    assert!(frac >= 0.98, "{frac} of {n} within 3σ");
    assert!((0.8..=1.25).contains(&rms), "RMS z = {rms} over {n}");
    rms
}

#[test]
fn pathtrace_furnace_sees_le_over_one_minus_rho_everywhere() {
    // A closed cube, every face facing in with ρ = 0.5 and L_e = 1: L = L_e / (1 − ρ) = 2.
    let c = Vec3::splat(0.5);
    let corner = |i: u32| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32);
    let faces = [
        [0, 1, 3, 2],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 3, 7, 5],
    ];
    let patches = faces
        .iter()
        .map(|f| quad(f.map(corner), c, 0.5, 1.0))
        .collect();
    let s = scene(patches);
    let camera = Camera::new(c, Vec3::new(0.7, 0.6, 1.0), Vec3::Y, 100.0, 16, 16).expect("camera");
    let t = trace(&s, &camera, 1024, 3);
    check_z(&t.frame, &|_| 2.0);
    // Capped at K bounces the series stops: L = L_e (1 + ρ + … + ρ^K). Light sampling and
    // cosine sampling stop at the same vertex, so their weights still add up to 1.
    for (depth, exact) in [(1, 1.5), (2, 1.75)] {
        let opts = TraceOptions {
            spp: 1024,
            seed: 3,
            max_depth: Some(depth),
        };
        let t = pathtrace::render(&s.0, &s.1, &camera, &opts).expect("traced");
        check_z(&t.frame, &|_| exact);
    }
    // With no bounce only the emission is seen: exactly L_e, with no spread.
    let opts = TraceOptions {
        spp: 4,
        seed: 3,
        max_depth: Some(0),
    };
    let t = pathtrace::render(&s.0, &s.1, &camera, &opts).expect("traced");
    let (v, e) = layers(&t.frame);
    assert!(v.iter().all(|p| *p == [1.0; 3]) && e.iter().all(|p| *p == [0.0; 3]));
}

/// The floor point seen through image position `(x, y)` by a camera looking down at `y = 0`.
fn floor_point(camera: &Camera, x: f32, y: f32) -> DVec3 {
    let (o, d) = camera.ray(x, y);
    let t = -o.y / d.y;
    (o + d * t).as_dvec3()
}

/// The closed-form radiance of the floor (ρ, facing up) under a square emitter (half side
/// `h` at height 1, facing down, `L_e`): `ρ/π · π L_e · F(x → emitter)`, averaged over a 4 × 4
/// grid in each pixel.
fn direct_exact(camera: &Camera, k: usize, rho: f64, le: f64, h: f64) -> f64 {
    let (px, py) = (
        (k % camera.width as usize) as f32,
        (k / camera.width as usize) as f32,
    );
    let emitter = [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(x, z)| DVec3::new(x, 1.0, z));
    let mut sum = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            let x = floor_point(
                camera,
                px + (i as f32 + 0.5) / 4.0,
                py + (j as f32 + 0.5) / 4.0,
            );
            sum += lambert::point_to_polygon(x, DVec3::Y, &emitter);
        }
    }
    rho / std::f64::consts::PI * std::f64::consts::PI * le * sum / 16.0
}

fn down_camera(height: f32, fov: f32, size: u32) -> Camera {
    Camera::new(
        Vec3::new(0.0, height, 0.0),
        Vec3::ZERO,
        Vec3::Z,
        fov,
        size,
        size,
    )
    .expect("camera")
}

#[test]
fn pathtrace_direct_light_matches_the_point_to_polygon_form_factor() {
    // A 0.2 square emitter at height 1 facing a floor; it reflects nothing, the floor cannot
    // see itself: the floor's radiance is direct light only.
    let (rho, le, h) = (0.6, 5.0, 0.1);
    let s = scene(vec![
        square(2.0, 0.0, true, rho, 0.0),
        square(h, 1.0, false, 0.0, le),
    ]);
    // Below the emitter, looking straight down: every pixel sees the floor.
    let camera = down_camera(0.8, 60.0, 16);
    let t = trace(&s, &camera, 1024, 5);
    let (rho, le, h) = (f64::from(rho), f64::from(le), f64::from(h));
    check_z(&t.frame, &|k| direct_exact(&camera, k, rho, le, h));
}

fn all_black(t: &PathTraced) -> bool {
    let (v, s) = layers(&t.frame);
    v.iter().chain(s).all(|p| p.iter().all(|&c| c == 0.0))
}

#[test]
fn pathtrace_faces_are_one_sided_but_block_from_either_side() {
    let floor = || square(2.0, 0.0, true, 0.6, 0.0);
    let below = down_camera(0.4, 60.0, 8);
    // An emitter facing away from the floor lights nothing.
    let away = scene(vec![floor(), square(0.1, 1.0, true, 0.0, 5.0)]);
    assert!(
        all_black(&trace(&away, &below, 16, 1)),
        "emitter seen from behind"
    );
    // A lit floor seen from below, and a lit emitter seen from behind, are black.
    let lit = scene(vec![floor(), square(0.1, 1.0, false, 0.5, 5.0)]);
    let under =
        Camera::new(Vec3::new(0.0, -1.0, 0.0), Vec3::ZERO, Vec3::Z, 40.0, 8, 8).expect("camera");
    assert!(
        all_black(&trace(&lit, &under, 16, 1)),
        "floor seen from behind"
    );
    let above = down_camera(2.0, 5.0, 8);
    assert!(
        all_black(&trace(&lit, &above, 16, 1)),
        "emitter seen from behind"
    );
    // The same floor with nothing in the way is lit where the camera looks ...
    let open = trace(&lit, &below, 16, 1);
    assert!(
        layers(&open.frame).0.iter().all(|p| p[0] > 0.01),
        "unshadowed floor is lit"
    );
    // ... and a black plate between floor and emitter shadows it whichever way the plate
    // faces (the camera looks at the umbra, |x|, |z| < 0.5 on the floor).
    for up in [true, false] {
        let blocked = scene(vec![
            floor(),
            square(0.1, 1.0, false, 0.0, 5.0),
            square(0.3, 0.5, up, 0.0, 0.0),
        ]);
        assert!(
            all_black(&trace(&blocked, &below, 16, 1)),
            "blocker facing up: {up}"
        );
    }
}

fn cornell(width: u32, spp: u32, seed: u64) -> PathTraced {
    let path = scene_path("cornell-box");
    let s = radiosity::scene::load(&path, &Default::default()).expect("scene");
    let t = Tracer::new(&s).expect("tracer");
    let choice = radiosity::bake::CameraChoice {
        width: Some(width),
        height: Some(width),
        ..Default::default()
    };
    let camera = radiosity::bake::choose_camera(&choice, &path, &s).expect("camera");
    let opts = TraceOptions {
        spp,
        seed,
        max_depth: None,
    };
    pathtrace::render(&s, &t, &camera, &opts).expect("traced")
}

#[test]
fn pathtrace_is_bit_identical_for_one_and_two_threads() {
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| cornell(24, 8, 11))
    };
    let (a, b) = (on(1), on(2));
    let bits = |f: &Frame| -> Vec<u32> {
        f.layers
            .iter()
            .flat_map(|(_, v)| v.iter().flatten().map(|c| c.to_bits()))
            .collect()
    };
    assert_eq!(bits(&a.frame), bits(&b.frame));
    assert_eq!(a.rays, b.rays);
    assert_ne!(
        bits(&a.frame),
        bits(&cornell(24, 8, 12).frame),
        "the seed matters"
    );
}

/// A path-traced image in memory: all of its error bar is independent pixel noise.
fn image(name: &str, f: &Frame, stderr_scale: Option<f32>) -> Image {
    let (v, s) = layers(f);
    let stderr: Option<Vec<[f32; 3]>> =
        stderr_scale.map(|k| s.iter().map(|p| p.map(|c| c * k)).collect());
    Image {
        path: name.into(),
        width: f.width,
        height: f.height,
        value: v.to_vec(),
        noise: stderr.clone(),
        stderr,
    }
}

#[test]
fn pathtrace_verify_of_a_reference_against_itself_and_a_scaled_copy() {
    let t = cornell(32, 8, 1);
    let r = image("ref.exr", &t.frame, Some(1.0));
    let opts = VerifyOptions {
        block: 8,
        ..VerifyOptions::default()
    };
    let same = verify::compare(&r, &r, &opts).expect("same size");
    assert_eq!(same.ratio, 1.0);
    assert_eq!(
        (same.median_block_error, same.worst_block_error),
        (0.0, 0.0)
    );
    assert_eq!(same.block_within, 1.0);
    assert_eq!(same.pixels, 32 * 32);
    // A bake 10 % too bright, without error bars of its own.
    let mut bright = image("bake.exr", &t.frame, None);
    bright
        .value
        .iter_mut()
        .for_each(|p| *p = p.map(|c| c * 1.1));
    let v = verify::compare(&bright, &r, &opts).expect("same size");
    assert!((v.ratio - 1.1).abs() < 1e-6, "{}", v.ratio);
    for b in v.blocks.iter().filter(|b| !b.relative_error.is_nan()) {
        assert!((b.relative_error - 0.1).abs() < 1e-5, "{b:?}");
    }
    assert!((v.median_block_error - 0.1).abs() < 1e-5);
    // Another size is refused, naming both files.
    let small = image("small.exr", &cornell(16, 2, 1).frame, Some(1.0));
    let e = verify::compare(&small, &r, &opts).expect_err("sizes differ");
    assert!(matches!(e, VerifyError::Size { .. }));
    let m = e.to_string();
    assert!(
        m.contains("small.exr") && m.contains("ref.exr") && m.contains("16x16"),
        "{m}"
    );
}

#[test]
fn pathtrace_two_seeds_agree_within_their_error_bars_and_only_with_the_right_ones() {
    let (a, b) = (cornell(64, 16, 1), cornell(64, 16, 2));
    let opts = VerifyOptions {
        block: 8,
        ..VerifyOptions::default()
    };
    let with = |k: f32| {
        verify::compare(
            &image("a", &a.frame, Some(k)),
            &image("b", &b.frame, Some(k)),
            &opts,
        )
        .expect("same size")
    };
    let v = with(1.0);
    assert!(
        v.block_values > 150,
        "{} block channels judged",
        v.block_values
    );
    assert!(v.block_within >= 0.97, "{} within 3σ", v.block_within);
    assert!(
        (0.75..=1.3).contains(&v.block_rms_z),
        "RMS z {}",
        v.block_rms_z
    );
    assert!((v.ratio - 1.0).abs() < 0.02, "ratio {}", v.ratio);
    // Error bars half as wide fail; twice as wide fail too.
    let narrow = with(0.5);
    assert!(
        narrow.block_rms_z > 1.3 && narrow.block_within < 0.97,
        "{}",
        narrow.block_rms_z
    );
    let wide = with(2.0);
    assert!(wide.block_rms_z < 0.75, "{}", wide.block_rms_z);
}

#[test]
fn pathtrace_and_verify_commands_write_and_judge_a_reference() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = |n: &str| dir.path().join(n).to_str().expect("utf8").to_string();
    let scene = scene_path("cornell-box");
    let scene = scene.to_str().expect("utf8");
    for (out, seed) in [("a.exr", "1"), ("b.exr", "2")] {
        let o = run_cli(
            &[
                "pathtrace",
                scene,
                "--out",
                &p(out),
                "--width",
                "64",
                "--height",
                "64",
                "--spp",
                "4",
                "--seed",
                seed,
                "--preview",
                &p("a.png"),
            ],
            &[],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        for key in [
            "4 samples per pixel",
            "rays",
            "relative standard error",
            "32x32 blocks",
        ] {
            assert!(stdout.contains(key), "summary lacks {key}: {stdout}");
        }
    }
    let o = run_cli(
        &[
            "verify",
            &p("a.exr"),
            "--reference",
            &p("b.exr"),
            "--heatmap",
            &p("map.png"),
            "--csv",
            &p("blocks.csv"),
            "--window",
            "floor=0,48,64,64",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for key in [
        "ratio",
        "median",
        "worst",
        "within 3",
        "pixels compared",
        "error bar",
    ] {
        assert!(stdout.contains(key), "table lacks {key}: {stdout}");
    }
    // Two seeds of one path tracer: the window's ratio is 1 within its (independent) noise.
    let window = stdout
        .lines()
        .find(|l| l.contains("window floor"))
        .expect("the window's line");
    let z: f64 = window
        .rsplit("z ")
        .next()
        .and_then(|z| z.trim_end_matches(')').parse().ok())
        .expect("a z value");
    assert!(z.abs() < 4.0, "{window}");
    assert!(dir.path().join("map.png").exists());
    let csv = std::fs::read_to_string(dir.path().join("blocks.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 1 + 4, "a header and 2 × 2 blocks");
    // A reference of another size is refused, naming both; an output over an input too.
    let o = run_cli(
        &[
            "pathtrace",
            scene,
            "--out",
            &p("c.exr"),
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "2",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_cli(&["verify", &p("a.exr"), "--reference", &p("c.exr")], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("a.exr") && err.contains("c.exr"),
        "{err}"
    );
    let o = run_cli(
        &[
            "verify",
            &p("a.exr"),
            "--reference",
            &p("b.exr"),
            "--csv",
            &p("a.exr"),
        ],
        &[],
    );
    assert!(!o.status.success());
    let o = run_cli(&["pathtrace", scene, "--out", scene], &[]);
    assert!(!o.status.success(), "an output over the scene is refused");
}
