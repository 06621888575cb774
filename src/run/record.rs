//! What a run carries across a restart: the validation's observations (in the checkpoint's
//! run record) and the rows of `series.h5` before the checkpoint.

use super::{RunError, ValidationSample, SERIES_FLUSH_ROWS};
use crate::io::series::SeriesWriter;
use crate::particles::{Kind, Particles};
use crate::validation::hydrostatic::Hydrostatic;
use crate::validation::open_channel::{self, OpenMonitor};
use std::path::{Path, PathBuf};

/// Mass of each phase's fluid particles [kg], summed in f64.
pub(super) fn phase_masses<const D: usize>(p: &Particles<D>, phases: usize) -> Vec<f64> {
    let mut m = vec![0.0; phases];
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid as u8 {
            m[p.phase[i] as usize] += p.mass_kg[i] as f64;
        }
    }
    m
}

/// What the run loop has observed up to a checkpoint, carried in it
/// ([`Checkpoint::run_record`](crate::io::checkpoint::Checkpoint::run_record)) so that a
/// restarted run's validation and `series.h5` cover the whole run.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct RunRecord {
    /// The validation samples taken at the output times: name, time [s] and the bits of the
    /// error (it may be infinite, which JSON cannot hold).
    pub(super) samples: Vec<(String, f64, u64)>,
    /// The Poiseuille profiles at the output times, for the chart.
    pub(super) profiles: Vec<(f64, Vec<(f64, f64)>)>,
    /// Each phase's mean u_x relative to the walls at the output times [m/s] (the steady
    /// window's drift).
    #[serde(default)]
    pub(super) mean_velocities: Vec<(f64, Vec<f64>)>,
    /// The hydrostatic reference level p_top at t = 0 [Pa].
    pub(super) hydrostatic_p_top_start_pa: Option<f64>,
    /// Each phase's fluid mass at step 0 [kg].
    pub(super) masses_start_kg: Option<Vec<f64>>,
    /// The open-boundary monitor's sums.
    pub(super) open_monitor: Option<open_channel::OpenMonitorState>,
    /// Rows of the series' open-boundary table (the first one).
    pub(super) series_rows: Option<usize>,
    /// Rows of the series' coupling tables (after the first one) at the start of the window
    /// the checkpoint is in: where a restart goes on (coupled runs).
    pub(super) coupling_rows: Option<Vec<usize>>,
}

/// What the run loop observes for the validation (carried in checkpoints as a [`RunRecord`]).
#[derive(Debug, Default)]
pub(super) struct Observed {
    /// Errors against the references at the output times.
    pub(super) samples: Vec<ValidationSample>,
    /// The Poiseuille profiles at the output times, for the chart.
    pub(super) profiles: Vec<(f64, Vec<(f64, f64)>)>,
    /// Each phase's mean u_x relative to the walls at the output times [m/s].
    pub(super) mean_velocities: Vec<(f64, Vec<f64>)>,
    /// Each phase's fluid mass at step 0 [kg].
    pub(super) masses_start_kg: Vec<f64>,
    /// The hydrostatic reference level p_top at t = 0 [Pa].
    pub(super) hydrostatic_p_top_start_pa: Option<f64>,
}

impl Observed {
    /// The observations carried by a checkpoint's record (empty for a run from step 0), with
    /// the quantities of `particles` (the state the run starts from) where the record lacks
    /// them.
    pub(super) fn new<const D: usize>(
        mut record: RunRecord,
        particles: &Particles<D>,
        phases: usize,
        hydrostatic: Option<&Hydrostatic>,
        dx_m: f64,
    ) -> Self {
        Observed {
            samples: std::mem::take(&mut record.samples)
                .into_iter()
                .map(|(name, time_s, bits)| ValidationSample {
                    name,
                    time_s,
                    relative_l2: f64::from_bits(bits),
                })
                .collect(),
            profiles: record.profiles,
            mean_velocities: record.mean_velocities,
            masses_start_kg: record
                .masses_start_kg
                .unwrap_or_else(|| phase_masses(particles, phases)),
            hydrostatic_p_top_start_pa: record
                .hydrostatic_p_top_start_pa
                .or_else(|| hydrostatic.map(|h| h.errors(particles, dx_m, None).p_top_pa)),
        }
    }
}

