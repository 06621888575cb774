//! Particle snapshots: one H5Part-compatible HDF5 file per output step.
//!
//! # Layout (schema `pipesph.particles`, version 1.0.0)
//!
//! `DIR/particles_{index:06}.h5part`, written with the pure-Rust `hdf5-pure`
//! crate and read by libhdf5 (h5py, h5dump, ParaView/VTK):
//!
//! ```text
//! /                      attrs: dimension (u32), dx_m (f64), h_m (f64),
//!                               solver_version, case (strings),
//!                               schema = "pipesph.particles",
//!                               schema_version = "1.0.0", units = "SI"
//! /Step#0                attrs: TimeValue (f64 scalar), step (u64),
//!                               dt (f64), n_particles (u64)
//! /Step#0/x, y[, z]      f64  [n]   units "m"
//! /Step#0/vel_0..vel_d-1 f32  [n]   units "m/s"
//! /Step#0/rho            f64  [n]   units "kg/m^3"
//! /Step#0/p              f32  [n]   units "Pa"
//! /Step#0/mass           f32  [n]   units "kg"
//! /Step#0/phase, kind    u8   [n]   units "1"
//! /Step#0/id             i64  [n]   units "1"
//! ```
//!
//! * `Step#<k>` groups and the `TimeValue` attribute are what VTK's H5Part
//!   reader looks for. The reader merges `vel_0, vel_1, vel_2` into one vector,
//!   so no scalar field may be named `something_<digit>`.
//! * H5Part readers do not reliably pick up `TimeValue`; the true times are
//!   published in the XDMF sidecar (see `xdmf.rs`), which ParaView should open.
//!   VTK's H5Part reader (VTK 9.7 wheel) also skips the `u8` columns `phase`
//!   and `kind`; the XDMF path shows them.
//! * Ids are `i64` (XDMF declares them `Int`/8; `UInt`/8 saturates in VTK).
//!
//! # Storage and the chunk-size pitfall
//!
//! By default datasets are contiguous and uncompressed: with the pure-Rust
//! deflate, compression costs ~4x the write time (see [`DEFAULT_STORAGE`] for
//! the numbers). [`write_snapshot_with`] + [`SnapshotStorage::Deflate`] writes
//! compressed files instead.
//!
//! Pitfall: HDF5 2.x (bundled in current h5py wheels) refuses chunked datasets
//! whose chunk holds 65,536 elements or more ("stored chunk dimension encoding
//! length does not match"), even though `hdf5-pure` itself reads them back. So
//! compressed datasets use 1D chunks of `min(n, CHUNK_ELEMENTS)`, at most
//! 32,768 elements, with shuffle + deflate level 1 (deflate is the only filter
//! every consumer reads without plugins). Never raise [`CHUNK_ELEMENTS`] to the
//! 2^17 that generic HDF5 advice suggests. An empty snapshot (`n = 0`) is
//! always contiguous: a chunk cannot exceed a fixed, zero-sized dataset.
//!
//! # Crash safety: temporary file + rename
//!
//! The whole file image is built in memory, written to a hidden temporary name
//! in the *same* directory (`.particles_000003.h5part.tmp-<pid>-<seq>`), fsynced,
//! then renamed over the final name, and the directory is fsynced. A reader
//! (ParaView polling the run, a restart after a crash) therefore sees either
//! the previous complete file or the new complete file, never a truncated one.
//! Same directory matters: `rename` is only atomic within one filesystem.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

use hdf5_pure::{AttrValue, DType, Dataset, DatasetBuilder, FileBuilder, Group, GroupBuilder};

/// Value of the root `schema` attribute.
pub const SCHEMA: &str = "pipesph.particles";
/// Value of the root `schema_version` attribute.
pub const SCHEMA_VERSION: &str = "1.0.0";
/// Name of the single H5Part step group in each snapshot file.
pub const STEP_GROUP: &str = "Step#0";
/// Largest chunk (in elements) used for compressed datasets; must stay below
/// 65,536 for HDF5 2.x readers.
pub const CHUNK_ELEMENTS: usize = 32_768;
/// Deflate level used for compressed datasets.
const DEFLATE_LEVEL: u32 = 1;

/// How datasets are stored on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SnapshotStorage {
    /// Contiguous, uncompressed (the default, see [`DEFAULT_STORAGE`]).
    Contiguous,
    /// Chunks of at most [`CHUNK_ELEMENTS`], shuffle + deflate level 1.
    /// About 40% smaller files, but roughly 4x slower to write.
    Deflate,
}

/// Storage used by [`write_snapshot`].
///
/// Measured for a 200,000-particle 3D snapshot (release build, 2 cores,
/// `bench_200k_3d` test, best of 5): contiguous about 6 ms to encode and
/// 18 ms including write + fsync, 11.1 MiB; deflate(1) + shuffle about 58 ms
/// to encode and 75 ms in total, 6.4 MiB (noisy data). The pure-Rust deflate
/// exceeds the ~50 ms budget per snapshot, so contiguous is the default;
/// [`write_snapshot_with`] selects compression explicitly.
pub const DEFAULT_STORAGE: SnapshotStorage = SnapshotStorage::Contiguous;

