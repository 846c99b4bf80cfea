//! The size of the form factor pass, estimated from the pair count before it runs, and the
//! limits (the patch count and the matrix's memory) that refuse a pass too large to finish.
//!
//! Every method computes all `n(n − 1)` ordered pairs, so time and memory grow as `n²`:
//! - memory: at most `BYTES_PER_PAIR` per pair (a row's entries, then the same entries in
//!   the compressed matrix while the rows are still held), an upper bound reached when no
//!   pair is culled;
//! - time: `CPU_SECONDS_PER_PAIR` per pair, shared by the worker threads (the measured cost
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

/// Parses a byte count such as `8G`, `512M`, `2.5GiB` or `1000000` (a whole number is taken
/// exactly, up to `u64::MAX`).
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let scale: u64 = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 1,
        "K" | "KB" | "KIB" => 1 << 10,
        "M" | "MB" | "MIB" => 1 << 20,
        "G" | "GB" | "GIB" => 1 << 30,
        "T" | "TB" | "TIB" => 1 << 40,
        _ => return Err(format!("expected a size such as 8G or 512M, got '{s}'")),
    };
    let too_large = || {
        format!(
            "'{s}' is more than the largest size this machine can count ({} bytes)",
            u64::MAX
        )
    };
    let bytes = if let Ok(whole) = num.parse::<u64>() {
        whole.checked_mul(scale).ok_or_else(too_large)?
    } else {
        match num.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => {
                let b = v * scale as f64;
                // u64::MAX as f64 rounds up to 2^64, which does not fit.
                if b >= u64::MAX as f64 {
                    return Err(too_large());
                }
                b as u64
            }
            _ => 0,
        }
    };
    if bytes == 0 {
        return Err(format!(
            "expected a positive size such as 8G or 512M, got '{s}'"
        ));
    }
    Ok(bytes)
}

/// What [`patch_size_that_fits`] found.
enum Fit {
    /// This patch size (3 significant digits) makes this many patches, few enough.
    Size(f32, u64),
    /// Even unsplit, the scene has this many faces: too many.
    Faces(u64),
    /// The scene could not be read again.
    Unknown,
}

/// The smallest patch size above `from`, rounded up to 3 significant digits, that splits the
/// faces of `scene` into at most `fit` patches: counted with the splitting rule itself
/// (whole pieces per edge), not guessed from the 1/size² trend. Only on the refusal path.
fn patch_size_that_fits(scene: &Path, from: f32, fit: u64) -> Fit {
    let Ok(whole) = crate::scene::load(scene, &crate::scene::LoadOptions::default()) else {
        return Fit::Unknown;
    };
    let count = |size: f32| {
        whole
            .patches
            .iter()
            .map(|p| crate::scene::patch_count(&p.vertices, size).unwrap_or(u64::MAX))
            .fold(0u64, u64::saturating_add)
    };
    let faces = whole.patches.len() as u64;
    if faces > fit {
        return Fit::Faces(faces);
    }
    let (lo, hi) = whole.bounds();
    // No edge is longer than the bounding box's diagonal: at that size no face is split.
    let largest = f64::from((hi - lo).length()) * 1.01;
    let (mut lo, mut hi) = (
        f64::from(from.max(f32::MIN_POSITIVE)),
        largest.max(f64::from(from)),
    );
    if count(hi as f32) > fit {
        return Fit::Unknown;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if count(mid as f32) <= fit {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    // Rounding up only makes pieces fewer.
    let size = round_up(hi);
    match count(size) {
        c if c <= fit => Fit::Size(size, c),
        _ => Fit::Size(hi as f32, count(hi as f32)),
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
    /// What would fit.
    pub way_out: WayOut,
}

/// What a refused pass could do instead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WayOut {
    /// Not even two patches fit the memory limit, which must be at least this many bytes.
    RaiseMemory(u64),
    /// Fewer than two patches are allowed.
    RaisePatches,
    /// This patch size (3 significant digits) makes this many patches, at most `fit` fit.
    Size { size: f32, patches: u64, fit: f64 },
    /// Even unsplit the scene has this many faces, more than the `fit` that fit.
    Faces { faces: u64, fit: f64 },
    /// At most `fit` patches fit; the scene could not be read again to find a size.
    Unknown { fit: f64 },
    /// No patch size was given: faces split less, or a coarser mesh.
    NoSize,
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
        let size = names.patch_size;
        if self.over == Limit::Patches(0) {
            return format!(
                "{} must be at least 1 (0 refuses every scene)",
                names.max_patches
            );
        }
        let way_out = match self.way_out {
            WayOut::RaiseMemory(b) => format!(
                "no pass over 2 or more patches fits (it needs at least {}): raise {}",
                human_bytes(b),
                names.max_memory
            ),
            WayOut::RaisePatches => format!(
                "no pass over 2 or more patches fits: raise {}",
                names.max_patches
            ),
            WayOut::Size { size: l, patches, fit } => format!(
                "use a larger {size} ({l} or more: {patches} patches, at most {fit:.0} fit), or raise the limit"
            ),
            WayOut::Faces { faces, fit } => format!(
                "no {size} fits: the scene's {faces} faces unsplit are more than the {fit:.0} patches that fit; use a coarser mesh, or raise the limit"
            ),
            WayOut::Unknown { fit } => {
                format!("use a larger {size} (at most {fit:.0} patches fit), or raise the limit")
            }
            WayOut::NoSize => format!(
                "use a larger {size} (faces split less) or a coarser mesh, or raise the limit"
            ),
        };
        let limit = match self.over {
            Limit::Patches(n) => format!("more than {} {n}", names.max_patches),
            Limit::Memory(b) => format!("more than {} {}", names.max_memory, human_bytes(b)),
        };
        format!(
            "{}: {} patches make {:.3e} pairs: the form factor matrix may take up to {} and the pass about {}, {limit}; {way_out}",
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
    if limits.max_patches == 0 {
        return Err(PassTooLarge {
            scene: scene.to_path_buf(),
            patches,
            pairs: 0.0,
            bytes: 0.0,
            seconds: 0.0,
            over: Limit::Patches(0),
            way_out: WayOut::RaisePatches,
        });
    }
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
    // The most patches fitting both limits: m (m − 1) pairs within the memory.
    let pairs_max = max_memory as f64 / BYTES_PER_PAIR;
    let by_memory = ((1.0 + (1.0 + 4.0 * pairs_max).sqrt()) / 2.0).floor();
    let fit = (limits.max_patches as f64).min(by_memory);
    let way_out = match patch_size {
        _ if by_memory < 2.0 => WayOut::RaiseMemory((2.0 * BYTES_PER_PAIR) as u64),
        _ if fit < 2.0 => WayOut::RaisePatches,
        Some(l) => match patch_size_that_fits(scene, l, fit as u64) {
            Fit::Size(size, count) => WayOut::Size {
                size,
                patches: count,
                fit,
            },
            Fit::Faces(faces) => WayOut::Faces { faces, fit },
            Fit::Unknown => WayOut::Unknown { fit },
        },
        None => WayOut::NoSize,
    };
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
        way_out,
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
        assert_eq!(parse_bytes("18446744073709551615"), Ok(u64::MAX));
        assert!(parse_bytes("18446744073709551616").is_err());
        assert!(parse_bytes("17179869184G").is_err());
    }
}
