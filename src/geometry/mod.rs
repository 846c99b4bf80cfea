//! Geometry of polygons: clipping, Lambert's point-to-polygon formula, the double contour
//! integral and adaptive cubature, the exact unoccluded form factor of two patches built
//! from them, and the exact form factor from a point to what it sees of a polygon past
//! occluders.
//!
//! Pure functions of polygons in f64; nothing here traces rays or knows an estimator. May use:
//! `scene` (the `Patch` type).

pub(crate) mod clip;
pub(crate) mod contour;
pub(crate) mod lambert;
pub(crate) mod quadrature;
mod unoccluded;
pub(crate) mod visible;

pub use clip::with_clipped;
pub use lambert::{contour, point_to_patch, point_to_polygon};
pub use quadrature::{integrate_over_polygon, QuadratureOptions};
pub use unoccluded::{corners_f64, geometry_error, unoccluded_form_factor};
pub use visible::{visible_form_factor, VisibleScratch};
