//! What a run writes as it goes: snapshots with their XDMF index, `series.h5` (the
//! open-boundary table and, coupled, the message record), and the coupling's window ends; and
//! how a restart takes up the output of the run it continues.

use super::record::{copy_series_rows, series_source, RunRecord};
use super::{io_error, RunError, SERIES_FLUSH_ROWS};
use crate::case::ResolvedCase;
use crate::coupling::record::Recorder;
use crate::coupling::Coupler;
use crate::io::checkpoint::Checkpoint;
use crate::io::series::{SeriesColumn, SeriesWriter};
use crate::io::snapshot::{self, SnapshotMeta, SnapshotView};
use crate::io::xdmf::{self, XdmfEntry};
use crate::solver::Solver;
use crate::validation::open_channel::OpenMonitor;
use std::path::{Path, PathBuf};

/// The snapshots of a run and their XDMF index.
pub(super) struct Output<'a> {
    dir: &'a Path,
    case: &'a ResolvedCase,
    entries: Vec<XdmfEntry>,
}

impl<'a> Output<'a> {
    /// No snapshot yet.
    pub(super) fn new(dir: &'a Path, case: &'a ResolvedCase) -> Self {
        Self {
            dir,
            case,
            entries: Vec::new(),
        }
    }

    /// [`Self::snapshot`] unless the last snapshot is of this very state (a run stopped
    /// right after an output time): the index never lists one time twice.
    pub(super) fn final_snapshot<const D: usize>(
        &mut self,
        solver: &Solver<D>,
    ) -> Result<(), RunError> {
        if self
            .entries
            .last()
            .is_some_and(|e| e.time_s == solver.time_s)
        {
            return Ok(());
        }
        self.snapshot(solver)
    }

    /// Writes the solver's state as the next snapshot and rewrites the XDMF index.
    pub(super) fn snapshot<const D: usize>(&mut self, solver: &Solver<D>) -> Result<(), RunError> {
        if !self.case.file.output.snapshots {
            return Ok(());
        }
        let p = &solver.particles;
        let pos: Vec<&[f64]> = p.pos_m.iter().map(|c| c.as_slice()).collect();
        // Snapshots keep velocities in f32 (the output layout); checkpoints carry the f64 state.
        let vel32: Vec<Vec<f32>> = p
            .vel_m_s
            .iter()
            .map(|c| c.iter().map(|&v| v as f32).collect())
            .collect();
        let vel: Vec<&[f32]> = vel32.iter().map(Vec::as_slice).collect();
        let view = SnapshotView {
            time_s: solver.time_s,
            step: solver.step,
            dt_s: solver.dt_s,
            pos_m: &pos,
            vel_m_s: &vel,
            rho_kg_m3: &p.rho_kg_m3,
            p_pa: &p.p_pa,
            mass_kg: &p.mass_kg,
            phase: &p.phase,
            kind: &p.kind,
            id: &p.id,
        };
        let meta = SnapshotMeta {
            dimension: D as u32,
            dx_m: self.case.dx_m,
            h_m: self.case.h_m,
            solver_version: crate::SOLVER_VERSION,
            case_name: &self.case.file.name,
        };
        let index = self.entries.len();
        snapshot::write_snapshot(&self.dir.join("particles"), index, &meta, &view)?;
        self.entries.push(XdmfEntry {
            file: format!("particles/{}", snapshot::snapshot_file_name(index)),
            time_s: solver.time_s,
            n_particles: p.len(),
            dimension: D as u32,
        });
        let xmf = self.dir.join("particles.xmf");
        xdmf::write_xdmf(&xmf, &self.entries).map_err(io_error(&xmf))
    }
}

/// The XDMF entries of the snapshots already in `dir` up to `time_s` (a restart keeps them
/// and writes the later ones again), in index order.
fn snapshots_until(dir: &Path, time_s: f64) -> Vec<XdmfEntry> {
    let mut entries = Vec::new();
    for index in 0.. {
        let file = format!("particles/{}", snapshot::snapshot_file_name(index));
        match snapshot::read_snapshot_header(&dir.join(&file)) {
            Ok(h) if h.time_s <= time_s => entries.push(XdmfEntry {
                file,
                time_s: h.time_s,
                n_particles: h.n_particles as usize,
                dimension: h.dimension,
            }),
            _ => break,
        }
    }
    entries
}

