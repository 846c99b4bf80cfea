//! Reflectance textures (glTF `baseColorTexture`, MTL `map_Kd`): an image decoded to linear
//! RGB and its mean over a patch, which scales the patch's reflectance ρ.
//!
//! A radiosity patch has one ρ, so a texture enters as its area mean over the patch. The image
//! is decoded from sRGB (the encoding glTF requires for base colour and 8-bit MTL maps use) to
//! linear values, and each texel is a constant cell `[i, i+1) × [j, j+1)` in texel units
//! (`x = u·width`, `y = v·height`, `v` down the image rows as glTF has it; OBJ's `vt`, whose `v`
//! points up, is flipped when read). The mean is exact for that reconstruction: the patch is
//! mapped into texture space through the affine UV map of each source triangle it lies on and
//! cut into rows of texels; in each row the cells the polygon covers over the row's whole
//! height are summed from the row's prefix sums, and only the cells its outline crosses are
//! clipped and weighted by their clipped areas (a bilinear reconstruction differs only within
//! half a texel of the outline). The cost is the outline's length in texels, not the area: a
//! face mapped onto a whole 256² texture costs a few hundred clips. A patch spanning more
//! than [`MAX_SPAN`] texel rows or columns (a big face under a tiled texture) is averaged
//! instead over the centroids of a regular split of each of its triangles into
//! [`SAMPLE_SPLITS`]² equal triangles. Wrap modes (repeat, clamp, mirrored repeat) and an
//! affine transform of the texture coordinates (`KHR_texture_transform`, MTL `-o`/`-s`) are
//! applied before the lookup.

use std::sync::Arc;

use glam::{DVec2, DVec3, Vec3};

/// Most texel rows or columns one patch's exact mean spans; beyond, the mean is sampled.
pub const MAX_SPAN: f64 = 65536.0;

/// The sampled mean splits each triangle of a patch's texture-space polygon into this many
/// pieces along each edge (16,384 equal triangles).
pub const SAMPLE_SPLITS: usize = 128;

/// An image as linear RGB texels, row 0 at the top, with each row's prefix sums (24 bytes
/// per texel beside the texels' 12).
#[derive(Debug)]
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<[f32; 3]>,
    /// `prefix[j (w + 1) + i]`: the sum of row `j`'s texels `0..i`.
    prefix: Vec<[f64; 3]>,
}

impl Texture {
    /// Decodes a PNG or JPEG file's bytes (sRGB-encoded) to linear RGB; alpha is dropped.
    pub fn decode(bytes: &[u8]) -> Result<Texture, String> {
        let image = image::load_from_memory(bytes).map_err(|e| e.to_string())?;
        let rgb = image.to_rgb32f();
        let (width, height) = (rgb.width() as usize, rgb.height() as usize);
        if width == 0 || height == 0 {
            return Err("the image has no pixels".into());
        }
        let texels = rgb.pixels().map(|p| p.0.map(srgb_to_linear)).collect();
        Ok(Texture::new(width, height, texels))
    }

    /// A texture of linear texels (`width × height`, row 0 at the top).
    fn new(width: usize, height: usize, texels: Vec<[f32; 3]>) -> Texture {
        let mut prefix = Vec::with_capacity(height * (width + 1));
        for row in texels.chunks(width) {
            let mut sum = [0.0f64; 3];
            prefix.push(sum);
            for t in row {
                for c in 0..3 {
                    sum[c] += f64::from(t[c]);
                }
                prefix.push(sum);
            }
        }
        Texture {
            width,
            height,
            texels,
            prefix,
        }
    }

    /// The sum of row `j`'s (wrapped) texels over cells `i0..i1`.
    fn row_sum(&self, i0: i64, i1: i64, j: i64, wrap: [Wrap; 2]) -> [f64; 3] {
        let y = wrap[1].index(j, self.height);
        let w = self.width as i64;
        let row = &self.prefix[y * (self.width + 1)..(y + 1) * (self.width + 1)];
        let total = row[self.width];
        let p = |k: i64| row[k as usize];
        // The sum over cells 0..k of the wrapped row, for any k.
        let upto = |k: i64| -> [f64; 3] {
            match wrap[0] {
                Wrap::Repeat => {
                    let (q, r) = (k.div_euclid(w), k.rem_euclid(w));
                    [0, 1, 2].map(|c| q as f64 * total[c] + p(r)[c])
                }
                Wrap::Mirror => {
                    let (q, r) = (k.div_euclid(2 * w), k.rem_euclid(2 * w));
                    let within = if r <= w {
                        p(r)
                    } else {
                        [0, 1, 2].map(|c| 2.0 * total[c] - p(2 * w - r)[c])
                    };
                    [0, 1, 2].map(|c| 2.0 * q as f64 * total[c] + within[c])
                }
                Wrap::Clamp => {
                    let first = self.texels[y * self.width];
                    let last = self.texels[y * self.width + self.width - 1];
                    let inside = p(k.clamp(0, w));
                    [0, 1, 2].map(|c| {
                        let below = k.min(0) as f64 * f64::from(first[c]);
                        let above = (k - w).max(0) as f64 * f64::from(last[c]);
                        below + inside[c] + above
                    })
                }
            }
        };
        let (a, b) = (upto(i0), upto(i1));
        [0, 1, 2].map(|c| b[c] - a[c])
    }

