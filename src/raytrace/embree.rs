//! A safe, `Sync`, committed Embree 4 triangle scene with occlusion and closest-hit queries.
//!
//! This is the only module with `unsafe` code in the crate. It talks to Embree through the raw
//! bindings of `embree4-sys` because `embree4-rs` 0.0.16 has no occlusion query, keeps its
//! device and scene handles private, and passes its config string without a NUL terminator.
//!
//! Two facts shape the code:
//! - `embree4-sys` runs bindgen on Embree **4.2** headers, while Embree ≥ 4.3 (the 4.4 wheel
//!   included) appends `instPrimID` to `RTCHit`, so `rtcIntersect1` would write 4 bytes past a
//!   4.2-layout `RTCRayHit`. Closest-hit queries therefore go through [`RayHitPadded`], laid
//!   out for the newer header (the extra word is harmless for a 4.2 library). `rtcOccluded*`
//!   only touches `RTCRay`, whose layout did not change.
//! - `rtcGetDeviceError` is per thread, so errors are collected by a device error callback.

use std::ffi::{c_char, c_void, CStr};
use std::ptr;
use std::sync::Mutex;

use embree4_sys as sys;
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
}

/// The first error Embree reported on a device, written by [`record_error`].
#[derive(Default)]
struct ErrorSink {
    first: Mutex<Option<(u32, String)>>,
}

/// Device error callback. The code is read as a plain `u32` (not the bindgen enum) because a
/// newer library may report codes the 4.2 headers do not list.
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

/// `RTCHit` as Embree ≥ 4.3 lays it out (with `instPrimID`).
#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct HitPadded {
    ng: [f32; 3],
    u: f32,
    v: f32,
    prim_id: u32,
    geom_id: u32,
    inst_id: [u32; 1],
    inst_prim_id: [u32; 1],
}

/// `RTCRayHit` with the padded hit.
#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RayHitPadded {
    ray: sys::RTCRay,
    hit: HitPadded,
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
                // them), 64-byte aligned; `rays` is the bindgen packet type, aligned as the
                // header asks; both are exclusively borrowed; a `RayScene` is always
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
    Packet4, RTCRay4, 4, rtcOccluded4
);
ray_packet!(
    /// Up to 8 rays for `rtcOccluded8`.
    Packet8, RTCRay8, 8, rtcOccluded8
);
ray_packet!(
    /// Up to 16 rays for `rtcOccluded16`: the packet the engine casts.
    Packet16, RTCRay16, 16, rtcOccluded16
);

/// A committed Embree triangle scene, shared read-only by all threads.
pub struct RayScene {
    device: sys::RTCDevice,
    scene: sys::RTCScene,
    triangles: usize,
    // Boxed so its address stays fixed while Embree holds it as the callback's user pointer.
    errors: Box<ErrorSink>,
}

// SAFETY: after `rtcCommitScene`, Embree allows concurrent queries on one scene from any
// thread; the handles are never mutated after construction and released only in `Drop`.
unsafe impl Send for RayScene {}
// SAFETY: as above; `&RayScene` only offers read-only queries.
unsafe impl Sync for RayScene {}

const INVALID_ID: u32 = u32::MAX;

impl RayScene {
    /// Builds and commits a scene of triangles `triangles[k]` (indices into `vertices`);
    /// hits report `k` as [`Hit::triangle`].
    pub fn new(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Result<RayScene, EmbreeError> {
        if triangles.len() >= u32::MAX as usize || vertices.len() >= u32::MAX as usize {
            return Err(EmbreeError::TooLarge(triangles.len()));
        }
        let config = c"verbose=0";
        // SAFETY: `config` is NUL-terminated and outlives the call.
        let device = unsafe { sys::rtcNewDevice(config.as_ptr()) };
        if device.is_null() {
            // SAFETY: a null device asks for the thread's last device-creation error.
            let code = unsafe { sys::rtcGetDeviceError(ptr::null_mut()) };
            return Err(EmbreeError::NoDevice(code as u32));
        }
        let errors = Box::<ErrorSink>::default();
        type RawCallback = unsafe extern "C" fn(*mut c_void, u32, *const c_char);
        // SAFETY: `RTCError` is `repr(u32)`, so both function types have the same C ABI; the
        // callback reads the code as `u32` and never forms an `RTCError` from it.
        let callback: sys::RTCErrorFunction = unsafe {
            std::mem::transmute::<Option<RawCallback>, sys::RTCErrorFunction>(Some(record_error))
        };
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
            sys::rtcSetSceneBuildQuality(out.scene, sys::RTCBuildQuality::HIGH);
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
        let geom = unsafe { sys::rtcNewGeometry(self.device, sys::RTCGeometryType::TRIANGLE) };
        self.check()?;
        // SAFETY: Embree allocates a buffer of `vertices.len()` FLOAT3 items (16-byte aligned,
        // with the padding its SSE loads need) and returns a pointer we fill exactly once.
        let vbuf = unsafe {
            sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTCBufferType::VERTEX,
                0,
                sys::RTCFormat::FLOAT3,
                12,
                vertices.len(),
            )
        } as *mut f32;
        // SAFETY: as above, `triangles.len()` UINT3 items.
        let ibuf = unsafe {
            sys::rtcSetNewGeometryBuffer(
                geom,
                sys::RTCBufferType::INDEX,
                0,
                sys::RTCFormat::UINT3,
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
        let mut rh = RayHitPadded {
            ray: make_ray(origin, dir, tnear, tfar),
            hit: HitPadded {
                ng: [0.0; 3],
                u: 0.0,
                v: 0.0,
                prim_id: INVALID_ID,
                geom_id: INVALID_ID,
                inst_id: [INVALID_ID],
                inst_prim_id: [INVALID_ID],
            },
        };
        // SAFETY: `RayHitPadded` starts with the same `RTCRay` and an `RTCHit` prefix at the
        // same offset (48) as `RTCRayHit`, and is large enough for the ≥4.3 layout, so Embree
        // writes only inside `rh`. The scene is committed.
        unsafe {
            sys::rtcIntersect1(
                self.scene,
                &mut rh as *mut RayHitPadded as *mut sys::RTCRayHit,
                ptr::null_mut(),
            )
        };
        (rh.hit.geom_id != INVALID_ID).then_some(Hit {
            t: rh.ray.tfar,
            triangle: rh.hit.prim_id,
            u: rh.hit.u,
            v: rh.hit.v,
        })
    }

    /// Embree's version as `major.minor.patch`, read from the device.
    pub fn version(&self) -> String {
        // SAFETY: `device` is valid; VERSION is a read-only property.
        let v = unsafe { sys::rtcGetDeviceProperty(self.device, sys::RTCDeviceProperty::VERSION) };
        format!("{}.{}.{}", v / 10000, (v / 100) % 100, v % 100)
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

#[inline]
fn make_ray(origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) -> sys::RTCRay {
    sys::RTCRay {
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
    fn reports_a_version() {
        assert!(quad_scene().version().starts_with('4'));
    }
}
