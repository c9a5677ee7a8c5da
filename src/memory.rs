//! What the process uses of the machine's memory.

/// The process's peak resident memory (VmHWM), in bytes, where /proc says it.
pub fn peak_rss_bytes() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// The memory the machine has free for a new allocation (MemAvailable), in bytes, where /proc
/// says it.
pub fn available_bytes() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// The least a particle costs in a run: its state, the tree's share and the output's copies
/// (measured 530–2400 bytes at peak: BENCHMARKS.md, `bench solver`).
pub const BYTES_PER_PARTICLE: f64 = 500.0;

/// Refuses a set-up of about `particles` particles (set by `options`) that cannot be held: more
/// than the tree's 32-bit indices count, or more than `available` bytes at
/// [`BYTES_PER_PARTICLE`] each.
pub fn check_particles(
    particles: f64,
    options: &str,
    available: Option<f64>,
) -> Result<(), String> {
    let need = particles * BYTES_PER_PARTICLE;
    if !particles.is_finite() || particles > u32::MAX as f64 {
        return Err(format!(
            "{options} give about {particles:.3e} particles: more than a run can index \
             ({} at most)",
            u32::MAX
        ));
    }
    match available {
        Some(free) if need > free => Err(format!(
            "{options} give about {particles:.3e} particles, which need at least {:.1} GB \
             ({BYTES_PER_PARTICLE} bytes each), and this machine has {:.1} GB available",
            need / 1e9,
            free / 1e9
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_up_is_refused_beyond_the_indices_or_the_free_memory() {
        assert!(check_particles(1e6, "setup.n = 100", Some(1e10)).is_ok());
        assert!(check_particles(1e6, "setup.n = 100", None).is_ok());
        // 2e7 particles at 500 bytes is 10 GB: more than 5 GB free.
        let e = check_particles(2e7, "setup.n = 272", Some(5e9)).unwrap_err();
        assert!(
            e.starts_with("setup.n = 272 give about 2.000e7 particles"),
            "{e}"
        );
        assert!(
            e.contains("10.0 GB") && e.contains("5.0 GB available"),
            "{e}"
        );
        // Past what the tree's u32 indices count, whatever the memory.
        let e = check_particles(5e9, "setup.nx = 1710", None).unwrap_err();
        assert!(e.contains("more than a run can index"), "{e}");
        assert!(check_particles(f64::INFINITY, "x", None).is_err());
        assert!(check_particles(f64::NAN, "x", None).is_err());
    }
}
