//! The report's plots, as PNG and SVG, drawn with `plotters` (no system fonts: the PNG's text
//! uses a TTF bundled in the binary).
//!
//! Log axes are drawn as linear axes over `log10` of the values, labelled with the values
//! themselves; points that are zero, negative or not finite cannot sit on a log axis and are
//! left out.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Report, ReportError, Run};

const SIZE: (u32, u32) = (900, 620);

/// One curve of a chart.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Guides are drawn grey and without markers.
    pub guide: bool,
}

/// A chart: title, axis labels, which axes are logarithmic, and its curves.
pub struct Chart {
    pub file: &'static str,
    pub title: String,
    pub x_label: &'static str,
    pub y_label: &'static str,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
}

/// The file stem of every chart of [`charts`] (each written as SVG and PNG).
pub const CHART_FILES: [&str; 5] = [
    "error-vs-time",
    "hemicube-vs-resolution",
    "solver-residual-vs-iteration",
    "solver-residual-vs-seconds",
    "calibration",
];

/// The file stem of the image panel's figure (written with the panel's other files).
pub const IMAGE_CHART: &str = "image-error-vs-time";

/// The image panel's figure: per-pixel RMS relative error against seconds, and beside it the
/// median block error, one curve per method, each with the reference's noise floor drawn as
/// a grey line (what an exact image would still measure).
pub fn image_charts(panel: &super::ImagePanel) -> Vec<Chart> {
    let floor = &panel.reference.floor;
    let times: Vec<f64> = panel.runs.iter().map(|r| r.seconds).collect();
    let (t0, t1) = times
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
    let curves = |metric: fn(&super::image_errors::ImageErrors) -> f64, floor: f64| {
        let mut series: Vec<Series> = super::ImageMethod::ALL
            .iter()
            .map(|&m| Series {
                name: format!("{} ({})", m.name(), m.parameter()),
                points: panel
                    .runs
                    .iter()
                    .filter(|r| r.method == m)
                    .map(|r| (r.seconds, metric(&r.errors)))
                    .collect(),
                guide: false,
            })
            .collect();
        if t1 > 0.0 {
            series.push(Series {
                name: format!("reference noise ({} spp)", panel.reference.spp),
                points: vec![(t0, floor), (t1, floor)],
                guide: true,
            });
        }
        series
    };
    let c = &panel.reference.camera;
    vec![
        Chart {
            file: IMAGE_CHART,
            title: format!("Per-pixel error vs time ({}x{})", c.width, c.height),
            x_label: "seconds (whole bake)",
            y_label: "RMS |Y/Y_ref - 1| over lit pixels",
            log_x: true,
            log_y: true,
            series: curves(|e| e.pixel_rms_rel, floor.pixel_rms_rel),
        },
        Chart {
            file: IMAGE_CHART,
            title: format!(
                "Median {b}x{b} block error vs time",
                b = super::image_reference::BLOCK
            ),
            x_label: "seconds (whole bake)",
            y_label: "median block |Y/Y_ref - 1|",
            log_x: true,
            log_y: true,
            series: curves(|e| e.median_block, floor.median_block),
        },
    ]
}

/// Draws every plot of `report` into `dir`; returns the files written.
///
/// # Errors
/// A plot that cannot be drawn or written.
pub fn write_all(report: &Report, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut out = Vec::new();
    let all = charts(report);
    // Consecutive charts with the same file are panels of one figure, side by side.
    for figure in all.chunk_by(|a, b| a.file == b.file) {
        out.extend(write_panels(figure, dir)?);
    }
    Ok(out)
}