/// Borrowed view of one snapshot's particle columns (all slices have length n).
#[derive(Debug, Clone, Copy)]
pub struct SnapshotView<'a> {
    /// Simulation time of the snapshot, s (`Step#0` attribute `TimeValue`).
    pub time_s: f64,
    /// Time-step counter (`Step#0` attribute `step`).
    pub step: u64,
    /// Current time step, s (`Step#0` attribute `dt`).
    pub dt_s: f64,
    /// positions per axis, f64, length = dimension (2 or 3)
    pub pos_m: &'a [&'a [f64]],
    /// velocity per axis, f32, length = dimension
    pub vel_m_s: &'a [&'a [f32]],
    /// Density, kg/m^3.
    pub rho_kg_m3: &'a [f64],
    /// Pressure, Pa.
    pub p_pa: &'a [f32],
    /// Particle mass, kg.
    pub mass_kg: &'a [f32],
    /// Phase index.
    pub phase: &'a [u8],
    /// Particle kind (fluid, wall, inlet/outlet buffer, ...).
    pub kind: &'a [u8],
    /// Unique particle id.
    pub id: &'a [i64],
}

/// Root attributes of every snapshot file.
#[derive(Debug, Clone, Copy)]
pub struct SnapshotMeta<'a> {
    /// Spatial dimension, 2 or 3 (root attribute `dimension`).
    pub dimension: u32,
    /// Initial particle spacing, m (root attribute `dx_m`).
    pub dx_m: f64,
    /// Smoothing length, m (root attribute `h_m`).
    pub h_m: f64,
    /// Solver version string (root attribute `solver_version`).
    pub solver_version: &'a str,
    /// Case name (root attribute `case`).
    pub case_name: &'a str,
}

/// Errors of snapshot writing and reading; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// Filesystem error (create, write, fsync, rename, open).
    #[error("I/O error on {}: {source}", .path.display())]
    Io {
        /// File or directory concerned.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Error reported by the HDF5 library while encoding or decoding.
    #[error("HDF5 error in {}: {message}", .path.display())]
    Hdf5 {
        /// File concerned.
        path: PathBuf,
        /// Message from `hdf5-pure`.
        message: String,
    },
    /// The file is valid HDF5 but does not follow the snapshot layout.
    #[error("bad snapshot file {}: {message}", .path.display())]
    Format {
        /// File concerned.
        path: PathBuf,
        /// What does not match the layout.
        message: String,
    },
    /// The data handed to [`write_snapshot`] is inconsistent (nothing written).
    #[error("invalid snapshot data for {}: {message}", .path.display())]
    InvalidInput {
        /// File that would have been written.
        path: PathBuf,
        /// What is inconsistent.
        message: String,
    },
}

/// Owned snapshot read back from a file (for tests and restart).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulation time, s.
    pub time_s: f64,
    /// Time-step counter.
    pub step: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Spatial dimension, 2 or 3.
    pub dimension: u32,
    /// Initial particle spacing, m (root attribute `dx_m`).
    pub dx_m: f64,
    /// Smoothing length, m (root attribute `h_m`).
    pub h_m: f64,
    /// Positions per axis, m (`dimension` vectors of length n).
    pub pos_m: Vec<Vec<f64>>,
    /// Velocity per axis, m/s (`dimension` vectors of length n).
    pub vel_m_s: Vec<Vec<f32>>,
    /// Density, kg/m^3.
    pub rho_kg_m3: Vec<f64>,
    /// Pressure, Pa.
    pub p_pa: Vec<f32>,
    /// Particle mass, kg.
    pub mass_kg: Vec<f32>,
    /// Phase index.
    pub phase: Vec<u8>,
    /// Particle kind.
    pub kind: Vec<u8>,
    /// Unique particle id.
    pub id: Vec<i64>,
}

/// What a snapshot file says about itself, without its particle columns
/// ([`read_snapshot_header`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotHeader {
    /// Simulation time, s (`Step#0` attribute `TimeValue`).
    pub time_s: f64,
    /// Time-step counter.
    pub step: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Spatial dimension, 2 or 3.
    pub dimension: u32,
    /// Number of particles.
    pub n_particles: u64,
    /// Initial particle spacing, m.
    pub dx_m: f64,
    /// Smoothing length, m.
    pub h_m: f64,
}

/// File name of snapshot `index`: `particles_{index:06}.h5part`.
pub fn snapshot_file_name(index: usize) -> String {
    format!("particles_{index:06}.h5part")
}

