//! Checkpoints: the complete state of a run at an output time, from which `pipesph run CASE
//! --restart RUN_DIR|FILE` continues bit for bit.
//!
//! # What a checkpoint holds
//!
//! Every particle column in the store's order (positions and densities `f64`, velocities,
//! pressures and masses `f32`, phase, kind, id: the order matters, since it is the order of
//! every neighbour sum), the solver's clock (time, step, last time step, neighbour builds, the
//! step of the last Morton sort), the open boundary's counters (next particle id, every
//! cumulative crossing total, the inflow plane's row pressures), and the resolved case as
//! `case.toml` renders it. Nothing else carries from one step to the next but the neighbour
//! rows. At an output time they are rebuilt at the next step in the uninterrupted run too
//! ([`Solver::invalidate_neighbours`](crate::solver::Solver::invalidate_neighbours)); a
//! checkpoint between output times (a stop request: SIGTERM at a cluster's time limit) carries
//! what the rows were built from (the positions and kinds of the last build, and the share of
//! the skin used), and the restart builds the same rows. Rows differing only by candidates
//! beyond the support would change no term but the order of the sums, and with it the last
//! bits; either way the restarted run is identical to the uninterrupted one.
//!
//! # Format (version 1)
//!
//! ```text
//! MAGIC (b"PIPESPH-CHECKPOINT\n")
//! u64 LE  header length H
//! H bytes JSON header (CheckpointHeader: schema, version, case, clock, counters, columns)
//! the columns' little-endian bytes, in header order
//! u64 LE  FNV-1a 64 of every byte before it
//! ```
//!
//! Files are `DIR/checkpoints/checkpoint_<step>.ckpt`, written to a temporary name, fsynced
//! and renamed, so a reader never sees a torn one; the last [`KEEP`] are kept. The latest
//! checkpoint of a directory is the one of the highest step whose checksum holds.

use crate::boundaries::open::BoundaryTotals;
use crate::particles::{ColumnImage, Particles};
use std::path::{Path, PathBuf};

/// First bytes of every checkpoint.
pub const MAGIC: &[u8] = b"PIPESPH-CHECKPOINT\n";
/// Format version.
pub const VERSION: u32 = 1;
/// Checkpoints kept per run directory (older ones are removed after a new one is written).
pub const KEEP: usize = 2;
/// Subdirectory of the run directory.
pub const DIR: &str = "checkpoints";

/// The solver's clock.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Clock {
    /// Simulated time [s].
    pub time_s: f64,
    /// Steps taken.
    pub step: u64,
    /// Last time step [s].
    pub dt_s: f64,
    /// Neighbour builds so far.
    pub builds: u64,
    /// Step of the last Morton sort.
    pub sorted_at_step: Option<u64>,
    /// The share of the Verlet skin the rows have used [m], when the checkpoint carries what
    /// the rows were built from ([`BUILT_AT_COLUMN`], [`BUILT_KIND_COLUMN`]: a checkpoint
    /// between output times, at a stop request); absent when the rows are rebuilt at the next
    /// step anyway.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin_used_m: Option<f64>,
}

/// The open boundary's counters (its row pressures travel as a column).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OpenCounters {
    /// Next free particle id.
    pub next_id: i64,
    /// Cumulative crossings.
    pub totals: BoundaryTotals,
}

/// One column's entry in the header.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct ColumnEntry {
    name: String,
    type_name: String,
    bytes: usize,
}

/// The JSON header.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Header {
    schema: String,
    version: u32,
    solver_version: String,
    dimension: usize,
    /// The resolved case as `case.toml` holds it.
    case_toml: String,
    /// The case's end time [s] (a restart may change it).
    end_s: f64,
    clock: Clock,
    open: Option<OpenCounters>,
    particles: usize,
    columns: Vec<ColumnEntry>,
    /// What the run has observed so far (validation sums, samples, series rows); see
    /// [`Checkpoint::run_record`].
    #[serde(default)]
    run_record: Option<serde_json::Value>,
}

