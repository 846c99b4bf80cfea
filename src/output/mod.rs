//! Output: what the engine writes (JSON form factors), always atomically.

mod atomic;
pub mod json;

pub use atomic::write_atomically;
