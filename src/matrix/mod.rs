//! The form factor matrix and what is read off it: the sparse matrix with an error bar and
//! replicates per entry (`sparse`), reciprocity and closure diagnostics ([`diagnostics`]),
//! patches merged into the surfaces a user reports on ([`surfaces`]), and the enclosure
//! correction of a View3D case's rows ([`enclosure`]).
//!
//! May use: `scene`, `geometry`.

pub mod diagnostics;
pub mod enclosure;
pub(crate) mod sparse;
pub mod surfaces;

pub use sparse::{replicate_stderr, Deviations, Entry, FormFactorMatrix, REPLICATES, T_FACTOR};
