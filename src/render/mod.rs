//! Rendering: turns per-patch radiosity into a multi-layer radiance image seen by a camera.
//!
//! [`render`] traces `spp` stratified camera rays per pixel (Owen-scrambled Sobol points from
//! `sobol_burley`, seeded by a hash of the render seed and the pixel index), takes each ray's
//! first hit from [`Tracer::first_hit`] and, if the hit is on a patch's front side, adds every
//! layer's radiance there (B / π, flat or smooth, see `shading`). Back faces and background
//! are black. All layers share the same rays, so layers that add up per patch add up per
//! pixel. Rows are rendered in parallel with rayon and every sample position depends only on
//! (seed, pixel, sample index), so the image is bit-identical for any thread count.
//!
//! [`render_gathered`] is the final gather: layer 0 then holds only the emitted and indirect
//! part of the radiosity, and each hit adds its patch's reflectance times the direct light at
//! the hit point itself (`direct`), exact where an emitter is wholly visible or hidden. The
//! full gather (`GatherOptions::bounce`) also gathers the indirect light at the hit point, one
//! bounce of the solution by cosine rays (`indirect`); layer 0 then holds only the emission.

pub mod camera;
pub(crate) mod direct;
mod emitters;
pub(crate) mod indirect;
pub(crate) mod shading;
pub mod view;

use glam::Vec3;
use rayon::prelude::*;

pub use camera::{
    camera_file_beside, frame_bounds, frame_bounds_along, load_camera_file, Camera, CameraError,
};
pub use direct::{MAX_GATHER_RAYS, MIN_GATHER_RAYS};
pub use indirect::{MAX_BOUNCE_RAYS, MIN_BOUNCE_RAYS};
pub use shading::corner_radiance;
pub use view::{choose_view, survey, ViewNote, ViewSurvey};

use crate::raytrace::Tracer;
use crate::scene::{Patch, Scene};
use camera::Basis;
use direct::DirectLight;
use indirect::IndirectLight;
use shading::{Scratch, Shader};

/// Most samples per pixel (the limit of `sobol_burley`'s sample index).
pub const MAX_SPP: u32 = 1 << 16;

/// How radiance varies across a patch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Shading {
    /// One value per patch: B / π.
    #[default]
    Flat,
    /// Interpolated across shared vertices of coplanar patches of one object.
    Smooth,
}

/// Settings of one render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderOptions {
    /// Samples per pixel, clamped to `1..=MAX_SPP`.
    pub spp: u32,
    pub shading: Shading,
    pub seed: u64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            spp: 16,
            shading: Shading::Flat,
            seed: 0,
        }
    }
}

/// Settings of the final gather ([`render_gathered`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GatherOptions {
    /// Shadow rays per emitter and camera sample, clamped to
    /// `MIN_GATHER_RAYS..=MAX_GATHER_RAYS`.
    pub rays: u32,
    /// The full gather: cosine rays per camera sample that gather one bounce of the
    /// solution at the shading point (clamped to `MIN_BOUNCE_RAYS..=MAX_BOUNCE_RAYS`);
    /// `None`: the direct light only, the indirect light from the solution per patch.
    pub bounce: Option<u32>,
}

impl Default for GatherOptions {
    /// The direct gather, 4 shadow rays per emitter and camera sample.
    fn default() -> Self {
        GatherOptions {
            rays: 4,
            bounce: None,
        }
    }
}

impl GatherOptions {
    /// The full gather: 4 shadow rays per emitter and 16 cosine rays per camera sample.
    pub fn full() -> GatherOptions {
        GatherOptions {
            rays: 4,
            bounce: Some(16),
        }
    }
}

/// What the final gather adds at every front-face hit, and where its error goes.
pub(crate) struct GatherPlan<'a> {
    pub direct: &'a DirectLight,
    /// The full gather's bounce (else the direct light only).
    pub indirect: Option<&'a IndirectLight<'a>>,
    /// The layer that gains the gather's error bar: its sampling error in quadrature, the
    /// solution's error seen through the bounce linearly.
    pub stderr_layer: Option<usize>,
    /// The layer that gets the sampling error alone (independent between pixels).
    pub noise_layer: Option<usize>,
}

