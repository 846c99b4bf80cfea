//! The size of the form factor pass, estimated from the pair count before it runs, and the
//! limits (the patch count and the matrix's memory) that refuse a pass too large to finish.
//!
//! Every method computes all `n(n − 1)` ordered pairs, so time and memory grow as `n²`:
//! - memory: at most [`BYTES_PER_PAIR`] per pair (a row's entries, then the same entries in
//!   the compressed matrix while the rows are still held), an upper bound reached when no
//!   pair is culled;
//! - time: [`CPU_SECONDS_PER_PAIR`] per pair, shared by the worker threads (the measured cost
//!   of `auto` on a 22k-patch scene: 600 s for 4.8·10⁸ pairs on 2 cores), a rough figure
//!   that only says whether a pass takes seconds or days.

use std::path::{Path, PathBuf};

use crate::machine::human_bytes;

/// Bytes of matrix per ordered pair at most: 12 for the row's entry, 12 in the CSR arrays.
const BYTES_PER_PAIR: f64 = 24.0;

/// CPU seconds per pair of the `auto` pass, measured (see the module docs).
const CPU_SECONDS_PER_PAIR: f64 = 2.5e-6;

/// The memory limit of a bake when none is given, for either method: half the physical
/// memory (the other half left to the system and the rest of the process), or 8 GiB where
/// it cannot be read.
pub fn default_max_memory() -> u64 {
    crate::machine::physical_memory_bytes().map_or(8 << 30, |b| b / 2)
}

/// Parses a byte count such as `8G`, `512M`, `2.5GiB` or `1000000`.
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let scale: f64 = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 1.0,
        "K" | "KB" | "KIB" => 1024.0,
        "M" | "MB" | "MIB" => 1024f64.powi(2),
        "G" | "GB" | "GIB" => 1024f64.powi(3),
        "T" | "TB" | "TIB" => 1024f64.powi(4),
        _ => return Err(format!("expected a size such as 8G or 512M, got '{s}'")),
    };
    match num.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v * scale < u64::MAX as f64 => Ok((v * scale) as u64),
        _ => Err(format!(
            "expected a positive size such as 8G or 512M, got '{s}'"
        )),
    }
}

/// `x` rounded up to 3 significant digits, printed as briefly as it reads (`0.138`).
fn round_up(x: f64) -> f32 {
    let unit = 10f64.powi(libm::log10(x).floor() as i32 - 2);
    ((x / unit).ceil() * unit) as f32
}

/// A duration for people: `3.2 h`.
fn human_seconds(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s if s < 2.0 * 86400.0 => format!("{:.1} h", s / 3600.0),
        s => format!("{:.0} days", s / 86400.0),
    }
}

/// The limits a full form factor pass must fit under.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassLimits {
    /// `--max-patches`.
    pub max_patches: u64,
    /// `--max-memory` (default: [`default_max_memory`]).
    pub max_memory: Option<u64>,
}

impl Default for PassLimits {
    fn default() -> Self {
        PassLimits {
            max_patches: 100_000,
            max_memory: None,
        }
    }
}

/// A pass refused before it ran: the estimate, the limit and the way out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.describe(&LimitNames::SETTINGS))]
pub struct PassTooLarge {
    pub scene: PathBuf,
    pub patches: usize,
    /// Ordered pairs, `n (n − 1)`.
    pub pairs: f64,
    /// The matrix's bytes at most.
    pub bytes: f64,
    /// The pass's seconds, roughly.
    pub seconds: f64,
    /// The limit passed.
    pub over: Limit,
    /// The patch size that fits both limits (with the patch count it would give), when the
    /// size used is known.
    pub fit: Option<(f32, f64)>,
}

/// Which limit a pass would pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// More patches than [`PassLimits::max_patches`].
    Patches(u64),
    /// A matrix larger than this many bytes.
    Memory(u64),
}

/// What a refusal calls the limits and the patch size: the settings' names in the library,
/// the flags on the command line.
pub struct LimitNames<'a> {
    pub max_patches: &'a str,
    pub max_memory: &'a str,
    pub patch_size: &'a str,
}

impl LimitNames<'static> {
    /// The settings' own names.
    pub const SETTINGS: LimitNames<'static> = LimitNames {
        max_patches: "the patch limit",
        max_memory: "the memory limit",
        patch_size: "patch size",
    };
}

impl PassTooLarge {
    /// The estimate, the limit and the way out, with the limits called by `names`.
    pub fn describe(&self, names: &LimitNames) -> String {
        let way_out = match self.fit {
            Some((size, patches)) => format!(
                "use a larger {} ({size} or more, for at most {patches:.0} patches)",
                names.patch_size
            ),
            None => format!(
                "use a larger {} (faces split less) or a coarser mesh",
                names.patch_size
            ),
        };
        let limit = match self.over {
            Limit::Patches(n) => format!("more than {} {n}", names.max_patches),
            Limit::Memory(b) => format!("more than {} {}", names.max_memory, human_bytes(b)),
        };
        format!(
            "{}: {} patches make {:.3e} pairs: the form factor matrix may take up to {} and the pass about {}, {limit}; {way_out}, or raise the limit",
            self.scene.display(),
            self.patches,
            self.pairs,
            human_bytes(self.bytes as u64),
            human_seconds(self.seconds)
        )
    }
}

/// Refuses a pass over `patches` patches of `scene` above [`PassLimits::max_patches`] or whose
/// matrix may exceed [`PassLimits::max_memory`], with the estimate and the way out;
/// `patch_size` (the size used, if any) lets the refusal suggest one that fits.
///
/// # Errors
/// [`PassTooLarge`] over either limit.
pub fn check_pass(
    limits: &PassLimits,
    scene: &Path,
    patches: usize,
    patch_size: Option<f32>,
) -> Result<(), PassTooLarge> {
    let n = patches as f64;
    let pairs = n * (n - 1.0).max(0.0);
    let bytes = pairs * BYTES_PER_PAIR;
    let seconds = pairs * CPU_SECONDS_PER_PAIR / rayon::current_num_threads() as f64;
    let max_memory = limits.max_memory.unwrap_or_else(default_max_memory);
    let over_count = patches as u64 > limits.max_patches;
    let over_memory = bytes > max_memory as f64;
    if !(over_count || over_memory) {
        return Ok(());
    }
    // Patches fitting both limits; the patch count goes as 1/size².
    let fit = (limits.max_patches as f64).min((max_memory as f64 / BYTES_PER_PAIR).sqrt());
    Err(PassTooLarge {
        scene: scene.to_path_buf(),
        patches,
        pairs,
        bytes,
        seconds,
        over: if over_count {
            Limit::Patches(limits.max_patches)
        } else {
            Limit::Memory(max_memory)
        },
        fit: patch_size.map(|l| (round_up(f64::from(l) * (n / fit).sqrt() * 1.05), fit)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One memory limit by default for either method: half the physical memory (what the
    /// README says).
    #[test]
    fn the_default_memory_limit_is_half_the_physical_memory() {
        match crate::machine::physical_memory_bytes() {
            Some(total) => assert_eq!(default_max_memory(), total / 2),
            None => assert_eq!(default_max_memory(), 8 << 30),
        }
    }

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_bytes("8G"), Ok(8 << 30));
        assert_eq!(parse_bytes("512MiB"), Ok(512 << 20));
        assert_eq!(parse_bytes("1000"), Ok(1000));
        assert!(parse_bytes("-1G").is_err());
        assert!(parse_bytes("lots").is_err());
        assert!(parse_bytes("0").is_err());
    }
}
