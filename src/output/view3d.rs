//! View3D's view factor file (`out=0`, text) and a sparse text form of the same matrix.
//!
//! The dense file is what View3D's `SaveF0` writes and `ReadF0s` reads:
//!
//! ```text
//! radiosity 0.1.0 0 ENCL EMIT N      (header, padded to 30 characters)
//! A_1 A_2 … A_N                      (areas, C's %g, as single precision)
//! F_11 F_12 … F_1N                   (N rows, %.6f; entry n of row m is F_mn)
//! …
//! ε_1 ε_2 … ε_N                      (%.3f)
//! ```
//!
//! The first two header words are the program and its version (View3D writes `View3D 3.3`);
//! readers take them as two strings. Its size is `N²` numbers (3.9 GB at 22k surfaces), so the
//! sparse form lists only nonzero entries, one per line, `i j F_ij sigma_ij` (1-based surface
//! numbers of the dense file, so `i j` is row and column), after `#` comment lines that give
//! the surfaces' areas, emissivities and names: `numpy.loadtxt(path)` reads the entries.

use std::io::Write;
use std::path::Path;

use crate::matrix::surfaces::{SurfaceGroups, SurfaceMatrix};

use super::{write_atomically, OutputError};

/// What the header says about the run.
#[derive(Clone, Debug, Default)]
pub struct Header {
    /// The case's title (`T` line), written in the sparse file's header.
    pub title: String,
    /// The matrix was conditioned for an enclosure (`encl`).
    pub enclosure: bool,
    /// The matrix holds exchange factors (`emit`).
    pub exchange: bool,
}

/// Rows and columns to report (View3D's `row` and `col`; `None` = all), 0-based.
#[derive(Clone, Copy, Debug, Default)]
pub struct Selection {
    pub row: Option<usize>,
    pub col: Option<usize>,
}

impl Selection {
    fn keeps(&self, i: usize, j: usize) -> bool {
        self.row.is_none_or(|r| r == i) && self.col.is_none_or(|c| c == j)
    }
}

/// The header line, as View3D pads it: at least 30 characters, then a newline.
pub fn header_line(h: &Header, n: usize) -> String {
    let line = format!(
        "radiosity {} 0 {} {} {n}",
        env!("CARGO_PKG_VERSION"),
        u8::from(h.enclosure),
        u8::from(h.exchange)
    );
    format!("{line:<30}\n")
}

/// C's `printf("%g", x)`: 6 significant digits, trailing zeros dropped, exponent form when
/// the decimal exponent is below −4 or at least 6.
pub fn c_format_g(x: f64) -> String {
    const P: i32 = 6;
    if x == 0.0 {
        return if x.is_sign_negative() { "-0" } else { "0" }.into();
    }
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    let sci = format!("{:.*e}", (P - 1) as usize, x);
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let strip = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if (-4..P).contains(&exp) {
        strip(&format!("{:.*}", (P - 1 - exp) as usize, x))
    } else {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip(mantissa), exp.abs())
    }
}

/// Writes View3D's `out=0` text file (atomically).
pub fn write_view3d(
    path: &Path,
    header: &Header,
    groups: &SurfaceGroups,
    m: &SurfaceMatrix,
    selection: &Selection,
) -> Result<(), OutputError> {
    let n = m.n();
    write_atomically(path, |w| {
        w.write_all(header_line(header, n).as_bytes())?;
        let areas: Vec<String> = m
            .areas
            .iter()
            .map(|&a| c_format_g(a as f32 as f64))
            .collect();
        writeln!(w, "{}", areas.join(" "))?;
        let mut row = vec![0.0f32; n];
        for (i, entries) in m.rows.iter().enumerate() {
            row.iter_mut().for_each(|v| *v = 0.0);
            for e in entries {
                if selection.keeps(i, e.j as usize) {
                    row[e.j as usize] = e.value as f32;
                }
            }
            for (j, v) in row.iter().enumerate() {
                if j > 0 {
                    w.write_all(b" ")?;
                }
                write!(w, "{v:.6}")?;
            }
            w.write_all(b"\n")?;
        }
        let emit: Vec<String> = groups
            .emissivity
            .iter()
            .map(|&e| format!("{:.3}", e as f32))
            .collect();
        writeln!(w, "{}", emit.join(" "))?;
        Ok::<(), std::io::Error>(())
    })
}

/// Writes the sparse text form (atomically): `#` lines, then `i j F_ij sigma_ij` per nonzero.
pub fn write_sparse(
    path: &Path,
    header: &Header,
    groups: &SurfaceGroups,
    m: &SurfaceMatrix,
    selection: &Selection,
) -> Result<(), OutputError> {
    write_atomically(path, |w| {
        writeln!(
            w,
            "# radiosity {} sparse view factors",
            env!("CARGO_PKG_VERSION")
        )?;
        writeln!(w, "# title {}", header.title)?;
        writeln!(
            w,
            "# surfaces {} enclosure {} exchange {}",
            m.n(),
            u8::from(header.enclosure),
            u8::from(header.exchange)
        )?;
        writeln!(
            w,
            "# one line per nonzero entry: i j F_ij sigma_ij (1-based surface numbers; F_ij is the fraction of the power leaving i that reaches j; sigma_ij its standard error)"
        )?;
        writeln!(
            w,
            "# read with: numpy.loadtxt(path) (columns i, j, F, sigma)"
        )?;
        writeln!(
            w,
            "# surface number area emissivity name (input surface number)"
        )?;
        for (k, a) in m.areas.iter().enumerate() {
            writeln!(
                w,
                "# surface {} {a:e} {} {} ({})",
                k + 1,
                groups.emissivity[k],
                groups.names[k],
                groups.number[k]
            )?;
        }
        for (i, entries) in m.rows.iter().enumerate() {
            for e in entries {
                if selection.keeps(i, e.j as usize) {
                    writeln!(w, "{} {} {:e} {:e}", i + 1, e.j + 1, e.value, e.stderr)?;
                }
            }
        }
        Ok::<(), std::io::Error>(())
    })
}

#[cfg(test)]
mod tests {
    use super::c_format_g;

    /// C's `%g`, as C99 §7.19.6.1 specifies it (checked against glibc's printf).
    #[test]
    fn areas_are_printed_as_c_prints_percent_g() {
        let cases = [
            (1.0, "1"),
            (0.25, "0.25"),
            (9.0, "9"),
            (1.23456789, "1.23457"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (123456.0, "123456"),
            (1234567.0, "1.23457e+06"),
            (999999.5, "1e+06"),
            (0.000123456789, "0.000123457"),
            (2.5e-12, "2.5e-12"),
            (0.0, "0"),
        ];
        for (x, want) in cases {
            assert_eq!(c_format_g(x), want, "{x}");
        }
    }
}
