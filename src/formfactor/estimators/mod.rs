//! The form factor estimators, one file each, all behind [`super::Estimator`]:
//! `area` (point pairs), `solid-angle` and `projected` (directions from points of `i`),
//! `analytic` (Lambert's formula, no rays), `auto` (analytic where the shaft is empty),
//! `exact-visibility` (occluders' shadows subtracted exactly at each point, no rays), and
//! the `hemicube` (a z-buffer per point, a whole row at a time).

pub(crate) mod analytic;
pub(crate) mod area;
pub(crate) mod auto;
pub(crate) mod exact_visibility;
pub mod hemicube;
pub(crate) mod projected;
mod shadow_cells;
pub(crate) mod solid_angle;

pub use analytic::Analytic;
pub use area::AreaSampling;
pub use auto::{
    all_shafts_empty, exact_visibility_pays, Auto, Route, EXACT_LOOSEST_ABSOLUTE,
    EXACT_LOOSEST_RELATIVE, EXACT_MOST_OCCLUDERS,
};
pub use exact_visibility::ExactVisibility;
pub use projected::Projected;
pub use solid_angle::SolidAngle;
