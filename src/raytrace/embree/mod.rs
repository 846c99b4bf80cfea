//! A safe, `Sync`, committed Embree 4 triangle scene with occlusion and closest-hit queries.
//!
//! This module and its [`ffi`] declarations are the only place in the crate with `unsafe`
//! code. The engine binds Embree itself (about twenty functions, see `ffi.rs`) rather than
//! through `embree4-sys`, which runs bindgen (and so needs libclang) on every build and binds
//! Embree 4.2 headers whose `RTCHit` is smaller than the linked 4.4 library's, nor through
//! `embree4-rs`, which has no occlusion query and keeps its handles private.
//!
//! What is checked before Embree sees anything:
//! - the library's version, at device creation: outside [4.3, 5) is an error naming the
//!   library file that was loaded;
//! - the scene's buffers: no empty buffer, every corner index below the vertex count, every
//!   coordinate finite, counts within Embree's 32-bit indices.
//!
//! `rtcGetDeviceError` is per thread, so errors are collected by a device error callback.

mod ffi;

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr;
use std::sync::Mutex;

use ffi as sys;
use glam::Vec3;

/// An error reported by Embree, or a scene Embree cannot take.
#[derive(Debug, thiserror::Error)]
pub enum EmbreeError {
    /// `rtcNewDevice` returned no device (unsupported CPU, bad config).
    #[error("Embree could not create a device (error code {0})")]
    NoDevice(u32),
    /// Embree called the device error callback.
    #[error("Embree error {code}: {message}")]
    Device { code: u32, message: String },
    /// More triangles or vertices than Embree's 32-bit indices can address.
    #[error("scene too large for Embree: {0} triangles")]
    TooLarge(usize),
    /// The linked library is not an Embree the engine was written for.
    #[error(
        "Embree {found} loaded from {library} is not supported: the engine needs Embree \
         4.3 or newer, below 5. Rebuild with EMBREE_DIR pointing at an Embree 4.3+ install \
         (with lib/libembree4.so*), or unset EMBREE_DIR and LD_LIBRARY_PATH to use the \
         Embree 4.4.0 the build fetches itself"
    )]
    UnsupportedVersion { found: String, library: String },
    /// Scene data Embree must not be handed (it would read out of bounds or build garbage).
    #[error("invalid scene for Embree: {0}")]
    InvalidScene(String),
    /// The extra device configuration in `DEVICE_CONFIG_VAR` holds a NUL byte.
    #[error("{DEVICE_CONFIG_VAR} holds a NUL byte")]
    BadConfig,
}

/// Environment variable whose value is appended to the Embree device configuration, e.g.
/// `max_isa=sse4.2` to run Embree's SSE kernels on an AVX-512 machine. Used to check that
/// output does not depend on which of Embree's kernels the CPU selects (docs/numerics.md).
pub const DEVICE_CONFIG_VAR: &str = "RADIOSITY_EMBREE_CONFIG";

/// `verbose=0`, then the contents of [`DEVICE_CONFIG_VAR`] if it is set and not empty.
fn device_config() -> Result<CString, EmbreeError> {
    let mut config = String::from("verbose=0");
    if let Some(extra) = std::env::var_os(DEVICE_CONFIG_VAR) {
        let extra = extra.to_string_lossy();
        if !extra.trim().is_empty() {
            config.push(',');
            config.push_str(extra.trim());
        }
    }
    CString::new(config).map_err(|_| EmbreeError::BadConfig)
}

/// The Embree versions the bindings in [`ffi`] match: [4.3.0, 5.0.0), as
/// `major·10000 + minor·100 + patch`.
const SUPPORTED_VERSIONS: std::ops::Range<isize> = 40300..50000;

/// `major.minor.patch` of a packed Embree version number.
fn version_string(v: isize) -> String {
    format!("{}.{}.{}", v / 10000, (v / 100) % 100, v % 100)
}

/// Accepts a library version inside [`SUPPORTED_VERSIONS`].
fn check_version(version: isize, library: &str) -> Result<(), EmbreeError> {
    if SUPPORTED_VERSIONS.contains(&version) {
        Ok(())
    } else {
        Err(EmbreeError::UnsupportedVersion {
            found: version_string(version),
            library: library.to_string(),
        })
    }
}

