//! Time series: one HDF5 file of growing 1D columns, appended in place while the run goes on.
//!
//! # Layout (schema `pipesph.series`, version 1.0.0)
//!
//! `DIR/series.h5`, written with the pure-Rust `hdf5-pure` crate and read by libhdf5 (h5py):
//!
//! ```text
//! /                         attrs: schema = "pipesph.series", schema_version = "1.0.0",
//!                                  solver_version, case (strings)
//! /<group>[/<group>...]/<name>   f64 [rows], resizable (maxshape unlimited), chunked
//!                                attr: units (string)
//! ```
//!
//! Every column is a dataset named by its path, e.g. `open_boundary/time_s`; the groups along
//! the path are created with the file. The columns form one or more *tables*, each with its
//! own row count (a run writes one row per step into `open_boundary/...` and one per coupling
//! message into `coupling/...`): row `i` of a table is element `i` of each of its datasets.
//! Extra root attributes (strings) may be given at creation.
//!
//! # Writing
//!
//! [`SeriesWriter::push`] copies one row into an in-memory buffer (no I/O).
//! [`SeriesWriter::flush`] appends every buffered row to the datasets in place and ends with one
//! `fsync`; once it returns, any reader that opens the file (after the writer is dropped, or a
//! copy of the file) sees every row pushed so far. Dropping the writer flushes, closes the file
//! and compacts it (below). Creating the file replaces an existing one: the empty file is built
//! in memory, written to a hidden temporary name in the same directory, fsynced and renamed over
//! `path`; after that, rows are appended to the file in place.
//!
//! Measured for 10^6 rows x 30 columns (release build, ext4, 2 shared cores; scratch benchmark,
//! not part of the test suite): a push takes about 40 ns; a flush of 1000 rows takes about 2 ms
//! (4 ms while another build keeps both cores busy), of 100 rows about 1 ms (mostly a fixed cost:
//! 30 appends plus one `fsync`); dropping the writer (flush, close, compaction) about 1 s.
//!
//! # Chunk size and dead space
//!
//! Chunks hold [`CHUNK_ROWS`] rows. They must stay below 65,536 elements because HDF5 2.x (the
//! libhdf5 in current h5py wheels) refuses larger ones (see the module documentation of
//! [`snapshot`](super::snapshot)). The size is also a file-size trade-off: a flush that ends
//! mid-chunk leaves that chunk partly filled, and the next flush rewrites it into a fresh place
//! (the old copy is never overwritten, which is what makes the append crash-atomic), so every
//! such flush leaves one dead chunk per column in the file. While the run goes on, the file is
//! therefore about `1 + CHUNK_ROWS / rows_per_flush` times the data. When the writer is dropped,
//! a file with more than [`COMPACT_THRESHOLD`] of dead space is rewritten compactly (`repack`
//! to a temporary file, fsync, rename; `repack` itself took 0.33 s for 807 MiB -> 230 MiB), so
//! the final file is about the size of the data whatever the flush cadence (229.9 MiB for
//! 228.9 MiB of values).
//!
//! # Crash safety
//!
//! Each column's append is crash-atomic (`hdf5-pure` writes the new chunks and the chunk index
//! first and publishes the new dataset length last), and the file is opened with
//! [`SyncPolicy::OnClose`], which keeps that ordering against a crash of this process: a
//! process killed between flushes leaves a file that libhdf5 opens, holding exactly the rows of
//! the last completed flush. A process killed *during* a flush can leave the columns with
//! different lengths, each one a valid prefix of the series (the previous flush's length or
//! the interrupted one's, columns earlier in column order first); a reader of such a file
//! should truncate every column to the shortest. The `fsync` that ends each flush makes the
//! rows of a completed flush survive a power loss too; the ordering *within* a flush is not
//! forced to the disk (`SyncPolicy::Always` would, at five `fsync`s per column per flush:
//! measured 115 ms per flush instead of 2 ms). Checked outside the test suite by SIGKILLing a
//! writing process 280 times (flushes every 1, 7, 100 and 1000 rows), 98 of them during a flush:
//! h5py opened every file, every value was intact, and every column held the rows of the last
//! completed flush or of the interrupted one.
//!
//! While the writer is alive it holds an exclusive OS lock on the file (`hdf5-pure`'s in-place
//! editor). libhdf5 takes a lock too, so h5py refuses to open the file while the run is going
//! unless `HDF5_USE_FILE_LOCKING=FALSE` is set; a copy of the file opens normally.

use std::fmt;
use std::fs;
use std::path::{Path, PathBuf};

use hdf5_pure::{
    AttrValue, Dataset, DatasetBuilder, File, FileAccessProperties, FileBuilder, GroupBuilder,
    MaxExtent, SyncPolicy,
};