/// What a restart takes up: the validation's record and the series rows to copy.
#[derive(Default)]
pub(super) struct Restored {
    /// The checkpoint's run record (empty when it has none).
    pub(super) record: RunRecord,
    /// A series file holding the rows up to the checkpoint, and the rows of each table.
    pub(super) series: Option<(PathBuf, Vec<usize>)>,
}

/// Restores the solver from checkpoint `c`, keeps the snapshots up to it, and sets the old
/// `series.h5` aside (its rows up to the checkpoint are copied into the new one).
pub(super) fn restore<const D: usize>(
    c: &Checkpoint,
    solver: &mut Solver<D>,
    output: &mut Output<'_>,
    dir: &Path,
) -> Result<Restored, RunError> {
    solver.restore(c)?;
    output.entries = snapshots_until(dir, solver.time_s);
    let carried = RunRecord::from_checkpoint(c);
    let series = dir.join("series.h5");
    let kept = dir.join(format!("series_until_step_{}.h5", solver.step));
    if series.exists() {
        std::fs::rename(&series, &kept).map_err(io_error(&kept))?;
    }
    let mut restored = Restored::default();
    if let Some(rows) = carried.as_ref().and_then(RunRecord::kept_series_rows) {
        // The checkpoint's own run directory (`RUN/checkpoints/FILE`) may be another one.
        let origin = crate::io::checkpoint::run_folder_of(&c.path);
        restored.series = series_source(dir, origin, rows[0]).map(|from| (from, rows));
        if restored.series.is_none() {
            log::warn!(
                "no series file holds the rows up to the checkpoint; series.h5 starts at \
                 the restart"
            );
        }
    }
    if let Some(r) = carried {
        restored.record = r;
    }
    Ok(restored)
}

/// `series.h5` of a run with open boundaries: the open-boundary table, then (coupled) the
/// message record's tables.
pub(super) struct Series {
    writer: SeriesWriter,
    recorder: Option<Recorder>,
    /// Rows of each table at the start of the current coupling window.
    window_start_rows: Option<Vec<usize>>,
}

impl Series {
    /// Creates the file (with the handshake as root attributes, coupled), copies the rows a
    /// restart keeps, and records the coupling's first messages.
    pub(super) fn create<const D: usize>(
        dir: &Path,
        case: &ResolvedCase,
        monitor: &OpenMonitor,
        phase_names: &[String],
        coupler: Option<&mut Coupler>,
        restored: Option<(PathBuf, Vec<usize>)>,
        solver: &Solver<D>,
    ) -> Result<Self, RunError> {
        let mut tables = vec![monitor
            .columns(phase_names)
            .into_iter()
            .map(|(name, unit)| SeriesColumn {
                path: format!("open_boundary/{name}"),
                unit,
            })
            .collect()];
        let mut attrs = Vec::new();
        let mut recorder = None;
        if case.coupling.is_some() {
            recorder = Some(Recorder::new(tables.len()));
            tables.extend(crate::coupling::record::tables());
        }
        if let Some(c) = &coupler {
            attrs = crate::coupling::record::handshake_attrs(&c.hello, c.welcome());
        }
        let mut writer = SeriesWriter::create_tables(
            &dir.join("series.h5"),
            &case.file.name,
            crate::SOLVER_VERSION,
            &attrs,
            tables,
        )?;
        if let Some((from, rows)) = &restored {
            copy_series_rows(from, &mut writer, rows)?;
            // Set aside in this directory and now copied: no longer needed.
            for set_aside in [
                from,
                &dir.join(format!("series_until_step_{}.h5", solver.step)),
            ] {
                if set_aside.parent() == Some(dir) {
                    let _ = std::fs::remove_file(set_aside);
                }
            }
        }
        let mut series = Self {
            writer,
            recorder,
            window_start_rows: restored.map(|(_, rows)| rows),
        };
        // The handshake and first messages of this run follow the kept rows.
        if let Some(c) = coupler {
            series.record(c)?;
        }
        Ok(series)
    }

    /// Appends a step's row of the open-boundary table (flushed every
    /// [`SERIES_FLUSH_ROWS`] rows).
    pub(super) fn push(&mut self, row: &[f64]) -> Result<(), RunError> {
        self.writer.push(row)?;
        if self.writer.rows().is_multiple_of(SERIES_FLUSH_ROWS) {
            self.writer.flush()?;
        }
        Ok(())
    }

