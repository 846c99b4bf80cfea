//! Which method a bake uses when none is asked for: the full form factor matrix while its N²
//! pass is affordable, the hierarchy above a patch count.
//!
//! The count is of patches after splitting at the size the full matrix would use (the
//! configured patch size, or its default), because that is the N whose square the matrix's
//! time and memory grow with; the hierarchy's cost grows with the input faces and ε instead, and stays
//! at seconds where the matrix takes minutes. The threshold is measured (see
//! `docs/hierarchical.md`): below it the full `auto` matrix bakes within about a minute on 2
//! cores and is the more accurate per second on the Cornell box (2,464 patches); above it
//! the matrix's time passes a minute and grows as N², while the hierarchy's grows with the
//! faces. Measured against the path tracer at the hierarchy's default ε = 0.3
//! (`docs/hierarchical.md`), the full matrix is the more accurate on the Cornell box (median
//! 32×32 block 0.9 % in 166 s against 4.6 % in 3.7 s) and on `generate room-clutter
//! --patches 2500` (1.4 % in 76 s against 2.6 % in 31 s), so it stays the choice up to the
//! threshold. The line printed names the error each is expected to make
//! ([`expected_error`]).

use super::config::BakeConfig;
use crate::formfactor::Method;
use crate::scene::{patch_count, Scene};

/// Above this many patches `bake` without `--method` chooses the hierarchy.
pub const AUTO_HIERARCHICAL_ABOVE: u64 = 4_000;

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
            "about 3 % per 32x32 block (measured 2.6 % on a lamp-lit room, 4.6 % on the Cornell box)"
        }
        BakeMethod::Matrix(_) => {
            "about 1 % per 32x32 block (measured 0.9 % on the Cornell box, 1.4 % on a lamp-lit room)"
        }
    }
}

/// Why `method` was chosen for `patches` patches and the error it is expected to make, e.g.
/// `auto-selected: 12,000 patches > 4,000, expect about 3 % per 32x32 block (…)`.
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
        // The Cornell box at bake's default patch size has 2,464 patches: the full matrix.
        assert_eq!(choose_bake_method(2_464), BakeMethod::Matrix(Method::Auto));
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
        assert!(s.starts_with("auto-selected: 12,000 patches > 4,000, expect about 3 %"));
        let s = describe_choice(BakeMethod::Matrix(Method::Auto), 2_464);
        assert!(s.starts_with("auto-selected: 2,464 patches <= 4,000, expect about 1 %"));
        assert_eq!(thousands(1_000_707), "1,000,707");
        assert_eq!(thousands(999), "999");
    }
}
