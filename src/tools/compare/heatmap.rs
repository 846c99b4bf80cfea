//! Error heat maps: one value per patch, coloured with viridis, with a labelled colour bar.
//!
//! A heat map is the rendered [`Frame`] recoloured: each pixel takes the colour of the value of
//! the patch its centre ray hits ([`Frame::patch_id`]), so a patch is one flat colour and a
//! pixel's colour depends on that patch's value only. Pixels that see no patch are white;
//! pixels that see a patch from behind, or a patch without a value (NaN), are grey. The
//! image sits at the top left of the PNG, unscaled; a panel to its right states the quantity,
//! the scale (linear or log) and its range, and draws the colour bar with labelled values.
//!
//! The colour map is plotters' viridis: eight sRGB nodes at `t = k/7` (from `(68, 1, 84)` to
//! `(254, 232, 37)`), linearly interpolated and rounded. A value `v` sits at
//! `t = (v − lo)/(hi − lo)` on a linear scale and `t = log(v/lo)/log(hi/lo)` on a log scale,
//! clamped to `[0, 1]` (values outside the range take the end colours; on a log scale zero
//! and negative values take the low end).

use std::path::Path;

use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

use crate::output::{write_atomically, OutputError};
use crate::render::Frame;

/// Width of the panel beside the image, and the least height of the PNG.
const PANEL: (u32, u32) = (270, 340);
/// Pixels that see no patch.
pub const BACKGROUND: [u8; 3] = [255, 255, 255];
/// Back faces and patches without a value.
pub const NO_VALUE: [u8; 3] = [150, 150, 150];

/// How values map to positions on the colour bar.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ScaleKind {
    Linear,
    Log,
}

/// A colour scale: kind and range `[lo, hi]`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ColourScale {
    pub kind: ScaleKind,
    pub lo: f64,
    pub hi: f64,
}

/// A colour scale that cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScaleError {
    #[error("error range {lo},{hi}: need finite LO < HI")]
    Order { lo: f64, hi: f64 },
    #[error("error range {lo},{hi}: a log scale needs LO > 0")]
    LogNonPositive { lo: f64, hi: f64 },
}

impl ColourScale {
    /// A scale over `[lo, hi]`.
    ///
    /// # Errors
    /// `lo ≥ hi`, a non-finite bound, or `lo ≤ 0` on a log scale.
    pub fn new(kind: ScaleKind, lo: f64, hi: f64) -> Result<ColourScale, ScaleError> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(ScaleError::Order { lo, hi });
        }
        if kind == ScaleKind::Log && lo <= 0.0 {
            return Err(ScaleError::LogNonPositive { lo, hi });
        }
        Ok(ColourScale { kind, lo, hi })
    }

    /// The range of `values` (NaN ignored): `[0, max]` on a linear scale, `[min > 0, max]` on
    /// a log scale, kept within one to four decades; `[0, 1]` or `[1e-3, 1]` without data.
    pub fn fit(kind: ScaleKind, values: &[f64]) -> ColourScale {
        let finite = values.iter().copied().filter(|v| v.is_finite());
        match kind {
            ScaleKind::Linear => {
                let hi = finite.fold(0.0f64, f64::max);
                ColourScale {
                    kind,
                    lo: 0.0,
                    hi: if hi > 0.0 { hi } else { 1.0 },
                }
            }
            ScaleKind::Log => {
                let (lo, hi) = finite
                    .filter(|&v| v > 0.0)
                    .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
                if hi > 0.0 {
                    ColourScale {
                        kind,
                        lo: lo.clamp(hi * 1e-4, hi / 10.0),
                        hi,
                    }
                } else {
                    ColourScale {
                        kind,
                        lo: 1e-3,
                        hi: 1.0,
                    }
                }
            }
        }
    }

    /// Position of `v` on the bar, clamped to `[0, 1]`; `None` for NaN.
    pub fn position(&self, v: f64) -> Option<f64> {
        if v.is_nan() {
            return None;
        }
        let t = match self.kind {
            ScaleKind::Linear => (v - self.lo) / (self.hi - self.lo),
            ScaleKind::Log if v <= 0.0 => 0.0,
            ScaleKind::Log => libm::log(v / self.lo) / libm::log(self.hi / self.lo),
        };
        Some(t.clamp(0.0, 1.0))
    }

    /// The value at position `t` of the bar.
    pub fn value_at(&self, t: f64) -> f64 {
        match self.kind {
            ScaleKind::Linear => self.lo + t * (self.hi - self.lo),
            ScaleKind::Log => self.lo * libm::pow(self.hi / self.lo, t),
        }
    }

    /// One line, e.g. `log scale, 1.0e-3 to 1.0e-1`.
    pub fn describe(&self) -> String {
        let kind = match self.kind {
            ScaleKind::Linear => "linear",
            ScaleKind::Log => "log",
        };
        format!("{kind} scale, {} to {}", label(self.lo), label(self.hi))
    }

    /// Values labelled on the bar: both ends and, between them, the decades (log) or three
    /// evenly spaced values (linear).
    fn ticks(&self) -> Vec<f64> {
        let mut t = vec![self.lo];
        match self.kind {
            ScaleKind::Linear => t.extend((1..4).map(|k| self.value_at(f64::from(k) / 4.0))),
            ScaleKind::Log => {
                let (a, b) = (
                    libm::log10(self.lo).ceil() as i32,
                    libm::log10(self.hi).floor() as i32,
                );
                t.extend(
                    (a..=b)
                        .map(|e| 10f64.powi(e))
                        .filter(|&v| v > self.lo * 1.2 && v < self.hi / 1.2),
                );
            }
        }
        t.push(self.hi);
        t
    }
}

