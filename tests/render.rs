//! Tests of the camera, renderer and image writers against values computed by hand.

use std::f64::consts::PI;
use std::path::Path;

use glam::Vec3;
use radiosity::output::{
    read_exr_channel, read_exr_channel_u32, read_exr_summary, write_exr, write_preview_png,
    OutputError,
};
use radiosity::raytrace::Tracer;
use radiosity::render::{
    camera_file_beside, frame_bounds, load_camera_file, render, Camera, CameraError, Frame,
    RenderOptions, Shading,
};
use radiosity::scene::{Patch, Scene};

/// An axis-aligned rectangle in the plane z = `z`, facing −z (towards cameras at z < 0),
/// or +z if `flip`.
fn rect(object: u32, x: [f32; 2], y: [f32; 2], z: f32, flip: bool, emission: f32) -> Patch {
    let mut v = vec![
        Vec3::new(x[0], y[0], z),
        Vec3::new(x[0], y[1], z),
        Vec3::new(x[1], y[1], z),
        Vec3::new(x[1], y[0], z),
    ];
    if flip {
        v.reverse();
    }
    Patch::new(0, object, 0, v, [0.5; 3], [emission; 3]).expect("valid rectangle")
}

fn scene(patches: Vec<Patch>) -> (Scene, Tracer) {
    let s = Scene::from_patches("test", vec!["a".into(), "b".into()], patches);
    let t = Tracer::new(&s).expect("Embree scene");
    (s, t)
}

fn cam(eye: Vec3, target: Vec3, fov: f32, w: u32, h: u32) -> Camera {
    Camera::new(eye, target, Vec3::Y, fov, w, h).expect("valid camera")
}

fn opts(spp: u32, shading: Shading) -> RenderOptions {
    RenderOptions {
        spp,
        shading,
        seed: 7,
    }
}

fn dist_to_ray(origin: Vec3, dir: Vec3, p: Vec3) -> f32 {
    let d = p - origin;
    (d - dir * d.dot(dir)).length()
}

#[test]
fn camera_projects_a_point_to_the_hand_computed_pixel() {
    // fov 90° → tan = 1; aspect 2; right = (0,0,1)×(0,1,0) = (−1,0,0).
    let c = cam(Vec3::ZERO, Vec3::Z, 90.0, 100, 50);
    let p = Vec3::new(-1.0, 0.5, 2.0);
    // ndc x = (d·right / z) / (tan·aspect) = (1/2)/2 = 0.25 → x = 1.25/2·100 = 62.5
    // ndc y = (0.5/2) / 1 = 0.25 → y = (1 − 0.25)/2·50 = 18.75
    let (x, y) = c.project(p).expect("in front");
    assert!(
        (x - 62.5).abs() < 1e-4 && (y - 18.75).abs() < 1e-4,
        "{x} {y}"
    );
    let (o, d) = c.ray(x, y);
    assert!((d.length() - 1.0).abs() < 1e-6);
    assert!(dist_to_ray(o, d, p) < 1e-5);
    assert!(c.project(Vec3::new(0.0, 0.0, -1.0)).is_none());
    // The centre of pixel (0, 0) is up and to the left: world +x, +y.
    let (_, d) = c.ray(0.5, 0.5);
    assert!(d.x > 0.0 && d.y > 0.0 && d.z > 0.0);
}

#[test]
fn cornell_camera_convention() {
    let c = Camera::new(
        Vec3::new(278.0, 273.0, -800.0),
        Vec3::new(278.0, 273.0, 0.0),
        Vec3::Y,
        39.3077,
        256,
        256,
    )
    .expect("Cornell camera");
    let (x, y) = c.project(Vec3::new(278.0, 273.0, 0.0)).expect("in front");
    assert!(
        (x - 128.0).abs() < 1e-3 && (y - 128.0).abs() < 1e-3,
        "{x} {y}"
    );
    let p = Vec3::new(100.0, 400.0, 300.0);
    let (x, y) = c.project(p).expect("in front");
    assert!(
        x > 128.0 && y < 128.0,
        "smaller x is right, larger y is up: {x} {y}"
    );
    let (o, d) = c.ray(x, y);
    assert!(dist_to_ray(o, d, p) < 1e-3);
}

