//! Tools built on the pipeline, apart from it: [`compare`] (hemicube against Monte Carlo, heat
//! maps and error causes), [`report`] (the accuracy sweep and its plots), [`stress`] (stiff
//! and extreme scenes) and [`generate`] (scenes of any size).
//!
//! May use: everything in the pipeline; nothing in the pipeline uses them.

pub mod compare;
pub mod generate;
pub mod report;
pub mod stress;
pub mod verify;