    /// Width and height in texels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The texel at cell `(i, j)` (any integers, wrapped by `wrap`).
    fn texel(&self, i: i64, j: i64, wrap: [Wrap; 2]) -> [f32; 3] {
        let x = wrap[0].index(i, self.width);
        let y = wrap[1].index(j, self.height);
        self.texels[y * self.width + x]
    }
}

/// The sRGB transfer function's inverse (IEC 61966-2-1).
fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        libm::powf((c + 0.055) / 1.055, 2.4)
    }
}

/// How texture coordinates outside [0, 1) find a texel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    Repeat,
    Clamp,
    Mirror,
}

impl Wrap {
    /// The texel index in `0..n` of cell `i`.
    fn index(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        let k = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::Clamp => i.clamp(0, n - 1),
            Wrap::Mirror => {
                let k = i.rem_euclid(2 * n);
                if k < n {
                    k
                } else {
                    2 * n - 1 - k
                }
            }
        };
        k as usize
    }
}

/// An affine map of texture coordinates: `uv' = A·uv + b`, rows `[a11, a12, b1]`, `[a21, a22, b2]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform(pub [[f64; 3]; 2]);

impl UvTransform {
    pub const IDENTITY: UvTransform = UvTransform([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);

    /// `KHR_texture_transform`: `T(offset) · R(rotation) · S(scale)`, the rotation counter-
    /// clockwise in UV space as the extension defines it.
    pub fn khr(offset: [f64; 2], rotation: f64, scale: [f64; 2]) -> UvTransform {
        let (s, c) = (libm::sin(rotation), libm::cos(rotation));
        UvTransform([
            [c * scale[0], s * scale[1], offset[0]],
            [-s * scale[0], c * scale[1], offset[1]],
        ])
    }

    fn apply(&self, p: DVec2) -> DVec2 {
        let [a, b] = self.0;
        DVec2::new(
            a[0] * p.x + a[1] * p.y + a[2],
            b[0] * p.x + b[1] * p.y + b[2],
        )
    }
}

/// A texture as a material uses it: the image, its wrap modes and coordinate transform.
#[derive(Clone, Debug)]
pub struct TextureMap {
    pub image: Arc<Texture>,
    pub wrap: [Wrap; 2],
    pub transform: UvTransform,
}

/// A source face's corners (scene coordinates) and texture coordinates, for the mean of the
/// patches cut from it.
#[derive(Clone, Debug)]
pub struct UvFace {
    pub corners: Vec<Vec3>,
    pub uvs: Vec<DVec2>,
}

impl TextureMap {
    /// The texture's linear mean over `patch` (a planar convex polygon lying on `face`), by
    /// area; `None` if the patch overlaps no triangle of the face's fan.
    pub fn mean_over(&self, patch: &[Vec3], face: &UvFace) -> Option<[f64; 3]> {
        let patch: Vec<DVec3> = patch.iter().map(|v| v.as_dvec3()).collect();
        let normal = newell(&patch).try_normalize()?;
        let corners: Vec<DVec3> = face.corners.iter().map(|v| v.as_dvec3()).collect();
        if corners.len() < 3 || corners.len() != face.uvs.len() {
            return None;
        }
        let (mut weight, mut sum) = (0.0, [0.0f64; 3]);
        for k in 1..corners.len() - 1 {
            let tri = [corners[0], corners[k], corners[k + 1]];
            let uvs = [face.uvs[0], face.uvs[k], face.uvs[k + 1]];
            if let Some((area, mean)) = self.mean_on_triangle(&patch, normal, tri, uvs) {
                weight += area;
                for c in 0..3 {
                    sum[c] += area * mean[c];
                }
            }
        }
        (weight > 0.0).then(|| sum.map(|s| s / weight))
    }

