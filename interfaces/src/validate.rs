//! Validation of every incoming coupling message, without iceoryx2.
//!
//! A receiver runs the matching function on each sample before it touches the data:
//! [`validate_profile`] for `[ProfilePointV1]`, [`validate_bulk`] for `BulkStateV1`,
//! [`validate_status`] for `StatusV1`, and at handshake [`validate_hello`] for `HelloV1`. A
//! message that fails is dropped whole (never partly applied), and the [`Rejection`]'s
//! `Display` is the reason to log; [`Rejection::code`] goes into `StatusV1::last_rejection`.
//! None of these functions panics, whatever the bytes.
//!
//! What is checked, in this order (the first failure is returned):
//! 1. header: schema major, kind, undefined or conflicting flags; an `ABORT` message passes
//!    here without further checks (the caller acts on the flag); iteration 0; finite times,
//!    `t_end_s ≥ t_begin_s`; the window against [`WindowRule`]; the times against the agreed
//!    [`WindowGrid`];
//! 2. point counts: slice and header `n_points` within the capacity, equal, not zero;
//! 3. per point: every used field finite; unused entries zero; coordinate inside the section;
//!    coordinates strictly increasing; phase fractions in [0, 1] summing to 1 within
//!    [`PHASE_FRACTION_SUM_TOLERANCE`]; temperature 0 (not given) or positive;
//! 4. bulk: finite, unused entries zero, known enums, holdups in [0, 1] summing to 1, no flow in
//!    a phase without holdup.

use crate::payload::{BulkStateV1, HelloV1, MsgHeaderV1, ProfilePointV1, StatusV1};
use crate::text::read_text;
use crate::{
    coord_kind, flag, flow_basis, inflow_kind, kind, profile_model, regime, rejection_code, role,
    state, sync_mode, units, welcome_reason, WelcomeV1, COORD_TOLERANCE, DEFINED_FLAGS,
    DENSITY_REL_TOLERANCE, DIAMETER_REL_TOLERANCE, MAX_PHASES, MAX_PROFILE_POINTS,
    PHASE_FRACTION_SUM_TOLERANCE, SCHEMA_MAJOR, SCHEMA_MINOR, WINDOW_TIME_TOLERANCE,
};
use core::fmt;

/// Which window a receiver accepts next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowRule {
    /// Lock-step and parallel modes: exactly window `window`; `initial` says whether this is the
    /// `INITIAL` message of that window (sent once, before its window data).
    Exactly {
        /// The expected window index.
        window: u64,
        /// Whether the `INITIAL` flag is expected.
        initial: bool,
    },
    /// Free-running mode: any window after `last` (gaps allowed, never one already seen);
    /// `None` before the first message, which may be `INITIAL`. The `INITIAL` message of window
    /// k comes before the window-k data, so after it window k itself is still accepted.
    After {
        /// The last window accepted, if any.
        last: Option<u64>,
        /// Whether that last accepted message was the `INITIAL` one.
        last_initial: bool,
    },
}

/// The agreed window grid: window k covers `[t_start_s + k·window_dt_s, t_start_s +
/// (k+1)·window_dt_s]`, and no window ends after `t_end_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowGrid {
    /// Start of the coupled run [s] (`WelcomeV1::t_start_s`).
    pub t_start_s: f64,
    /// Window length [s] (`WelcomeV1::window_dt_s`).
    pub window_dt_s: f64,
    /// End of the coupled run [s] (`WelcomeV1::t_end_s`).
    pub t_end_s: f64,
}

/// What a receiver expects of the next data message (from the agreed Welcome and its own
/// progress).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Expected {
    /// Number of phases, 1..=[`MAX_PHASES`] (larger values count as [`MAX_PHASES`]).
    pub n_phases: usize,
    /// Most points a profile may have (`WelcomeV1::max_points` for the inflow, the announced
    /// `outlet_points` for the outflow); never more than [`MAX_PROFILE_POINTS`].
    pub capacity: u32,
    /// The window accepted next.
    pub window: WindowRule,
    /// The agreed window grid the times must lie on; `None` skips that check.
    pub grid: Option<WindowGrid>,
    /// Meaning of `ProfilePointV1::coord`, [`coord_kind`].
    pub coord_kind: u16,
    /// Pipe diameter [m], for the coordinate range of the metre kinds.
    pub pipe_diameter_m: f64,
}