#[test]
fn bad_camera_arguments_are_rejected_with_the_value() {
    let e = Vec3::ZERO;
    let t = Vec3::Z;
    let err = |r: Result<Camera, CameraError>| r.expect_err("should fail").to_string();
    assert!(err(Camera::new(e, e, Vec3::Y, 40.0, 8, 8)).contains("eye and target"));
    assert!(err(Camera::new(e, t, Vec3::Y, 0.0, 8, 8)).contains("got 0"));
    assert!(err(Camera::new(e, t, Vec3::Y, 180.0, 8, 8)).contains("got 180"));
    assert!(err(Camera::new(e, t, Vec3::Z * 3.0, 40.0, 8, 8)).contains("parallel"));
    assert!(err(Camera::new(e, t, Vec3::ZERO, 40.0, 8, 8)).contains("parallel"));
    assert!(err(Camera::new(e, t, Vec3::Y, 40.0, 0, 8)).contains("width"));
    assert!(err(Camera::new(e, t, Vec3::Y, 40.0, 8, 20000)).contains("height"));
    let nan = Vec3::new(f32::NAN, 0.0, 0.0);
    assert!(err(Camera::new(nan, t, Vec3::Y, 40.0, 8, 8)).contains("eye"));
}

#[test]
fn camera_files_load_and_name_bad_fields() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("box.camera.json");
    let json = r#"{"eye":[0,1,-5],"target":[0,1,0],"up":[0,1,0],"fov":45,"width":64}"#;
    std::fs::write(&path, json).expect("write");
    let c = load_camera_file(&path, None, None).expect("loads");
    assert_eq!(
        (c.eye, c.fov_y_deg, c.width, c.height),
        (Vec3::new(0.0, 1.0, -5.0), 45.0, 64, 512)
    );
    let c = load_camera_file(&path, Some(32), Some(16)).expect("loads");
    assert_eq!((c.width, c.height), (32, 16));

    std::fs::write(&path, r#"{"eye":[0,1],"target":[0,1,0],"fov":45}"#).expect("write");
    let msg = load_camera_file(&path, None, None)
        .expect_err("bad eye")
        .to_string();
    assert!(
        msg.contains("box.camera.json") && msg.contains("`eye`"),
        "{msg}"
    );
    std::fs::write(&path, r#"{"eye":[0,1,-5],"target":[0,1,0],"fov":180}"#).expect("write");
    let msg = load_camera_file(&path, None, None)
        .expect_err("bad fov")
        .to_string();
    assert!(
        msg.contains("box.camera.json") && msg.contains("180"),
        "{msg}"
    );
    std::fs::write(&path, r#"{"eye":[0,1,-5],"target":[0,1,0],"fovy":40}"#).expect("write");
    let msg = load_camera_file(&path, None, None)
        .expect_err("typo")
        .to_string();
    assert!(msg.contains("`fovy`"), "{msg}");
    let missing = dir.path().join("none.json");
    let msg = load_camera_file(&missing, None, None)
        .expect_err("missing")
        .to_string();
    assert!(msg.contains("none.json"), "{msg}");

    let beside = camera_file_beside(Path::new("scenes/cornell-box.obj"));
    assert_eq!(beside, Path::new("scenes/cornell-box.camera.json"));
}

#[test]
fn frame_bounds_sees_the_whole_box() {
    let (lo, hi) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(556.0, 548.0, 559.0));
    for (w, h) in [(256, 256), (320, 120), (100, 300)] {
        let c = frame_bounds(lo, hi, w, h);
        for k in 0..8 {
            let p = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            let (x, y) = c.project(p).expect("in front");
            assert!(
                x >= 0.0 && x <= w as f32 && y >= 0.0 && y <= h as f32,
                "{p} → {x} {y}"
            );
        }
    }
}

#[test]
fn flat_square_renders_b_over_pi_and_back_faces_black() {
    let c = cam(Vec3::new(0.0, 0.0, -1.0), Vec3::ZERO, 90.0, 16, 12);
    let b = [[PI, 2.0 * PI, 3.0 * PI]];
    let big = [-10.0, 10.0];
    for flip in [false, true] {
        let (s, t) = scene(vec![rect(0, big, big, 0.0, flip, 0.0)]);
        let f = render(&s, &t, &c, &opts(4, Shading::Flat), &[("rgb", &b)]);
        let want = if flip { [0.0; 3] } else { [1.0, 2.0, 3.0] };
        assert!(f.layers[0].1.iter().all(|p| *p == want), "flip {flip}");
        assert!(f.patch_id.iter().all(|&id| id == 0));
    }
    // Background: a square off to the side leaves most pixels black with no patch id.
    let (s, t) = scene(vec![rect(0, [5.0, 6.0], [5.0, 6.0], 0.0, false, 0.0)]);
    let f = render(&s, &t, &c, &opts(2, Shading::Flat), &[("rgb", &b)]);
    assert!(f.layers[0].1.iter().all(|p| *p == [0.0; 3]));
    assert!(f.patch_id.iter().all(|&id| id == u32::MAX));
    // A back face in front still blocks the lit square behind it.
    let (s, t) = scene(vec![
        rect(0, big, big, 1.0, false, 0.0),
        rect(0, big, big, 0.5, true, 0.0),
    ]);
    let b2 = [b[0], b[0]];
    let f = render(&s, &t, &c, &opts(2, Shading::Flat), &[("rgb", &b2)]);
    assert!(f.layers[0].1.iter().all(|p| *p == [0.0; 3]));
    assert!(f.patch_id.iter().all(|&id| id == 1));
}

/// Two coplanar unit squares side by side, x ∈ [−1, 0] and [0, 1], seen face-on so the
/// image spans exactly x ∈ [−1, 1], y ∈ [−0.5, 0.5].
fn two_squares(right_emits: bool) -> (Scene, Tracer, Camera) {
    let e = if right_emits { 1.0 } else { 0.0 };
    let (s, t) = scene(vec![
        rect(0, [-1.0, 0.0], [-0.5, 0.5], 0.0, false, 0.0),
        rect(0, [0.0, 1.0], [-0.5, 0.5], 0.0, false, e),
    ]);
    let fov = 2.0 * 0.25f32.atan().to_degrees();
    (
        s,
        t,
        cam(Vec3::new(0.0, 0.0, -2.0), Vec3::ZERO, fov, 128, 64),
    )
}

/// World x of the centre of image column `px` for [`two_squares`] (world −x is on the right).
fn world_x(px: u32) -> f64 {
    1.0 - (px as f64 + 0.5) / 64.0
}

#[test]
fn layers_that_sum_per_patch_sum_per_pixel() {
    let mut patches = Vec::new();
    for i in 0..4 {
        for j in 0..4 {
            let (x, y) = (i as f32 * 0.5 - 1.0, j as f32 * 0.5 - 1.0);
            patches.push(rect(
                0,
                [x, x + 0.5],
                [y, y + 0.5],
                0.1 * i as f32,
                false,
                0.0,
            ));
        }
    }
    let (s, t) = scene(patches);
    let c = cam(Vec3::new(0.3, 0.2, -2.5), Vec3::ZERO, 50.0, 40, 30);
    let a: Vec<[f64; 3]> = (0..16)
        .map(|k| [k as f64, 1.0 / (k + 1) as f64, 0.3])
        .collect();
    let b: Vec<[f64; 3]> = (0..16)
        .map(|k| [2.0, (k * k) as f64, 0.1 * k as f64])
        .collect();
    let ab: Vec<[f64; 3]> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| [x[0] + y[0], x[1] + y[1], x[2] + y[2]])
        .collect();
    for shading in [Shading::Flat, Shading::Smooth] {
        let f = render(
            &s,
            &t,
            &c,
            &opts(4, shading),
            &[("rgb", &ab), ("a", &a), ("b", &b)],
        );
        for ((sum, x), y) in f.layers[0].1.iter().zip(&f.layers[1].1).zip(&f.layers[2].1) {
            for ch in 0..3 {
                let want = x[ch] + y[ch];
                assert!(
                    (sum[ch] - want).abs() <= 1e-6 * want.abs().max(1.0),
                    "{sum:?}"
                );
            }
        }
    }
}