/// The file the process loaded `libembree4` from, read from `/proc/self/maps`.
fn loaded_library() -> String {
    std::fs::read_to_string("/proc/self/maps")
        .ok()
        .and_then(|maps| {
            maps.lines()
                .filter_map(|line| line.split_whitespace().nth(5))
                .find(|path| path.contains("libembree4"))
                .map(str::to_string)
        })
        .unwrap_or_else(|| String::from("libembree4 (path unknown)"))
}

/// Checks what [`RayScene::new`] hands Embree: no empty buffer, every index in range, every
/// coordinate finite, counts within 32 bits.
fn validate_scene(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Result<(), EmbreeError> {
    if triangles.len() >= u32::MAX as usize || vertices.len() >= u32::MAX as usize {
        return Err(EmbreeError::TooLarge(triangles.len()));
    }
    if triangles.is_empty() {
        return Ok(());
    }
    if vertices.is_empty() {
        return Err(EmbreeError::InvalidScene(format!(
            "{} triangles but no vertices",
            triangles.len()
        )));
    }
    if let Some((k, p)) = vertices.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(EmbreeError::InvalidScene(format!(
            "vertex {k} is not finite ({p})"
        )));
    }
    let n = vertices.len();
    if let Some((k, t)) = triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
    {
        return Err(EmbreeError::InvalidScene(format!(
            "triangle {k} has corners {t:?}, but there are only {n} vertices"
        )));
    }
    Ok(())
}

/// The first error Embree reported on a device, written by [`record_error`].
#[derive(Default)]
struct ErrorSink {
    first: Mutex<Option<(u32, String)>>,
}

/// Device error callback. The code is read as a plain `u32` (never a Rust enum) because a
/// newer library may report codes the bindings do not list.
unsafe extern "C" fn record_error(user: *mut c_void, code: u32, message: *const c_char) {
    // SAFETY: `user` is the `ErrorSink` boxed in `RayScene`, alive as long as the device.
    let sink = unsafe { &*(user as *const ErrorSink) };
    let text = if message.is_null() {
        String::from("(no message)")
    } else {
        // SAFETY: Embree passes a NUL-terminated string valid for the call.
        unsafe { CStr::from_ptr(message) }
            .to_string_lossy()
            .into_owned()
    };
    if let Ok(mut first) = sink.first.lock() {
        first.get_or_insert((code, text));
    }
}

/// A closest hit: distance along the (unnormalised) direction, triangle index, barycentrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub triangle: u32,
    pub u: f32,
    pub v: f32,
}

/// One segment for a batched occlusion query.
#[derive(Clone, Copy, Debug)]
pub struct Segment {
    pub origin: Vec3,
    pub dir: Vec3,
    pub tnear: f32,
    pub tfar: f32,
}

/// Rays in the packet the engine casts (`rtcOccluded16`, the fastest measured; `bench`
/// times 4 and 8 too).
pub const PACKET_WIDTH: usize = 16;

/// A packet's valid mask: -1 for a lane to trace, 0 to skip. Embree reads it with aligned
/// vector loads, so it is aligned for the widest packet.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct ValidMask<const W: usize>([i32; W]);

/// Up to `WIDTH` occlusion rays laid out the way `rtcOccludedN` reads them (structure of
/// arrays), filled in place so a cast copies nothing.
pub trait RayPacket: Clone + Send {
    /// Lanes in the packet (4, 8 or 16).
    const WIDTH: usize;
    /// An empty packet.
    fn empty() -> Self;
    /// Rays pushed since the last clear.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    fn is_full(&self) -> bool {
        self.len() == Self::WIDTH
    }
    /// Adds the segment `origin + t·dir`, `tnear < t < tfar`.
    ///
    /// # Panics
    /// If the packet is full.
    fn push(&mut self, origin: Vec3, dir: Vec3, tnear: f32, tfar: f32);
    /// Empties the packet.
    fn clear(&mut self);
    /// Casts the packet on `scene` and returns the blocked lanes as a bit mask (see
    /// [`RayScene::occluded_packet`]).
    fn cast(&mut self, scene: &RayScene) -> u16;
}