/// Why a message was rejected. `Display` gives the reason to log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rejection {
    /// `schema_major` is not [`SCHEMA_MAJOR`].
    SchemaMajor {
        /// The received value.
        got: u16,
    },
    /// `kind` does not belong on this service.
    Kind {
        /// The received value.
        got: u16,
        /// The service's kind.
        expected: u16,
    },
    /// Flag bits that v1 does not define.
    UnknownFlags {
        /// The received flags.
        flags: u16,
    },
    /// Flags that exclude each other (`INITIAL` with `FINAL`, `REPEAT` or `EXTRAPOLATED`).
    ConflictingFlags {
        /// The received flags.
        flags: u16,
    },
    /// A non-zero implicit-coupling iteration (v1 is explicit only).
    Iteration {
        /// The received value.
        got: u32,
    },
    /// A header time is NaN or infinite.
    NonFiniteTime {
        /// The header field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// `t_end_s < t_begin_s`.
    TimeReversed {
        /// The window start.
        t_begin_s: f64,
        /// The window end.
        t_end_s: f64,
    },
    /// A window time is off the agreed grid.
    WindowTime {
        /// The window.
        window: u64,
        /// The header field.
        field: &'static str,
        /// Its value [s].
        got: f64,
        /// The grid's value [s].
        expected: f64,
    },
    /// The window ends after the agreed end of the run.
    WindowAfterEnd {
        /// The window.
        window: u64,
        /// Its end [s].
        t_end_s: f64,
        /// The run's end [s].
        run_end_s: f64,
    },
    /// A window before the expected one: a duplicate or a stale message.
    WindowDuplicate {
        /// The received window.
        got: u64,
        /// The first window accepted.
        expected: u64,
    },
    /// A window after the expected one: at least one was skipped.
    WindowOutOfOrder {
        /// The received window.
        got: u64,
        /// The expected window.
        expected: u64,
    },
    /// The `INITIAL` flag is missing where initial data is expected, or set where it is not.
    Initial {
        /// The received window.
        window: u64,
        /// Whether initial data was expected.
        expected: bool,
    },
    /// More points than announced or than fit.
    TooManyPoints {
        /// The larger of the header's `n_points` and the slice length.
        n_points: u64,
        /// The capacity.
        capacity: u32,
    },
    /// The header's `n_points` differs from the number of elements received.
    PointCount {
        /// The header's `n_points`.
        header: u32,
        /// The elements in the payload.
        payload: usize,
    },
    /// A profile without points.
    NoPoints,
    /// A value is NaN or infinite.
    NonFinite {
        /// The field.
        field: &'static str,
        /// The profile point, for profiles.
        point: Option<usize>,
        /// The array index within the field (0 for scalars).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A coordinate lies outside the pipe section.
    CoordRange {
        /// The profile point.
        point: usize,
        /// Its coordinate (r/R, y/D, y) or its distance from the axis (the (y, z) kinds), in
        /// the coordinate's unit.
        value: f64,
        /// The smallest accepted value.
        min: f64,
        /// The largest accepted value.
        max: f64,
    },
    /// A point's coordinate is not greater than the previous point's.
    NonMonotone {
        /// The profile point.
        point: usize,
    },
    /// A phase fraction or holdup outside [0, 1].
    FractionRange {
        /// The field.
        field: &'static str,
        /// The profile point, for profiles.
        point: Option<usize>,
        /// The phase.
        phase: usize,
        /// The value.
        value: f64,
    },
    /// Phase fractions or holdups that do not sum to 1.
    FractionSum {
        /// The field.
        field: &'static str,
        /// The profile point, for profiles.
        point: Option<usize>,
        /// The sum over the used phases.
        sum: f64,
    },
    /// An entry that must be 0: a phase at or beyond `n_phases`, or `coord[1]` of a
    /// one-dimensional coordinate.
    UnusedNonZero {
        /// The field.
        field: &'static str,
        /// The profile point, for profiles.
        point: Option<usize>,
        /// The array index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A negative temperature.
    Temperature {
        /// The profile point, for profiles.
        point: Option<usize>,
        /// The value [K].
        value: f64,
    },
    /// An enum field with a value v1 does not define.
    UnknownValue {
        /// The field.
        field: &'static str,
        /// The value.
        value: u16,
    },
    /// A phase with zero holdup carries flow.
    FlowWithoutHoldup {
        /// The phase.
        phase: usize,
        /// The flow value of the flow basis.
        value: f64,
    },
    /// A text field that is not NUL-padded UTF-8.
    Text {
        /// The field.
        field: &'static str,
    },
}

impl Rejection {
    /// The [`rejection_code`] of this rejection, for `StatusV1::last_rejection`.
    pub const fn code(&self) -> u16 {
        use rejection_code as c;
        match self {
            Rejection::SchemaMajor { .. } => c::SCHEMA_MAJOR,
            Rejection::Kind { .. } => c::KIND,
            Rejection::UnknownFlags { .. } => c::UNKNOWN_FLAGS,
            Rejection::ConflictingFlags { .. } => c::CONFLICTING_FLAGS,
            Rejection::Iteration { .. } => c::ITERATION,
            Rejection::NonFiniteTime { .. } => c::NON_FINITE_TIME,
            Rejection::TimeReversed { .. } => c::TIME_REVERSED,
            Rejection::WindowTime { .. } => c::WINDOW_TIME,
            Rejection::WindowAfterEnd { .. } => c::WINDOW_AFTER_END,
            Rejection::WindowDuplicate { .. } => c::WINDOW_DUPLICATE,
            Rejection::WindowOutOfOrder { .. } => c::WINDOW_OUT_OF_ORDER,
            Rejection::Initial { .. } => c::INITIAL,
            Rejection::TooManyPoints { .. } => c::TOO_MANY_POINTS,
            Rejection::PointCount { .. } => c::POINT_COUNT,
            Rejection::NoPoints => c::NO_POINTS,
            Rejection::NonFinite { .. } => c::NON_FINITE,
            Rejection::CoordRange { .. } => c::COORD_RANGE,
            Rejection::NonMonotone { .. } => c::NON_MONOTONE,
            Rejection::FractionRange { .. } => c::FRACTION_RANGE,
            Rejection::FractionSum { .. } => c::FRACTION_SUM,
            Rejection::UnusedNonZero { .. } => c::UNUSED_NON_ZERO,
            Rejection::Temperature { .. } => c::TEMPERATURE,
            Rejection::UnknownValue { .. } => c::UNKNOWN_VALUE,
            Rejection::FlowWithoutHoldup { .. } => c::FLOW_WITHOUT_HOLDUP,
            Rejection::Text { .. } => c::TEXT,
        }
    }
}

/// "point 3: " or "" for a bulk value.
struct At(Option<usize>);

impl fmt::Display for At {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(i) => write!(f, "point {i}: "),
            None => Ok(()),
        }
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Rejection::SchemaMajor { got } => {
                write!(f, "schema major version {got}, expected {SCHEMA_MAJOR}")
            }
            Rejection::Kind { got, expected } => {
                write!(f, "message kind {got} on a service of kind {expected}")
            }
            Rejection::UnknownFlags { flags } => write!(
                f,
                "flags {flags:#06x} set bits v1 does not define (defined: {DEFINED_FLAGS:#06x})"
            ),
            Rejection::ConflictingFlags { flags } => write!(
                f,
                "flags {flags:#06x}: INITIAL excludes FINAL, REPEAT and EXTRAPOLATED"
            ),
            Rejection::Iteration { got } => {
                write!(
                    f,
                    "iteration {got}: v1 couples explicitly, iteration must be 0"
                )
            }
            Rejection::NonFiniteTime { field, value } => write!(f, "{field} is {value}"),
            Rejection::TimeReversed { t_begin_s, t_end_s } => {
                write!(f, "t_end_s {t_end_s} s before t_begin_s {t_begin_s} s")
            }
            Rejection::WindowTime {
                window,
                field,
                got,
                expected,
            } => write!(
                f,
                "window {window}: {field} {got} s, the agreed grid says {expected} s"
            ),
            Rejection::WindowAfterEnd {
                window,
                t_end_s,
                run_end_s,
            } => write!(
                f,
                "window {window} ends at {t_end_s} s, after the run's end {run_end_s} s"
            ),
            Rejection::WindowDuplicate { got, expected } => write!(
                f,
                "window {got} again (duplicate or stale): expected window {expected} or later"
            ),
            Rejection::WindowOutOfOrder { got, expected } => {
                write!(f, "window {got} out of order: expected window {expected}")
            }
            Rejection::Initial { window, expected } => {
                if expected {
                    write!(f, "window {window}: expected the INITIAL data first")
                } else {
                    write!(f, "window {window}: INITIAL data not expected now")
                }
            }
            Rejection::TooManyPoints { n_points, capacity } => write!(
                f,
                "{n_points} points, more than the {capacity} announced or that fit"
            ),
            Rejection::PointCount { header, payload } => write!(
                f,
                "header announces {header} points, the payload has {payload}"
            ),
            Rejection::NoPoints => f.write_str("profile without points"),
            Rejection::NonFinite {
                field,
                point,
                index,
                value,
            } => write!(f, "{}{field}[{index}] is {value}", At(point)),
            Rejection::CoordRange {
                point,
                value,
                min,
                max,
            } => write!(
                f,
                "point {point}: coordinate {value} outside the section [{min}, {max}]"
            ),
            Rejection::NonMonotone { point } => write!(
                f,
                "point {point}: coordinate not greater than point {}'s (must increase strictly)",
                point.saturating_sub(1)
            ),
            Rejection::FractionRange {
                field,
                point,
                phase,
                value,
            } => write!(f, "{}{field}[{phase}] = {value} outside [0, 1]", At(point)),
            Rejection::FractionSum { field, point, sum } => write!(
                f,
                "{}{field} sums to {sum}, not 1 within {PHASE_FRACTION_SUM_TOLERANCE}",
                At(point)
            ),
            Rejection::UnusedNonZero {
                field,
                point,
                index,
                value,
            } => write!(
                f,
                "{}{field}[{index}] is unused and must be 0, is {value}",
                At(point)
            ),
            Rejection::Temperature { point, value } => write!(
                f,
                "{}temperature_k {value}: must be 0 (not given) or positive",
                At(point)
            ),
            Rejection::UnknownValue { field, value } => {
                write!(f, "{field} = {value} is not a v1 value")
            }
            Rejection::FlowWithoutHoldup { phase, value } => {
                write!(f, "phase {phase} has holdup 0 but flow {value}")
            }
            Rejection::Text { field } => {
                write!(f, "{field} is not NUL-padded UTF-8 text")
            }
        }
    }
}

