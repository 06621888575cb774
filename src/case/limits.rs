//! `[limits]`: refuse a run too large for this machine, or for any machine, before anything
//! per particle is allocated.
//!
//! The resolver estimates, from the case alone,
//! * the particles: lattice sites of the domain box grown by the wall layers (an upper bound);
//! * the memory: particles × [`crate::memory::bytes_per_particle`];
//! * the time steps: end time over the time step at the start of the run;
//! * the snapshots: end time over the output interval.
//!
//! Each estimate is compared with its limit, and a refusal names the estimate, the limit and the
//! key that raises it (`--set limits.max_memory_gib=64` for one run, or a `[limits]` table in the
//! case). The defaults let every case in `cases/` through and stop what is almost surely a typo
//! (a spacing or an end time off by orders of magnitude) or cannot fit: the memory limit is the
//! physical memory of the machine that resolves the case (smaller under a cgroup memory limit),
//! so a case checked on a small machine for a large one needs the key. The particle count has a
//! hard ceiling no key raises: neighbour lists index particles with 32-bit integers.

use super::schema::LimitsSpec;
use super::CaseError;
use std::path::Path;

/// Default largest number of particles.
pub const DEFAULT_MAX_PARTICLES: f64 = 1e9;
/// Largest number of particles any case may have: neighbour lists hold `u32` indices.
pub const HARD_MAX_PARTICLES: f64 = u32::MAX as f64;
/// Default largest number of time steps.
pub const DEFAULT_MAX_STEPS: f64 = 1e9;
/// Largest `max_steps`: step counts are exact integers in an `f64` up to 2^53.
pub const HARD_MAX_STEPS: f64 = 9_007_199_254_740_992.0;
/// Default largest number of snapshots.
pub const DEFAULT_MAX_SNAPSHOTS: f64 = 1e6;
/// Memory limit where the machine's memory cannot be read [GiB].
pub const FALLBACK_MAX_MEMORY_GIB: f64 = 20.0;

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// Where the memory limit comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MemoryLimitSource {
    /// `limits.max_memory_gib` in the case (or `--set`).
    Case,
    /// The physical memory of this machine (or its cgroup limit).
    Machine,
    /// [`FALLBACK_MAX_MEMORY_GIB`]: this machine's memory is unknown.
    Fallback,
}

/// The limits a case is resolved against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Most particles.
    pub max_particles: f64,
    /// Most memory [bytes].
    pub max_memory_bytes: f64,
    /// Where `max_memory_bytes` comes from.
    pub memory_source: MemoryLimitSource,
    /// Most time steps.
    pub max_steps: f64,
    /// Most snapshots.
    pub max_snapshots: f64,
}

impl Limits {
    /// One line for the `check` report.
    pub fn describe(&self) -> String {
        let memory = match self.memory_source {
            MemoryLimitSource::Case => "limits.max_memory_gib",
            MemoryLimitSource::Machine => "this machine's memory",
            MemoryLimitSource::Fallback => "default: this machine's memory is unknown",
        };
        format!(
            "{:.3e} particles, {:.1} GiB ({memory}), {:.3e} steps, {:.3e} snapshots",
            self.max_particles,
            self.max_memory_bytes / GIB,
            self.max_steps,
            self.max_snapshots
        )
    }
}

/// Physical memory of this machine [bytes]: `MemTotal` of `/proc/meminfo`, or a smaller cgroup
/// limit (v2 `memory.max`, v1 `memory.limit_in_bytes`). `None` where none can be read.
pub fn machine_memory_bytes() -> Option<f64> {
    let total = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib * 1024.0)
        })?;
    let cgroup = [
        "/sys/fs/cgroup/memory.max",
        "/sys/fs/cgroup/memory/memory.limit_in_bytes",
    ]
    .iter()
    .filter_map(|p| std::fs::read_to_string(p).ok())
    // "max" (no limit) does not parse; v1 reports "no limit" as a huge number.
    .filter_map(|s| s.trim().parse::<f64>().ok())
    .filter(|&b| b > 0.0)
    .fold(f64::INFINITY, f64::min);
    Some(total.min(cgroup))
}

fn invalid(file: &Path, key: &str, message: String) -> CaseError {
    CaseError::Invalid {
        file: file.to_path_buf(),
        key: key.into(),
        message,
    }
}

/// Reads and checks `[limits]`, filling in the defaults.
pub fn resolve(f: &Path, spec: &LimitsSpec) -> Result<Limits, CaseError> {
    let read = |key: &str, v: Option<f64>, default: f64, hard: f64| match v {
        None => Ok(default),
        Some(v) if v.is_finite() && v >= 1.0 && v <= hard => Ok(v),
        Some(v) => Err(invalid(
            f,
            key,
            format!("must lie in [1, {hard:.6e}], got {v}"),
        )),
    };
    let max_particles = read(
        "limits.max_particles",
        spec.max_particles,
        DEFAULT_MAX_PARTICLES.min(HARD_MAX_PARTICLES),
        HARD_MAX_PARTICLES,
    )
    .map_err(|e| match e {
        CaseError::Invalid { file, key, message } => CaseError::Invalid {
            file,
            key,
            message: format!(
                "{message}: neighbour lists index particles with 32-bit integers, so no run holds more than {HARD_MAX_PARTICLES} particles"
            ),
        },
        other => other,
    })?;
    let max_steps = read(
        "limits.max_steps",
        spec.max_steps,
        DEFAULT_MAX_STEPS,
        HARD_MAX_STEPS,
    )?;
    let max_snapshots = read(
        "limits.max_snapshots",
        spec.max_snapshots,
        DEFAULT_MAX_SNAPSHOTS,
        HARD_MAX_STEPS,
    )?;
    let (max_memory_bytes, memory_source) = match spec.max_memory_gib {
        Some(gib) if gib.is_finite() && gib > 0.0 && gib * GIB < f64::MAX => {
            (gib * GIB, MemoryLimitSource::Case)
        }
        Some(gib) => {
            return Err(invalid(
                f,
                "limits.max_memory_gib",
                format!("must be a positive finite number of GiB, got {gib}"),
            ))
        }
        None => match machine_memory_bytes() {
            Some(b) => (b, MemoryLimitSource::Machine),
            None => (FALLBACK_MAX_MEMORY_GIB * GIB, MemoryLimitSource::Fallback),
        },
    };
    Ok(Limits {
        max_particles,
        max_memory_bytes,
        memory_source,
        max_steps,
        max_snapshots,
    })
}