macro_rules! ray_packet {
    ($(#[$doc:meta])* $name:ident, $ray:ident, $width:literal, $occluded:ident) => {
        $(#[$doc])*
        #[derive(Clone)]
        pub struct $name {
            rays: sys::$ray,
            valid: ValidMask<$width>,
            len: usize,
        }

        impl Default for $name {
            fn default() -> Self {
                <$name as RayPacket>::empty()
            }
        }

        impl $name {
            /// An empty packet.
            pub fn new() -> Self {
                <$name as RayPacket>::empty()
            }
        }

        impl RayPacket for $name {
            const WIDTH: usize = $width;

            fn empty() -> Self {
                $name {
                    rays: sys::$ray {
                        org_x: [0.0; $width],
                        org_y: [0.0; $width],
                        org_z: [0.0; $width],
                        tnear: [0.0; $width],
                        dir_x: [0.0; $width],
                        dir_y: [0.0; $width],
                        dir_z: [1.0; $width],
                        time: [0.0; $width],
                        tfar: [0.0; $width],
                        mask: [u32::MAX; $width],
                        id: [0; $width],
                        flags: [0; $width],
                    },
                    valid: ValidMask([0; $width]),
                    len: 0,
                }
            }

            #[inline]
            fn len(&self) -> usize {
                self.len
            }

            #[inline]
            fn push(&mut self, origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) {
                let k = self.len;
                let r = &mut self.rays;
                r.org_x[k] = origin.x;
                r.org_y[k] = origin.y;
                r.org_z[k] = origin.z;
                r.dir_x[k] = dir.x;
                r.dir_y[k] = dir.y;
                r.dir_z[k] = dir.z;
                r.tnear[k] = tnear;
                r.tfar[k] = tfar;
                self.valid.0[k] = -1;
                self.len = k + 1;
            }

            #[inline]
            fn clear(&mut self) {
                self.valid = ValidMask([0; $width]);
                self.len = 0;
            }

            #[inline]
            fn cast(&mut self, scene: &RayScene) -> u16 {
                if self.len == 0 {
                    return 0;
                }
                // SAFETY: `valid` holds WIDTH ints (-1 for the `len` pushed lanes, 0 after
                // them), 64-byte aligned; `rays` is the packet struct, aligned as the
                // header asks (checked in `ffi`); both are exclusively borrowed; a `RayScene` is always
                // committed; null arguments select Embree's defaults.
                unsafe {
                    sys::$occluded(
                        self.valid.0.as_ptr(),
                        scene.scene,
                        &mut self.rays,
                        ptr::null_mut(),
                    )
                };
                let mut blocked = 0u16;
                for k in 0..self.len {
                    blocked |= u16::from(self.rays.tfar[k] == f32::NEG_INFINITY) << k;
                }
                blocked
            }
        }
    };
}

ray_packet!(
    /// Up to 4 rays for `rtcOccluded4`.
    Packet4, Ray4, 4, rtcOccluded4
);
ray_packet!(
    /// Up to 8 rays for `rtcOccluded8`.
    Packet8, Ray8, 8, rtcOccluded8
);
ray_packet!(
    /// Up to 16 rays for `rtcOccluded16`: the packet the engine casts.
    Packet16, Ray16, 16, rtcOccluded16
);

/// A committed Embree triangle scene, shared read-only by all threads.
pub struct RayScene {
    device: sys::Device,
    scene: sys::Scene,
    triangles: usize,
    // Boxed so its address stays fixed while Embree holds it as the callback's user pointer.
    errors: Box<ErrorSink>,
}

// SAFETY: after `rtcCommitScene`, Embree allows concurrent queries on one scene from any
// thread; the handles are never mutated after construction and released only in `Drop`.
unsafe impl Send for RayScene {}
// SAFETY: as above; `&RayScene` only offers read-only queries.
unsafe impl Sync for RayScene {}

impl RayScene {
    /// Builds and commits a scene of triangles `triangles[k]` (indices into `vertices`);
    /// hits report `k` as [`Hit::triangle`].
    pub fn new(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Result<RayScene, EmbreeError> {
        validate_scene(vertices, triangles)?;
        let config = device_config()?;
        // SAFETY: `config` is NUL-terminated and outlives the call.
        let device = unsafe { sys::rtcNewDevice(config.as_ptr()) };
        if device.is_null() {
            // SAFETY: a null device asks for the thread's last device-creation error.
            let code = unsafe { sys::rtcGetDeviceError(ptr::null_mut()) };
            return Err(EmbreeError::NoDevice(code));
        }
        // SAFETY: `device` is valid; VERSION is a read-only property.
        let version = unsafe { sys::rtcGetDeviceProperty(device, sys::DEVICE_PROPERTY_VERSION) };
        if let Err(e) = check_version(version, &loaded_library()) {
            // SAFETY: `device` is valid, has no scene yet, and is released exactly once.
            unsafe { sys::rtcReleaseDevice(device) };
            return Err(e);
        }
        let errors = Box::<ErrorSink>::default();
        let callback: sys::ErrorFunction = Some(record_error);
        let user = &*errors as *const ErrorSink as *mut c_void;
        // SAFETY: `device` is valid; `user` points into a box owned by the returned scene,
        // which releases the device before the box is dropped.
        unsafe { sys::rtcSetDeviceErrorFunction(device, callback, user) };
        // SAFETY: `device` is a valid device.
        let scene = unsafe { sys::rtcNewScene(device) };
        let out = RayScene {
            device,
            scene,
            triangles: triangles.len(),
            errors,
        };
        out.check()?;
        if !triangles.is_empty() {
            out.attach_triangles(vertices, triangles)?;
        }
        // SAFETY: `scene` is a valid scene handle.
        unsafe {
            sys::rtcSetSceneBuildQuality(out.scene, sys::BUILD_QUALITY_HIGH);
            sys::rtcCommitScene(out.scene);
        }
        out.check()?;
        Ok(out)
    }

    fn attach_triangles(
        &self,
        vertices: &[Vec3],
        triangles: &[[u32; 3]],
    ) -> Result<(), EmbreeError> {
        // SAFETY: `device` is valid.
        let geom = unsafe { sys::rtcNewGeometry(self.device, sys::GEOMETRY_TYPE_TRIANGLE) };
        self.check()?;
        // SAFETY: Embree allocates a buffer of `vertices.len()` FLOAT3 items (16-byte aligned,
        // with the padding its SSE loads need) and returns a pointer we fill exactly once.
        let vbuf = unsafe {
            sys::rtcSetNewGeometryBuffer(
                geom,
                sys::BUFFER_TYPE_VERTEX,
                0,
                sys::FORMAT_FLOAT3,
                12,
                vertices.len(),
            )
        } as *mut f32;
        // SAFETY: as above, `triangles.len()` UINT3 items.
        let ibuf = unsafe {
            sys::rtcSetNewGeometryBuffer(
                geom,
                sys::BUFFER_TYPE_INDEX,
                0,
                sys::FORMAT_UINT3,
                12,
                triangles.len(),
            )
        } as *mut u32;
        if let Err(e) = self.check() {
            // SAFETY: `geom` is a valid geometry we own.
            unsafe { sys::rtcReleaseGeometry(geom) };
            return Err(e);
        }
        // SAFETY: `vbuf` holds 3 * vertices.len() floats and `ibuf` 3 * triangles.len() u32s,
        // both freshly allocated by Embree and not aliased.
        unsafe {
            let v = std::slice::from_raw_parts_mut(vbuf, 3 * vertices.len());
            for (dst, p) in v.chunks_exact_mut(3).zip(vertices) {
                dst.copy_from_slice(&p.to_array());
            }
            let t = std::slice::from_raw_parts_mut(ibuf, 3 * triangles.len());
            for (dst, tri) in t.chunks_exact_mut(3).zip(triangles) {
                dst.copy_from_slice(tri);
            }
        }
        // SAFETY: `geom` and `scene` are valid; the scene retains the geometry on attach.
        unsafe {
            sys::rtcCommitGeometry(geom);
            sys::rtcAttachGeometry(self.scene, geom);
            sys::rtcReleaseGeometry(geom);
        }
        self.check()
    }

    /// Returns the first error Embree reported on this device, if any.
    fn check(&self) -> Result<(), EmbreeError> {
        let first = self.errors.first.lock().ok().and_then(|mut e| e.take());
        match first {
            Some((code, message)) => Err(EmbreeError::Device { code, message }),
            None => Ok(()),
        }
    }

    /// Number of triangles in the scene.
    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// True if any triangle lies on `origin + t·dir` for `tnear < t < tfar` (any-hit query).
    #[inline]
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) -> bool {
        let mut ray = make_ray(origin, dir, tnear, tfar);
        // SAFETY: `scene` is committed; `ray` is a valid, exclusively borrowed RTCRay; null
        // arguments select Embree's defaults.
        unsafe { sys::rtcOccluded1(self.scene, &mut ray, ptr::null_mut()) };
        ray.tfar == f32::NEG_INFINITY
    }

    /// Occlusion of up to 16 segments in one `rtcOccluded16` packet; `out[k]` is set for
    /// `segments[k]`.
    ///
    /// # Panics
    /// If `segments` holds more than 16 entries or `out` is shorter than `segments`.
    #[track_caller]
    pub fn occluded16(&self, segments: &[Segment], out: &mut [bool]) {
        assert!(segments.len() <= PACKET_WIDTH && out.len() >= segments.len());
        let mut packet = Packet16::new();
        for s in segments {
            packet.push(s.origin, s.dir, s.tnear, s.tfar);
        }
        let blocked = self.occluded_packet(&mut packet);
        for (k, o) in out.iter_mut().take(segments.len()).enumerate() {
            *o = blocked & (1 << k) != 0;
        }
    }

    /// Casts `packet` (`rtcOccluded4/8/16` by its width) and returns the blocked lanes as a
    /// bit mask (bit `k` for the `k`-th ray pushed). The packet's rays are spent:
    /// [`RayPacket::clear`] it before pushing new ones.
    #[inline]
    pub fn occluded_packet<P: RayPacket>(&self, packet: &mut P) -> u16 {
        packet.cast(self)
    }

    /// The closest triangle on `origin + t·dir` for `tnear < t < tfar`, if any.
    #[inline]
    pub fn intersect(&self, origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) -> Option<Hit> {
        let mut rh = ray_hit(make_ray(origin, dir, tnear, tfar), sys::INVALID_GEOMETRY_ID);
        // SAFETY: `rh` is laid out as `RTCRayHit` (checked in `ffi`) with room for a library
        // built with up to `MAX_INSTANCE_LEVELS` instance levels, so Embree writes only inside
        // it; it is exclusively borrowed; the scene is committed; null selects the defaults.
        unsafe { sys::rtcIntersect1(self.scene, &mut rh, ptr::null_mut()) };
        (rh.hit.geom_id != sys::INVALID_GEOMETRY_ID).then_some(Hit {
            t: rh.ray.tfar,
            triangle: rh.hit.prim_id,
            u: rh.hit.u,
            v: rh.hit.v,
        })
    }

    /// Embree's version as `major.minor.patch`, read from the device.
    pub fn version(&self) -> String {
        // SAFETY: `device` is valid; VERSION is a read-only property.
        let v = unsafe { sys::rtcGetDeviceProperty(self.device, sys::DEVICE_PROPERTY_VERSION) };
        version_string(v)
    }
}

impl Drop for RayScene {
    fn drop(&mut self) {
        // SAFETY: both handles are valid and released exactly once; the error sink outlives
        // the device because it is dropped after this body.
        unsafe {
            sys::rtcReleaseScene(self.scene);
            sys::rtcReleaseDevice(self.device);
        }
    }
}

/// A ray with an empty hit: no geometry, the instance tail filled with `tail`.
#[inline]
fn ray_hit(ray: sys::Ray, tail: u32) -> sys::RayHit {
    sys::RayHit {
        ray,
        hit: sys::Hit {
            ng_x: 0.0,
            ng_y: 0.0,
            ng_z: 0.0,
            u: 0.0,
            v: 0.0,
            prim_id: sys::INVALID_GEOMETRY_ID,
            geom_id: sys::INVALID_GEOMETRY_ID,
            instance_tail: [tail; 2 * sys::MAX_INSTANCE_LEVELS],
        },
    }
}

#[inline]
fn make_ray(origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) -> sys::Ray {
    sys::Ray {
        org_x: origin.x,
        org_y: origin.y,
        org_z: origin.z,
        tnear,
        dir_x: dir.x,
        dir_y: dir.y,
        dir_z: dir.z,
        time: 0.0,
        tfar,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_scene() -> RayScene {
        // A unit square in the z = 1 plane.
        let v = [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ];
        RayScene::new(&v, &[[0, 1, 2], [0, 2, 3]]).expect("scene")
    }

    #[test]
    fn occlusion_and_closest_hit_agree_on_a_square() {
        let s = quad_scene();
        let up = Vec3::Z;
        assert!(s.occluded(Vec3::new(0.5, 0.5, 0.0), up, 0.0, 2.0));
        assert!(!s.occluded(Vec3::new(0.5, 0.5, 0.0), up, 0.0, 0.9));
        assert!(!s.occluded(Vec3::new(1.5, 0.5, 0.0), up, 0.0, 2.0));
        let hit = s
            .intersect(Vec3::new(0.25, 0.75, 0.0), up, 0.0, 10.0)
            .expect("hit");
        assert!((hit.t - 1.0).abs() < 1e-6);
        assert_eq!(hit.triangle, 1);
        assert!(s
            .intersect(Vec3::new(2.0, 0.5, 0.0), up, 0.0, 10.0)
            .is_none());
    }

    #[test]
    fn packet_matches_single_rays() {
        let s = quad_scene();
        let segs: Vec<Segment> = (0..13)
            .map(|k| Segment {
                origin: Vec3::new(k as f32 * 0.13 - 0.2, 0.5, 0.0),
                dir: Vec3::Z,
                tnear: 0.0,
                tfar: if k % 3 == 0 { 0.5 } else { 2.0 },
            })
            .collect();
        let mut packed = [false; 16];
        s.occluded16(&segs, &mut packed);
        for (k, g) in segs.iter().enumerate() {
            assert_eq!(
                packed[k],
                s.occluded(g.origin, g.dir, g.tnear, g.tfar),
                "ray {k}"
            );
        }
    }

    /// The blocked mask of `segs` cast in packets of `P::WIDTH`, one bit per segment.
    fn packet_mask<P: RayPacket>(s: &RayScene, segs: &[Segment]) -> Vec<bool> {
        let mut out = Vec::new();
        let mut p = P::empty();
        for chunk in segs.chunks(P::WIDTH) {
            p.clear();
            for g in chunk {
                p.push(g.origin, g.dir, g.tnear, g.tfar);
            }
            let blocked = s.occluded_packet(&mut p);
            out.extend((0..chunk.len()).map(|k| blocked & (1 << k) != 0));
        }
        out
    }

    #[test]
    fn packets_of_4_8_and_16_match_single_rays_and_reuse_cleanly() {
        // 37 rays: full packets and a partial last one, reused after `clear` (a stale lane of
        // a longer earlier packet must not be traced again).
        let s = quad_scene();
        let segs: Vec<Segment> = (0..37)
            .map(|k| Segment {
                origin: Vec3::new(k as f32 * 0.05 - 0.3, 0.5, 0.0),
                dir: Vec3::Z,
                tnear: 0.0,
                tfar: if k % 3 == 0 { 0.5 } else { 2.0 },
            })
            .collect();
        let single: Vec<bool> = segs
            .iter()
            .map(|g| s.occluded(g.origin, g.dir, g.tnear, g.tfar))
            .collect();
        assert!(single.iter().any(|&b| b) && single.iter().any(|&b| !b));
        assert_eq!(packet_mask::<Packet4>(&s, &segs), single);
        assert_eq!(packet_mask::<Packet8>(&s, &segs), single);
        assert_eq!(packet_mask::<Packet16>(&s, &segs), single);
    }

    #[test]
    fn reports_a_supported_version() {
        let v = quad_scene().version();
        let mut parts = v.split('.').map(|x| x.parse::<isize>().expect("number"));
        let (major, minor) = (parts.next().expect("major"), parts.next().expect("minor"));
        assert!(major == 4 && minor >= 3, "{v}");
    }

    #[test]
    fn versions_outside_4_3_to_5_are_refused_with_the_library_named() {
        for ok in [40300, 40400, 49999] {
            assert!(check_version(ok, "lib").is_ok(), "{ok}");
        }
        for bad in [40299, 40200, 30000, 50000, 0, -1] {
            let err = check_version(bad, "/opt/e/libembree4.so.4").expect_err("refused");
            let msg = err.to_string();
            assert!(msg.contains("/opt/e/libembree4.so.4"), "{msg}");
            assert!(msg.contains("EMBREE_DIR"), "{msg}");
            assert!(msg.contains(&version_string(bad)), "{msg}");
        }
    }

    #[test]
    fn the_loaded_library_is_found_in_the_process_maps() {
        let _scene = quad_scene();
        assert!(
            loaded_library().contains("libembree4"),
            "{}",
            loaded_library()
        );
    }

    #[test]
    fn bad_scene_data_is_an_error_before_embree_sees_it() {
        let v = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let bad_index = RayScene::new(&v, &[[0, 1, 3]]);
        assert!(
            matches!(&bad_index, Err(EmbreeError::InvalidScene(m)) if m.contains("only 3 vertices")),
            "{:?}",
            bad_index.err()
        );
        let no_vertices = RayScene::new(&[], &[[0, 0, 0]]);
        assert!(matches!(no_vertices, Err(EmbreeError::InvalidScene(_))));
        let nan = [Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y];
        assert!(matches!(
            RayScene::new(&nan, &[[0, 1, 2]]),
            Err(EmbreeError::InvalidScene(_))
        ));
        let inf = [Vec3::ZERO, Vec3::X, Vec3::new(0.0, f32::INFINITY, 0.0)];
        assert!(matches!(
            RayScene::new(&inf, &[[0, 1, 2]]),
            Err(EmbreeError::InvalidScene(_))
        ));
        // An empty scene is valid (nothing is attached) and blocks nothing.
        let empty = RayScene::new(&[], &[]).expect("empty scene");
        assert!(!empty.occluded(Vec3::ZERO, Vec3::Z, 0.0, 1.0));
        assert!(empty.intersect(Vec3::ZERO, Vec3::Z, 0.0, 1.0).is_none());
    }

    #[test]
    fn a_closest_hit_writes_only_inside_the_padded_hit() {
        // Embree 4.4 with one instance level writes the hit up to instPrimID[0] (bytes 28..36
        // of the hit); everything after that in the padded tail must come back untouched, and
        // the struct has room for libraries built with up to MAX_INSTANCE_LEVELS levels.
        assert!(std::mem::size_of::<sys::Hit>() >= 28 + 8 * sys::MAX_INSTANCE_LEVELS);
        let s = quad_scene();
        const CANARY: u32 = 0xDEAD_BEEF;
        let mut rh = ray_hit(
            make_ray(Vec3::new(0.25, 0.75, 0.0), Vec3::Z, 0.0, 10.0),
            CANARY,
        );
        // SAFETY: as in `RayScene::intersect`.
        unsafe { sys::rtcIntersect1(s.scene, &mut rh, ptr::null_mut()) };
        assert_eq!(rh.hit.geom_id, 0);
        assert_eq!(rh.hit.prim_id, 1);
        assert!((rh.ray.tfar - 1.0).abs() < 1e-6);
        // The first two tail words are this library's instID[0] and instPrimID[0].
        assert!(rh.hit.instance_tail[2..].iter().all(|&w| w == CANARY));
    }
}