impl std::error::Error for Rejection {}

/// Checks a header on a service of kind `expected_kind` (steps 1 of the module docs). An
/// `ABORT` message passes once schema, kind and flags are valid.
pub fn validate_header(
    header: &MsgHeaderV1,
    expected_kind: u16,
    expected: &Expected,
) -> Result<(), Rejection> {
    check_envelope(header, expected_kind)?;
    if header.has(flag::ABORT) {
        return Ok(());
    }
    if header.iteration != 0 {
        return Err(Rejection::Iteration {
            got: header.iteration,
        });
    }
    check_times(header)?;
    check_window(header, expected.window)?;
    if let Some(grid) = expected.grid {
        check_grid(header, &grid)?;
    }
    Ok(())
}

/// Schema, kind and flags: what every message, `ABORT` included, must get right.
fn check_envelope(header: &MsgHeaderV1, expected_kind: u16) -> Result<(), Rejection> {
    if header.schema_major != SCHEMA_MAJOR {
        return Err(Rejection::SchemaMajor {
            got: header.schema_major,
        });
    }
    if header.kind != expected_kind {
        return Err(Rejection::Kind {
            got: header.kind,
            expected: expected_kind,
        });
    }
    let flags = header.flags;
    if flags & !DEFINED_FLAGS != 0 {
        return Err(Rejection::UnknownFlags { flags });
    }
    if flags & flag::INITIAL != 0 && flags & (flag::FINAL | flag::REPEAT | flag::EXTRAPOLATED) != 0
    {
        return Err(Rejection::ConflictingFlags { flags });
    }
    Ok(())
}