/// The charts of a report: error vs seconds (two panels: RMS error of F, and area-weighted
/// relative error of B, where the hierarchy, which has no matrix, also appears), hemicube
/// error vs resolution, solver residual vs iteration and vs seconds, reported vs true error.
pub fn charts(report: &Report) -> Vec<Chart> {
    let mut methods: Vec<(String, Vec<&Run>)> = Vec::new();
    for r in report.runs.iter().filter(|r| r.parameter != "iterations") {
        let name = if r.points > 0 {
            format!("hemicube S={}", r.points)
        } else {
            r.method.clone()
        };
        match methods.iter_mut().find(|(n, _)| *n == name) {
            Some((_, v)) => v.push(r),
            None => methods.push((name, vec![r])),
        }
    }
    let series = |f: &dyn Fn(&Run) -> (f64, f64), keep: &dyn Fn(&str) -> bool| -> Vec<Series> {
        methods
            .iter()
            .filter(|(n, _)| keep(n))
            .map(|(n, runs)| Series {
                name: n.clone(),
                points: runs.iter().map(|r| f(r)).collect(),
                guide: false,
            })
            .collect()
    };
    let mut time = series(&|r| (r.seconds, r.errors.f_rms), &|n| n != "hierarchical");
    time.push(sqrt_guide(&time));
    let b_time = series(&|r| (r.seconds, r.errors.b_area_weighted_rel), &|_| true);
    let hemi = series(&|r| (r.value, r.errors.f_rms), &|n| {
        n.starts_with("hemicube")
    });
    let mut calib = series(&|r| (r.errors.stderr_rms, r.errors.error_rms), &|_| true);
    let all: Vec<f64> = calib
        .iter()
        .flat_map(|s| s.points.iter().flat_map(|&(x, y)| [x, y]))
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let (lo, hi) = all
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    if hi > 0.0 {
        calib.push(Series {
            name: "y = x".into(),
            points: vec![(lo, lo), (hi, hi)],
            guide: true,
        });
    }
    let solver = |f: &dyn Fn(&crate::solve::IterationRecord) -> f64| -> Vec<Series> {
        report
            .solvers
            .iter()
            .map(|s| Series {
                name: s.solver.into(),
                points: s.history.iter().map(|r| (f(r), r.residual)).collect(),
                guide: false,
            })
            .collect()
    };
    let scene = &report.scene;
    vec![
        Chart {
            file: CHART_FILES[0],
            title: format!("RMS error of F vs time: {scene}"),
            x_label: "seconds (form factor pass)",
            y_label: "RMS |dF|",
            log_x: true,
            log_y: true,
            series: time,
        },
        Chart {
            file: CHART_FILES[0],
            title: format!("B area-weighted rel. error vs time: {scene}"),
            x_label: "seconds (form factor pass; hierarchical: whole run)",
            y_label: "sum A|dB| / sum A B",
            log_x: true,
            log_y: true,
            series: b_time,
        },
        Chart {
            file: CHART_FILES[1],
            title: format!("Hemicube RMS error vs resolution: {scene}"),
            x_label: "resolution R",
            y_label: "RMS |dF|",
            log_x: true,
            log_y: true,
            series: hemi,
        },
        Chart {
            file: CHART_FILES[2],
            title: format!("Solver residual vs iteration: {scene}"),
            x_label: "iteration",
            y_label: "true residual (channel 0)",
            log_x: false,
            log_y: true,
            series: solver(&|r| r.iteration as f64),
        },
        Chart {
            file: CHART_FILES[3],
            title: format!("Solver residual vs seconds: {scene}"),
            x_label: "seconds",
            y_label: "true residual (channel 0)",
            log_x: true,
            log_y: true,
            series: solver(&|r| r.seconds),
        },
        Chart {
            file: CHART_FILES[4],
            title: format!("Reported vs true error: {scene}"),
            x_label: "reported RMS error bar",
            y_label: "true RMS error",
            log_x: true,
            log_y: true,
            series: calib,
        },
    ]
}