/// A value as a bar label: 3 significant digits.
fn label(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-2..1e3).contains(&v.abs()) {
        format!("{v:.3}")
    } else {
        format!("{v:.2e}")
    }
}

/// The viridis colour at position `t ∈ [0, 1]`.
pub fn viridis(t: f64) -> [u8; 3] {
    let c = ViridisRGB.get_color(t.clamp(0.0, 1.0) as f32);
    [c.0, c.1, c.2]
}

/// What a heat map shows: a title, the formula of its value, and its scale.
pub struct HeatMap<'a> {
    pub title: &'a str,
    pub formula: &'a str,
    pub scale: ColourScale,
    /// One value per patch (NaN: no value).
    pub values: &'a [f64],
    /// Per pixel of the frame: whether the centre ray sees its patch's front side.
    pub front: &'a [bool],
}

/// Writes `map` over `frame`'s pixels to `path` as an sRGB PNG (atomically): the image at
/// the top left, the colour bar panel to its right.
///
/// # Errors
/// A `front` mask or patch ids of the wrong size, a failed drawing or write.
pub fn write_heatmap_png(path: &Path, frame: &Frame, map: &HeatMap) -> Result<(), OutputError> {
    let bad = |reason: String| OutputError::Frame {
        path: path.to_path_buf(),
        reason,
    };
    let n = frame.pixel_count();
    if frame.patch_id.len() != n || map.front.len() != n {
        return Err(bad(format!(
            "{} patch ids and {} front flags for {n} pixels",
            frame.patch_id.len(),
            map.front.len()
        )));
    }
    let (w, h) = (frame.width + PANEL.0, frame.height.max(PANEL.1));
    let size = (w as usize)
        .checked_mul(h as usize)
        .and_then(|s| s.checked_mul(3))
        .ok_or_else(|| bad(format!("image of {w} × {h} pixels is too large")))?;
    let mut rgb = vec![255u8; size];
    for (k, (&id, &front)) in frame.patch_id.iter().zip(map.front).enumerate() {
        let (x, y) = (k % frame.width as usize, k / frame.width as usize);
        let c = pixel_colour(map, id, front);
        let at = (y * w as usize + x) * 3;
        rgb[at..at + 3].copy_from_slice(&c);
    }
    super::super::report::plot::register_font();
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_panel(&root, frame.width as i32, h as i32, map).map_err(|e| bad(e.to_string()))?;
        root.present().map_err(|e| bad(e.to_string()))?;
    }
    let png_err = |source| OutputError::Png {
        path: path.to_path_buf(),
        source,
    };
    write_atomically(path, |out| {
        let mut encoder = ::png::Encoder::new(out, w, h);
        encoder.set_color(::png::ColorType::Rgb);
        encoder.set_depth(::png::BitDepth::Eight);
        encoder.set_source_srgb(::png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder.write_header().map_err(png_err)?;
        writer.write_image_data(&rgb).map_err(png_err)?;
        writer.finish().map_err(png_err)
    })
}