fn check_times(header: &MsgHeaderV1) -> Result<(), Rejection> {
    for (field, value) in [
        ("t_begin_s", header.t_begin_s),
        ("t_end_s", header.t_end_s),
        ("sender_time_s", header.sender_time_s),
    ] {
        if !value.is_finite() {
            return Err(Rejection::NonFiniteTime { field, value });
        }
    }
    if header.t_end_s < header.t_begin_s {
        return Err(Rejection::TimeReversed {
            t_begin_s: header.t_begin_s,
            t_end_s: header.t_end_s,
        });
    }
    Ok(())
}

fn check_window(header: &MsgHeaderV1, rule: WindowRule) -> Result<(), Rejection> {
    let got = header.window;
    let initial = header.has(flag::INITIAL);
    match rule {
        WindowRule::Exactly {
            window,
            initial: want_initial,
        } => {
            if got < window {
                return Err(Rejection::WindowDuplicate {
                    got,
                    expected: window,
                });
            }
            if got > window {
                return Err(Rejection::WindowOutOfOrder {
                    got,
                    expected: window,
                });
            }
            if initial != want_initial {
                return Err(Rejection::Initial {
                    window: got,
                    expected: want_initial,
                });
            }
        }
        WindowRule::After { last, last_initial } => {
            if let Some(last) = last {
                let data_after_its_initial = got == last && last_initial && !initial;
                if got < last || (got == last && !data_after_its_initial) {
                    return Err(Rejection::WindowDuplicate {
                        got,
                        expected: last.saturating_add(1),
                    });
                }
                if initial {
                    return Err(Rejection::Initial {
                        window: got,
                        expected: false,
                    });
                }
            }
        }
    }
    Ok(())
}

fn check_grid(header: &MsgHeaderV1, grid: &WindowGrid) -> Result<(), Rejection> {
    let window = header.window;
    let t_k = grid.t_start_s + window as f64 * grid.window_dt_s;
    let t_next = if header.has(flag::INITIAL) {
        t_k
    } else {
        grid.t_start_s + (window as f64 + 1.0) * grid.window_dt_s
    };
    let tolerance = WINDOW_TIME_TOLERANCE * grid.window_dt_s.abs();
    for (field, got, expected) in [
        ("t_begin_s", header.t_begin_s, t_k),
        ("t_end_s", header.t_end_s, t_next),
    ] {
        // A NaN difference (a non-finite grid) is not within the tolerance: it rejects.
        let on_grid = (got - expected).abs() <= tolerance;
        if !on_grid {
            return Err(Rejection::WindowTime {
                window,
                field,
                got,
                expected,
            });
        }
    }
    if header.t_end_s > grid.t_end_s + tolerance {
        return Err(Rejection::WindowAfterEnd {
            window,
            t_end_s: header.t_end_s,
            run_end_s: grid.t_end_s,
        });
    }
    Ok(())
}

