//! The record of every coupling message in `DIR/series.h5`, and the replay of a run from it
//! without the partner (`pipesph run CASE --replay DIR`).
//!
//! # What is recorded
//!
//! Every message the solver takes or sends, in the order it does so:
//!
//! | table (group of `series.h5`) | one row per | columns |
//! |---|---|---|
//! | `coupling/inflow` | inflow message taken off the inlet services, valid or rejected | `solver_window`, `rejection_code`, `has_bulk`, `first_point`, `points`, the `MsgHeaderV1` fields, the `BulkStateV1` fields prefixed `bulk_` |
//! | `coupling/inflow_points` | point of an inflow profile | `message` (its row in `coupling/inflow`), the `ProfilePointV1` fields |
//! | `coupling/outflow` | outflow message published (INITIAL, every window, FINAL, ABORT) | as `coupling/inflow` (`rejection_code` 0) |
//! | `coupling/outflow_points` | point of an outflow profile | as `coupling/inflow_points` |
//! | `coupling/status` | heartbeat the solver published | the `MsgHeaderV1` fields and the numeric `StatusV1` fields |
//!
//! `solver_window` is the window the solver was computing when it took the message (for an
//! inflow message: which is what makes a free-running run replayable), `rejection_code` the
//! [`pipesph_interfaces::rejection_code`] of a rejected message (0: accepted), `points` the
//! points actually received (a hostile message may announce another count in `n_points`).
//! Array fields become one column per element (`phase_fraction_0` ...); every value is an
//! `f64` (exact for every field, except `wall_clock_ns`, which rounds to about 256 ns). Units
//! come from the field names' suffixes. The partner's `HelloV1` and the solver's `WelcomeV1`
//! are the root attributes `coupling_hello_v1_hex` and `coupling_welcome_v1_hex`: the structs'
//! bytes in hexadecimal (Python: `HelloV1.from_buffer_copy(bytes.fromhex(attr.decode()))`, h5py
//! returning the attribute as bytes).
//!
//! The record is written with the rest of the series (at every output time, every 1000 steps
//! and at the end), so a run killed mid-way keeps the messages up to its last flush.
//!
//! # Replay
//!
//! [`ReplayLink`] is a [`Link`] that answers the handshake with the recorded Hello and hands
//! the recorded inflow messages back in their order, each once the solver has reached the
//! window it was taken in, never waiting. Rejected messages are replayed too (and rejected
//! again). When the record holds nothing more for the window the solver waits for, the
//! partner counts as lost, as it was in the recorded run. Each outflow message the replay
//! publishes is compared with the recorded one; `summary.json` `coupling.replay` reports how
//! many matched bit for bit and the largest differences.
//!
//! # A restarted run's record
//!
//! A coupled run restarted at the start of window k keeps the record up to the end of window
//! k − 1 (the rows the checkpoint counts) and appends its own: the new partner's `INITIAL`
//! message of window k, the solver's `INITIAL` outflow at t_k, then the windows. A replay from
//! the start takes that `INITIAL` inflow as window k's start value, as the restarted run did
//! ([`Link::restarted_at`]), and skips the `INITIAL` outflow in its comparison.

use super::{CouplingError, InflowMessage, Link};
use crate::io::series::{SeriesColumn, SeriesError, SeriesReader, SeriesWriter};
use pipesph_interfaces::{
    flag, rejection_code, BulkStateV1, HelloV1, MsgHeaderV1, Payload, ProfilePointV1, StatusV1,
    WelcomeV1,
};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Root attribute holding the partner's Hello (hexadecimal bytes).
pub const HELLO_ATTR: &str = "coupling_hello_v1_hex";
/// Root attribute holding the solver's Welcome (hexadecimal bytes).
pub const WELCOME_ATTR: &str = "coupling_welcome_v1_hex";

/// The record's tables, in the order [`tables`] lists them.
const INFLOW: usize = 0;
const INFLOW_POINTS: usize = 1;
const OUTFLOW: usize = 2;
const OUTFLOW_POINTS: usize = 3;
const STATUS: usize = 4;
/// Groups of the tables, in table order.
const GROUPS: [&str; 5] = [
    "coupling/inflow",
    "coupling/inflow_points",
    "coupling/outflow",
    "coupling/outflow_points",
    "coupling/status",
];
/// Columns of a message row before the header's.
const MESSAGE_COLUMNS: [&str; 5] = [
    "solver_window",
    "rejection_code",
    "has_bulk",
    "first_point",
    "points",
];