/// Value of the root `schema` attribute.
pub const SCHEMA: &str = "pipesph.series";
/// Value of the root `schema_version` attribute.
pub const SCHEMA_VERSION: &str = "1.0.0";
/// Rows per chunk of every dataset (must stay below 65,536 for HDF5 2.x readers).
///
/// Measured for 10^6 rows x 30 columns, file size before compaction relative to the data, with
/// a flush every 1000 / every 100 rows, and the time h5py takes to read all 30 columns:
///
/// | rows per chunk | 1000-row flushes | 100-row flushes | h5py read |
/// |---------------:|-----------------:|----------------:|----------:|
/// |             64 |            1.07x |           1.62x |     3.2 s |
/// |            128 |            1.13x |           2.25x |     1.5 s |
/// |        **256** |        **1.25x** |       **3.52x** | **0.9 s** |
/// |           1024 |            2.02x |          11.20x |     0.4 s |
///
/// Flush times do not depend on the chunk size (1 to 2.5 ms). 256 rows (2 KiB per chunk) keep
/// the live file reasonable for callers that flush often, and readers fast.
pub const CHUNK_ROWS: u64 = 256;

/// Dead space, as a fraction of the data, above which dropping the writer compacts the file.
pub const COMPACT_THRESHOLD: f64 = 0.1;

/// One column of the series: a dataset path and its unit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeriesColumn {
    /// Dataset path, `group/name` (nested groups allowed, e.g. `a/b/c`; a bare `name` lives in
    /// the root group). Components must be non-empty, not `.` or `..`; paths must be unique and
    /// no path may be a group of another.
    pub path: String,
    /// Unit of the values, stored as the dataset's `units` attribute (`"1"` for dimensionless).
    pub unit: String,
}

/// Errors of the series writer; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum SeriesError {
    /// Filesystem error (create, write, fsync, rename).
    #[error("I/O error on {}: {source}", .path.display())]
    Io {
        /// File or directory concerned.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Error reported by the HDF5 library.
    #[error("HDF5 error in {}: {message}", .path.display())]
    Hdf5 {
        /// File concerned.
        path: PathBuf,
        /// What failed, with the message from `hdf5-pure`.
        message: String,
    },
    /// The column list handed to [`SeriesWriter::create`] is unusable (nothing written).
    #[error("invalid series columns for {}: {message}", .path.display())]
    InvalidColumns {
        /// File that would have been written.
        path: PathBuf,
        /// What is wrong with the columns.
        message: String,
    },
    /// A row handed to [`SeriesWriter::push`] does not have one value per column of its table
    /// (not buffered).
    #[error("row for {} has {got} values, the table has {expected} columns", .path.display())]
    RowLength {
        /// File of the series.
        path: PathBuf,
        /// Number of columns.
        expected: usize,
        /// Number of values in the rejected row.
        got: usize,
    },
}

/// Appends rows of `f64` values to `series.h5`; see the [module documentation](self).
///
/// Dropping the writer flushes the buffered rows, closes the file and, if flushes left more
/// than [`COMPACT_THRESHOLD`] of dead space, compacts it. Errors are ignored there (call
/// [`flush`](Self::flush) first to see the flush's); a failed compaction leaves the valid,
/// uncompacted file. Compaction is skipped while unwinding from a panic.
pub struct SeriesWriter {
    path: PathBuf,
    /// Every column of every table, table after table.
    columns: Vec<SeriesColumn>,
    /// Open read-write session; `None` only once `Drop` has closed it.
    file: Option<File>,
    /// One handle per column, in column order.
    datasets: Vec<Dataset>,
    /// The tables, each a run of consecutive columns with its own rows.
    tables: Vec<Table>,
    /// Reused gather buffer for one column.
    scratch: Vec<f64>,
}

/// One table of a [`SeriesWriter`]: columns `first..first + width` of the writer.
#[derive(Debug)]
struct Table {
    first: usize,
    width: usize,
    /// Rows pushed since the last completed flush, row-major.
    buffer: Vec<f64>,
    /// Rows every column of the table holds in the file.
    flushed: u64,
    /// Rows each column holds in the file (differs from `flushed` only after a failed flush).
    written: Vec<u64>,
}

impl Table {
    fn rows(&self) -> usize {
        self.flushed as usize + self.buffer.len() / self.width
    }
}

impl fmt::Debug for SeriesWriter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SeriesWriter")
            .field("path", &self.path)
            .field("columns", &self.columns.len())
            .field("tables", &self.tables)
            .finish()
    }
}

impl SeriesWriter {
    /// Creates (or replaces) the series file at `path` with one empty dataset per column, and
    /// opens it for appending.
    ///
    /// The parent directory is created if missing. `case` and `solver_version` become root
    /// attributes. The column list is validated first (see [`SeriesColumn`]); at least one
    /// column is required.
    pub fn create(
        path: &Path,
        case: &str,
        solver_version: &str,
        columns: Vec<SeriesColumn>,
    ) -> Result<Self, SeriesError> {
        Self::create_tables(path, case, solver_version, &[], vec![columns])
    }