fn finite(
    field: &'static str,
    point: Option<usize>,
    values: impl IntoIterator<Item = f64>,
) -> Result<(), Rejection> {
    for (index, value) in values.into_iter().enumerate() {
        if !value.is_finite() {
            return Err(Rejection::NonFinite {
                field,
                point,
                index,
                value,
            });
        }
    }
    Ok(())
}

/// Entries from `first` on must be exactly 0.
fn unused_zero(
    field: &'static str,
    point: Option<usize>,
    values: &[f64],
    first: usize,
) -> Result<(), Rejection> {
    for (index, &value) in values.iter().enumerate().skip(first) {
        if value != 0.0 {
            return Err(Rejection::UnusedNonZero {
                field,
                point,
                index,
                value,
            });
        }
    }
    Ok(())
}

/// Used entries in [0, 1] summing to 1, unused ones 0.
fn fractions(
    field: &'static str,
    point: Option<usize>,
    values: &[f64],
    n_phases: usize,
) -> Result<(), Rejection> {
    finite(field, point, values[..n_phases].iter().copied())?;
    unused_zero(field, point, values, n_phases)?;
    for (phase, &value) in values[..n_phases].iter().enumerate() {
        if !(0.0..=1.0).contains(&value) {
            return Err(Rejection::FractionRange {
                field,
                point,
                phase,
                value,
            });
        }
    }
    let sum: f64 = values[..n_phases].iter().sum();
    if (sum - 1.0).abs() > PHASE_FRACTION_SUM_TOLERANCE {
        return Err(Rejection::FractionSum { field, point, sum });
    }
    Ok(())
}

/// 0 means "not given"; anything else must be finite and positive.
fn temperature(point: Option<usize>, value: f64) -> Result<(), Rejection> {
    finite("temperature_k", point, [value])?;
    if value < 0.0 {
        return Err(Rejection::Temperature { point, value });
    }
    Ok(())
}

fn widen<const N: usize>(values: [f32; N]) -> [f64; N] {
    values.map(f64::from)
}

/// Whether the coordinate kind uses `coord[1]`.
fn two_dimensional(coord: u16) -> bool {
    matches!(coord, coord_kind::YZ_OVER_D | coord_kind::YZ_M)
}

/// What of a point's coordinate must lie in which range, in the coordinate's unit: (the
/// coordinate, or the distance from the axis for the (y, z) kinds; smallest; largest). `None`
/// for an unknown kind.
fn coord_extent(coord: u16, c: [f64; 2], pipe_diameter_m: f64) -> Option<(f64, f64, f64)> {
    let half = match coord {
        coord_kind::R_OVER_R => return Some((c[0], 0.0, 1.0 + COORD_TOLERANCE)),
        coord_kind::Y_OVER_D | coord_kind::YZ_OVER_D => 0.5,
        coord_kind::Y_M | coord_kind::YZ_M => 0.5 * pipe_diameter_m,
        _ => return None,
    } * (1.0 + COORD_TOLERANCE);
    if two_dimensional(coord) {
        Some((c[0].hypot(c[1]), 0.0, half))
    } else {
        Some((c[0], -half, half))
    }
}

/// Checks a `[ProfilePointV1]` sample on a profile service: its header (see
/// [`validate_header`]) and every point. `points` is the payload slice as received; its length
/// is what iceoryx2 reports (`number_of_elements`), independent of the header.
pub fn validate_profile(
    header: &MsgHeaderV1,
    points: &[ProfilePointV1],
    expected: &Expected,
) -> Result<(), Rejection> {
    validate_header(header, kind::PROFILE, expected)?;
    if header.has(flag::ABORT) {
        return Ok(());
    }
    let capacity = expected.capacity.min(MAX_PROFILE_POINTS);
    let largest = (points.len() as u64).max(u64::from(header.n_points));
    if largest > u64::from(capacity) {
        return Err(Rejection::TooManyPoints {
            n_points: largest,
            capacity,
        });
    }
    if header.n_points as usize != points.len() {
        return Err(Rejection::PointCount {
            header: header.n_points,
            payload: points.len(),
        });
    }
    if points.is_empty() {
        return Err(Rejection::NoPoints);
    }
    let n_phases = expected.n_phases.min(MAX_PHASES);
    let coord = expected.coord_kind;
    let two_d = two_dimensional(coord);
    let mut previous: Option<[f64; 2]> = None;
    for (i, p) in points.iter().enumerate() {
        let at = Some(i);
        let c = widen(p.coord);
        finite("coord", at, c)?;
        if !two_d {
            unused_zero("coord", at, &c, 1)?;
        }
        finite("vel_m_s", at, widen(p.vel_m_s))?;
        finite("p_gauge_pa", at, [f64::from(p.p_gauge_pa)])?;
        fractions("phase_fraction", at, &widen(p.phase_fraction), n_phases)?;
        temperature(at, f64::from(p.temperature_k))?;
        let Some((value, min, max)) = coord_extent(coord, c, expected.pipe_diameter_m) else {
            return Err(Rejection::UnknownValue {
                field: "coord_kind",
                value: coord,
            });
        };
        if !(min..=max).contains(&value) {
            return Err(Rejection::CoordRange {
                point: i,
                value,
                min,
                max,
            });
        }
        if let Some(prev) = previous {
            let increasing = if two_d {
                c[0] > prev[0] || (c[0] == prev[0] && c[1] > prev[1])
            } else {
                c[0] > prev[0]
            };
            if !increasing {
                return Err(Rejection::NonMonotone { point: i });
            }
        }
        previous = Some(c);
    }
    Ok(())
}