/// Writes `dir/particles_{index:06}.h5part` atomically (write to a temporary name in the same dir, fsync, rename). Returns the final path.
///
/// `dir` is created if missing. An existing file of the same name is replaced.
pub fn write_snapshot(
    dir: &Path,
    index: usize,
    meta: &SnapshotMeta,
    view: &SnapshotView,
) -> Result<PathBuf, SnapshotError> {
    write_snapshot_with(dir, index, meta, view, DEFAULT_STORAGE)
}

/// [`write_snapshot`] with an explicit dataset [`SnapshotStorage`].
pub fn write_snapshot_with(
    dir: &Path,
    index: usize,
    meta: &SnapshotMeta,
    view: &SnapshotView,
    storage: SnapshotStorage,
) -> Result<PathBuf, SnapshotError> {
    let path = dir.join(snapshot_file_name(index));
    let n = validate(meta, view).map_err(|message| SnapshotError::InvalidInput {
        path: path.clone(),
        message,
    })?;
    let file = builder(meta, view, n, storage);
    fs::create_dir_all(dir).map_err(|source| SnapshotError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    // Streamed: the file is never held whole in memory beside the particles.
    crate::io::write_atomic_with(&path, |f| file.finish_to(f)).map_err(|e| match e {
        hdf5_pure::Error::Io(source) => SnapshotError::Io {
            path: path.clone(),
            source,
        },
        other => SnapshotError::Hdf5 {
            path: path.clone(),
            message: other.to_string(),
        },
    })?;
    Ok(path)
}

/// Checks the view against the metadata; returns the particle count.
fn validate(meta: &SnapshotMeta, view: &SnapshotView) -> Result<usize, String> {
    let dim = meta.dimension as usize;
    if dim != 2 && dim != 3 {
        return Err(format!("dimension must be 2 or 3, got {}", meta.dimension));
    }
    if view.pos_m.len() != dim {
        return Err(format!(
            "pos_m has {} axes, dimension is {dim}",
            view.pos_m.len()
        ));
    }
    if view.vel_m_s.len() != dim {
        return Err(format!(
            "vel_m_s has {} axes, dimension is {dim}",
            view.vel_m_s.len()
        ));
    }
    let n = view.pos_m.first().map_or(0, |x| x.len());
    let mut lengths: Vec<(String, usize)> = Vec::with_capacity(2 * dim + 6);
    for (axis, col) in view.pos_m.iter().enumerate() {
        lengths.push((format!("pos_m[{axis}]"), col.len()));
    }
    for (axis, col) in view.vel_m_s.iter().enumerate() {
        lengths.push((format!("vel_m_s[{axis}]"), col.len()));
    }
    lengths.push(("rho_kg_m3".into(), view.rho_kg_m3.len()));
    lengths.push(("p_pa".into(), view.p_pa.len()));
    lengths.push(("mass_kg".into(), view.mass_kg.len()));
    lengths.push(("phase".into(), view.phase.len()));
    lengths.push(("kind".into(), view.kind.len()));
    lengths.push(("id".into(), view.id.len()));
    for (name, len) in lengths {
        if len != n {
            return Err(format!("{name} has length {len}, pos_m[0] has {n}"));
        }
    }
    Ok(n)
}

/// Applies the storage layout to one dataset and sets its `units`.
fn finish_column(ds: &mut DatasetBuilder, n: usize, storage: SnapshotStorage, units: &str) {
    if storage == SnapshotStorage::Deflate && n > 0 {
        let chunk = n.min(CHUNK_ELEMENTS) as u64;
        ds.with_chunks(&[chunk])
            .with_shuffle()
            .with_deflate(DEFLATE_LEVEL);
    }
    ds.set_attr("units", AttrValue::String(units.to_owned()));
}

fn put_f64(g: &mut GroupBuilder, name: &str, data: &[f64], units: &str, storage: SnapshotStorage) {
    let ds = g.create_dataset(name);
    ds.with_f64_data(data).with_shape(&[data.len() as u64]);
    finish_column(ds, data.len(), storage, units);
}

fn put_f32(g: &mut GroupBuilder, name: &str, data: &[f32], units: &str, storage: SnapshotStorage) {
    let ds = g.create_dataset(name);
    ds.with_f32_data(data).with_shape(&[data.len() as u64]);
    finish_column(ds, data.len(), storage, units);
}

fn put_u8(g: &mut GroupBuilder, name: &str, data: &[u8], units: &str, storage: SnapshotStorage) {
    let ds = g.create_dataset(name);
    ds.with_u8_data(data).with_shape(&[data.len() as u64]);
    finish_column(ds, data.len(), storage, units);
}

fn put_i64(g: &mut GroupBuilder, name: &str, data: &[i64], units: &str, storage: SnapshotStorage) {
    let ds = g.create_dataset(name);
    ds.with_i64_data(data).with_shape(&[data.len() as u64]);
    finish_column(ds, data.len(), storage, units);
}

const POS_NAMES: [&str; 3] = ["x", "y", "z"];
const VEL_NAMES: [&str; 3] = ["vel_0", "vel_1", "vel_2"];

/// Builds the complete HDF5 file image in memory.
/// The snapshot as an HDF5 file image in memory (the tests' view of what is written).
#[cfg(test)]
fn encode(
    meta: &SnapshotMeta,
    view: &SnapshotView,
    n: usize,
    storage: SnapshotStorage,
) -> Result<Vec<u8>, String> {
    builder(meta, view, n, storage)
        .finish()
        .map_err(|e| e.to_string())
}

/// The snapshot's file, staged: every attribute and dataset of the layout.
fn builder(
    meta: &SnapshotMeta,
    view: &SnapshotView,
    n: usize,
    storage: SnapshotStorage,
) -> FileBuilder {
    let mut fb = FileBuilder::new();
    fb.set_attr("dimension", AttrValue::U32(meta.dimension));
    fb.set_attr("dx_m", AttrValue::F64(meta.dx_m));
    fb.set_attr("h_m", AttrValue::F64(meta.h_m));
    fb.set_attr(
        "solver_version",
        AttrValue::String(meta.solver_version.to_owned()),
    );
    fb.set_attr("case", AttrValue::String(meta.case_name.to_owned()));
    fb.set_attr("schema", AttrValue::String(SCHEMA.to_owned()));
    fb.set_attr(
        "schema_version",
        AttrValue::String(SCHEMA_VERSION.to_owned()),
    );
    fb.set_attr("units", AttrValue::String("SI".to_owned()));

    let mut g = fb.create_group(STEP_GROUP);
    g.set_attr("TimeValue", AttrValue::F64(view.time_s));
    g.set_attr("step", AttrValue::U64(view.step));
    g.set_attr("dt", AttrValue::F64(view.dt_s));
    g.set_attr("n_particles", AttrValue::U64(n as u64));
    for (name, col) in POS_NAMES.iter().zip(view.pos_m) {
        put_f64(&mut g, name, col, "m", storage);
    }
    for (name, col) in VEL_NAMES.iter().zip(view.vel_m_s) {
        put_f32(&mut g, name, col, "m/s", storage);
    }
    put_f64(&mut g, "rho", view.rho_kg_m3, "kg/m^3", storage);
    put_f32(&mut g, "p", view.p_pa, "Pa", storage);
    put_f32(&mut g, "mass", view.mass_kg, "kg", storage);
    put_u8(&mut g, "phase", view.phase, "1", storage);
    put_u8(&mut g, "kind", view.kind, "1", storage);
    put_i64(&mut g, "id", view.id, "1", storage);
    fb.add_group(g.finish());
    fb
}

// ---------------------------------------------------------------- reading

/// Reads a snapshot written by [`write_snapshot`], checking schema, dtypes and
/// lengths.
pub fn read_snapshot(path: &Path) -> Result<Snapshot, SnapshotError> {
    let (file, header) = open_snapshot(path)?;
    let group = file.group(STEP_GROUP).map_err(hdf5_error(path))?;
    let col = Columns {
        group: &group,
        n: header.n_particles,
        path,
    };
    let dim = header.dimension as usize;
    let mut pos_m = Vec::with_capacity(dim);
    for name in &POS_NAMES[..dim] {
        pos_m.push(col.read(name, &DType::F64, Dataset::read_f64)?);
    }
    let mut vel_m_s = Vec::with_capacity(dim);
    for name in &VEL_NAMES[..dim] {
        vel_m_s.push(col.read(name, &DType::F32, Dataset::read_f32)?);
    }
    Ok(Snapshot {
        time_s: header.time_s,
        step: header.step,
        dt_s: header.dt_s,
        dimension: header.dimension,
        dx_m: header.dx_m,
        h_m: header.h_m,
        pos_m,
        vel_m_s,
        rho_kg_m3: col.read("rho", &DType::F64, Dataset::read_f64)?,
        p_pa: col.read("p", &DType::F32, Dataset::read_f32)?,
        mass_kg: col.read("mass", &DType::F32, Dataset::read_f32)?,
        phase: col.read("phase", &DType::U8, Dataset::read_u8)?,
        kind: col.read("kind", &DType::U8, Dataset::read_u8)?,
        id: col.read("id", &DType::I64, Dataset::read_i64)?,
    })
}

/// Reads the root and step attributes of a snapshot (schema checked), not its columns: the
/// cheap way to learn a file's time.
pub fn read_snapshot_header(path: &Path) -> Result<SnapshotHeader, SnapshotError> {
    open_snapshot(path).map(|(_, header)| header)
}

/// Maps an `hdf5-pure` error on `path` to [`SnapshotError`] (I/O errors stay I/O errors).
fn hdf5_error(path: &Path) -> impl Fn(hdf5_pure::Error) -> SnapshotError + '_ {
    move |e| match e {
        hdf5_pure::Error::Io(source) => SnapshotError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => SnapshotError::Hdf5 {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    }
}

/// Opens a snapshot file and checks and reads its root and step attributes.
fn open_snapshot(path: &Path) -> Result<(hdf5_pure::File, SnapshotHeader), SnapshotError> {
    let hdf = hdf5_error(path);
    let bad = |message: String| SnapshotError::Format {
        path: path.to_path_buf(),
        message,
    };
    // Check existence first so a missing file is a plain I/O error.
    fs::metadata(path).map_err(|source| SnapshotError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file = hdf5_pure::File::open(path).map_err(&hdf)?;
    let root = file.root().attrs().map_err(&hdf)?;
    let schema = attr_str(&root, "schema").map_err(&bad)?;
    if schema != SCHEMA {
        return Err(bad(format!("schema is {schema:?}, expected {SCHEMA:?}")));
    }
    let version = attr_str(&root, "schema_version").map_err(&bad)?;
    if version.split('.').next() != SCHEMA_VERSION.split('.').next() {
        return Err(bad(format!(
            "unsupported schema_version {version:?} (reader is {SCHEMA_VERSION})"
        )));
    }
    let dimension = attr_u64(&root, "dimension").map_err(&bad)?;
    let dimension = match dimension {
        2 => 2u32,
        3 => 3u32,
        d => return Err(bad(format!("dimension is {d}, expected 2 or 3"))),
    };
    let dx_m = attr_f64(&root, "dx_m").map_err(&bad)?;
    let h_m = attr_f64(&root, "h_m").map_err(&bad)?;

    let group = file.group(STEP_GROUP).map_err(&hdf)?;
    let gattrs = group.attrs().map_err(&hdf)?;
    let header = SnapshotHeader {
        time_s: attr_f64(&gattrs, "TimeValue").map_err(&bad)?,
        step: attr_u64(&gattrs, "step").map_err(&bad)?,
        dt_s: attr_f64(&gattrs, "dt").map_err(&bad)?,
        dimension,
        n_particles: attr_u64(&gattrs, "n_particles").map_err(&bad)?,
        dx_m,
        h_m,
    };
    Ok((file, header))
}

/// Reads the 1D datasets of the step group with dtype and length checks.
struct Columns<'a> {
    group: &'a Group,
    n: u64,
    path: &'a Path,
}

impl Columns<'_> {
    fn read<T>(
        &self,
        name: &str,
        expected: &DType,
        read: impl Fn(&Dataset) -> Result<Vec<T>, hdf5_pure::Error>,
    ) -> Result<Vec<T>, SnapshotError> {
        let err = |message: String| SnapshotError::Format {
            path: self.path.to_path_buf(),
            message: format!("{STEP_GROUP}/{name}: {message}"),
        };
        let ds = self.group.dataset(name).map_err(|e| err(e.to_string()))?;
        let dtype = ds.dtype().map_err(|e| err(e.to_string()))?;
        if &dtype != expected {
            return Err(err(format!("dtype is {dtype}, expected {expected}")));
        }
        let shape = ds.shape().map_err(|e| err(e.to_string()))?;
        if shape != [self.n] {
            return Err(err(format!(
                "shape is {shape:?}, expected [{}] (n_particles)",
                self.n
            )));
        }
        let values = read(&ds).map_err(|e| err(e.to_string()))?;
        if values.len() as u64 != self.n {
            return Err(err(format!(
                "read {} values, expected {}",
                values.len(),
                self.n
            )));
        }
        Ok(values)
    }
}