/// One message as the solver took or sent it.
#[derive(Clone, Debug, PartialEq)]
pub enum Recorded {
    /// An inflow message taken off the inlet services.
    Inflow {
        /// The window the solver was computing.
        solver_window: u64,
        /// 0: accepted; else the rejection code.
        rejection_code: u16,
        /// The message.
        message: InflowMessage,
    },
    /// An outflow message published.
    Outflow {
        /// The profile's header.
        header: MsgHeaderV1,
        /// The profile.
        points: Vec<ProfilePointV1>,
        /// The bulk state.
        bulk: BulkStateV1,
    },
    /// A heartbeat published.
    Status {
        /// The header.
        header: MsgHeaderV1,
        /// The status.
        status: StatusV1,
    },
}

/// Unit of a field from its name's suffix (the interface's naming rule).
fn unit_of(field: &str) -> &'static str {
    const SUFFIXES: [(&str, &str); 9] = [
        ("_kg_m3", "kg/m^3"),
        ("_kg_s", "kg/s"),
        ("_m3_s", "m^3/s"),
        ("_m_s", "m/s"),
        ("_pa", "Pa"),
        ("_ns", "ns"),
        ("_k", "K"),
        ("_s", "s"),
        ("_m", "m"),
    ];
    SUFFIXES
        .iter()
        .find(|(suffix, _)| field.ends_with(suffix))
        .map_or("1", |(_, unit)| unit)
}

/// Whether a field of `T` is text (not recorded as columns).
fn is_text<T: Payload>(field: &str) -> bool {
    T::FIELDS
        .iter()
        .any(|f| f.name == field && f.rust_type.contains("u8"))
}

fn columns_of<T: Payload>(group: &str, prefix: &str) -> Vec<SeriesColumn> {
    T::value_names()
        .into_iter()
        .filter(|(_, field)| !is_text::<T>(field))
        .map(|(name, field)| SeriesColumn {
            path: format!("{group}/{prefix}{name}"),
            unit: unit_of(field).into(),
        })
        .collect()
}

fn plain(group: &str, names: &[&str]) -> Vec<SeriesColumn> {
    names
        .iter()
        .map(|n| SeriesColumn {
            path: format!("{group}/{n}"),
            unit: "1".into(),
        })
        .collect()
}

/// The record's tables (append them to the series' own; [`Recorder::new`] takes the index of
/// the first).
pub fn tables() -> Vec<Vec<SeriesColumn>> {
    let message = |group: &str| {
        let mut c = plain(group, &MESSAGE_COLUMNS);
        c.extend(columns_of::<MsgHeaderV1>(group, ""));
        c.extend(columns_of::<BulkStateV1>(group, "bulk_"));
        c
    };
    let points = |group: &str| {
        let mut c = plain(group, &["message"]);
        c.extend(columns_of::<ProfilePointV1>(group, ""));
        c
    };
    let mut status = columns_of::<MsgHeaderV1>(GROUPS[STATUS], "");
    status.extend(columns_of::<StatusV1>(GROUPS[STATUS], ""));
    vec![
        message(GROUPS[INFLOW]),
        points(GROUPS[INFLOW_POINTS]),
        message(GROUPS[OUTFLOW]),
        points(GROUPS[OUTFLOW_POINTS]),
        status,
    ]
}

/// The handshake as root attributes of the series file.
pub fn handshake_attrs(hello: &HelloV1, welcome: &WelcomeV1) -> Vec<(&'static str, String)> {
    vec![
        (HELLO_ATTR, hex(&hello.to_le_bytes())),
        (WELCOME_ATTR, hex(&welcome.to_le_bytes())),
    ]
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Option<Vec<u8>> {
    if !text.len().is_multiple_of(2) || !text.is_ascii() {
        return None;
    }
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).ok())
        .collect()
}

/// Writes [`Recorded`] messages into the record's tables of a series file.
#[derive(Debug)]
pub struct Recorder {
    first_table: usize,
    row: Vec<f64>,
}

impl Recorder {
    /// A recorder for tables `first_table..first_table + 5` of the series (as [`tables`]).
    pub fn new(first_table: usize) -> Self {
        Self {
            first_table,
            row: Vec::new(),
        }
    }