/// Checks a `BulkStateV1` sample on a bulk service: its header (see [`validate_header`]; the
/// header's `n_points` must be 0) and the state.
pub fn validate_bulk(
    header: &MsgHeaderV1,
    bulk: &BulkStateV1,
    expected: &Expected,
) -> Result<(), Rejection> {
    validate_header(header, kind::BULK, expected)?;
    if header.has(flag::ABORT) {
        return Ok(());
    }
    if header.n_points != 0 {
        return Err(Rejection::PointCount {
            header: header.n_points,
            payload: 0,
        });
    }
    let n = expected.n_phases.min(MAX_PHASES);
    finite("p_mean_gauge_pa", None, [bulk.p_mean_gauge_pa])?;
    let flows = [
        ("mass_flow_kg_s", &bulk.mass_flow_kg_s),
        ("vol_flow_m3_s", &bulk.vol_flow_m3_s),
        ("phase_vel_m_s", &bulk.phase_vel_m_s),
    ];
    for (field, values) in flows {
        finite(field, None, values[..n].iter().copied())?;
        unused_zero(field, None, values, n)?;
    }
    fractions("holdup", None, &bulk.holdup, n)?;
    temperature(None, bulk.temperature_k)?;
    if !regime::ALL.iter().any(|&(_, v)| v == bulk.regime) {
        return Err(Rejection::UnknownValue {
            field: "regime",
            value: bulk.regime,
        });
    }
    let basis = match bulk.flow_basis {
        flow_basis::MASS_FLOW => &bulk.mass_flow_kg_s,
        flow_basis::VOL_FLOW => &bulk.vol_flow_m3_s,
        flow_basis::PHASE_VEL => &bulk.phase_vel_m_s,
        value => {
            return Err(Rejection::UnknownValue {
                field: "flow_basis",
                value,
            })
        }
    };
    for (phase, (&holdup, &value)) in bulk.holdup.iter().zip(basis).take(n).enumerate() {
        if holdup == 0.0 && value != 0.0 {
            return Err(Rejection::FlowWithoutHoldup { phase, value });
        }
    }
    Ok(())
}

/// Checks a `StatusV1` heartbeat: schema, kind `STATUS`, flags, finite times, known role and
/// state, readable text. Windows are not checked (a heartbeat repeats its window).
pub fn validate_status(header: &MsgHeaderV1, status: &StatusV1) -> Result<(), Rejection> {
    check_envelope(header, kind::STATUS)?;
    check_times(header)?;
    finite("data_age_s", None, [status.data_age_s])?;
    if !role::ALL.iter().any(|&(_, v)| v == status.role) {
        return Err(Rejection::UnknownValue {
            field: "role",
            value: status.role,
        });
    }
    if !state::ALL.iter().any(|&(_, v)| v == status.state) {
        return Err(Rejection::UnknownValue {
            field: "state",
            value: status.state,
        });
    }
    if !rejection_code::ALL
        .iter()
        .any(|&(_, v)| v == status.last_rejection)
    {
        return Err(Rejection::UnknownValue {
            field: "last_rejection",
            value: status.last_rejection,
        });
    }
    for (field, bytes) in [
        ("last_error", &status.last_error[..]),
        ("participant", &status.participant[..]),
    ] {
        if read_text(bytes).is_err() {
            return Err(Rejection::Text { field });
        }
    }
    Ok(())
}

/// One phase of the case, as the solver knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseSpec<'a> {
    /// Name as in the case file.
    pub name: &'a str,
    /// Reference density [kg/m³].
    pub density_kg_m3: f64,
}

/// What the solver's case accepts of a partner's Hello.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverExpectations<'a> {
    /// The case's phases, in order.
    pub phases: &'a [PhaseSpec<'a>],
    /// Coordinate kinds the solver can map onto its inflow.
    pub coord_kinds: &'a [u16],
    /// The sync mode the case (and so the services' QoS) is configured for.
    pub sync_mode: u16,
    /// Start of the coupled run [s]; the Hello's `t_start_s` must equal it.
    pub t_start_s: f64,
    /// The case's end time [s]; the Hello's `t_end_s` must not be later.
    pub t_end_s: f64,
    /// The case's pipe diameter (channel height in 2-D) [m].
    pub pipe_diameter_m: f64,
    /// Shortest window the solver accepts [s] (e.g. ten of its time steps).
    pub min_window_dt_s: f64,
    /// The window must be a whole multiple of this [s] (e.g. the output interval); 0: any.
    pub window_quantum_s: f64,
    /// Role bits already held by an accepted partner ([`role`]); a Hello asking for one of
    /// them is `BUSY`.
    pub roles_taken: u16,
}