/// A run's state at one moment.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The file it was read from (empty before it is written).
    pub path: PathBuf,
    /// Dimension of the run.
    pub dimension: usize,
    /// The resolved case as `case.toml` renders it.
    pub case_toml: String,
    /// The case's end time [s].
    pub end_s: f64,
    /// The clock.
    pub clock: Clock,
    /// The open boundary's counters, for an open-boundary case.
    pub open: Option<OpenCounters>,
    /// Number of particles.
    pub particles: usize,
    /// The particle columns, then `open_row_pressure_pa` for an open-boundary case.
    pub columns: Vec<ColumnImage>,
    /// What the run loop has observed up to the checkpoint (its validation monitors, samples
    /// and the rows of `series.h5`), so that a restarted run's `summary.json` and series are the
    /// uninterrupted run's; opaque here (`crate::run` writes and reads it).
    pub run_record: Option<serde_json::Value>,
}

/// Stem of the columns holding the positions the neighbour rows were built from
/// (`neighbours_built_at_pos_m_<axis>`, f64).
pub const BUILT_AT_COLUMN: &str = "neighbours_built_at_pos_m";

/// Name of the column holding the kinds the neighbour rows were built from (u8).
pub const BUILT_KIND_COLUMN: &str = "neighbours_built_kind";

/// Name of the open boundary's row-pressure column.
pub const ROW_PRESSURE_COLUMN: &str = "open_row_pressure_pa";

/// Name of the open boundary's column holding the absorbing inlet's running mean [p̄ Pa, t s].
pub const INLET_MEAN_COLUMN: &str = "open_inlet_mean";

impl Checkpoint {
    /// The particle store of the checkpoint.
    pub fn particles<const D: usize>(&self) -> Result<Particles<D>, CheckpointError> {
        if self.dimension != D {
            return Err(self.format(format!(
                "the checkpoint is {}-D, the case {D}-D",
                self.dimension
            )));
        }
        Particles::from_column_images(&self.columns, self.particles).map_err(|m| self.format(m))
    }

    /// The positions and kinds the neighbour rows were built from, when the checkpoint
    /// carries them ([`Clock::skin_used_m`]).
    #[allow(clippy::type_complexity)]
    pub fn rows_built_from<const D: usize>(
        &self,
    ) -> Result<Option<([Vec<f64>; D], Vec<u8>)>, CheckpointError> {
        let find = |name: &str| self.columns.iter().find(|c| c.name == name);
        let Some(kind) = find(BUILT_KIND_COLUMN) else {
            return Ok(None);
        };
        if kind.type_name != "u8" || kind.bytes.len() != self.particles {
            return Err(self.format(format!("column {BUILT_KIND_COLUMN} is malformed")));
        }
        let mut at: [Vec<f64>; D] = std::array::from_fn(|_| Vec::new());
        for (a, axis) in at.iter_mut().enumerate() {
            let name = format!("{BUILT_AT_COLUMN}_{a}");
            match find(&name) {
                Some(c) if c.type_name == "f64" && c.bytes.len() == 8 * self.particles => {
                    *axis = c
                        .bytes
                        .chunks_exact(8)
                        .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
                        .collect();
                }
                _ => return Err(self.format(format!("column {name} is missing or malformed"))),
            }
        }
        Ok(Some((at, kind.bytes.clone())))
    }

    /// The open boundary's row pressures [Pa] (NaN for a row without ghosts).
    pub fn row_pressures_pa(&self) -> Result<Vec<f64>, CheckpointError> {
        let Some(c) = self.columns.iter().find(|c| c.name == ROW_PRESSURE_COLUMN) else {
            return Ok(Vec::new());
        };
        if c.type_name != "f64" || !c.bytes.len().is_multiple_of(8) {
            return Err(self.format(format!("column {ROW_PRESSURE_COLUMN} is malformed")));
        }
        Ok(c.bytes
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect())
    }