/// A rendered image: linear radiance layers and a patch-id buffer, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// `(name, pixels)`, each `width × height` RGB radiance values, row-major from the top.
    /// Layer 0 is the main image.
    pub layers: Vec<(String, Vec<[f32; 3]>)>,
    /// Per pixel, the id of the patch hit by the ray through the pixel centre (front or back
    /// side), or `u32::MAX` if that ray hits nothing.
    pub patch_id: Vec<u32>,
}

impl Frame {
    /// The pixels of the layer called `name`.
    pub fn layer(&self, name: &str) -> Option<&[[f32; 3]]> {
        self.layers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// Number of pixels, `width × height`.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Renders `layers` (per-patch radiosity B in W/m², indexed by patch id) as seen by
/// `camera`. `tracer` must have been built from `scene`. Layer 0 is the main image by
/// convention. Each pixel value is the mean over `opts.spp` samples of the radiance B / π
/// of the front face hit, 0 for back faces and misses. `camera` should come from
/// [`Camera::new`] (a hand-built invalid camera renders black).
pub fn render(
    scene: &Scene,
    tracer: &Tracer,
    camera: &Camera,
    opts: &RenderOptions,
    layers: &[(&str, &[[f64; 3]])],
) -> Frame {
    render_with(scene, tracer, camera, opts, layers, None)
}

/// [`render`] with the final gather. Layer 0 must hold, per patch, `E + ρ·H_indirect` (the
/// radiosity without its direct part); at every front-face hit on patch `p` the pixel's
/// layer 0 gains `ρ_p Σ_e L_e F_{x→e} v(x, e)`, the direct light at the hit point `x` itself
/// (see `direct`). If `stderr_layer` names a layer, the direct light's sampling error of
/// the pixel is added to it in quadrature. Random streams are keyed by (seed, pixel, camera
/// sample, emitter), so the image is bit-identical for any thread count.
pub fn render_gathered(
    scene: &Scene,
    tracer: &Tracer,
    camera: &Camera,
    opts: &RenderOptions,
    layers: &[(&str, &[[f64; 3]])],
    gather: &GatherOptions,
    stderr_layer: Option<usize>,
) -> Frame {
    let light = DirectLight::new(scene, gather.rays, opts.seed);
    let plan = GatherPlan {
        direct: &light,
        indirect: None,
        stderr_layer,
        noise_layer: None,
    };
    render_with(scene, tracer, camera, opts, layers, Some(&plan))
}

pub(crate) fn render_with(
    scene: &Scene,
    tracer: &Tracer,
    camera: &Camera,
    opts: &RenderOptions,
    layers: &[(&str, &[[f64; 3]])],
    gather: Option<&GatherPlan>,
) -> Frame {
    let layer = |l: Option<usize>| l.filter(|&s| s > 0 && s < layers.len());
    let ctx = Context {
        scene,
        tracer,
        basis: camera.basis(),
        shader: Shader::new(scene, layers, opts.shading == Shading::Smooth),
        spp: opts.spp.clamp(1, MAX_SPP),
        seed: opts.seed,
        width: camera.width,
        direct: gather.map(|g| g.direct),
        indirect: gather.and_then(|g| g.indirect),
        stderr_layer: layer(gather.and_then(|g| g.stderr_layer)),
        noise_layer: layer(gather.and_then(|g| g.noise_layer)),
    };
    let rows: Vec<Row> = (0..camera.height)
        .into_par_iter()
        .map(|y| ctx.row(y))
        .collect();
    assemble(camera, layers, rows)
}

/// One rendered row: `pixels[layer][x]` and the centre ray's patch per pixel.
struct Row {
    pixels: Vec<Vec<[f32; 3]>>,
    patch_id: Vec<u32>,
}

/// Everything the per-row work needs, shared by all threads.
struct Context<'a> {
    scene: &'a Scene,
    tracer: &'a Tracer,
    basis: Basis,
    shader: Shader,
    spp: u32,
    seed: u64,
    width: u32,
    /// The final gather's direct light, added to layer 0.
    direct: Option<&'a DirectLight>,
    /// The full gather's bounce, added to layer 0.
    indirect: Option<&'a IndirectLight<'a>>,
    /// The layer that gains the gather's error bar.
    stderr_layer: Option<usize>,
    /// The layer that gets the gather's sampling error alone.
    noise_layer: Option<usize>,
}

impl Context<'_> {
    fn row(&self, y: u32) -> Row {
        let layers = self.shader.layer_count();
        let mut pixels = vec![Vec::with_capacity(self.width as usize); layers];
        let mut patch_id = Vec::with_capacity(self.width as usize);
        let mut acc = vec![[0.0f64; 3]; layers];
        let mut scratch = Scratch::default();
        for x in 0..self.width {
            acc.iter_mut().for_each(|a| *a = [0.0; 3]);
            let mut errors = Errors::default();
            let index = u64::from(y) * u64::from(self.width) + u64::from(x);
            let seed = pixel_seed(self.seed, index);
            let mut spread = Spread::default();
            for s in 0..self.spp {
                let u = sobol_burley::sample(s, 0, seed);
                let v = sobol_burley::sample(s, 1, seed);
                let at = (x as f32 + u, y as f32 + v);
                let before = acc[0];
                self.sample(at, (index, s), &mut scratch, &mut acc, &mut errors);
                spread.add([0, 1, 2].map(|c| acc[0][c] - before[c]));
            }
            if let Some(seen) = spread.variance_of_sum() {
                // Over two or more camera samples, the pixel's sampling error is measured
                // from their spread, which also holds what the model below does not: the
                // radiance varying over the pixel's footprint (an edge, a lamp's rim).
                errors.sampling = seen;
            }
            let variance = errors.sampling;
            let inv = 1.0 / f64::from(self.spp);
            if let Some(l) = self.stderr_layer {
                // The mean of spp independent estimates: variances add, over spp²; the
                // layer's own bar and the bounce's signed trend are the same error in every
                // sample, so they are averaged, and the solution's noise seen through all
                // the samples' bounce rays adds in quadrature, as independent leaves do. The
                // trend's mean holds its own noise, whose variance is taken out of its
                // square: what remains is the part the rays' leaves share.
                let k = self.indirect.map_or(0.0, IndirectLight::trend_noise);
                for ch in 0..3 {
                    let trend = acc[l][ch] * inv;
                    let held = k * k * errors.solution[ch] * inv * inv;
                    let shared =
                        (trend * trend - held).max(0.0).sqrt() + errors.solution[ch].sqrt() * inv;
                    acc[l][ch] = (shared * shared + variance[ch] * inv * inv).sqrt() / inv;
                }
            }
            if let Some(l) = self.noise_layer {
                for ch in 0..3 {
                    acc[l][ch] = variance[ch].sqrt();
                }
            }
            for (out, a) in pixels.iter_mut().zip(&acc) {
                out.push(a.map(|c| (c * inv) as f32));
            }
            patch_id.push(self.centre_patch(x, y));
        }
        Row { pixels, patch_id }
    }