/// A limit value to suggest: the estimate rounded up to two significant digits.
fn suggest(estimate: f64) -> String {
    if !(estimate.is_finite() && estimate > 0.0) {
        return format!("{estimate}");
    }
    let scale = 10f64.powi(estimate.log10().floor() as i32 - 1);
    let v = (estimate / scale - 1e-9).ceil() * scale;
    if v < 1e6 {
        format!("{v}")
    } else {
        format!("{v:.1e}")
    }
}

/// Checks the particle and memory estimates; `particles` are the lattice sites, `memory` the
/// bytes they need.
pub fn check_size(f: &Path, l: &Limits, particles: f64, memory: f64) -> Result<(), CaseError> {
    const FIX: &str = "use a coarser particles.spacing_m or a smaller domain";
    if particles.is_nan() || particles > HARD_MAX_PARTICLES {
        return Err(invalid(
            f,
            "particles.spacing_m",
            format!(
                "about {particles:.3e} particles ({:.1} GiB): neighbour lists index particles with 32-bit integers, so no run holds more than {HARD_MAX_PARTICLES} particles; {FIX}",
                memory / GIB
            ),
        ));
    }
    if particles > l.max_particles {
        return Err(invalid(
            f,
            "particles.spacing_m",
            format!(
                "about {particles:.3e} particles ({:.1} GiB) exceed limits.max_particles = {:.3e}; {FIX}, or raise the limit if the run is meant to be this large (--set limits.max_particles={})",
                memory / GIB,
                l.max_particles,
                suggest(particles)
            ),
        ));
    }
    if memory > l.max_memory_bytes {
        let limit = match l.memory_source {
            MemoryLimitSource::Case => "limits.max_memory_gib".to_string(),
            MemoryLimitSource::Machine => {
                "this machine's memory (limits.max_memory_gib by default)".to_string()
            }
            MemoryLimitSource::Fallback => format!(
                "the default limits.max_memory_gib ({FALLBACK_MAX_MEMORY_GIB} GiB: this machine's memory is unknown)"
            ),
        };
        return Err(invalid(
            f,
            "particles.spacing_m",
            format!(
                "about {particles:.3e} particles would need about {:.1} GiB, more than the {:.1} GiB of {limit}; {FIX}, or, for a machine with more memory, raise the limit (--set limits.max_memory_gib={})",
                memory / GIB,
                l.max_memory_bytes / GIB,
                suggest(memory / GIB)
            ),
        ));
    }
    Ok(())
}

/// Checks the step and snapshot estimates.
pub fn check_time(
    f: &Path,
    l: &Limits,
    steps: f64,
    dt_s: f64,
    snapshots: f64,
) -> Result<(), CaseError> {
    if steps.is_nan() || steps > l.max_steps {
        return Err(invalid(
            f,
            "time.end_s",
            format!(
                "the run would need about {steps:.3e} time steps (Δt = {dt_s:.3e} s at the start), more than limits.max_steps = {:.3e}; shorten time.end_s, or raise the limit if the run is meant to be this long (--set limits.max_steps={})",
                l.max_steps,
                suggest(steps)
            ),
        ));
    }
    if snapshots.is_nan() || snapshots > l.max_snapshots {
        return Err(invalid(
            f,
            "time.output_interval_s",
            format!(
                "the run would write about {snapshots:.3e} snapshots, more than limits.max_snapshots = {:.3e}; lengthen time.output_interval_s, or raise the limit (--set limits.max_snapshots={})",
                l.max_snapshots,
                suggest(snapshots)
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_round_up_to_two_digits() {
        assert_eq!(suggest(123.0), "130");
        assert_eq!(suggest(5.7e9), "5.7e9");
        assert_eq!(suggest(5.71e9), "5.8e9");
        assert_eq!(suggest(0.5), "0.5");
    }

    #[test]
    fn bad_limits_name_their_key() {
        let f = Path::new("c.toml");
        for (spec, key) in [
            (
                LimitsSpec {
                    max_particles: Some(1e10),
                    ..LimitsSpec::default()
                },
                "limits.max_particles",
            ),
            (
                LimitsSpec {
                    max_memory_gib: Some(f64::NAN),
                    ..LimitsSpec::default()
                },
                "limits.max_memory_gib",
            ),
            (
                LimitsSpec {
                    max_steps: Some(0.0),
                    ..LimitsSpec::default()
                },
                "limits.max_steps",
            ),
            (
                LimitsSpec {
                    max_snapshots: Some(-1.0),
                    ..LimitsSpec::default()
                },
                "limits.max_snapshots",
            ),
        ] {
            let e = resolve(f, &spec).map(|_| ()).unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        }
        let l = resolve(f, &LimitsSpec::default()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(l.max_particles, DEFAULT_MAX_PARTICLES);
        assert!(l.max_memory_bytes > 0.0);
    }
}