    /// The absorbing inlet's running mean, if the checkpoint holds one (older ones do not).
    pub fn inlet_mean(
        &self,
    ) -> Result<Option<crate::boundaries::open::InletMean>, CheckpointError> {
        let Some(c) = self.columns.iter().find(|c| c.name == INLET_MEAN_COLUMN) else {
            return Ok(None);
        };
        if c.type_name != "f64" || c.bytes.len() != 16 {
            return Err(self.format(format!("column {INLET_MEAN_COLUMN} is malformed")));
        }
        let value =
            |k: usize| f64::from_le_bytes(c.bytes[8 * k..8 * k + 8].try_into().expect("8 bytes"));
        Ok(Some(crate::boundaries::open::InletMean {
            pressure_pa: value(0),
            time_s: value(1),
        }))
    }

    fn format(&self, message: String) -> CheckpointError {
        CheckpointError::Format {
            path: self.path.clone(),
            message,
        }
    }
}

/// A checkpoint that cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Filesystem error.
    #[error("{}: {source}", .path.display())]
    Io {
        /// File or directory concerned.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Not a usable checkpoint.
    #[error("{}: {message}", .path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// FNV-1a, 64 bits: detects a truncated or altered file (not an attacker).
fn fnv1a(bytes: &[u8]) -> u64 {
    fnv1a_continue(FNV1A_OFFSET, bytes)
}

/// The FNV-1a offset basis (the hash of no bytes).
const FNV1A_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a of the bytes hashed to `h` followed by `bytes`.
fn fnv1a_continue(h: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(h, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// File name of the checkpoint at `step`.
pub fn file_name(step: u64) -> String {
    format!("checkpoint_{step:012}.ckpt")
}

/// The bytes of a checkpoint file.
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let mut out = Vec::new();
    encode_to(c, &mut out).expect("writing into memory does not fail");
    out
}

/// Writes the bytes of [`encode`] to `w` as they are made (the file is never held whole in
/// memory beside the state).
pub fn encode_to(c: &Checkpoint, w: &mut impl std::io::Write) -> std::io::Result<()> {
    let header = Header {
        schema: "pipesph.checkpoint".into(),
        version: VERSION,
        solver_version: crate::SOLVER_VERSION.into(),
        dimension: c.dimension,
        case_toml: c.case_toml.clone(),
        end_s: c.end_s,
        clock: c.clock.clone(),
        open: c.open.clone(),
        particles: c.particles,
        columns: c
            .columns
            .iter()
            .map(|col| ColumnEntry {
                name: col.name.clone(),
                type_name: col.type_name.clone(),
                bytes: col.bytes.len(),
            })
            .collect(),
        run_record: c.run_record.clone(),
    };
    let json = serde_json::to_vec(&header).expect("the header serialises");
    let mut sum = FNV1A_OFFSET;
    let mut put = |bytes: &[u8]| -> std::io::Result<()> {
        sum = fnv1a_continue(sum, bytes);
        w.write_all(bytes)
    };
    put(MAGIC)?;
    put(&(json.len() as u64).to_le_bytes())?;
    put(&json)?;
    for col in &c.columns {
        put(&col.bytes)?;
    }
    w.write_all(&sum.to_le_bytes())
}

/// A checkpoint from the bytes of a file (`path` for messages).
pub fn decode(bytes: &[u8], path: &Path) -> Result<Checkpoint, CheckpointError> {
    let bad = |message: &str| CheckpointError::Format {
        path: path.to_path_buf(),
        message: message.to_owned(),
    };
    if bytes.len() < MAGIC.len() + 16 || &bytes[..MAGIC.len()] != MAGIC {
        return Err(bad("not a pipesph checkpoint"));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
        return Err(bad("checksum mismatch: the file is truncated or damaged"));
    }
    let mut at = MAGIC.len();
    let header_len = u64::from_le_bytes(body[at..at + 8].try_into().expect("8 bytes"));
    at += 8;
    let header_end = usize::try_from(header_len)
        .ok()
        .and_then(|n| at.checked_add(n))
        .filter(|&end| end <= body.len())
        .ok_or_else(|| bad("header length beyond the file"))?;
    let header: Header =
        serde_json::from_slice(&body[at..header_end]).map_err(|e| bad(&format!("header: {e}")))?;
    if header.schema != "pipesph.checkpoint" || header.version != VERSION {
        return Err(bad(&format!(
            "schema {} version {}, this solver reads pipesph.checkpoint version {VERSION}",
            header.schema, header.version
        )));
    }
    at = header_end;
    let mut columns = Vec::with_capacity(header.columns.len());
    for entry in &header.columns {
        let end = at
            .checked_add(entry.bytes)
            .filter(|&end| end <= body.len())
            .ok_or_else(|| bad(&format!("column {} beyond the file", entry.name)))?;
        columns.push(ColumnImage {
            name: entry.name.clone(),
            type_name: entry.type_name.clone(),
            bytes: body[at..end].to_vec(),
        });
        at = end;
    }
    if at != body.len() {
        return Err(bad("bytes after the last column"));
    }
    Ok(Checkpoint {
        path: path.to_path_buf(),
        dimension: header.dimension,
        case_toml: header.case_toml,
        end_s: header.end_s,
        clock: header.clock,
        open: header.open,
        particles: header.particles,
        columns,
        run_record: header.run_record,
    })
}

/// Writes `c` into `run_dir/checkpoints/` atomically and removes all but the newest [`KEEP`].
pub fn write(run_dir: &Path, c: &Checkpoint) -> Result<PathBuf, CheckpointError> {
    let dir = run_dir.join(DIR);
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CheckpointError::Io { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let path = dir.join(file_name(c.clock.step));
    crate::io::write_atomic_with(&path, |f| {
        let mut w = std::io::BufWriter::new(f);
        encode_to(c, &mut w)?;
        std::io::Write::flush(&mut w)
    })
    .map_err(io(&path))?;
    let mut all = list(&dir).map_err(io(&dir))?;
    all.sort();
    let stale = all.len().saturating_sub(KEEP);
    for old in &all[..stale] {
        // A checkpoint that cannot be removed costs disk, not correctness.
        let _ = std::fs::remove_file(old);
    }
    Ok(path)
}

/// The checkpoint files of a `checkpoints` folder.
fn list(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("checkpoint_") && name.ends_with(".ckpt") {
            out.push(path);
        }
    }
    Ok(out)
}

/// Reads a checkpoint: `path` is a checkpoint file, or a run directory (its latest valid
/// checkpoint; a damaged newer one is skipped with a note on stderr).
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    read_where(path, |_| Ok(()))
}

/// The run folder a checkpoint file lies in (`RUN/checkpoints/FILE`).
pub fn run_folder_of(checkpoint_file: &Path) -> Option<&Path> {
    checkpoint_file.parent().and_then(Path::parent)
}

/// The bytes of `path` if it is a regular file (after symbolic links): a FIFO would block the
/// read forever and a device (`/dev/zero`) fill the memory; either is an `InvalidInput` error.
fn read_regular(path: &Path) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a checkpoint is one; this is a FIFO, a device or a socket)",
        ));
    }
    std::fs::read(path)
}

