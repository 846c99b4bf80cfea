//! What the machine a run is on has: its physical memory, this process's peak resident memory,
//! and byte counts written for people. The one reader of `/proc` in the library; elsewhere
//! (other systems) each reader says it does not know.

/// A `/proc` file's `Key:   123 kB` line as bytes.
fn proc_kib(file: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(file).ok()?;
    let value = text.lines().find_map(|l| l.strip_prefix(key))?;
    let kib: u64 = value
        .trim_start_matches(':')
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    kib.checked_mul(1024)
}

/// The machine's physical memory (Linux: `MemTotal`), `None` where it cannot be read.
pub fn physical_memory_bytes() -> Option<u64> {
    proc_kib("/proc/meminfo", "MemTotal")
}

/// This process's peak resident memory so far (Linux: `VmHWM`), `None` where it cannot be
/// read.
pub fn peak_memory_bytes() -> Option<u64> {
    proc_kib("/proc/self/status", "VmHWM")
}

/// A byte count for people: whole KiB below a MiB (`64 KiB`), one decimal above (`14.6 MiB`,
/// `11.6 GiB`), bytes below a KiB.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    if bytes < 1024 {
        return format!("{bytes} B");
    }
    let b = bytes as f64;
    let k = ((libm::log2(b) / 10.0).floor() as usize).clamp(1, UNITS.len());
    let scaled = b / 1024f64.powi(k as i32);
    match k {
        1 => format!("{scaled:.0} {}", UNITS[0]),
        _ => format!("{scaled:.1} {}", UNITS[k - 1]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_counts_read_as_people_write_them() {
        assert_eq!(human_bytes(100), "100 B");
        assert_eq!(human_bytes(64 << 10), "64 KiB");
        assert_eq!(human_bytes(100 << 20), "100.0 MiB");
        assert_eq!(human_bytes(15_309_000), "14.6 MiB");
        assert_eq!(human_bytes(3 << 29), "1.5 GiB");
        assert_eq!(human_bytes(u64::MAX), "16.0 EiB");
    }

    #[test]
    fn this_machine_has_memory_and_a_peak() {
        if cfg!(target_os = "linux") {
            let total = physical_memory_bytes().expect("MemTotal");
            let peak = peak_memory_bytes().expect("VmHWM");
            assert!(peak > 0 && peak < total, "peak {peak} of {total}");
        }
    }
}