    /// Buffers the messages as rows of the series (written at its next flush).
    pub fn write(
        &mut self,
        series: &mut SeriesWriter,
        messages: impl IntoIterator<Item = Recorded>,
    ) -> Result<(), SeriesError> {
        for m in messages {
            match m {
                Recorded::Inflow {
                    solver_window,
                    rejection_code,
                    message,
                } => self.message(
                    series,
                    INFLOW,
                    [solver_window as f64, rejection_code as f64],
                    &message.header,
                    &message.points,
                    message.bulk.as_ref(),
                )?,
                Recorded::Outflow {
                    header,
                    points,
                    bulk,
                } => self.message(
                    series,
                    OUTFLOW,
                    [header.window as f64, 0.0],
                    &header,
                    &points,
                    Some(&bulk),
                )?,
                Recorded::Status { header, status } => {
                    self.row.clear();
                    header.to_values(&mut self.row);
                    let mut values = Vec::new();
                    status.to_values(&mut values);
                    let names = StatusV1::value_names();
                    self.row.extend(
                        names
                            .iter()
                            .zip(values)
                            .filter(|((_, field), _)| !is_text::<StatusV1>(field))
                            .map(|(_, v)| v),
                    );
                    series.push_to(self.first_table + STATUS, &self.row)?;
                }
            }
        }
        Ok(())
    }

    fn message(
        &mut self,
        series: &mut SeriesWriter,
        table: usize,
        [solver_window, rejection_code]: [f64; 2],
        header: &MsgHeaderV1,
        points: &[ProfilePointV1],
        bulk: Option<&BulkStateV1>,
    ) -> Result<(), SeriesError> {
        let message_row = series.rows_in(self.first_table + table) as f64;
        let first_point = series.rows_in(self.first_table + table + 1) as f64;
        self.row.clear();
        self.row.extend([
            solver_window,
            rejection_code,
            bulk.is_some() as u8 as f64,
            first_point,
            points.len() as f64,
        ]);
        header.to_values(&mut self.row);
        bulk.copied()
            .unwrap_or(BulkStateV1::ZEROED)
            .to_values(&mut self.row);
        series.push_to(self.first_table + table, &self.row)?;
        for p in points {
            self.row.clear();
            self.row.push(message_row);
            p.to_values(&mut self.row);
            series.push_to(self.first_table + table + 1, &self.row)?;
        }
        Ok(())
    }
}

/// A recorded run's coupling messages, read back for a replay.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// The file read.
    pub path: PathBuf,
    /// The partner's Hello.
    pub hello: HelloV1,
    /// The solver's Welcome.
    pub welcome: WelcomeV1,
    /// Inflow messages in the order taken: (solver window, rejection code, message).
    pub inflow: Vec<(u64, u16, InflowMessage)>,
    /// Outflow messages in the order published: header, points, bulk state.
    pub outflow: Vec<(MsgHeaderV1, Vec<ProfilePointV1>, BulkStateV1)>,
}