    /// Adds the radiance seen along the ray through image position `(x, y)` to `acc`, and
    /// the variances of its gather to `errors`; `(pixel, sample)` key the gather's random
    /// streams.
    fn sample(
        &self,
        (x, y): (f32, f32),
        (pixel, sample): (u64, u32),
        scratch: &mut Scratch,
        acc: &mut [[f64; 3]],
        errors: &mut Errors,
    ) {
        let (origin, dir) = self.basis.ray(x, y);
        if !dir.is_finite() {
            return; // only for a Camera built by hand, bypassing Camera::new
        }
        let Some(hit) = self.tracer.first_hit(self.scene, origin, dir) else {
            return;
        };
        let Some(patch) = self.scene.patches.get(hit.patch as usize) else {
            return;
        };
        if dir.dot(patch.normal) < 0.0 {
            let point = match hit.point.is_finite() {
                true => hit.point,
                // Embree's distance overflowed f32 (scenes near 1e14 units, where its
                // products of coordinates pass 1e38): the hit on the patch's plane, in f64.
                false => plane_hit(patch, origin, dir),
            };
            self.shader
                .add(hit.patch as usize, patch, point, scratch, acc);
            if self.direct.is_some() && patch.reflectance.iter().any(|&r| r > 0.0) {
                self.gather(hit.patch, patch, point, (pixel, sample), acc, errors);
            }
        }
    }