impl RunRecord {
    /// `series_rows`: the rows of each table of the series to keep on a restart (the first
    /// table's alone for an uncoupled run).
    pub(super) fn to_checkpoint(
        observed: &Observed,
        open_monitor: Option<&OpenMonitor>,
        series_rows: Option<&[usize]>,
    ) -> Option<serde_json::Value> {
        serde_json::to_value(RunRecord {
            samples: observed
                .samples
                .iter()
                .map(|v| (v.name.clone(), v.time_s, v.relative_l2.to_bits()))
                .collect(),
            profiles: observed.profiles.clone(),
            mean_velocities: observed.mean_velocities.clone(),
            hydrostatic_p_top_start_pa: observed.hydrostatic_p_top_start_pa,
            masses_start_kg: Some(observed.masses_start_kg.clone()),
            open_monitor: open_monitor.map(OpenMonitor::state),
            series_rows: series_rows.and_then(|r| r.first().copied()),
            coupling_rows: series_rows.filter(|r| r.len() > 1).map(|r| r[1..].to_vec()),
        })
        .ok()
    }

    /// The rows of each series table a restart keeps (see [`to_checkpoint`](Self::to_checkpoint)).
    pub(super) fn kept_series_rows(&self) -> Option<Vec<usize>> {
        let first = self.series_rows?;
        let mut rows = vec![first];
        rows.extend(self.coupling_rows.iter().flatten());
        Some(rows)
    }

    /// The record a checkpoint carries, if it has a readable one. JSON has no NaN or infinity:
    /// a record holding one does not read back, and the restarted run then judges only its own
    /// part (said on stderr).
    pub(super) fn from_checkpoint(c: &crate::io::checkpoint::Checkpoint) -> Option<Self> {
        let value = c.run_record.as_ref()?;
        match serde_json::from_value(value.clone()) {
            Ok(r) => Some(r),
            Err(e) => {
                log::warn!(
                    "{}: the validation record does not read back ({e}); \
                     summary.json and series.h5 cover the restarted part only",
                    c.path.display()
                );
                None
            }
        }
    }
}

/// A series file holding at least `rows` rows of a run restarted into `dir` from a checkpoint
/// of the run in `origin`: the one set aside at this restart, then any set aside before (a run
/// killed during a restart), then `origin`'s own. Rows are compared by count only: every file
/// here comes from the same deterministic run.
pub(super) fn series_source(dir: &Path, origin: Option<&Path>, rows: usize) -> Option<PathBuf> {
    let mut candidates = Vec::new();
    for d in std::iter::once(dir).chain(origin.filter(|&o| o != dir)) {
        let mut kept: Vec<PathBuf> = std::fs::read_dir(d)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("series_until_step_") && n.ends_with(".h5"))
            })
            .collect();
        // Newest first, by step number.
        kept.sort_by_key(|p| {
            std::cmp::Reverse(p.file_stem().and_then(|n| n.to_str()).and_then(|n| {
                n.trim_start_matches("series_until_step_")
                    .parse::<u64>()
                    .ok()
            }))
        });
        candidates.extend(kept);
        candidates.push(d.join("series.h5"));
    }
    candidates.into_iter().find(|path| {
        crate::io::series::SeriesReader::open(path)
            .ok()
            .and_then(|r| r.column(OPEN_SERIES_PROBE).ok().flatten())
            .is_some_and(|c| c.len() >= rows)
    })
}

/// A column every open-boundary series has (one value per step).
const OPEN_SERIES_PROBE: &str = "open_boundary/dt_s";

/// Copies the first `rows[t]` rows of each table t of the series `from` into `to` (a restart:
/// the rows after the checkpoint are computed again).
pub(super) fn copy_series_rows(
    from: &Path,
    to: &mut SeriesWriter,
    rows: &[usize],
) -> Result<(), RunError> {
    let old = crate::io::series::SeriesReader::open(from)?;
    for (table, &rows) in rows.iter().enumerate() {
        let mut columns = Vec::new();
        for c in to.table_columns(table) {
            let values = old.column(&c.path)?.unwrap_or_default();
            if values.len() < rows {
                return Err(RunError::Io {
                    path: from.to_path_buf(),
                    source: std::io::Error::other(format!(
                        "{} holds {} rows, the checkpoint counts {rows}",
                        c.path,
                        values.len()
                    )),
                });
            }
            columns.push(values);
        }
        let mut row = vec![0.0; columns.len()];
        for r in 0..rows {
            for (value, column) in row.iter_mut().zip(&columns) {
                *value = column[r];
            }
            to.push_to(table, &row)?;
            if (r + 1).is_multiple_of(SERIES_FLUSH_ROWS) {
                to.flush()?;
            }
        }
    }
    to.flush()?;
    Ok(())
}