#[test]
fn smooth_shading_interpolates_shared_vertices() {
    let (s, t, c) = two_squares(false);
    let b = [[0.0; 3], [2.0 * PI; 3]];
    let f = render(&s, &t, &c, &opts(4, Shading::Smooth), &[("rgb", &b)]);
    let px = |x: u32, y: u32| f.layers[0].1[(y * 128 + x) as usize][0] as f64;
    // Corner values 0, 1 (shared edge), 2 are those of the linear function 1 + x, which
    // mean-value coordinates reproduce exactly: every pixel shows ≈ 1 + x.
    for y in [0, 20, 63] {
        for x in 0..128 {
            let want = 1.0 + world_x(x);
            assert!(
                (px(x, y) - want).abs() < 0.01,
                "({x},{y}): {} vs {want}",
                px(x, y)
            );
        }
    }
    assert!((px(63, 32) - 1.0).abs() < 0.02 && (px(64, 32) - 1.0).abs() < 0.02);
    assert!(px(127, 63) < 0.015, "far corner of the B = 0 square");
    assert!(px(0, 0) > 1.985, "far corner of the B = 2π square");
    let flat = render(&s, &t, &c, &opts(4, Shading::Flat), &[("rgb", &b)]);
    assert_eq!(flat.layers[0].1[20 * 128 + 10], [2.0; 3]);
}