    /// Adds the final gather at `point` on `patch` (id `id`) to layer 0, its sampling
    /// variance and the solution's noise seen through the bounce to `errors`, and the
    /// solution's signed trend seen through the bounce to the stderr layer.
    fn gather(
        &self,
        id: u32,
        patch: &Patch,
        point: Vec3,
        (pixel, sample): (u64, u32),
        acc: &mut [[f64; 3]],
        errors: &mut Errors,
    ) {
        let Some(light) = self.direct else {
            return;
        };
        let h = light.at(
            self.scene,
            self.tracer,
            id,
            point,
            patch.normal,
            pixel,
            sample,
        );
        let bounce = self.indirect.map(|ind| {
            ind.at(
                self.scene,
                self.tracer,
                point,
                patch.normal,
                (pixel, u64::from(sample)),
            )
        });
        for (ch, &r) in patch.reflectance.iter().enumerate() {
            let rho = f64::from(r);
            let (mut value, mut var) = (h.value[ch], h.variance[ch]);
            if let Some(b) = &bounce {
                value += b.value[ch];
                var += b.variance[ch];
                if let Some(l) = self.stderr_layer {
                    acc[l][ch] += rho * b.trend[ch];
                }
                errors.solution[ch] += rho * rho * b.solution_variance[ch];
            }
            acc[0][ch] += rho * value;
            errors.sampling[ch] += rho * rho * var;
        }
    }

    fn centre_patch(&self, x: u32, y: u32) -> u32 {
        let (origin, dir) = self.basis.ray(x as f32 + 0.5, y as f32 + 0.5);
        if !dir.is_finite() {
            return u32::MAX;
        }
        self.tracer
            .first_hit(self.scene, origin, dir)
            .map_or(u32::MAX, |h| h.patch)
    }
}

/// What one pixel's gather accumulates of its error, per channel.
#[derive(Default)]
struct Errors {
    /// The variance of the sum of the samples' gathers (their sampling).
    sampling: [f64; 3],
    /// The variance the solution's noise brings through every sample's bounce.
    solution: [f64; 3],
}

/// The spread of one pixel's camera samples of layer 0.
#[derive(Default)]
struct Spread {
    n: u32,
    sum: [f64; 3],
    sum2: [f64; 3],
}

impl Spread {
    fn add(&mut self, v: [f64; 3]) {
        self.n += 1;
        for (c, x) in v.iter().enumerate() {
            self.sum[c] += x;
            self.sum2[c] += x * x;
        }
    }

    /// The variance of the samples' sum, `n s²` (`s²` their sample variance), when there
    /// are at least two.
    fn variance_of_sum(&self) -> Option<[f64; 3]> {
        let n = f64::from(self.n);
        (self.n >= 2).then(|| {
            [0, 1, 2].map(|c| {
                let mean = self.sum[c] / n;
                (n * (self.sum2[c] / n - mean * mean) * n / (n - 1.0)).max(0.0)
            })
        })
    }
}

/// Stitches rows (top to bottom) into a [`Frame`].
fn assemble(camera: &Camera, layers: &[(&str, &[[f64; 3]])], rows: Vec<Row>) -> Frame {
    let n = camera.width as usize * camera.height as usize;
    let mut out: Vec<(String, Vec<[f32; 3]>)> = layers
        .iter()
        .map(|(name, _)| (name.to_string(), Vec::with_capacity(n)))
        .collect();
    let mut patch_id = Vec::with_capacity(n);
    for row in rows {
        for ((_, dst), src) in out.iter_mut().zip(row.pixels) {
            dst.extend(src);
        }
        patch_id.extend(row.patch_id);
    }
    Frame {
        width: camera.width,
        height: camera.height,
        layers: out,
        patch_id,
    }
}

/// A 32-bit Sobol scrambling seed from the render seed and the pixel index (SplitMix64).
fn pixel_seed(seed: u64, index: u64) -> u32 {
    (splitmix64(seed ^ splitmix64(index)) >> 32) as u32
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Where the ray `origin + t·dir` meets the plane of `patch`, computed in f64 (not finite if
/// the ray runs along the plane: the shader then shades the patch flat).
fn plane_hit(patch: &Patch, origin: Vec3, dir: Vec3) -> Vec3 {
    let (o, d) = (origin.as_dvec3(), dir.as_dvec3());
    let n = patch.normal.as_dvec3();
    let t = n.dot(patch.centroid.as_dvec3() - o) / n.dot(d);
    (o + d * t).as_vec3()
}
