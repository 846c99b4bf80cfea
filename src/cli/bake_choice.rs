//! `bake` without `--method`: the library chooses between the full matrix and the hierarchy
//! ([`radiosity::bake::choose_method`]); this prints the choice, why, and the flag that
//! overrides it.

use anyhow::Result;

use radiosity::bake::{choose_method, describe_choice, BakeMethod, MethodChoice};
use radiosity::formfactor::Method;
use radiosity::solve::SolverKind;

use super::args::BakeArgs;

/// The method for a bake without `--method`, and the line that says why (printed by the
/// caller once every setting has been checked, and not with `--quiet`).
pub fn choose(args: &BakeArgs) -> Result<(BakeMethod, String)> {
    let config = super::bake::config(args, Method::default(), SolverKind::GaussSeidel)?;
    let choice = choose_method(&config).map_err(super::bake::in_flags)?;
    let method = choice.method();
    let why = match choice {
        MethodChoice::NeedsMatrix(_) => {
            format!("{method} (--bounces and --layers bounces|stderr need the full matrix)")
        }
        MethodChoice::ByPatches { patches, .. } => {
            let other = match method {
                BakeMethod::Hierarchical => "auto",
                BakeMethod::Matrix(_) => "hierarchical",
            };
            format!(
                "{method} ({}; --method {other} to override)",
                describe_choice(method, patches)
            )
        }
    };
    Ok((method, why))
}