    /// Writes the coupling messages exchanged since the last call (coupled runs).
    pub(super) fn record(&mut self, coupler: &mut Coupler) -> Result<(), RunError> {
        if let Some(r) = self.recorder.as_mut() {
            r.write(&mut self.writer, coupler.take_record())?;
        }
        Ok(())
    }

    /// A coupling window starts here: a restart from its checkpoint keeps the rows so far.
    pub(super) fn mark_window_start(&mut self) {
        if self.recorder.is_some() {
            let w = &self.writer;
            self.window_start_rows = Some((0..w.tables()).map(|t| w.rows_in(t)).collect());
        }
    }

    /// The rows of each table a checkpoint keeps for a restart: the open-boundary table's rows
    /// (uncoupled), or every table's at the start of the current window (coupled).
    pub(super) fn kept_rows(&self) -> Option<Vec<usize>> {
        match self.recorder {
            Some(_) => self.window_start_rows.clone(),
            None => Some(vec![self.writer.rows()]),
        }
    }

    /// Writes the buffered rows.
    pub(super) fn flush(&mut self) -> Result<(), RunError> {
        Ok(self.writer.flush()?)
    }
}

/// Opens the shared-memory channel of a coupled case, waits for the partner's handshake and
/// puts the first window's inflow on the open boundary.
pub(super) fn start_coupling<const D: usize>(
    config: &crate::coupling::CouplingConfig,
    solver: &mut Solver<D>,
    replay: Option<&crate::coupling::record::Record>,
    first_window: u64,
) -> Result<crate::coupling::Coupler, crate::coupling::CouplingError> {
    let link: Box<dyn crate::coupling::Link> = match replay {
        Some(record) => {
            log::info!(
                "coupling: replaying {} ({} inflow messages)",
                record.path.display(),
                record.inflow.len()
            );
            Box::new(crate::coupling::record::ReplayLink::new(record.clone()))
        }
        None => {
            log::info!(
                "coupling: waiting up to {} s for a partner on pipesph/{}/v1/...",
                config.handshake_timeout_s,
                config.service
            );
            Box::new(crate::coupling::iox2::Iox2Link::create(
                &config.service,
                config.sync,
                config.outflow_coord,
                config.outlet_points,
                config.partner_provides_inflow(),
            )?)
        }
    };
    let mut coupler = crate::coupling::Coupler::start(config.clone(), link, first_window)?;
    log::info!("coupling: partner {:?} accepted", coupler.stats.partner);
    if let Some(open) = solver.open.as_mut() {
        open.outflow_cells_wanted =
            config.outflow_coord == pipesph_interfaces::coord_kind::YZ_OVER_D;
        open.update_outflow_profile(&solver.particles, solver.model.phases.len());
        coupler.initial_outflow(outflow(open))?;
    }
    let inflow = coupler.inflow_for_window(solver.time_s)?;
    if let (Some(open), Some(inflow)) = (solver.open.as_mut(), inflow) {
        open.boundary.coupled = Some(inflow);
    }
    Ok(coupler)
}

/// At a window end: publishes the window's outflow.
pub(super) fn end_window<const D: usize>(
    coupler: &mut crate::coupling::Coupler,
    solver: &mut Solver<D>,
) -> Result<(), crate::coupling::CouplingError> {
    let Some(open) = solver.open.as_mut() else {
        return Ok(());
    };
    coupler.end_window(solver.time_s, solver.step, outflow(open))
}

/// The outflow threshold's state a coupled window end publishes.
fn outflow<const D: usize>(
    open: &crate::boundaries::open::OpenState<D>,
) -> crate::coupling::Outflow<'_> {
    crate::coupling::Outflow {
        rows: &open.outflow,
        rings: &open.outflow_radial,
        cells: &open.outflow_cells,
        outlet_mass_kg: &open.totals.mass_outlet_kg,
    }
}

/// After a window end: takes the next window's inflow.
pub(super) fn next_inflow<const D: usize>(
    coupler: &mut crate::coupling::Coupler,
    solver: &mut Solver<D>,
) -> Result<(), crate::coupling::CouplingError> {
    let Some(open) = solver.open.as_mut() else {
        return Ok(());
    };
    if solver.time_s < coupler.config.t_end_s {
        if let Some(inflow) = coupler.inflow_for_window(solver.time_s)? {
            open.boundary.coupled = Some(inflow);
        }
    }
    Ok(())
}