#[test]
fn emitters_stay_flat_and_do_not_blend_into_neighbours() {
    let (s, t, c) = two_squares(true);
    let b = [[0.0; 3], [2.0 * PI; 3]];
    let f = render(&s, &t, &c, &opts(4, Shading::Smooth), &[("rgb", &b)]);
    for y in 0..64 {
        for x in (0..62).chain(66..128) {
            let want = if world_x(x) > 0.0 { [2.0; 3] } else { [0.0; 3] };
            assert_eq!(f.layers[0].1[(y * 128 + x) as usize], want, "({x},{y})");
        }
    }
}

#[test]
fn render_is_identical_for_any_thread_count() {
    let (s, t, c) = two_squares(false);
    let b = [[0.3, 1.0, 2.0], [2.0 * PI; 3]];
    let o = opts(4, Shading::Smooth);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        pool.install(|| render(&s, &t, &c, &o, &[("rgb", &b)]))
    };
    let (one, two) = (run(1), run(2));
    let bits = |f: &Frame| -> Vec<u32> {
        f.layers[0]
            .1
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(&one), bits(&two));
    assert_eq!(one.patch_id, two.patch_id);
}

fn small_frame() -> Frame {
    let n = 5 * 3;
    let rgb = (0..n).map(|k| [k as f32, 0.5 * k as f32, -1.25]).collect();
    let direct = (0..n).map(|k| [1e-3 * k as f32, 7.0, 1e6]).collect();
    let mut patch_id: Vec<u32> = (0..n as u32).map(|k| k * 1000).collect();
    patch_id[0] = u32::MAX;
    patch_id[1] = 4_000_000_001;
    Frame {
        width: 5,
        height: 3,
        layers: vec![("rgb".into(), rgb), ("direct".into(), direct)],
        patch_id,
    }
}

