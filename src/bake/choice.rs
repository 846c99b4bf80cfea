//! Which method a bake uses when none is asked for: the full form factor matrix while its N²
//! pass takes seconds, the hierarchy (with its full final gather and two residual passes)
//! above a patch count.
//!
//! The count is of patches after splitting at the size the full matrix would use (the
//! configured patch size, or its default), because that is the N whose square the matrix's
//! time and memory grow with. Measured against the path tracer (`radiosity verify`, median
//! 32×32 block; `docs/hierarchical.md`, "Bake's default"):
//! - the unit box at 384 patches: the full `auto` matrix 0.16 % off in 1.2 s, the hierarchy
//!   0.09 % in 5.0 s; at 1,536 patches the matrix 0.05 % in 18.5 s;
//! - the Cornell box (2,464 patches) at 128×128: the matrix 0.92 % in 166 s, the hierarchy
//!   0.20 % in 5.7 s, every window (floor, ceiling, walls, both blocks' fronts) within 0.8 %;
//! - `generate room-clutter --patches 2500` (2,509 patches) at 192×128: the matrix 1.4 % in
//!   76 s, the hierarchy 0.16 % in 28 s, mean ratio 0.9995.
//!
//! Below [`AUTO_HIERARCHICAL_ABOVE`] both are within a fraction of a percent and the matrix
//! takes seconds; above it the matrix's time grows into minutes as N² and it is the less
//! accurate on every scene measured. The line printed names the error each is expected to
//! make ([`expected_error`]).

use super::config::BakeConfig;
use crate::formfactor::Method;
use crate::scene::{patch_count, Scene};

/// Above this many patches `bake` without `--method` chooses the hierarchy.
pub const AUTO_HIERARCHICAL_ABOVE: u64 = 1_000;

/// How a bake computes the light: the full form factor matrix by one of its estimators, or
/// hierarchical radiosity with clustering (no full matrix).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BakeMethod {
    Matrix(Method),
    /// Hierarchical radiosity with clustering.
    Hierarchical,
}

impl std::str::FromStr for BakeMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<BakeMethod, String> {
        match s {
            "hierarchical" => Ok(BakeMethod::Hierarchical),
            other => other
                .parse()
                .map(BakeMethod::Matrix)
                .map_err(|e: String| e.replace("auto, hemicube)", "auto, hemicube, hierarchical)")),
        }
    }
}

impl std::fmt::Display for BakeMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BakeMethod::Matrix(m) => m.fmt(f),
            BakeMethod::Hierarchical => f.write_str("hierarchical"),
        }
    }
}

/// The method for a scene of `patches` patches (after splitting at the full matrix's patch
/// size): the hierarchy strictly above [`AUTO_HIERARCHICAL_ABOVE`], the full `auto` matrix at
/// or below it.
pub fn choose_bake_method(patches: u64) -> BakeMethod {
    if patches > AUTO_HIERARCHICAL_ABOVE {
        BakeMethod::Hierarchical
    } else {
        BakeMethod::Matrix(Method::default())
    }
}

/// The method chosen for a bake that names none, and why.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodChoice {
    /// The configuration asks for what only the full matrix makes (a bounce limit or bounce
    /// layers): the default estimator.
    NeedsMatrix(Method),
    /// Chosen by the patch count at the full matrix's patch size.
    ByPatches { method: BakeMethod, patches: u64 },
}

impl MethodChoice {
    /// The method chosen.
    pub fn method(self) -> BakeMethod {
        match self {
            MethodChoice::NeedsMatrix(m) => BakeMethod::Matrix(m),
            MethodChoice::ByPatches { method, .. } => method,
        }
    }
}

/// The method for `config` when none is asked for, from `whole`, its scene's input faces
/// (split in count only, no patches are made, at the patch size the full matrix would use).
pub fn choose_method(config: &BakeConfig, whole: &Scene) -> MethodChoice {
    let (layers, solve) = (&config.layers, &config.solve);
    if solve.bounces.is_some() || layers.bounces {
        return MethodChoice::NeedsMatrix(Method::default());
    }
    let size = config.patch_size.resolve(whole);
    let patches = whole
        .patches
        .iter()
        .map(|p| patch_count(&p.vertices, size).unwrap_or(u64::MAX))
        .fold(0u64, u64::saturating_add);
    MethodChoice::ByPatches {
        method: choose_bake_method(patches),
        patches,
    }
}

/// The error the chosen method is expected to make, as measured against the path tracer
/// (`radiosity verify`, median 32×32 block; `docs/hierarchical.md`, "Bake's default").
pub fn expected_error(method: BakeMethod) -> &'static str {
    match method {
        BakeMethod::Hierarchical => {
            "about 0.5 % per 32x32 block (measured 0.2 % on the Cornell box and on a lamp-lit room, 0.9 % on a 50,000-face hall)"
        }
        BakeMethod::Matrix(_) => {
            "about 0.2 % per 32x32 block at this size (measured 0.16 % on the unit box at 384 patches)"
        }
    }
}

/// Why `method` was chosen for `patches` patches and the error it is expected to make, e.g.
/// `auto-selected: 12,000 patches > 1,000, expect about 0.5 % per 32x32 block (…)`.
pub fn describe_choice(method: BakeMethod, patches: u64) -> String {
    let cmp = match method {
        BakeMethod::Hierarchical => ">",
        BakeMethod::Matrix(_) => "<=",
    };
    format!(
        "auto-selected: {} patches {cmp} {}, expect {}",
        thousands(patches),
        thousands(AUTO_HIERARCHICAL_ABOVE),
        expected_error(method)
    )
}

/// `12345678` as `12,345,678`.
fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (k, c) in digits.chars().enumerate() {
        if k > 0 && (digits.len() - k).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_separates_the_methods() {
        // The Cornell box at bake's default patch size has 2,464 patches: the hierarchy.
        assert_eq!(choose_bake_method(2_464), BakeMethod::Hierarchical);
        assert_eq!(choose_bake_method(384), BakeMethod::Matrix(Method::Auto));
        assert_eq!(choose_bake_method(0), BakeMethod::Matrix(Method::Auto));
        assert_eq!(
            choose_bake_method(AUTO_HIERARCHICAL_ABOVE),
            BakeMethod::Matrix(Method::Auto)
        );
        assert_eq!(
            choose_bake_method(AUTO_HIERARCHICAL_ABOVE + 1),
            BakeMethod::Hierarchical
        );
        assert_eq!(choose_bake_method(u64::MAX), BakeMethod::Hierarchical);
    }

    #[test]
    fn the_line_names_the_count_and_the_threshold() {
        let s = describe_choice(BakeMethod::Hierarchical, 12_000);
        assert!(s.starts_with("auto-selected: 12,000 patches > 1,000, expect about 0.5 %"));
        let s = describe_choice(BakeMethod::Matrix(Method::Auto), 384);
        assert!(s.starts_with("auto-selected: 384 patches <= 1,000, expect about 0.2 %"));
        assert_eq!(thousands(1_000_707), "1,000,707");
        assert_eq!(thousands(999), "999");
    }
}