/// Why a record cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The series file cannot be read.
    #[error("{0}")]
    Series(#[from] SeriesError),
    /// The file holds no usable record.
    #[error("{}: {message}", .path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Reads the record of a run: `path` is its output directory or its `series.h5`.
pub fn read(path: &Path) -> Result<Record, RecordError> {
    let file = if path.is_dir() {
        path.join("series.h5")
    } else {
        path.to_path_buf()
    };
    let bad = |message: String| RecordError::Format {
        path: file.clone(),
        message,
    };
    let series = SeriesReader::open(&file)?;
    let handshake = |name: &str| -> Result<Vec<u8>, RecordError> {
        let text = series.attr(name)?.ok_or_else(|| {
            bad(format!(
                "no attribute {name}: not the record of a coupled run"
            ))
        })?;
        unhex(&text).ok_or_else(|| bad(format!("attribute {name} is not hexadecimal")))
    };
    let hello = HelloV1::from_le_bytes(&handshake(HELLO_ATTR)?)
        .ok_or_else(|| bad(format!("attribute {HELLO_ATTR} is not a HelloV1")))?;
    let welcome = WelcomeV1::from_le_bytes(&handshake(WELCOME_ATTR)?)
        .ok_or_else(|| bad(format!("attribute {WELCOME_ATTR} is not a WelcomeV1")))?;
    let all = tables();
    let inflow_rows = read_table(&series, &all[INFLOW], &bad)?;
    let inflow_points = read_table(&series, &all[INFLOW_POINTS], &bad)?;
    let outflow_rows = read_table(&series, &all[OUTFLOW], &bad)?;
    let outflow_points = read_table(&series, &all[OUTFLOW_POINTS], &bad)?;
    let mut inflow = Vec::with_capacity(inflow_rows.len());
    for (i, row) in inflow_rows.iter().enumerate() {
        let (solver_window, code, header, points, bulk) =
            message(row, &inflow_points, i, GROUPS[INFLOW], &bad)?;
        inflow.push((
            solver_window,
            code,
            InflowMessage {
                header,
                points,
                bulk,
            },
        ));
    }
    let mut outflow = Vec::with_capacity(outflow_rows.len());
    for (i, row) in outflow_rows.iter().enumerate() {
        let (_, _, header, points, bulk) = message(row, &outflow_points, i, GROUPS[OUTFLOW], &bad)?;
        outflow.push((header, points, bulk.unwrap_or(BulkStateV1::ZEROED)));
    }
    Ok(Record {
        path: file.clone(),
        hello,
        welcome,
        inflow,
        outflow,
    })
}

/// The rows of one table (row-major), cut to its shortest column: a run killed during a
/// flush can leave columns one flush apart, each a valid prefix.
fn read_table(
    series: &SeriesReader,
    columns: &[SeriesColumn],
    bad: &dyn Fn(String) -> RecordError,
) -> Result<Vec<Vec<f64>>, RecordError> {
    let data = columns
        .iter()
        .map(|c| {
            series
                .column(&c.path)?
                .ok_or_else(|| bad(format!("no column {}", c.path)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let rows = data.iter().map(Vec::len).min().unwrap_or(0);
    Ok((0..rows)
        .map(|r| data.iter().map(|c| c[r]).collect())
        .collect())
}

type Message = (
    u64,
    u16,
    MsgHeaderV1,
    Vec<ProfilePointV1>,
    Option<BulkStateV1>,
);

/// Message row `i` of a table and its points.
fn message(
    row: &[f64],
    points: &[Vec<f64>],
    i: usize,
    group: &str,
    bad: &dyn Fn(String) -> RecordError,
) -> Result<Message, RecordError> {
    let corrupt = |what: &str| bad(format!("{group} row {i}: {what}"));
    let whole = |v: f64| (v.fract() == 0.0 && v >= 0.0 && v < 2f64.powi(53)).then_some(v as u64);
    let field = |k: usize| whole(row[k]).ok_or_else(|| corrupt(MESSAGE_COLUMNS[k]));
    let (solver_window, code, has_bulk, first, count) =
        (field(0)?, field(1)?, field(2)?, field(3)?, field(4)?);
    let header_len = MsgHeaderV1::value_names().len();
    let rest = &row[MESSAGE_COLUMNS.len()..];
    let header = MsgHeaderV1::from_values(&rest[..header_len]).ok_or_else(|| corrupt("header"))?;
    let bulk = BulkStateV1::from_values(&rest[header_len..]).ok_or_else(|| corrupt("bulk"))?;
    let range = (first as usize)..(first as usize).saturating_add(count as usize);
    let slice = points
        .get(range)
        .ok_or_else(|| corrupt("points beyond the points table"))?;
    let points = slice
        .iter()
        .map(|p| {
            (p[0] == i as f64)
                .then(|| ProfilePointV1::from_values(&p[1..]))
                .flatten()
                .ok_or_else(|| corrupt("a point that belongs to another message"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let code = u16::try_from(code).map_err(|_| corrupt("rejection_code"))?;
    Ok((
        solver_window,
        code,
        header,
        points,
        (has_bulk == 1).then_some(bulk),
    ))
}

/// How a replay's outflow compares with the recorded run's (`summary.json`
/// `coupling.replay`).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ReplayReport {
    /// The record replayed.
    pub record: String,
    /// Inflow messages handed to the solver.
    pub inflow_replayed: u64,
    /// Inflow messages of the record.
    pub inflow_recorded: u64,
    /// Outflow messages compared with the record.
    pub outflow_compared: u64,
    /// Outflow messages of the record.
    pub outflow_recorded: u64,
    /// Outflow messages whose header (window, flags, times, point count), points and bulk
    /// state equal the recorded ones bit for bit (the wall clock aside).
    pub outflow_identical: u64,
    /// Largest difference of a profile velocity or bulk phase velocity [m/s].
    pub max_velocity_difference_m_s: f64,
    /// Largest difference of a profile or bulk pressure [Pa].
    pub max_pressure_difference_pa: f64,
    /// Largest difference of a phase fraction or holdup.
    pub max_fraction_difference: f64,
}

/// The [`Link`] of a replay: the partner's side comes from a [`Record`].
pub struct ReplayLink {
    record: Record,
    /// Next inflow message to hand out.
    next: usize,
    /// Next recorded outflow message to compare with.
    next_outflow: usize,
    /// Windows the recorded run restarted at, ascending ([`Link::restarted_at`]).
    restarts: Vec<u64>,
    /// The window the solver computes.
    window: u64,
    answered: bool,
    report: ReplayReport,
}

impl ReplayLink {
    /// A link that replays `record`.
    pub fn new(record: Record) -> Self {
        let report = ReplayReport {
            record: record.path.display().to_string(),
            inflow_recorded: record.inflow.len() as u64,
            outflow_recorded: record.outflow.len() as u64,
            ..ReplayReport::default()
        };
        // The windows the recorded run restarted at: those of its accepted INITIAL messages
        // after the first window.
        let mut restarts: Vec<u64> = record
            .inflow
            .iter()
            .filter(|(_, rejection, m)| {
                *rejection == rejection_code::NONE && m.header.has(flag::INITIAL)
            })
            .map(|(_, _, m)| m.header.window)
            .filter(|&k| k > 0)
            .collect();
        restarts.sort_unstable();
        Self {
            record,
            restarts,
            next: 0,
            next_outflow: 0,
            window: 0,
            answered: false,
            report,
        }
    }

    fn compare(&mut self, header: &MsgHeaderV1, points: &[ProfilePointV1], bulk: &BulkStateV1) {
        // A run restarted at window k published an INITIAL outflow there that a replay from
        // the start does not: skip it.
        while self
            .record
            .outflow
            .get(self.next_outflow)
            .is_some_and(|(h, _, _)| {
                h.has(flag::INITIAL) && h.window > 0 && !header.has(flag::INITIAL)
            })
        {
            self.next_outflow += 1;
        }
        let Some((h, p, b)) = self.record.outflow.get(self.next_outflow) else {
            return;
        };
        self.next_outflow += 1;
        self.report.outflow_compared += 1;
        let r = &mut self.report;
        let grow = |max: &mut f64, a: f64, b: f64| {
            let d = (a - b).abs();
            // A NaN on one side only is the largest difference there is.
            *max = max.max(if d.is_nan() && a.is_nan() != b.is_nan() {
                f64::INFINITY
            } else {
                d
            });
        };
        if p.len() == points.len() {
            for (x, y) in p.iter().zip(points) {
                for k in 0..3 {
                    grow(
                        &mut r.max_velocity_difference_m_s,
                        x.vel_m_s[k] as f64,
                        y.vel_m_s[k] as f64,
                    );
                }
                grow(
                    &mut r.max_pressure_difference_pa,
                    x.p_gauge_pa as f64,
                    y.p_gauge_pa as f64,
                );
                for k in 0..x.phase_fraction.len() {
                    grow(
                        &mut r.max_fraction_difference,
                        x.phase_fraction[k] as f64,
                        y.phase_fraction[k] as f64,
                    );
                }
            }
        }
        for k in 0..b.holdup.len() {
            grow(
                &mut r.max_velocity_difference_m_s,
                b.phase_vel_m_s[k],
                bulk.phase_vel_m_s[k],
            );
            grow(&mut r.max_fraction_difference, b.holdup[k], bulk.holdup[k]);
        }
        grow(
            &mut r.max_pressure_difference_pa,
            b.p_mean_gauge_pa,
            bulk.p_mean_gauge_pa,
        );
        let same_header = MsgHeaderV1 {
            wall_clock_ns: 0,
            ..*h
        } == MsgHeaderV1 {
            wall_clock_ns: 0,
            ..*header
        };
        let bits = |x: &ProfilePointV1| x.to_le_bytes();
        if same_header
            && p.len() == points.len()
            && p.iter().zip(points).all(|(x, y)| bits(x) == bits(y))
            && b.to_le_bytes() == bulk.to_le_bytes()
        {
            r.outflow_identical += 1;
        }
    }
}

impl Link for ReplayLink {
    fn handshake(
        &mut self,
        _timeout: Duration,
        answer: &mut dyn FnMut(&HelloV1) -> WelcomeV1,
    ) -> Result<Option<(HelloV1, WelcomeV1)>, CouplingError> {
        if std::mem::replace(&mut self.answered, true) {
            // The recorded Hello was answered once: nobody else will say Hello.
            return Ok(None);
        }
        let hello = self.record.hello;
        Ok(Some((hello, answer(&hello))))
    }

    fn next_inflow(&mut self, _timeout: Duration) -> Result<Option<InflowMessage>, CouplingError> {
        match self.record.inflow.get(self.next) {
            Some((window, _, message)) if *window <= self.window => {
                self.next += 1;
                self.report.inflow_replayed += 1;
                Ok(Some(message.clone()))
            }
            _ => Ok(None),
        }
    }

    fn publish_outflow(
        &mut self,
        header: &MsgHeaderV1,
        points: &[ProfilePointV1],
        bulk: &BulkStateV1,
    ) -> Result<(), CouplingError> {
        self.compare(header, points, bulk);
        Ok(())
    }

    fn acknowledge(&mut self, _kind: u16) -> Result<(), CouplingError> {
        Ok(())
    }

    fn set_bulk_inflow(&mut self, _bulk: bool) {}

    fn publish_status(
        &mut self,
        _header: &MsgHeaderV1,
        _status: &StatusV1,
    ) -> Result<(), CouplingError> {
        Ok(())
    }

    fn partner_alive(&mut self) -> bool {
        !self.nothing_due()
    }

    fn restarted_at(&self, window: u64) -> bool {
        self.restarts.binary_search(&window).is_ok()
    }

    fn enter_window(&mut self, window: u64) {
        self.window = window;
    }

    fn nothing_due(&self) -> bool {
        self.record
            .inflow
            .get(self.next)
            .is_none_or(|(window, _, _)| *window > self.window)
    }

    fn replay_report(&self) -> Option<ReplayReport> {
        Some(self.report.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pipesph_interfaces::kind;

    #[test]
    fn units_follow_the_field_suffixes() {
        for (field, unit) in [
            ("t_begin_s", "s"),
            ("vel_m_s", "m/s"),
            ("p_gauge_pa", "Pa"),
            ("mass_flow_kg_s", "kg/s"),
            ("vol_flow_m3_s", "m^3/s"),
            ("temperature_k", "K"),
            ("wall_clock_ns", "ns"),
            ("holdup", "1"),
            ("window", "1"),
        ] {
            assert_eq!(unit_of(field), unit, "{field}");
        }
    }

    #[test]
    fn hex_round_trips_and_refuses_garbage() {
        let bytes = [0u8, 1, 0xab, 0xff];
        assert_eq!(unhex(&hex(&bytes)).as_deref(), Some(&bytes[..]));
        assert_eq!(unhex("abc"), None);
        assert_eq!(unhex("zz"), None);
        assert_eq!(unhex("é0"), None);
    }

    fn point(y: f32, u: f32) -> ProfilePointV1 {
        ProfilePointV1 {
            coord: [y, 0.0],
            vel_m_s: [u, 0.0, 0.0],
            phase_fraction: [1.0, 0.0, 0.0, 0.0],
            ..ProfilePointV1::ZEROED
        }
    }

    /// Messages written by the recorder come back from `read` as they were, hostile ones
    /// (NaN, a wrong point count) included; the replay link hands them out window by window.
    #[test]
    fn record_round_trips_and_replays_in_order() {
        let dir = std::env::temp_dir().join(format!("pipesph_record_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("series.h5");
        let hello = HelloV1 {
            role: 1,
            window_dt_s: 0.01,
            ..HelloV1::ZEROED
        };
        let welcome = WelcomeV1 {
            accepted: 1,
            ..WelcomeV1::ZEROED
        };
        let mut initial = MsgHeaderV1::new(kind::PROFILE, 0, 0.0, 0.0);
        initial.n_points = 2;
        let mut hostile = MsgHeaderV1::new(kind::PROFILE, 1, 0.01, 0.02);
        hostile.n_points = 7;
        let bulk = BulkStateV1 {
            p_mean_gauge_pa: 12.5,
            holdup: [0.25, 0.75, 0.0, 0.0],
            ..BulkStateV1::ZEROED
        };
        let messages = vec![
            Recorded::Inflow {
                solver_window: 0,
                rejection_code: 0,
                message: InflowMessage {
                    header: initial,
                    points: vec![point(-0.5, 1.0), point(0.5, 2.0)],
                    bulk: None,
                },
            },
            Recorded::Outflow {
                header: initial,
                points: vec![point(0.0, 3.0)],
                bulk,
            },
            Recorded::Inflow {
                solver_window: 1,
                rejection_code: 3,
                message: InflowMessage {
                    header: hostile,
                    points: vec![point(f32::NAN, 1.0)],
                    bulk: None,
                },
            },
            Recorded::Inflow {
                solver_window: 2,
                rejection_code: 0,
                message: InflowMessage {
                    header: MsgHeaderV1::new(kind::BULK, 1, 0.01, 0.02),
                    points: vec![],
                    bulk: Some(bulk),
                },
            },
            Recorded::Status {
                header: MsgHeaderV1::new(kind::STATUS, 1, 0.01, 0.01),
                status: StatusV1 {
                    steps: 42,
                    ..StatusV1::ZEROED
                },
            },
        ];
        {
            let mut tables = vec![vec![SeriesColumn {
                path: "open_boundary/time_s".into(),
                unit: "s".into(),
            }]];
            tables.extend(super::tables());
            let mut series = SeriesWriter::create_tables(
                &path,
                "c",
                "0",
                &handshake_attrs(&hello, &welcome),
                tables,
            )
            .unwrap();
            let mut recorder = Recorder::new(1);
            recorder.write(&mut series, messages.clone()).unwrap();
            assert_eq!(series.rows_in(1 + INFLOW_POINTS), 3);
        }
        let record = read(&dir).unwrap();
        assert_eq!((record.hello, record.welcome), (hello, welcome));
        assert_eq!(record.inflow.len(), 3);
        let (w, code, m) = &record.inflow[1];
        assert_eq!((*w, *code, m.header), (1, 3, hostile));
        assert!(m.points[0].coord[0].is_nan());
        assert_eq!(record.inflow[0].2.points[1].vel_m_s[0], 2.0);
        assert_eq!(record.inflow[2].2.bulk, Some(bulk));
        assert_eq!(record.outflow[0].1, vec![point(0.0, 3.0)]);

        let mut link = ReplayLink::new(record);
        let mut answer = |_: &HelloV1| welcome;
        let got = link.handshake(Duration::ZERO, &mut answer).unwrap();
        assert_eq!(got.map(|(h, _)| h), Some(hello));
        assert!(link
            .handshake(Duration::ZERO, &mut answer)
            .unwrap()
            .is_none());
        link.enter_window(0);
        assert!(link.next_inflow(Duration::ZERO).unwrap().is_some());
        // The next one was taken in window 1: nothing is due in window 0.
        assert!(link.nothing_due());
        assert!(link.next_inflow(Duration::ZERO).unwrap().is_none());
        link.enter_window(2);
        assert_eq!(
            link.next_inflow(Duration::ZERO).unwrap().unwrap().header,
            hostile
        );
        assert!(link.next_inflow(Duration::ZERO).unwrap().is_some());
        assert!(link.nothing_due() && !link.partner_alive());
        link.publish_outflow(&initial, &[point(0.0, 3.0)], &bulk)
            .unwrap();
        let report = link.replay_report().unwrap();
        assert_eq!(
            (
                report.inflow_replayed,
                report.outflow_compared,
                report.outflow_identical
            ),
            (3, 1, 1)
        );

        // A series file without a record is refused with the reason.
        let plain = dir.join("plain.h5");
        drop(
            SeriesWriter::create(
                &plain,
                "c",
                "0",
                vec![SeriesColumn {
                    path: "t_s".into(),
                    unit: "s".into(),
                }],
            )
            .unwrap(),
        );
        let e = read(&plain).unwrap_err().to_string();
        assert!(e.contains("not the record of a coupled run"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