/// A rejected Hello: the Welcome reason code and a message for the log and `WelcomeV1::message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HelloRejection {
    /// [`welcome_reason`] code.
    pub reason: u16,
    /// Human-readable explanation.
    pub message: String,
}

impl fmt::Display for HelloRejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = welcome_reason::ALL
            .iter()
            .find(|&&(_, v)| v == self.reason)
            .map_or("?", |&(n, _)| n);
        write!(f, "hello rejected ({name}): {}", self.message)
    }
}

impl std::error::Error for HelloRejection {}

impl WelcomeV1 {
    /// The Welcome that rejects a Hello for `rejection` (message cut to fit).
    pub fn rejected(rejection: &HelloRejection) -> Self {
        let mut welcome = Self {
            accepted: 0,
            reason: rejection.reason,
            schema_major: SCHEMA_MAJOR,
            schema_minor: SCHEMA_MINOR,
            ..Self::ZEROED
        };
        crate::text::write_text(&mut welcome.message, &rejection.message);
        welcome
    }
}

fn reject(reason: u16, message: String) -> Result<(), HelloRejection> {
    Err(HelloRejection { reason, message })
}

/// `x > 0`, false for NaN.
fn positive(x: f64) -> bool {
    x > 0.0
}

fn known(values: &[(&str, u16)], value: u16) -> bool {
    values.iter().any(|&(_, v)| v == value)
}

/// Relative difference |a − b| / |b|, infinite for b = 0 and a ≠ 0.
fn rel_diff(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs()
    }
}