    /// The part of `patch` on triangle `tri` (its area) and the texture's mean there.
    fn mean_on_triangle(
        &self,
        patch: &[DVec3],
        normal: DVec3,
        tri: [DVec3; 3],
        uvs: [DVec2; 3],
    ) -> Option<(f64, [f64; 3])> {
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        let n = n.try_normalize()?;
        let scale = (tri[1] - tri[0]).length().max((tri[2] - tri[0]).length());
        let coplanar = n.dot(normal) > 0.999
            && patch
                .iter()
                .all(|p| (*p - tri[0]).dot(n).abs() <= 1e-4 * scale);
        if !coplanar {
            return None;
        }
        let e1 = (tri[1] - tri[0]).normalize();
        let e2 = n.cross(e1);
        let flat = |p: DVec3| DVec2::new((p - tri[0]).dot(e1), (p - tri[0]).dot(e2));
        let t = tri.map(flat);
        let mut piece: Vec<DVec2> = patch.iter().map(|p| flat(*p)).collect();
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let inward = DVec2::new(-(b - a).y, (b - a).x);
            piece = clip(&piece, a, inward);
        }
        let area = polygon_area(&piece);
        if area <= 0.0 {
            return None;
        }
        // Barycentric coordinates in the triangle's plane, then the UV map and the transform.
        let det = (t[1] - t[0]).perp_dot(t[2] - t[0]);
        let (w, h) = self.image.size();
        let texel_space = |p: DVec2| {
            let l1 = (p - t[0]).perp_dot(t[2] - t[0]) / det;
            let l2 = (t[1] - t[0]).perp_dot(p - t[0]) / det;
            let uv = uvs[0] + l1 * (uvs[1] - uvs[0]) + l2 * (uvs[2] - uvs[0]);
            let uv = self.transform.apply(uv);
            DVec2::new(uv.x * w as f64, uv.y * h as f64)
        };
        let texel_poly: Vec<DVec2> = piece.iter().map(|p| texel_space(*p)).collect();
        Some((area, self.mean_in_texel_space(&texel_poly)))
    }

    /// Mean of the texel cells over a convex polygon in texel units.
    fn mean_in_texel_space(&self, poly: &[DVec2]) -> [f64; 3] {
        let area = polygon_area(poly);
        let (lo, hi) = bounds(poly);
        let span = (hi.x.ceil() - lo.x.floor()).max(hi.y.ceil() - lo.y.floor());
        let tiny = area <= 1e-12 * (1.0 + (hi - lo).length_squared());
        if !(lo.is_finite() && hi.is_finite()) || tiny {
            let c = poly.iter().copied().sum::<DVec2>() / poly.len().max(1) as f64;
            return self.at(c);
        }
        if span > MAX_SPAN {
            return self.sampled_mean(poly);
        }
        let mut sum = [0.0f64; 3];
        for j in (lo.y.floor() as i64)..(hi.y.ceil() as i64) {
            let y = j as f64;
            let strip = clip(
                &clip(poly, DVec2::new(0.0, y), DVec2::Y),
                DVec2::new(0.0, y + 1.0),
                -DVec2::Y,
            );
            if strip.len() < 3 {
                continue;
            }
            let (slo, shi) = bounds(&strip);
            let (first, last) = (slo.x.floor() as i64, shi.x.ceil() as i64);
            // Columns covered over the strip's whole height: the polygon is convex, so its
            // left edge is furthest right, and its right edge furthest left, at the strip's
            // bottom or top.
            let (c0, c1) = full_columns(&strip, slo.y, shi.y);
            let (c0, c1) = if c1 > c0 { (c0, c1) } else { (last, last) };
            if c1 > c0 {
                let full = self.image.row_sum(c0, c1, j, self.wrap);
                for c in 0..3 {
                    sum[c] += (shi.y - slo.y) * full[c];
                }
            }
            let left = clip(&strip, DVec2::new(c0 as f64, 0.0), -DVec2::X);
            self.add_cells(left, first, c0, j, &mut sum);
            let right = clip(&strip, DVec2::new(c1 as f64, 0.0), DVec2::X);
            self.add_cells(right, c1, last, j, &mut sum);
        }
        sum.map(|s| s / area)
    }

    /// Adds the texels of row `j`'s cells `i0..i1`, each weighted by its share of `strip`.
    fn add_cells(&self, mut rest: Vec<DVec2>, i0: i64, i1: i64, j: i64, sum: &mut [f64; 3]) {
        for i in i0..i1 {
            if rest.len() < 3 {
                return;
            }
            let x = i as f64 + 1.0;
            let cell = clip(&rest, DVec2::new(x, 0.0), -DVec2::X);
            rest = clip(&rest, DVec2::new(x, 0.0), DVec2::X);
            let a = polygon_area(&cell);
            if a > 0.0 {
                let t = self.image.texel(i, j, self.wrap);
                for c in 0..3 {
                    sum[c] += a * f64::from(t[c]);
                }
            }
        }
    }