/// A `c/√t` line through the point of lowest error of all curves, across their time range.
fn sqrt_guide(series: &[Series]) -> Series {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|&(x, y)| x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite())
        .collect();
    let best = pts
        .iter()
        .copied()
        .fold(None, |b: Option<(f64, f64)>, p| match b {
            Some(q) if q.1 <= p.1 => Some(q),
            _ => Some(p),
        });
    let (t0, t1) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let points = match best {
        Some((t, e)) => vec![(t0, e * (t / t0).sqrt()), (t1, e * (t / t1).sqrt())],
        None => Vec::new(),
    };
    Series {
        name: "1/sqrt(t) guide".into(),
        points,
        guide: true,
    }
}

/// Writes `chart` into `dir` as `<file>.svg` and `<file>.png` (atomically); returns both paths.
pub fn write_chart(chart: &Chart, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    write_panels(std::slice::from_ref(chart), dir)
}

/// Writes `panels` side by side as one figure named after the first one's file (nothing for
/// no panels); returns the PNG and SVG paths.
pub fn write_panels(panels: &[Chart], dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let Some(first) = panels.first() else {
        return Ok(Vec::new());
    };
    // Both backends lay text out with the registered font.
    register_font();
    let size = (SIZE.0 * panels.len() as u32, SIZE.1);
    let svg_path = dir.join(format!("{}.svg", first.file));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw_panels(&root, panels).map_err(|e| fail(&svg_path, e))?;
        root.present().map_err(|e| fail(&svg_path, e))?;
    }
    write(&svg_path, svg.as_bytes())?;
    let png_path = dir.join(format!("{}.png", first.file));
    let mut rgb = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw_panels(&root, panels).map_err(|e| fail(&png_path, e))?;
        root.present().map_err(|e| fail(&png_path, e))?;
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, size.0, size.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Flat plot colours compress well with per-row filter choice.
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut w = enc.write_header().map_err(|e| fail(&png_path, e))?;
        w.write_image_data(&rgb).map_err(|e| fail(&png_path, e))?;
    }
    write(&png_path, &bytes)?;
    Ok(vec![png_path, svg_path])
}

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TTF shipped by the crate; failure would only lose the labels.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Chart],
) -> DrawResult<DB> {
    for (area, chart) in root.split_evenly((1, panels.len())).iter().zip(panels) {
        draw(area, chart)?;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, chart: &Chart) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let tx = |v: f64| if chart.log_x { libm::log10(v) } else { v };
    let ty = |v: f64| if chart.log_y { libm::log10(v) } else { v };
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let curves: Vec<(&Series, Vec<(f64, f64)>)> = chart
        .series
        .iter()
        .map(|s| {
            (
                s,
                s.points
                    .iter()
                    .filter(|p| ok(p.0, chart.log_x) && ok(p.1, chart.log_y))
                    .map(|&(x, y)| (tx(x), ty(y)))
                    .collect(),
            )
        })
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (_, pts) in &curves {
        for &(x, y) in pts {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a { 0.05 * (b - a) } else { 0.5 };
        (a - d, b + d)
    };
    let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
    let mut c = ChartBuilder::on(root)
        .caption(&chart.title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let label = |log: bool| {
        move |v: &f64| {
            if log {
                format!("{:.1e}", libm::pow(10.0, *v))
            } else {
                format!("{v:.0}")
            }
        }
    };
    c.configure_mesh()
        .x_desc(chart.x_label)
        .y_desc(chart.y_label)
        .x_label_formatter(&label(chart.log_x))
        .y_label_formatter(&label(chart.log_y))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()?;
    for (k, (s, pts)) in curves.iter().enumerate() {
        let color = if s.guide {
            RGBColor(150, 150, 150)
        } else {
            {
                let (r, g, b) = Palette99::pick(k).rgb();
                RGBColor(r, g, b)
            }
        };
        let style = color.stroke_width(2);
        c.draw_series(LineSeries::new(pts.iter().copied(), style))?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        if !s.guide {
            c.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    crate::output::write_atomically(path, |w| std::io::Write::write_all(w, bytes))
        .map_err(|e: std::io::Error| fail(path, e))
}

fn fail(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}