/// As [`read`], with checkpoints that `usable` refuses (its reason) treated like damaged ones:
/// a run directory gives its latest usable checkpoint, a file is refused.
pub fn read_where(
    path: &Path,
    usable: impl Fn(&Checkpoint) -> Result<(), String>,
) -> Result<Checkpoint, CheckpointError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| CheckpointError::Io { path: p, source }
    };
    let checked = |bytes: &[u8], file: &Path| {
        let c = decode(bytes, file)?;
        usable(&c).map_err(|message| CheckpointError::Format {
            path: file.to_path_buf(),
            message,
        })?;
        Ok(c)
    };
    if !path.is_dir() {
        let bytes = read_regular(path).map_err(io(path))?;
        return checked(&bytes, path);
    }
    let dir = path.join(DIR);
    let mut all = list(&dir).map_err(io(&dir))?;
    all.sort();
    let mut last_error = None;
    for file in all.iter().rev() {
        let bytes = match read_regular(file) {
            Ok(b) => Ok(b),
            // Not a checkpoint at all (a FIFO, a device): passed over like a damaged one.
            Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => {
                Err(CheckpointError::Format {
                    path: file.clone(),
                    message: e.to_string(),
                })
            }
            Err(e) => return Err(io(file)(e)),
        };
        match bytes.and_then(|b| checked(&b, file)) {
            Ok(c) => return Ok(c),
            Err(e) => {
                log::warn!("skipping {e}");
                last_error = Some(e);
            }
        }
    }
    Err(last_error.unwrap_or(CheckpointError::Format {
        path: dir,
        message: "no checkpoint in this run directory".into(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::ParticleRecord;

    fn sample() -> Checkpoint {
        let mut p = Particles::<2>::default();
        for i in 0..5 {
            p.push(ParticleRecord {
                pos_m: [i as f64 * 0.1, 1.0 / 3.0],
                vel_m_s: [f64::MIN_POSITIVE, -0.0],
                rho_kg_m3: 1000.0 + i as f64,
                p_pa: 1.0e5,
                mass_kg: 0.01,
                phase: (i % 2) as u8,
                kind: 0,
                id: 10 + i,
            });
        }
        let mut columns = p.column_images();
        columns.push(ColumnImage {
            name: ROW_PRESSURE_COLUMN.into(),
            type_name: "f64".into(),
            bytes: [f64::NAN, 2.5]
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect(),
        });
        Checkpoint {
            path: PathBuf::new(),
            dimension: 2,
            case_toml: "name = \"x\"\n".into(),
            end_s: 0.1,
            clock: Clock {
                time_s: 0.05,
                step: 123,
                dt_s: 1.0e-4,
                builds: 7,
                sorted_at_step: Some(100),
                skin_used_m: None,
            },
            open: Some(OpenCounters {
                next_id: 15,
                totals: BoundaryTotals {
                    mass_in_kg: vec![0.1 + 0.2],
                    // Read back 1 ulp off by serde_json without `float_roundtrip`.
                    mass_into_fluid_kg: vec![13.305531769990923, 13.90000072494149],
                    spawned: 3,
                    ..BoundaryTotals::default()
                },
            }),
            particles: 5,
            columns,
            run_record: Some(serde_json::json!({ "samples": [0.1 + 0.2, 1.0e-300] })),
        }
    }

    #[test]
    fn a_checkpoint_round_trips_bit_for_bit_and_refuses_damage() {
        let c = sample();
        let bytes = encode(&c);
        let back = decode(&bytes, Path::new("c.ckpt")).unwrap();
        assert_eq!(back.particles::<2>().unwrap(), c.particles::<2>().unwrap());
        assert_eq!(
            (back.clock.clone(), back.open.clone()),
            (c.clock.clone(), c.open.clone())
        );
        let rows = back.row_pressures_pa().unwrap();
        assert!(rows[0].is_nan() && rows[1] == 2.5);
        assert!(back.particles::<3>().is_err());
        for damaged in [
            bytes[..bytes.len() - 1].to_vec(),
            {
                let mut b = bytes.clone();
                b[bytes.len() / 2] ^= 1;
                b
            },
            b"nothing".to_vec(),
        ] {
            let e = decode(&damaged, Path::new("c.ckpt"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("c.ckpt: "), "{e}");
        }
    }

    #[test]
    fn the_latest_valid_checkpoint_is_read_and_old_ones_are_removed() {
        let dir = std::env::temp_dir().join(format!("pipesph_ckpt_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut c = sample();
        for step in [10, 20, 30] {
            c.clock.step = step;
            write(&dir, &c).unwrap();
        }
        let files = list(&dir.join(DIR)).unwrap();
        assert_eq!(files.len(), KEEP);
        assert_eq!(read(&dir).unwrap().clock.step, 30);
        // A damaged newest one is skipped.
        std::fs::write(
            dir.join(DIR).join(file_name(40)),
            b"PIPESPH-CHECKPOINT\ntorn",
        )
        .unwrap();
        assert_eq!(read(&dir).unwrap().clock.step, 30);
        let empty = dir.join("empty");
        std::fs::create_dir_all(empty.join(DIR)).unwrap();
        assert!(read(&empty)
            .unwrap_err()
            .to_string()
            .contains("no checkpoint"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
