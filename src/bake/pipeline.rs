//! The one entry of a bake: the configuration checked, the scene read once, the method chosen
//! when none is named, then the full matrix's or the hierarchy's stages.

use std::time::Instant;

use super::baked::Baked;
use super::choice::{choose_method, BakeMethod, MethodChoice};
use super::config::{BakeConfig, BakeError};
use super::hierarchy::bake_hierarchy;
use super::run::{bake_matrix, load_whole, matrix_patches, Observer};

/// Bakes `config` with whichever method it names or its scene calls for: validation before
/// any work, one read of the scene, the form factors and solve (or the hierarchy's
/// refinement and solve), the render. No file is written: see [`super::write_outputs`].
///
/// # Errors
/// The configuration's own ([`BakeConfig::validate`], and [`BakeConfig::check_choice`] once a
/// method is chosen), a scene that does not load or is too large, a camera that does not fit
/// it, a solve that does not converge.
pub fn bake(config: &BakeConfig, observer: &dyn Observer) -> Result<Baked, BakeError> {
    config.validate()?;
    let load_start = Instant::now();
    let whole = load_whole(config)?;
    let (method, choice) = match config.method {
        Some(method) => (method, None),
        None => {
            let choice = choose_method(config, &whole);
            config.check_choice(choice)?;
            observer.method_chosen(&choice);
            (choice.method(), Some(choice))
        }
    };
    let mut baked = match method {
        BakeMethod::Matrix(m) => {
            let config = with_method(config, BakeMethod::Matrix(m), choice);
            let patches = matrix_patches(&config, &whole)?;
            drop(whole);
            bake_matrix(&config, patches, observer)?
        }
        BakeMethod::Hierarchical => bake_hierarchy(config, whole, load_start, observer)?,
    };
    baked.choice = choice;
    Ok(baked)
}

/// `config` with the method chosen for it, when it named none (the full matrix's stages read
/// their estimator from the configuration).
fn with_method(
    config: &BakeConfig,
    method: BakeMethod,
    choice: Option<MethodChoice>,
) -> std::borrow::Cow<'_, BakeConfig> {
    match choice {
        None => std::borrow::Cow::Borrowed(config),
        Some(_) => std::borrow::Cow::Owned(BakeConfig {
            method: Some(method),
            ..config.clone()
        }),
    }
}