/// The colour of a pixel whose centre ray hits patch `id`.
fn pixel_colour(map: &HeatMap, id: u32, front: bool) -> [u8; 3] {
    if id == u32::MAX {
        return BACKGROUND;
    }
    let value = map.values.get(id as usize).copied().unwrap_or(f64::NAN);
    match map.scale.position(value) {
        Some(t) if front => viridis(t),
        _ => NO_VALUE,
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Title, formula, scale and the vertical colour bar (high values at the top) with labels.
fn draw_panel<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    x0: i32,
    height: i32,
    map: &HeatMap,
) -> DrawResult<DB> {
    let text = |size| ("sans-serif", size).into_font().color(&BLACK);
    let left = x0 + 14;
    root.draw(&Text::new(map.title.to_string(), (left, 10), text(17)))?;
    root.draw(&Text::new(map.formula.to_string(), (left, 32), text(13)))?;
    root.draw(&Text::new(map.scale.describe(), (left, 50), text(13)))?;
    root.draw(&Text::new(
        "outside the range: end colours".to_string(),
        (left, 66),
        text(11),
    ))?;
    let (top, bottom) = (92, height - 36);
    let (bx0, bx1) = (left + 4, left + 34);
    for y in top..=bottom {
        let t = f64::from(bottom - y) / f64::from(bottom - top);
        let [r, g, b] = viridis(t);
        root.draw(&Rectangle::new(
            [(bx0, y), (bx1, y + 1)],
            RGBColor(r, g, b).filled(),
        ))?;
    }
    root.draw(&Rectangle::new([(bx0, top), (bx1, bottom + 1)], BLACK))?;
    for v in map.scale.ticks() {
        let t = map.scale.position(v).unwrap_or(0.0);
        let y = bottom - (t * f64::from(bottom - top)).round() as i32;
        root.draw(&PathElement::new(vec![(bx1, y), (bx1 + 6, y)], BLACK))?;
        root.draw(&Text::new(label(v), (bx1 + 10, y - 7), text(13)))?;
    }
    let [r, g, b] = NO_VALUE;
    root.draw(&Rectangle::new(
        [(left, height - 22), (left + 14, height - 10)],
        RGBColor(r, g, b).filled(),
    ))?;
    root.draw(&Text::new(
        "back face or no value".to_string(),
        (left + 20, height - 23),
        text(12),
    ))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Viridis from its definition: the eight nodes at k/7, linearly interpolated.
    fn nodes(t: f64) -> [f64; 3] {
        const N: [[f64; 3]; 8] = [
            [68.0, 1.0, 84.0],
            [70.0, 50.0, 127.0],
            [54.0, 92.0, 141.0],
            [39.0, 127.0, 143.0],
            [31.0, 162.0, 136.0],
            [74.0, 194.0, 110.0],
            [160.0, 219.0, 57.0],
            [254.0, 232.0, 37.0],
        ];
        let x = t * 7.0;
        let k = (x.floor() as usize).min(6);
        let f = x - k as f64;
        std::array::from_fn(|c| N[k][c] * (1.0 - f) + N[k + 1][c] * f)
    }

    fn png_pixel(path: &Path, x: usize, y: usize) -> [u8; 3] {
        let decoder = ::png::Decoder::new(std::fs::File::open(path).expect("open"));
        let mut reader = decoder.read_info().expect("header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("frame");
        assert_eq!(info.color_type, ::png::ColorType::Rgb);
        let at = (y * info.width as usize + x) * 3;
        [buf[at], buf[at + 1], buf[at + 2]]
    }

    #[test]
    fn a_patch_of_known_error_has_the_colour_of_its_value_on_the_bar() {
        // 4 × 2 pixels: patches 0, 1, 2 seen from the front, one back face, one miss.
        let patch_id = vec![0, 0, 1, 1, 2, 3, u32::MAX, 0];
        let front = [true, true, true, true, true, false, true, true];
        let frame = Frame {
            width: 4,
            height: 2,
            layers: vec![("rgb".into(), vec![[0.0; 3]; 8])],
            patch_id,
        };
        let values = [0.01, 0.1, 0.0316, 0.5];
        let dir = tempfile::tempdir().expect("tempdir");
        let check = |scale: ColourScale, t: [f64; 3]| {
            let path = dir.path().join("map.png");
            let map = HeatMap {
                title: "test",
                formula: "v",
                scale,
                values: &values,
                front: &front,
            };
            write_heatmap_png(&path, &frame, &map).expect("written");
            for (k, (x, y)) in [(0, 0), (2, 0), (0, 1)].into_iter().enumerate() {
                let want = nodes(t[k]);
                let got = png_pixel(&path, x, y);
                for c in 0..3 {
                    assert!(
                        (f64::from(got[c]) - want[c]).abs() <= 1.0,
                        "pixel ({x}, {y}): {got:?} against {want:?}"
                    );
                }
            }
            assert_eq!(png_pixel(&path, 1, 1), NO_VALUE, "back face");
            assert_eq!(png_pixel(&path, 2, 1), BACKGROUND, "miss");
        };
        // Log over [0.001, 1]: 0.01 is a third of the way, 0.1 two thirds, 0.0316 half.
        let log = ColourScale::new(ScaleKind::Log, 1e-3, 1.0).expect("scale");
        check(
            log,
            [1.0 / 3.0, 2.0 / 3.0, libm::log10(31.6f64 / 1.0) / 3.0],
        );
        // Linear over [0, 0.2]: 0.01 at 0.05, 0.1 at 0.5, 0.0316 at 0.158.
        let lin = ColourScale::new(ScaleKind::Linear, 0.0, 0.2).expect("scale");
        check(lin, [0.05, 0.5, 0.0316 / 0.2]);
    }

    #[test]
    fn bad_ranges_are_refused_and_fitted_ranges_cover_the_values() {
        assert!(ColourScale::new(ScaleKind::Linear, 1.0, 1.0).is_err());
        assert!(ColourScale::new(ScaleKind::Log, 0.0, 1.0).is_err());
        assert!(ColourScale::new(ScaleKind::Linear, f64::NAN, 1.0).is_err());
        let s = ColourScale::fit(ScaleKind::Log, &[0.0, 0.02, f64::NAN, 0.5]);
        assert_eq!((s.lo, s.hi), (0.02, 0.5));
        assert_eq!(s.position(0.0), Some(0.0));
        assert_eq!(s.position(f64::NAN), None);
        let s = ColourScale::fit(ScaleKind::Linear, &[0.3, 0.1]);
        assert_eq!((s.lo, s.hi, s.position(0.15)), (0.0, 0.3, Some(0.5)));
    }
}