    /// The texel under a point in texel units.
    fn at(&self, p: DVec2) -> [f64; 3] {
        let t = self
            .image
            .texel(p.x.floor() as i64, p.y.floor() as i64, self.wrap);
        t.map(f64::from)
    }

    /// Mean over the centroids of a regular split of each fan triangle of `poly` into
    /// [`SAMPLE_SPLITS`]² equal triangles, weighted by the triangles' areas.
    fn sampled_mean(&self, poly: &[DVec2]) -> [f64; 3] {
        let n = SAMPLE_SPLITS;
        let (mut weight, mut sum) = (0.0, [0.0f64; 3]);
        for k in 1..poly.len().saturating_sub(1) {
            let (a, b, c) = (poly[0], poly[k], poly[k + 1]);
            let area = 0.5 * (b - a).perp_dot(c - a).abs();
            let mut local = [0.0f64; 3];
            let mut count = 0usize;
            let mut add = |s: f64, t: f64| {
                let v = self.at(a + s * (b - a) + t * (c - a));
                for ch in 0..3 {
                    local[ch] += v[ch];
                }
                count += 1;
            };
            for i in 0..n {
                for j in 0..n - i {
                    let (fi, fj, fnn) = (i as f64, j as f64, n as f64);
                    add((fi + 1.0 / 3.0) / fnn, (fj + 1.0 / 3.0) / fnn);
                    if j + 1 < n - i {
                        add((fi + 2.0 / 3.0) / fnn, (fj + 2.0 / 3.0) / fnn);
                    }
                }
            }
            weight += area;
            for ch in 0..3 {
                sum[ch] += area * local[ch] / count as f64;
            }
        }
        if weight > 0.0 {
            sum.map(|s| s / weight)
        } else {
            self.at(poly[0])
        }
    }
}

/// The whole columns `c0..c1` a convex polygon lying between heights `y0` and `y1` covers at
/// every height: inside its x-extent at both its bottom and its top.
fn full_columns(poly: &[DVec2], y0: f64, y1: f64) -> (i64, i64) {
    let eps = 1e-12 * (1.0 + y1.abs());
    let extent = |y: f64| {
        poly.iter()
            .filter(|p| (p.y - y).abs() <= eps)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.x), hi.max(p.x))
            })
    };
    let (bl, br) = extent(y0);
    let (tl, tr) = extent(y1);
    let (lo, hi) = (bl.max(tl), br.min(tr));
    if lo.is_finite() && hi.is_finite() && hi > lo {
        (lo.ceil() as i64, hi.floor() as i64)
    } else {
        (0, 0)
    }
}

/// The part of `poly` where `(p − point)·inward ≥ 0` (Sutherland–Hodgman, one half-plane).
fn clip(poly: &[DVec2], point: DVec2, inward: DVec2) -> Vec<DVec2> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    let side = |p: DVec2| (p - point).dot(inward);
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (sa, sb) = (side(a), side(b));
        if sa >= 0.0 {
            out.push(a);
        }
        if (sa >= 0.0) != (sb >= 0.0) {
            out.push(a + (b - a) * (sa / (sa - sb)));
        }
    }
    out
}

/// Unsigned area of a planar polygon.
fn polygon_area(poly: &[DVec2]) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let twice: f64 = (0..poly.len())
        .map(|k| poly[k].perp_dot(poly[(k + 1) % poly.len()]))
        .sum();
    0.5 * twice.abs()
}