    /// Creates (or replaces) the series file with several tables (table `t` is the `t`-th
    /// column list; [`push_to`](Self::push_to) names it by that index) and extra root string
    /// attributes. Every table needs at least one column; the paths of all tables together
    /// follow the rules of [`SeriesColumn`]. Attribute names must not be the four built-in ones.
    pub fn create_tables(
        path: &Path,
        case: &str,
        solver_version: &str,
        attrs: &[(&str, String)],
        tables: Vec<Vec<SeriesColumn>>,
    ) -> Result<Self, SeriesError> {
        let invalid = |message: String| SeriesError::InvalidColumns {
            path: path.to_path_buf(),
            message,
        };
        if tables.is_empty() {
            return Err(invalid("at least one table is required".into()));
        }
        if let Some(t) = tables.iter().position(Vec::is_empty) {
            return Err(invalid(format!("table {t} has no columns")));
        }
        if let Some((name, _)) = attrs
            .iter()
            .find(|(name, _)| ["schema", "schema_version", "solver_version", "case"].contains(name))
        {
            return Err(invalid(format!("root attribute {name:?} is built in")));
        }
        let mut first = 0;
        let table_states: Vec<Table> = tables
            .iter()
            .map(|t| {
                let table = Table {
                    first,
                    width: t.len(),
                    buffer: Vec::with_capacity(t.len() * CHUNK_ROWS as usize),
                    flushed: 0,
                    written: vec![0; t.len()],
                };
                first += t.len();
                table
            })
            .collect();
        let columns: Vec<SeriesColumn> = tables.into_iter().flatten().collect();
        let tree = Node::build(&columns).map_err(invalid)?;
        let hdf = |what: &str| {
            let path = path.to_path_buf();
            let what = what.to_owned();
            move |e: hdf5_pure::Error| hdf5_error(&path, &what, e)
        };

        let mut fb = FileBuilder::new();
        fb.set_attr("schema", AttrValue::String(SCHEMA.to_owned()));
        fb.set_attr(
            "schema_version",
            AttrValue::String(SCHEMA_VERSION.to_owned()),
        );
        fb.set_attr(
            "solver_version",
            AttrValue::String(solver_version.to_owned()),
        );
        fb.set_attr("case", AttrValue::String(case.to_owned()));
        for (name, value) in attrs {
            fb.set_attr(name, AttrValue::String(value.clone()));
        }
        for &(ref name, col) in &tree.datasets {
            empty_column(fb.create_dataset(name), &columns[col].unit);
        }
        for (name, node) in &tree.groups {
            let mut g = fb.create_group(name);
            node.fill(&mut g, &columns);
            fb.add_group(g.finish());
        }
        let bytes = fb.finish().map_err(hdf("encoding the empty file"))?;

        let dir = path.parent().unwrap_or_else(|| Path::new(""));
        if !dir.as_os_str().is_empty() {
            fs::create_dir_all(dir).map_err(|source| SeriesError::Io {
                path: dir.to_path_buf(),
                source,
            })?;
        }
        write_atomically(path, &bytes)?;

        // OnClose: no fsync inside an append (the write order still protects against a crash of
        // this process); `flush` issues one `File::sync` instead.
        let props = FileAccessProperties::new().with_sync_policy(SyncPolicy::OnClose);
        let file = File::open_rw_with_options(path, props).map_err(hdf("opening for append"))?;
        let datasets = columns
            .iter()
            .map(|c| {
                file.dataset(&c.path)
                    .map_err(hdf(&format!("opening column {}", c.path)))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SeriesWriter {
            path: path.to_path_buf(),
            file: Some(file),
            datasets,
            tables: table_states,
            scratch: Vec::new(),
            columns,
        })
    }

    /// The columns of the first table, in the order [`push`](Self::push) expects the values.
    pub fn columns(&self) -> &[SeriesColumn] {
        &self.columns[..self.tables[0].width]
    }

    /// The columns of table `table`, in the order [`push_to`](Self::push_to) expects them.
    ///
    /// # Panics
    /// If `table` is not the index of a table (a programming error).
    pub fn table_columns(&self, table: usize) -> &[SeriesColumn] {
        let t = &self.tables[table];
        &self.columns[t.first..t.first + t.width]
    }

    /// Buffers one row of the first table: one value per column, in column order. A memory
    /// copy, no I/O.
    ///
    /// A row of the wrong length is rejected with [`SeriesError::RowLength`] and not buffered.
    pub fn push(&mut self, row: &[f64]) -> Result<(), SeriesError> {
        self.push_to(0, row)
    }

    /// Buffers one row of table `table` (as [`push`](Self::push) does for the first).
    ///
    /// # Panics
    /// If `table` is not the index of one of the tables given to
    /// [`create_tables`](Self::create_tables) (a programming error).
    pub fn push_to(&mut self, table: usize, row: &[f64]) -> Result<(), SeriesError> {
        let t = &mut self.tables[table];
        if row.len() != t.width {
            return Err(SeriesError::RowLength {
                path: self.path.clone(),
                expected: t.width,
                got: row.len(),
            });
        }
        t.buffer.extend_from_slice(row);
        Ok(())
    }

    /// Writes every buffered row to the file: one in-place append per column, then one `fsync`.
    ///
    /// Afterwards a reader of the file sees every row pushed so far. On error the rows stay
    /// buffered and the next `flush` retries (columns that already hold them are skipped, so no
    /// row is written twice).
    pub fn flush(&mut self) -> Result<(), SeriesError> {
        let mut appended = false;
        for t in &mut self.tables {
            let n = t.width;
            let pending = (t.buffer.len() / n) as u64;
            if pending == 0 {
                continue;
            }
            appended = true;
            let total = t.flushed + pending;
            for c in 0..n {
                let have = t.written[c];
                if have >= total {
                    continue;
                }
                let first = (have - t.flushed) as usize;
                self.scratch.clear();
                self.scratch
                    .extend(t.buffer[first * n + c..].iter().step_by(n));
                let ds = &mut self.datasets[t.first + c];
                if let Err(e) = ds.append(&self.scratch) {
                    // The file reports how far the append got; resume from there next time.
                    if let Ok(shape) = ds.shape() {
                        if let Some(&len) = shape.first() {
                            t.written[c] = len.clamp(have, total);
                        }
                    }
                    let what = format!("appending to column {}", self.columns[t.first + c].path);
                    return Err(hdf5_error(&self.path, &what, e));
                }
                t.written[c] = total;
            }
            t.buffer.clear();
            t.flushed = total;
        }
        if !appended {
            return Ok(());
        }
        if let Some(file) = &self.file {
            file.sync()
                .map_err(|e| hdf5_error(&self.path, "syncing after a flush", e))?;
        }
        Ok(())
    }

    /// Rows of the first table pushed so far (flushed or still buffered).
    pub fn rows(&self) -> usize {
        self.tables[0].rows()
    }

    /// Number of tables.
    pub fn tables(&self) -> usize {
        self.tables.len()
    }

    /// Rows of table `table` pushed so far (flushed or still buffered).
    ///
    /// # Panics
    /// If `table` is not the index of a table (a programming error).
    pub fn rows_in(&self, table: usize) -> usize {
        self.tables[table].rows()
    }
}

impl Drop for SeriesWriter {
    /// Flushes, closes the file and compacts it (see [`SeriesWriter`]); errors are ignored.
    fn drop(&mut self) {
        let _ = self.flush();
        self.datasets.clear();
        if let Some(file) = self.file.take() {
            // Compaction is skipped while unwinding from a panic: keep that path short.
            if file.close().is_ok() && !std::thread::panicking() {
                let _ = self.compact();
            }
        }
    }
}

impl SeriesWriter {
    /// Rewrites the closed file without the dead chunks left by flushes that ended mid-chunk,
    /// if they are more than [`COMPACT_THRESHOLD`] of the data.
    ///
    /// `hdf5-pure`'s `repack` writes a compact copy (same objects, attributes, chunking and
    /// maxshape) to a temporary name in the same directory, which is fsynced and renamed over
    /// the file; on any error the temporary is removed and the original file stays.
    fn compact(&self) -> Result<(), SeriesError> {
        let io_err = |p: &Path| {
            let p = p.to_path_buf();
            move |source| SeriesError::Io { path: p, source }
        };
        let len = fs::metadata(&self.path).map_err(io_err(&self.path))?.len();
        let data: u64 = self
            .tables
            .iter()
            .map(|t| t.flushed * t.width as u64 * 8)
            .sum();
        if (len.saturating_sub(data) as f64) <= COMPACT_THRESHOLD * data as f64 + 65_536.0 {
            return Ok(());
        }
        let tmp = crate::io::temp_path(&self.path);
        let result = (|| {
            hdf5_pure::repack(&self.path, &tmp, &hdf5_pure::RepackOptions::new())
                .map_err(|e| hdf5_error(&self.path, "compacting", e))?;
            fs::File::open(&tmp)
                .and_then(|f| f.sync_all())
                .map_err(io_err(&tmp))?;
            fs::rename(&tmp, &self.path).map_err(io_err(&self.path))
        })();
        if result.is_err() {
            // Best effort: the original error is the one worth reporting.
            let _ = fs::remove_file(&tmp);
            return result;
        }
        sync_parent(&self.path)
    }
}

/// Maps an `hdf5-pure` error to a [`SeriesError`] naming the file and the operation.
fn hdf5_error(path: &Path, what: &str, e: hdf5_pure::Error) -> SeriesError {
    match e {
        hdf5_pure::Error::Io(source) => SeriesError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => SeriesError::Hdf5 {
            path: path.to_path_buf(),
            message: format!("{what}: {other}"),
        },
    }
}

/// Declares an empty, resizable, chunked f64 dataset with its `units` attribute.
fn empty_column(ds: &mut DatasetBuilder, unit: &str) {
    ds.with_f64_data(&[])
        .with_shape(&[0])
        .with_maxshape(&[MaxExtent::Unlimited])
        .with_chunks(&[CHUNK_ROWS])
        .set_attr("units", AttrValue::String(unit.to_owned()));
}

/// Group tree of the column paths: datasets (name, column index) and subgroups, each in order of
/// first appearance.
#[derive(Default)]
struct Node {
    datasets: Vec<(String, usize)>,
    groups: Vec<(String, Node)>,
}

impl Node {
    /// Validates the columns and arranges them into groups.
    fn build(columns: &[SeriesColumn]) -> Result<Node, String> {
        if columns.is_empty() {
            return Err("at least one column is required".into());
        }
        let mut root = Node::default();
        for (index, col) in columns.iter().enumerate() {
            let parts: Vec<&str> = col.path.split('/').collect();
            if let Some(bad) = parts
                .iter()
                .find(|p| p.is_empty() || **p == "." || **p == "..")
            {
                return Err(format!(
                    "column path {:?} has an invalid component {bad:?} \
                     (expected non-empty names separated by single '/')",
                    col.path
                ));
            }
            if col.unit.is_empty() {
                return Err(format!(
                    "column {:?} has an empty unit (use \"1\" for dimensionless)",
                    col.path
                ));
            }
            let (name, groups) = parts.split_last().expect("split yields at least one part");
            let mut node = &mut root;
            for (depth, g) in groups.iter().enumerate() {
                if node.datasets.iter().any(|(d, _)| d == g) {
                    return Err(format!(
                        "column path {:?} uses {:?} as a group, but it is a column",
                        col.path,
                        groups[..=depth].join("/")
                    ));
                }
                let pos = match node.groups.iter().position(|(n, _)| n == g) {
                    Some(pos) => pos,
                    None => {
                        node.groups.push(((*g).to_owned(), Node::default()));
                        node.groups.len() - 1
                    }
                };
                node = &mut node.groups[pos].1;
            }
            if let Some(&(_, first)) = node.datasets.iter().find(|(d, _)| d == name) {
                return Err(format!(
                    "column path {:?} appears twice (columns {first} and {index})",
                    col.path
                ));
            }
            if node.groups.iter().any(|(g, _)| g == name) {
                return Err(format!(
                    "column path {:?} is also a group of other columns",
                    col.path
                ));
            }
            node.datasets.push(((*name).to_owned(), index));
        }
        Ok(root)
    }

