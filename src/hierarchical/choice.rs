//! Which method `bake` uses when none is asked for: the full form factor matrix while its N²
//! pass is affordable, the hierarchy above a patch count.
//!
//! The count is of patches after splitting at the size the full matrix would use (bake's
//! `--patch-size`, or its default), because that is the N whose square the matrix's time and
//! memory grow with; the hierarchy's cost grows with the input faces and ε instead, and stays
//! at seconds where the matrix takes minutes. The threshold is measured (see
//! `docs/hierarchical.md`): below it the full `auto` matrix bakes within about a minute on 2
//! cores and is the more accurate per second on the Cornell box (2,464 patches); above it
//! the matrix's time passes a minute and grows as N², while the hierarchy bakes the generated
//! city within a few seconds at a fraction of a per cent from the full matrix.

/// Above this many patches `bake` without `--method` chooses the hierarchy.
pub const AUTO_HIERARCHICAL_ABOVE: u64 = 4_000;

/// The method chosen for a bake without `--method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BakeChoice {
    /// The full form factor matrix (`auto` estimator).
    Matrix,
    /// Hierarchical radiosity with clustering.
    Hierarchical,
}

/// The method for a scene of `patches` patches (after splitting at the full matrix's patch
/// size): the hierarchy strictly above [`AUTO_HIERARCHICAL_ABOVE`], the full matrix at or
/// below it.
pub fn choose_bake_method(patches: u64) -> BakeChoice {
    if patches > AUTO_HIERARCHICAL_ABOVE {
        BakeChoice::Hierarchical
    } else {
        BakeChoice::Matrix
    }
}

/// One line saying what was chosen and why, e.g. `hierarchical (auto-selected: 12,000
/// patches > 4,000; --method auto to override)`.
pub fn describe_choice(choice: BakeChoice, patches: u64) -> String {
    let (name, cmp, other) = match choice {
        BakeChoice::Hierarchical => ("hierarchical", ">", "auto"),
        BakeChoice::Matrix => ("auto", "<=", "hierarchical"),
    };
    format!(
        "{name} (auto-selected: {} patches {cmp} {}; --method {other} to override)",
        thousands(patches),
        thousands(AUTO_HIERARCHICAL_ABOVE)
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
        assert_eq!(choose_bake_method(2_464), BakeChoice::Matrix);
        assert_eq!(choose_bake_method(0), BakeChoice::Matrix);
        assert_eq!(
            choose_bake_method(AUTO_HIERARCHICAL_ABOVE),
            BakeChoice::Matrix
        );
        assert_eq!(
            choose_bake_method(AUTO_HIERARCHICAL_ABOVE + 1),
            BakeChoice::Hierarchical
        );
        assert_eq!(choose_bake_method(u64::MAX), BakeChoice::Hierarchical);
    }

    #[test]
    fn the_line_names_the_count_the_threshold_and_the_override() {
        let s = describe_choice(BakeChoice::Hierarchical, 12_000);
        assert_eq!(
            s,
            "hierarchical (auto-selected: 12,000 patches > 4,000; --method auto to override)"
        );
        let s = describe_choice(BakeChoice::Matrix, 2_464);
        assert!(
            s.starts_with("auto (auto-selected: 2,464 patches <= 4,000;"),
            "{s}"
        );
        assert_eq!(thousands(1_000_707), "1,000,707");
        assert_eq!(thousands(999), "999");
    }
}