/// Checks a partner's Hello against the case. `Ok` means the solver may accept (and then fills
/// the Welcome); `Err` carries the Welcome reason code and message.
pub fn validate_hello(hello: &HelloV1, solver: &SolverExpectations) -> Result<(), HelloRejection> {
    use welcome_reason as r;
    if hello.schema_major != SCHEMA_MAJOR {
        return reject(
            r::SCHEMA,
            format!(
                "schema {}.{}, the solver speaks {SCHEMA_MAJOR}.{SCHEMA_MINOR}",
                hello.schema_major, hello.schema_minor
            ),
        );
    }
    if hello.units != units::SI {
        return reject(r::UNITS, format!("units {}, only SI (1)", hello.units));
    }
    let numbers = [
        ("window_dt_s", hello.window_dt_s),
        ("t_start_s", hello.t_start_s),
        ("t_end_s", hello.t_end_s),
        ("pipe_diameter_m", hello.pipe_diameter_m),
        ("p_ref_pa", hello.p_ref_pa),
        ("window_timeout_s", hello.window_timeout_s),
        ("send_timeout_s", hello.send_timeout_s),
        ("heartbeat_period_s", hello.heartbeat_period_s),
        ("heartbeat_timeout_s", hello.heartbeat_timeout_s),
    ];
    for (field, value) in numbers {
        if !value.is_finite() {
            return reject(r::MALFORMED, format!("{field} is {value}"));
        }
    }
    for (field, value) in &numbers[5..] {
        if *value < 0.0 {
            return reject(
                r::MALFORMED,
                format!("{field} {value} s is negative (0 asks for the default)"),
            );
        }
    }
    if hello.heartbeat_timeout_s != 0.0 && hello.heartbeat_timeout_s <= hello.heartbeat_period_s {
        return reject(
            r::MALFORMED,
            format!(
                "heartbeat_timeout_s {} s not longer than heartbeat_period_s {} s",
                hello.heartbeat_timeout_s, hello.heartbeat_period_s
            ),
        );
    }
    let participant = match read_text(&hello.participant) {
        Ok(name) if !name.is_empty() => name,
        Ok(_) => return reject(r::MALFORMED, "participant name is empty".into()),
        Err(e) => return reject(r::MALFORMED, format!("participant name: {e}")),
    };

    // Role and inflow.
    if !known(role::ALL, hello.role) || hello.role == role::SOLVER {
        return reject(
            r::ROLE,
            format!("{participant}: unknown role {}", hello.role),
        );
    }
    let provides = hello.role & role::INLET_PROVIDER != 0;
    match (provides, hello.inflow_kind) {
        (true, inflow_kind::PROFILE | inflow_kind::BULK) | (false, inflow_kind::NONE) => {}
        _ => {
            return reject(
                r::ROLE,
                format!(
                    "role {} with inflow_kind {}: an inlet provider sends PROFILE (1) or \
                     BULK (2), an outlet consumer NONE (0)",
                    hello.role, hello.inflow_kind
                ),
            )
        }
    }
    if !known(profile_model::ALL, hello.profile_model) {
        return reject(
            r::MALFORMED,
            format!("unknown profile_model {}", hello.profile_model),
        );
    }
    if !known(sync_mode::ALL, hello.sync_mode) || hello.sync_mode != solver.sync_mode {
        return reject(
            r::SYNC_MODE,
            format!(
                "sync_mode {}, the case runs sync_mode {}",
                hello.sync_mode, solver.sync_mode
            ),
        );
    }
    if !solver.coord_kinds.contains(&hello.coord_kind) {
        return reject(
            r::COORD,
            format!(
                "coord_kind {}, the case accepts {:?}",
                hello.coord_kind, solver.coord_kinds
            ),
        );
    }

    check_phases(hello, solver.phases)?;

    if !positive(hello.pipe_diameter_m)
        || rel_diff(hello.pipe_diameter_m, solver.pipe_diameter_m) > DIAMETER_REL_TOLERANCE
    {
        return reject(
            r::GEOMETRY,
            format!(
                "pipe_diameter_m {} m, the case has {} m",
                hello.pipe_diameter_m, solver.pipe_diameter_m
            ),
        );
    }

    // Times and windows.
    let dt = hello.window_dt_s;
    let time_tol = WINDOW_TIME_TOLERANCE * dt.abs().max(f64::MIN_POSITIVE);
    if (hello.t_start_s - solver.t_start_s).abs() > time_tol {
        return reject(
            r::TIME_RANGE,
            format!(
                "t_start_s {} s, the run starts at {} s",
                hello.t_start_s, solver.t_start_s
            ),
        );
    }
    if !positive(hello.t_end_s - hello.t_start_s) || hello.t_end_s > solver.t_end_s + time_tol {
        return reject(
            r::TIME_RANGE,
            format!(
                "t_end_s {} s: must be after t_start_s {} s and not after the case's end {} s",
                hello.t_end_s, hello.t_start_s, solver.t_end_s
            ),
        );
    }
    if !positive(dt) || dt < solver.min_window_dt_s {
        return reject(
            r::WINDOW,
            format!(
                "window_dt_s {dt} s, the solver needs at least {} s",
                solver.min_window_dt_s
            ),
        );
    }
    if solver.window_quantum_s > 0.0 {
        let multiple = dt / solver.window_quantum_s;
        if (multiple - multiple.round()).abs() > WINDOW_TIME_TOLERANCE * multiple.max(1.0) {
            return reject(
                r::WINDOW,
                format!(
                    "window_dt_s {dt} s is not a whole multiple of {} s",
                    solver.window_quantum_s
                ),
            );
        }
    }
    let windows = (hello.t_end_s - hello.t_start_s) / dt;
    if (windows - windows.round()).abs() > WINDOW_TIME_TOLERANCE * windows.max(1.0) {
        return reject(
            r::WINDOW,
            format!(
                "t_end_s − t_start_s = {} s is not a whole number of {dt} s windows",
                hello.t_end_s - hello.t_start_s
            ),
        );
    }

    if hello.max_points > MAX_PROFILE_POINTS
        || (hello.inflow_kind == inflow_kind::PROFILE && hello.max_points == 0)
    {
        return reject(
            r::CAPACITY,
            format!(
                "max_points {}: a profile provider announces 1 to {MAX_PROFILE_POINTS}",
                hello.max_points
            ),
        );
    }
    let wanted = hello.role & role::BOTH;
    if wanted & solver.roles_taken != 0 {
        return reject(
            r::BUSY,
            format!(
                "{participant}: role {} already taken by another partner",
                hello.role
            ),
        );
    }
    Ok(())
}

fn check_phases(hello: &HelloV1, phases: &[PhaseSpec]) -> Result<(), HelloRejection> {
    use welcome_reason as r;
    let n = usize::from(hello.n_phases);
    if n != phases.len() || n == 0 || n > MAX_PHASES {
        return reject(
            r::PHASES,
            format!("{n} phases, the case has {}", phases.len()),
        );
    }
    for i in 0..MAX_PHASES {
        let name = match read_text(&hello.phase_names[i]) {
            Ok(name) => name,
            Err(e) => return reject(r::MALFORMED, format!("phase_names[{i}]: {e}")),
        };
        let density = hello.phase_density_kg_m3[i];
        let Some(spec) = phases.get(i) else {
            if !name.is_empty() || density != 0.0 {
                return reject(
                    r::MALFORMED,
                    format!("phase {i} is beyond n_phases = {n} and must be empty"),
                );
            }
            continue;
        };
        if name != spec.name {
            return reject(
                r::PHASES,
                format!("phase {i} is {name:?}, the case's is {:?}", spec.name),
            );
        }
        if !positive(density) || rel_diff(density, spec.density_kg_m3) > DENSITY_REL_TOLERANCE {
            return reject(
                r::PHASES,
                format!(
                    "phase {i} ({name}) density {density} kg/m³, the case has {} kg/m³ \
                     (tolerance {} %)",
                    spec.density_kg_m3,
                    DENSITY_REL_TOLERANCE * 100.0
                ),
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