#[test]
fn exr_round_trip_keeps_layers_ids_and_attributes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("out.exr");
    let frame = small_frame();
    let attrs: Vec<(String, String)> = [
        ("samples", "16"),
        ("scene", "scenes/cornell-box – ü.obj"),
        ("seed", "7"),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    write_exr(&path, &frame, &attrs, true).expect("write exr");
    let sum = read_exr_summary(&path).expect("summary");
    assert_eq!((sum.width, sum.height), (5, 3));
    let channels = [
        "B", "G", "R", "direct.B", "direct.G", "direct.R", "patch.id",
    ];
    assert_eq!(sum.channels, channels);
    assert_eq!(sum.attributes, attrs);
    for (layer, prefix) in [(0, ""), (1, "direct.")] {
        for (ch, c) in ["R", "G", "B"].iter().enumerate() {
            let got = read_exr_channel(&path, &format!("{prefix}{c}")).expect("channel");
            let want: Vec<f32> = frame.layers[layer].1.iter().map(|p| p[ch]).collect();
            assert_eq!(got, want);
        }
    }
    assert_eq!(
        read_exr_channel_u32(&path, "patch.id").expect("ids"),
        frame.patch_id
    );
    let msg = read_exr_channel(&path, "A")
        .expect_err("no alpha")
        .to_string();
    assert!(msg.contains("`A`") && msg.contains("out.exr"), "{msg}");
    // Without ids there is no patch channel; a reserved attribute name is refused.
    write_exr(&path, &frame, &[], false).expect("write exr");
    assert!(!read_exr_summary(&path)
        .expect("summary")
        .channels
        .contains(&"patch.id".into()));
    let bad = [("owner".to_string(), "me".to_string())];
    assert!(matches!(
        write_exr(&path, &frame, &bad, false),
        Err(OutputError::Attribute { .. })
    ));
}

#[test]
fn writes_are_atomic() {
    let dir = tempfile::tempdir().expect("temp dir");
    let frame = small_frame();
    let missing = dir.path().join("no/such/dir/out.exr");
    let msg = write_exr(&missing, &frame, &[], true)
        .expect_err("missing dir")
        .to_string();
    assert!(msg.contains(&missing.display().to_string()), "{msg}");
    assert!(!missing.exists());
    let msg = write_preview_png(&missing.with_extension("png"), &frame, 1.0)
        .expect_err("missing dir")
        .to_string();
    assert!(msg.contains("out.png"), "{msg}");

    let exr = dir.path().join("out.exr");
    let png = dir.path().join("out.png");
    write_exr(&exr, &frame, &[], true).expect("exr");
    write_exr(&exr, &frame, &[], true).expect("overwrite exr");
    write_preview_png(&png, &frame, f32::NAN).expect("png");
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["out.exr", "out.png"]);
}

#[test]
fn png_preview_is_srgb_encoded() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("p.png");
    let frame = Frame {
        width: 2,
        height: 1,
        layers: vec![("rgb".into(), vec![[0.5, 0.0, 2.0], [0.25, 0.001, 1.0]])],
        patch_id: vec![0, 0],
    };
    assert_eq!(write_preview_png(&path, &frame, 1.0).expect("png"), 1.0);
    let decoder = png::Decoder::new(std::fs::File::open(&path).expect("open"));
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    reader.next_frame(&mut buf).expect("pixels");
    // sRGB(0.5) = 1.055·0.5^(1/2.4) − 0.055 = 0.7354 → 188; sRGB(0.25) = 0.5371 → 137;
    // 0.001 is in the linear segment: 12.92·0.001·255 = 3.29 → 3; 2.0 clips to 255.
    assert_eq!(&buf[..6], &[188, 0, 255, 137, 3, 255]);
}