fn bounds(poly: &[DVec2]) -> (DVec2, DVec2) {
    poly.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// Newell's normal (twice the vector area) of a polygon.
fn newell(p: &[DVec3]) -> DVec3 {
    (1..p.len().saturating_sub(1))
        .map(|k| (p[k] - p[0]).cross(p[k + 1] - p[0]))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(w: usize, h: usize, texels: Vec<[f32; 3]>, wrap: Wrap) -> TextureMap {
        TextureMap {
            image: Arc::new(Texture::new(w, h, texels)),
            wrap: [wrap; 2],
            transform: UvTransform::IDENTITY,
        }
    }

    fn square() -> UvFace {
        UvFace {
            corners: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            uvs: vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(1.0, 0.0),
                DVec2::new(1.0, 1.0),
                DVec2::new(0.0, 1.0),
            ],
        }
    }

    #[test]
    fn a_quarter_of_the_square_sees_one_texel() {
        let t = map(
            2,
            2,
            vec![
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
            ],
            Wrap::Repeat,
        );
        let face = square();
        let whole = t.mean_over(&face.corners, &face).expect("overlaps");
        for (c, want) in whole.iter().zip([0.5, 0.5, 0.5]) {
            assert!((c - want).abs() < 1e-12, "{whole:?}");
        }
        // The quarter at u < 1/2, v < 1/2 is texel (0, 0), red.
        let quarter = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(0.5, 0.5, 0.0),
            Vec3::new(0.0, 0.5, 0.0),
        ];
        let q = t.mean_over(&quarter, &face).expect("overlaps");
        assert!(
            (q[0] - 1.0).abs() < 1e-12 && q[1].abs() < 1e-12 && q[2].abs() < 1e-12,
            "{q:?}"
        );
    }

    #[test]
    fn the_sampled_mean_agrees_with_the_exact_one() {
        let texels: Vec<[f32; 3]> = (0..16).map(|k| [k as f32 / 15.0; 3]).collect();
        let t = map(4, 4, texels, Wrap::Mirror);
        let tri = [
            DVec2::new(0.3, 0.2),
            DVec2::new(3.7, 0.9),
            DVec2::new(1.1, 3.3),
        ];
        let exact = t.mean_in_texel_space(&tri);
        let sampled = t.sampled_mean(&tri);
        // Cells cut by the outline are where a 128-split lattice errs: about 1/128 of a cell's
        // value step per boundary cell, averaged over the area.
        assert!(
            (exact[0] - sampled[0]).abs() < 2e-3,
            "{exact:?} {sampled:?}"
        );
    }

    #[test]
    fn row_sums_agree_with_texel_by_texel_sums_in_every_wrap_mode() {
        let texels: Vec<[f32; 3]> = (0..6).map(|k| [k as f32, 1.0, 0.5 * k as f32]).collect();
        let t = Texture::new(3, 2, texels);
        for wrap in [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror] {
            for (i0, i1) in [(0, 3), (-5, 7), (2, 11), (-9, -2)] {
                let fast = t.row_sum(i0, i1, 1, [wrap; 2]);
                let slow: f64 = (i0..i1)
                    .map(|i| f64::from(t.texel(i, 1, [wrap; 2])[0]))
                    .sum();
                assert!(
                    (fast[0] - slow).abs() < 1e-9,
                    "{wrap:?} {i0}..{i1}: {fast:?} {slow}"
                );
            }
        }
    }

    #[test]
    fn the_row_sums_agree_with_clipping_every_cell() {
        let texels: Vec<[f32; 3]> = (0..64).map(|k| [(k * 37 % 64) as f32 / 63.0; 3]).collect();
        let t = map(8, 8, texels, Wrap::Repeat);
        let tri = [
            DVec2::new(0.3, 0.2),
            DVec2::new(13.7, 2.9),
            DVec2::new(4.1, 11.3),
        ];
        let fast = t.mean_in_texel_space(&tri);
        // Every cell of the bounding box clipped, the way the mean was first computed.
        let (mut sum, area) = (0.0, polygon_area(&tri));
        for j in 0..12 {
            for i in 0..14 {
                let mut cell = tri.to_vec();
                let (x, y) = (f64::from(i), f64::from(j));
                cell = clip(&cell, DVec2::new(x, 0.0), DVec2::X);
                cell = clip(&cell, DVec2::new(x + 1.0, 0.0), -DVec2::X);
                cell = clip(&cell, DVec2::new(0.0, y), DVec2::Y);
                cell = clip(&cell, DVec2::new(0.0, y + 1.0), -DVec2::Y);
                sum +=
                    polygon_area(&cell) * f64::from(t.image.texel(i.into(), j.into(), t.wrap)[0]);
            }
        }
        assert!(
            (fast[0] - sum / area).abs() < 1e-12,
            "{fast:?} {}",
            sum / area
        );
    }

    #[test]
    fn wrap_modes_find_their_texels() {
        assert_eq!(Wrap::Repeat.index(-1, 4), 3);
        assert_eq!(Wrap::Clamp.index(-1, 4), 0);
        assert_eq!(Wrap::Mirror.index(-1, 4), 0);
        assert_eq!(Wrap::Mirror.index(5, 4), 2);
        assert_eq!(Wrap::Clamp.index(9, 4), 3);
    }

    #[test]
    fn srgb_decoding_matches_the_standard() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        // 0.5 in sRGB is 0.21404 linear (IEC 61966-2-1).
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
    }
}