    /// Adds this node's datasets and subgroups to `g`.
    fn fill(&self, g: &mut GroupBuilder, columns: &[SeriesColumn]) {
        for &(ref name, col) in &self.datasets {
            empty_column(g.create_dataset(name), &columns[col].unit);
        }
        for (name, node) in &self.groups {
            let mut sub = g.create_group(name);
            node.fill(&mut sub, columns);
            g.add_group(sub.finish());
        }
    }
}

/// Reads columns and root attributes back from a series file (the coupling's replay uses it;
/// h5py is the reader for everything else).
pub struct SeriesReader {
    path: PathBuf,
    file: File,
}

impl SeriesReader {
    /// Opens `path` and checks it is a series file of a schema major version this reader knows.
    pub fn open(path: &Path) -> Result<Self, SeriesError> {
        fs::metadata(path).map_err(|source| SeriesError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file = File::open(path).map_err(|e| hdf5_error(path, "opening", e))?;
        let reader = Self {
            path: path.to_path_buf(),
            file,
        };
        let schema = reader.attr("schema")?;
        let version = reader.attr("schema_version")?;
        let major = |v: &str| v.split('.').next().map(str::to_owned);
        if schema.as_deref() != Some(SCHEMA)
            || version.as_deref().and_then(major) != major(SCHEMA_VERSION)
        {
            return Err(SeriesError::Hdf5 {
                path: path.to_path_buf(),
                message: format!(
                    "not a {SCHEMA} {SCHEMA_VERSION} file (schema {schema:?}, version {version:?})"
                ),
            });
        }
        Ok(reader)
    }

    /// The root string attribute `name`, if the file has one.
    pub fn attr(&self, name: &str) -> Result<Option<String>, SeriesError> {
        let attrs = self
            .file
            .root()
            .attrs()
            .map_err(|e| hdf5_error(&self.path, "reading the root attributes", e))?;
        Ok(attrs.get(name).and_then(|a| a.as_str()).map(str::to_owned))
    }

    /// Every value of the column at `path`; `Ok(None)` if the file has no such column.
    pub fn column(&self, path: &str) -> Result<Option<Vec<f64>>, SeriesError> {
        let Ok(ds) = self.file.dataset(path) else {
            return Ok(None);
        };
        ds.read_f64()
            .map(Some)
            .map_err(|e| hdf5_error(&self.path, &format!("reading column {path}"), e))
    }
}

/// [`crate::io::write_atomic`] with the error naming `path`.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SeriesError> {
    crate::io::write_atomic(path, bytes).map_err(|source| SeriesError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// [`crate::io::sync_parent`] with the error naming `path`'s folder.
fn sync_parent(path: &Path) -> Result<(), SeriesError> {
    crate::io::sync_parent(path).map_err(|source| SeriesError::Io {
        path: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fresh, empty directory under the system temp dir, unique per test.
    fn test_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("pipesph_series_{name}_{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn col(path: &str, unit: &str) -> SeriesColumn {
        SeriesColumn {
            path: path.into(),
            unit: unit.into(),
        }
    }

    fn columns() -> Vec<SeriesColumn> {
        vec![
            col("open_boundary/time_s", "s"),
            col("open_boundary/mass_flux_in_kg_s_water", "kg/s"),
            col("probes/inlet/pressure_pa", "Pa"),
            col("probes/inlet/deep/velocity_m_s", "m/s"),
            col("energy_j", "J"),
        ]
    }

    /// Deterministic value of row `r`, column `c`.
    fn value(r: usize, c: usize) -> f64 {
        (r as f64) * 0.5 + (c as f64) * 1.0e6 + 1.0 / (1.0 + r as f64)
    }

    fn row(r: usize, n: usize) -> Vec<f64> {
        (0..n).map(|c| value(r, c)).collect()
    }

    /// Reads every column of `file` and checks it holds rows `0..rows`.
    fn check_rows(file: &hdf5_pure::File, cols: &[SeriesColumn], rows: usize) {
        for (c, column) in cols.iter().enumerate() {
            let ds = file.dataset(&column.path).unwrap();
            assert_eq!(ds.shape().unwrap(), vec![rows as u64], "{}", column.path);
            let values = ds.read_f64().unwrap();
            assert_eq!(values.len(), rows, "{}", column.path);
            if let Some(r) = (0..rows).find(|&r| values[r].to_bits() != value(r, c).to_bits()) {
                panic!(
                    "{} row {r}: read {}, wrote {}",
                    column.path,
                    values[r],
                    value(r, c)
                );
            }
        }
    }

    #[test]
    fn round_trip_values_units_and_groups() {
        let dir = test_dir("round_trip");
        let path = dir.join("series.h5");
        let cols = columns();
        let rows = 3 * CHUNK_ROWS as usize + 17;
        {
            let mut w =
                SeriesWriter::create(&path, "pipe <case>", "0.1.0-test", cols.clone()).unwrap();
            assert_eq!(w.columns(), &cols[..]);
            for r in 0..rows {
                w.push(&row(r, cols.len())).unwrap();
            }
            assert_eq!(w.rows(), rows);
            w.flush().unwrap();
            assert_eq!(w.rows(), rows);
        }
        let file = hdf5_pure::File::open(&path).unwrap();
        let root = file.root().attrs().unwrap();
        assert_eq!(root["schema"].as_str(), Some(SCHEMA));
        assert_eq!(root["schema_version"].as_str(), Some(SCHEMA_VERSION));
        assert_eq!(root["solver_version"].as_str(), Some("0.1.0-test"));
        assert_eq!(root["case"].as_str(), Some("pipe <case>"));
        check_rows(&file, &cols, rows);
        for c in &cols {
            let ds = file.dataset(&c.path).unwrap();
            assert_eq!(ds.dtype().unwrap(), hdf5_pure::DType::F64);
            assert_eq!(ds.attrs().unwrap()["units"].as_str(), Some(c.unit.as_str()));
            assert_eq!(ds.chunk_shape().unwrap(), Some(vec![CHUNK_ROWS]));
            assert_eq!(ds.maxshape().unwrap(), Some(vec![MaxExtent::Unlimited]));
        }
        let mut groups = file.root().groups().unwrap();
        groups.sort();
        assert_eq!(groups, ["open_boundary", "probes"]);
        assert_eq!(file.group("probes").unwrap().groups().unwrap(), ["inlet"]);
        assert_eq!(
            file.group("probes/inlet").unwrap().datasets().unwrap(),
            ["pressure_pa"]
        );
        assert_eq!(file.root().datasets().unwrap(), ["energy_j"]);
        // No temporary file left behind.
        let entries: Vec<_> = fs::read_dir(&dir).unwrap().collect();
        assert_eq!(entries.len(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Tables keep their own row counts; extra root attributes are written; the reader reads
    /// both back.
    #[test]
    fn tables_have_their_own_rows() {
        let dir = test_dir("tables");
        let path = dir.join("series.h5");
        let steps = vec![
            col("open_boundary/time_s", "s"),
            col("open_boundary/q", "1"),
        ];
        let messages = vec![col("coupling/inflow/window", "1")];
        {
            let mut w = SeriesWriter::create_tables(
                &path,
                "c",
                "0",
                &[("coupling_hello_v1_hex", "00ff".into())],
                vec![steps.clone(), messages.clone()],
            )
            .unwrap();
            assert_eq!(w.columns(), &steps[..]);
            for r in 0..300 {
                w.push(&[r as f64, 2.0 * r as f64]).unwrap();
                if r % 100 == 0 {
                    w.push_to(1, &[r as f64]).unwrap();
                    w.flush().unwrap();
                }
            }
            assert!(w.push_to(1, &[1.0, 2.0]).is_err());
            assert_eq!((w.rows(), w.rows_in(1)), (300, 3));
        }
        let r = SeriesReader::open(&path).unwrap();
        assert_eq!(
            r.attr("coupling_hello_v1_hex").unwrap().as_deref(),
            Some("00ff")
        );
        assert_eq!(r.attr("case").unwrap().as_deref(), Some("c"));
        assert_eq!(r.attr("nothing").unwrap(), None);
        let q = r.column("open_boundary/q").unwrap().unwrap();
        assert_eq!((q.len(), q[299]), (300, 598.0));
        assert_eq!(
            r.column("coupling/inflow/window").unwrap(),
            Some(vec![0.0, 100.0, 200.0])
        );
        assert_eq!(r.column("coupling/none").unwrap(), None);
        // A table without columns, or a built-in attribute name, is refused.
        for (attrs, tables) in [
            (vec![], vec![steps.clone(), vec![]]),
            (vec![("case", "x".to_string())], vec![steps.clone()]),
        ] {
            let e = SeriesWriter::create_tables(&path, "c", "0", &attrs, tables).unwrap_err();
            assert!(matches!(e, SeriesError::InvalidColumns { .. }), "{e}");
        }
        assert!(SeriesReader::open(&dir.join("missing.h5")).is_err());
    }

    #[test]
    fn empty_series_is_valid() {
        let dir = test_dir("empty");
        let path = dir.join("sub/series.h5");
        let cols = columns();
        drop(SeriesWriter::create(&path, "c", "v", cols.clone()).unwrap());
        let file = hdf5_pure::File::open(&path).unwrap();
        check_rows(&file, &cols, 0);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn wrong_row_length_is_an_error() {
        let dir = test_dir("row_length");
        let path = dir.join("series.h5");
        let cols = columns();
        let mut w = SeriesWriter::create(&path, "c", "v", cols.clone()).unwrap();
        w.push(&row(0, cols.len())).unwrap();
        for bad in [cols.len() - 1, cols.len() + 1, 0] {
            let err = w.push(&vec![1.0; bad]).unwrap_err();
            assert!(
                matches!(err, SeriesError::RowLength { expected, got, .. }
                    if expected == cols.len() && got == bad),
                "{err:?}"
            );
            assert!(err.to_string().contains("series.h5"), "{err}");
        }
        assert_eq!(w.rows(), 1);
        drop(w);
        check_rows(&hdf5_pure::File::open(&path).unwrap(), &cols, 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn invalid_columns_are_rejected() {
        let dir = test_dir("invalid");
        let path = dir.join("series.h5");
        let cases: Vec<Vec<SeriesColumn>> = vec![
            vec![],
            vec![col("a//b", "s")],
            vec![col("/a", "s")],
            vec![col("a/", "s")],
            vec![col("a/./b", "s")],
            vec![col("a/b", "")],
            vec![col("a/b", "s"), col("a/b", "m")],
            vec![col("a/b", "s"), col("a/b/c", "m")],
            vec![col("a/b/c", "s"), col("a/b", "m")],
        ];
        for cols in cases {
            let err = SeriesWriter::create(&path, "c", "v", cols.clone()).unwrap_err();
            assert!(
                matches!(err, SeriesError::InvalidColumns { .. }),
                "{cols:?}: {err:?}"
            );
            assert!(err.to_string().contains("series.h5"), "{err}");
            assert!(!path.exists(), "{cols:?}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn flushes_concatenate() {
        let dir = test_dir("concat");
        let path = dir.join("series.h5");
        let cols = columns();
        let n = cols.len();
        let mut w = SeriesWriter::create(&path, "c", "v", cols.clone()).unwrap();
        // Uneven batches: mid-chunk, across chunk boundaries, empty flushes.
        let mut r = 0;
        for batch in [1usize, 0, 100, 300, 0, CHUNK_ROWS as usize, 7] {
            for _ in 0..batch {
                w.push(&row(r, n)).unwrap();
                r += 1;
            }
            w.flush().unwrap();
            assert_eq!(w.rows(), r);
        }
        drop(w);
        check_rows(&hdf5_pure::File::open(&path).unwrap(), &cols, r);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn drop_without_flush_keeps_everything() {
        let dir = test_dir("drop");
        let path = dir.join("series.h5");
        let cols = columns();
        let n = cols.len();
        let rows = 2 * CHUNK_ROWS as usize + 5;
        {
            let mut w = SeriesWriter::create(&path, "c", "v", cols.clone()).unwrap();
            for r in 0..100 {
                w.push(&row(r, n)).unwrap();
            }
            w.flush().unwrap();
            for r in 100..rows {
                w.push(&row(r, n)).unwrap();
            }
        }
        check_rows(&hdf5_pure::File::open(&path).unwrap(), &cols, rows);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn flushed_rows_survive_a_crash() {
        // A copy of the bytes taken while the writer is alive is what a killed process leaves.
        let dir = test_dir("crash");
        let path = dir.join("series.h5");
        let cols = columns();
        let n = cols.len();
        let mut w = SeriesWriter::create(&path, "c", "v", cols.clone()).unwrap();
        let snapshot = || hdf5_pure::File::from_bytes(fs::read(&path).unwrap()).unwrap();
        check_rows(&snapshot(), &cols, 0);
        let mut r = 0;
        for batch in [10usize, CHUNK_ROWS as usize, 1000] {
            for _ in 0..batch {
                w.push(&row(r, n)).unwrap();
                r += 1;
            }
            // Buffered rows are not in the file yet.
            check_rows(&snapshot(), &cols, r - batch);
            w.flush().unwrap();
            check_rows(&snapshot(), &cols, r);
        }
        // Rows pushed after the last flush are lost by a crash, the flushed ones are not.
        for k in 0..5 {
            w.push(&row(r + k, n)).unwrap();
        }
        let crashed = dir.join("crashed.h5");
        fs::copy(&path, &crashed).unwrap();
        check_rows(&hdf5_pure::File::open(&crashed).unwrap(), &cols, r);
        drop(w);
        check_rows(&hdf5_pure::File::open(&path).unwrap(), &cols, r + 5);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn drop_compacts_dead_space() {
        let dir = test_dir("compact");
        let path = dir.join("series.h5");
        let cols = columns();
        let n = cols.len();
        let rows = 300;
        let mut w = SeriesWriter::create(&path, "c", "v", cols.clone()).unwrap();
        for r in 0..rows {
            w.push(&row(r, n)).unwrap();
            w.flush().unwrap();
        }
        // One dead chunk per column per flush while the writer is alive.
        let live = fs::metadata(&path).unwrap().len();
        let data = (rows * n * 8) as u64;
        assert!(live > 20 * data, "live file {live} B, data {data} B");
        drop(w);
        let packed = fs::metadata(&path).unwrap().len();
        assert!(packed < live / 10, "compacted {packed} B from {live} B");
        let file = hdf5_pure::File::open(&path).unwrap();
        assert_eq!(
            file.root().attrs().unwrap()["schema"].as_str(),
            Some(SCHEMA)
        );
        check_rows(&file, &cols, rows);
        for c in &cols {
            let ds = file.dataset(&c.path).unwrap();
            assert_eq!(ds.attrs().unwrap()["units"].as_str(), Some(c.unit.as_str()));
            assert_eq!(ds.chunk_shape().unwrap(), Some(vec![CHUNK_ROWS]));
            assert_eq!(ds.maxshape().unwrap(), Some(vec![MaxExtent::Unlimited]));
        }
        let entries: Vec<_> = fs::read_dir(&dir).unwrap().collect();
        assert_eq!(entries.len(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn create_replaces_an_existing_file() {
        let dir = test_dir("replace");
        let path = dir.join("series.h5");
        fs::write(&path, b"not an HDF5 file").unwrap();
        let cols = vec![col("a/x", "m")];
        {
            let mut w = SeriesWriter::create(&path, "c", "v", cols.clone()).unwrap();
            w.push(&[value(0, 0)]).unwrap();
        }
        check_rows(&hdf5_pure::File::open(&path).unwrap(), &cols, 1);
        // A second run replaces the first one's file, even with other columns.
        let cols2 = columns();
        drop(SeriesWriter::create(&path, "c", "v", cols2.clone()).unwrap());
        let file = hdf5_pure::File::open(&path).unwrap();
        check_rows(&file, &cols2, 0);
        assert!(file.dataset("a/x").is_err());
        let entries: Vec<_> = fs::read_dir(&dir).unwrap().collect();
        assert_eq!(entries.len(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writer_is_send() {
        fn assert_send<T: Send>() {}
        assert_send::<SeriesWriter>();
    }
}