fn attr<'a>(attrs: &'a HashMap<String, AttrValue>, name: &str) -> Result<&'a AttrValue, String> {
    attrs
        .get(name)
        .ok_or_else(|| format!("missing attribute {name:?}"))
}

fn attr_str(attrs: &HashMap<String, AttrValue>, name: &str) -> Result<String, String> {
    attr(attrs, name)?
        .as_str()
        .map(str::to_owned)
        .ok_or_else(|| format!("attribute {name:?} is not a string"))
}

fn attr_u64(attrs: &HashMap<String, AttrValue>, name: &str) -> Result<u64, String> {
    attr(attrs, name)?
        .as_u64()
        .ok_or_else(|| format!("attribute {name:?} is not a non-negative integer"))
}

fn attr_f64(attrs: &HashMap<String, AttrValue>, name: &str) -> Result<f64, String> {
    attr(attrs, name)?
        .as_f64()
        .ok_or_else(|| format!("attribute {name:?} is not a float"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fresh, empty directory under the system temp dir, unique per test.
    fn test_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("pipesph_snapshot_{name}_{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Owned column data from which views are borrowed.
    struct Data {
        pos: Vec<Vec<f64>>,
        vel: Vec<Vec<f32>>,
        rho: Vec<f64>,
        p: Vec<f32>,
        mass: Vec<f32>,
        phase: Vec<u8>,
        kind: Vec<u8>,
        id: Vec<i64>,
    }

    impl Data {
        fn new(n: usize, dim: usize) -> Self {
            let f = |i: usize, k: usize| ((i * 7919 + k * 104_729) % 10_007) as f64 * 1.0e-4;
            Data {
                pos: (0..dim)
                    .map(|k| (0..n).map(|i| f(i, k) + 1.0e-9 * i as f64).collect())
                    .collect(),
                vel: (0..dim)
                    .map(|k| (0..n).map(|i| (f(i, k + 3) as f32) - 0.5).collect())
                    .collect(),
                rho: (0..n).map(|i| 1000.0 + (i % 13) as f64 * 0.01).collect(),
                p: (0..n).map(|i| (i % 101) as f32 * 12.5 - 3.0).collect(),
                mass: vec![1.0e-6; n],
                phase: (0..n).map(|i| (i % 2) as u8).collect(),
                kind: (0..n).map(|i| (i % 4) as u8).collect(),
                id: (0..n).map(|i| i as i64 * 3 + (1 << 33)).collect(),
            }
        }
    }

    fn meta(dim: u32) -> SnapshotMeta<'static> {
        SnapshotMeta {
            dimension: dim,
            dx_m: 1.0e-3,
            h_m: 1.3e-3,
            solver_version: "0.1.0-test",
            case_name: "pipe <&\"case\">",
        }
    }

    fn check_round_trip(name: &str, n: usize, dim: usize, storage: SnapshotStorage) {
        let dir = test_dir(name);
        let d = Data::new(n, dim);
        let pos: Vec<&[f64]> = d.pos.iter().map(Vec::as_slice).collect();
        let vel: Vec<&[f32]> = d.vel.iter().map(Vec::as_slice).collect();
        let view = SnapshotView {
            time_s: 0.1 + 0.2,
            step: 12_345_678_901,
            dt_s: 1.0e-5,
            pos_m: &pos,
            vel_m_s: &vel,
            rho_kg_m3: &d.rho,
            p_pa: &d.p,
            mass_kg: &d.mass,
            phase: &d.phase,
            kind: &d.kind,
            id: &d.id,
        };
        let path = write_snapshot_with(&dir, 7, &meta(dim as u32), &view, storage).unwrap();
        assert_eq!(path, dir.join("particles_000007.h5part"));
        let s = read_snapshot(&path).unwrap();
        let expected = Snapshot {
            time_s: 0.1 + 0.2,
            step: 12_345_678_901,
            dt_s: 1.0e-5,
            dimension: dim as u32,
            dx_m: 1.0e-3,
            h_m: 1.3e-3,
            pos_m: d.pos.clone(),
            vel_m_s: d.vel.clone(),
            rho_kg_m3: d.rho.clone(),
            p_pa: d.p.clone(),
            mass_kg: d.mass.clone(),
            phase: d.phase.clone(),
            kind: d.kind.clone(),
            id: d.id.clone(),
        };
        assert_eq!(s, expected);
        let header = read_snapshot_header(&path).unwrap();
        assert_eq!(
            header,
            SnapshotHeader {
                time_s: s.time_s,
                step: s.step,
                dt_s: s.dt_s,
                dimension: s.dimension,
                n_particles: n as u64,
                dx_m: s.dx_m,
                h_m: s.h_m,
            }
        );

        // Layout details beyond what read_snapshot checks.
        let file = hdf5_pure::File::open(&path).unwrap();
        let root = file.root().attrs().unwrap();
        assert_eq!(root["case"].as_str(), Some("pipe <&\"case\">"));
        assert_eq!(root["units"].as_str(), Some("SI"));
        assert_eq!(root["dx_m"].as_f64(), Some(1.0e-3));
        let g = file.group(STEP_GROUP).unwrap();
        let mut names = g.datasets().unwrap();
        names.sort();
        let mut want: Vec<&str> = vec!["rho", "p", "mass", "phase", "kind", "id"];
        want.extend(&POS_NAMES[..dim]);
        want.extend(&VEL_NAMES[..dim]);
        want.sort();
        assert_eq!(names, want);
        for name in &names {
            let ds = g.dataset(name).unwrap();
            assert!(ds.attrs().unwrap()["units"].as_str().is_some(), "{name}");
            let chunk = ds.chunk_shape().unwrap();
            if storage == SnapshotStorage::Deflate && n > 0 {
                let c = chunk.unwrap();
                assert_eq!(c, vec![n.min(CHUNK_ELEMENTS) as u64]);
                assert!(c[0] < 65_536);
            } else {
                assert_eq!(chunk, None);
            }
        }
        // No temporary files left behind.
        let entries: Vec<_> = fs::read_dir(&dir).unwrap().collect();
        assert_eq!(entries.len(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn round_trip_3d_deflate_multi_chunk() {
        // Several full chunks plus a partial one.
        check_round_trip(
            "rt3d_deflate",
            2 * CHUNK_ELEMENTS + 1234,
            3,
            SnapshotStorage::Deflate,
        );
    }

    #[test]
    fn round_trip_3d_contiguous() {
        check_round_trip("rt3d_contig", 5000, 3, SnapshotStorage::Contiguous);
    }

    #[test]
    fn round_trip_2d_default() {
        check_round_trip("rt2d", 321, 2, DEFAULT_STORAGE);
    }

    #[test]
    fn round_trip_empty() {
        check_round_trip("rt_empty_deflate", 0, 3, SnapshotStorage::Deflate);
        check_round_trip("rt_empty_contig", 0, 2, SnapshotStorage::Contiguous);
    }

    #[test]
    fn overwrite_replaces_file() {
        let dir = test_dir("overwrite");
        for n in [10usize, 3] {
            let d = Data::new(n, 2);
            let pos: Vec<&[f64]> = d.pos.iter().map(Vec::as_slice).collect();
            let vel: Vec<&[f32]> = d.vel.iter().map(Vec::as_slice).collect();
            let view = SnapshotView {
                time_s: n as f64,
                step: n as u64,
                dt_s: 0.0,
                pos_m: &pos,
                vel_m_s: &vel,
                rho_kg_m3: &d.rho,
                p_pa: &d.p,
                mass_kg: &d.mass,
                phase: &d.phase,
                kind: &d.kind,
                id: &d.id,
            };
            write_snapshot(&dir, 0, &meta(2), &view).unwrap();
        }
        let s = read_snapshot(&dir.join("particles_000000.h5part")).unwrap();
        assert_eq!(s.id.len(), 3);
        assert_eq!(s.time_s, 3.0);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn creates_missing_dir() {
        let base = test_dir("mkdir");
        let dir = base.join("a").join("particles");
        let d = Data::new(4, 3);
        let pos: Vec<&[f64]> = d.pos.iter().map(Vec::as_slice).collect();
        let vel: Vec<&[f32]> = d.vel.iter().map(Vec::as_slice).collect();
        let view = SnapshotView {
            time_s: 0.0,
            step: 0,
            dt_s: 0.0,
            pos_m: &pos,
            vel_m_s: &vel,
            rho_kg_m3: &d.rho,
            p_pa: &d.p,
            mass_kg: &d.mass,
            phase: &d.phase,
            kind: &d.kind,
            id: &d.id,
        };
        let path = write_snapshot(&dir, 999_999, &meta(3), &view).unwrap();
        assert!(path.ends_with("particles_999999.h5part"));
        assert!(path.is_file());
        fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn invalid_input_is_rejected_and_writes_nothing() {
        let dir = test_dir("invalid");
        let d = Data::new(5, 3);
        let pos: Vec<&[f64]> = d.pos.iter().map(Vec::as_slice).collect();
        let vel: Vec<&[f32]> = d.vel.iter().map(Vec::as_slice).collect();
        let short = [1u8; 4];
        let good = SnapshotView {
            time_s: 0.0,
            step: 0,
            dt_s: 0.0,
            pos_m: &pos,
            vel_m_s: &vel,
            rho_kg_m3: &d.rho,
            p_pa: &d.p,
            mass_kg: &d.mass,
            phase: &d.phase,
            kind: &d.kind,
            id: &d.id,
        };
        let cases: Vec<(SnapshotMeta, SnapshotView, &str)> = vec![
            (
                meta(3),
                SnapshotView {
                    kind: &short,
                    ..good
                },
                "kind",
            ),
            (
                meta(3),
                SnapshotView {
                    pos_m: &pos[..2],
                    ..good
                },
                "pos_m",
            ),
            (
                meta(3),
                SnapshotView {
                    vel_m_s: &vel[..1],
                    ..good
                },
                "vel_m_s",
            ),
            (meta(4), good, "dimension"),
            (meta(2), good, "pos_m"),
        ];
        for (m, v, needle) in cases {
            let err = write_snapshot(&dir, 1, &m, &v).unwrap_err();
            let msg = err.to_string();
            assert!(matches!(err, SnapshotError::InvalidInput { .. }), "{msg}");
            assert!(msg.contains(needle), "{msg}");
            assert!(msg.contains("particles_000001.h5part"), "{msg}");
        }
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 0);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn read_errors_name_the_file() {
        let dir = test_dir("read_errors");
        let missing = dir.join("nope.h5part");
        let err = read_snapshot(&missing).unwrap_err();
        assert!(matches!(err, SnapshotError::Io { .. }));
        assert!(err.to_string().contains("nope.h5part"));

        let garbage = dir.join("garbage.h5part");
        fs::write(&garbage, b"definitely not hdf5").unwrap();
        let err = read_snapshot(&garbage).unwrap_err();
        assert!(err.to_string().contains("garbage.h5part"), "{err}");

        // Valid HDF5, wrong schema.
        let other = dir.join("other.h5");
        let mut fb = FileBuilder::new();
        fb.set_attr("schema", AttrValue::String("something.else".into()));
        fs::write(&other, fb.finish().unwrap()).unwrap();
        let err = read_snapshot(&other).unwrap_err();
        assert!(matches!(err, SnapshotError::Format { .. }), "{err}");
        assert!(err.to_string().contains("other.h5"), "{err}");

        // Right schema, wrong dtype for a column.
        let wrong = dir.join("wrong_dtype.h5part");
        let d = Data::new(3, 2);
        let pos: Vec<&[f64]> = d.pos.iter().map(Vec::as_slice).collect();
        let vel: Vec<&[f32]> = d.vel.iter().map(Vec::as_slice).collect();
        let view = SnapshotView {
            time_s: 0.0,
            step: 0,
            dt_s: 0.0,
            pos_m: &pos,
            vel_m_s: &vel,
            rho_kg_m3: &d.rho,
            p_pa: &d.p,
            mass_kg: &d.mass,
            phase: &d.phase,
            kind: &d.kind,
            id: &d.id,
        };
        let good = encode(&meta(2), &view, 3, SnapshotStorage::Contiguous).unwrap();
        assert!(hdf5_pure::is_hdf5_bytes(&good));
        let mut fb = FileBuilder::new();
        fb.set_attr("schema", AttrValue::String(SCHEMA.into()));
        fb.set_attr("schema_version", AttrValue::String("1.2.0".into()));
        fb.set_attr("dimension", AttrValue::I64(2));
        fb.set_attr("dx_m", AttrValue::F64(1.0e-3));
        fb.set_attr("h_m", AttrValue::F64(1.3e-3));
        let mut g = fb.create_group(STEP_GROUP);
        g.set_attr("TimeValue", AttrValue::F64(0.0));
        g.set_attr("step", AttrValue::U64(0));
        g.set_attr("dt", AttrValue::F64(0.0));
        g.set_attr("n_particles", AttrValue::U64(3));
        g.create_dataset("x").with_f32_data(&[0.0, 1.0, 2.0]);
        fb.add_group(g.finish());
        fs::write(&wrong, fb.finish().unwrap()).unwrap();
        let err = read_snapshot(&wrong).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("Step#0/x") && msg.contains("dtype"), "{msg}");
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Timing and size of a 200,000-particle 3D snapshot, contiguous vs
    /// chunked + shuffle + deflate(1). Run with
    /// `cargo test -- --ignored --nocapture bench_200k_3d`.
    #[test]
    #[ignore]
    fn bench_200k_3d() {
        let dir = test_dir("bench");
        let n = 200_000;
        let d = Data::new(n, 3);
        // Noisier fields than `Data`, closer to real SPH output.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let pos: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..n).map(|i| i as f64 * 1e-5 + rnd() * 1e-3).collect())
            .collect();
        let vel: Vec<Vec<f32>> = (0..3)
            .map(|_| (0..n).map(|_| rnd() as f32).collect())
            .collect();
        let rho: Vec<f64> = (0..n).map(|_| 1000.0 + rnd()).collect();
        let p: Vec<f32> = (0..n).map(|_| rnd() as f32 * 1.0e4).collect();
        let pos_r: Vec<&[f64]> = pos.iter().map(Vec::as_slice).collect();
        let vel_r: Vec<&[f32]> = vel.iter().map(Vec::as_slice).collect();
        let view = SnapshotView {
            time_s: 1.0,
            step: 1,
            dt_s: 1.0e-5,
            pos_m: &pos_r,
            vel_m_s: &vel_r,
            rho_kg_m3: &rho,
            p_pa: &p,
            mass_kg: &d.mass,
            phase: &d.phase,
            kind: &d.kind,
            id: &d.id,
        };
        for storage in [SnapshotStorage::Contiguous, SnapshotStorage::Deflate] {
            let mut best_encode = f64::INFINITY;
            for _ in 0..5 {
                let t0 = std::time::Instant::now();
                let bytes = encode(&meta(3), &view, n, storage).unwrap();
                best_encode = best_encode.min(t0.elapsed().as_secs_f64());
                assert!(!bytes.is_empty());
            }
            let mut best = f64::INFINITY;
            let mut path = PathBuf::new();
            for rep in 0..5 {
                let t0 = std::time::Instant::now();
                path = write_snapshot_with(&dir, rep, &meta(3), &view, storage).unwrap();
                best = best.min(t0.elapsed().as_secs_f64());
            }
            let t0 = std::time::Instant::now();
            let s = read_snapshot(&path).unwrap();
            let read = t0.elapsed().as_secs_f64();
            assert_eq!(s.p_pa, p);
            let size = fs::metadata(&path).unwrap().len();
            println!(
                "{storage:?}: encode {:.1} ms, write_snapshot {:.1} ms (incl. fsync), read {:.1} ms, {:.2} MiB",
                best_encode * 1e3,
                best * 1e3,
                read * 1e3,
                size as f64 / 1048576.0
            );
        }
        fs::remove_dir_all(&dir).unwrap();
    }
}
