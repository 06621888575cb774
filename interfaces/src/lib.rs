//! Coupling interface of pipesph, schema v1: the payload types a partner process exchanges with
//! the solver over iceoryx2 shared memory, the protocol constants, and a pure validation of
//! every incoming message.
//!
//! This crate depends on `iceoryx2 = "=0.10.0"` only, so a partner never compiles the solver.
//! Every side must use exactly iceoryx2 0.10.0 (Python: `iceoryx2==0.10.0`): shared-memory names
//! carry the iceoryx2 version, and mixed versions corrupt services.
//!
//! The protocol (services, quality of service, the state machine, timeouts, versioning) is
//! described in `interfaces/README.md`; `interfaces/pipesph-coupling-v1.json` says the same for
//! machines, `interfaces/c/pipesph_coupling_v1.h` and `interfaces/python/pipesph_coupling_v1.py`
//! are the C and Python bindings. A layout test in the solver's test suite checks that size,
//! alignment and every field offset agree across Rust, C, Python and the JSON.
//!
//! # Units
//!
//! SI throughout, with the unit in the field name: `_s` seconds, `_m` metres, `_m_s` m/s,
//! `_pa` pascal, `_kg_m3` kg/m³, `_kg_s` kg/s, `_m3_s` m³/s, `_k` kelvin, `_ns` nanoseconds.
//! Pressures are gauge pressures relative to the `p_ref_pa` agreed in the handshake. Times are on
//! the coupled run's clock, which starts at the handshake's `t_start_s`.
//!
//! # Modules
//!
//! * [`payload`]: `MsgHeaderV1`, `ProfilePointV1`, `BulkStateV1`, `HelloV1`, `WelcomeV1`,
//!   `StatusV1`, each with its layout table.
//! * [`validate`]: [`validate::validate_profile`], [`validate::validate_bulk`],
//!   [`validate::validate_status`] return a [`validate::Rejection`] that names the problem;
//!   [`validate::validate_hello`] returns the Welcome reason code.
//! * [`text`]: the fixed-size UTF-8 text fields.
//! * [`partner`]: the partner's end of the channel for a Rust inflow provider (connect, Hello,
//!   send profiles, read the outflow).
//! * The enum-like constant groups ([`kind`], [`flag`], [`role`], ...), service names
//!   ([`service_name`], [`Channel`]), service attributes, [`qos`] and default [`timeouts`].

// Units are written in brackets, `[m/s]`, throughout the docs: not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod partner;
pub mod payload;
pub mod text;
pub mod validate;

pub use payload::{
    BulkStateV1, FieldLayout, HelloV1, MsgHeaderV1, Payload, PayloadLayout, ProfilePointV1,
    StatusV1, WelcomeV1,
};

/// Schema major version. A breaking change bumps it, together with the `V1` suffix of every type
/// name and the `/v1/` in every service name, so that old and new peers fail at `open`.
pub const SCHEMA_MAJOR: u16 = 1;

/// Schema minor version. A minor version only gives meaning to `reserved` fields or adds
/// optional services; a receiver accepts every minor of its major.
pub const SCHEMA_MINOR: u16 = 0;

/// Units used by every coupling field, as in the case files.
pub const UNITS: &str = "SI";

/// Most phases a message can describe (the length of every per-phase array).
pub const MAX_PHASES: usize = 4;

/// Most points in one profile: a D/dx = 100 pipe section has about 7,850 rows of particles.
pub const MAX_PROFILE_POINTS: u32 = 16_384;

/// Bytes of one phase name in [`HelloV1::phase_names`].
pub const PHASE_NAME_LEN: usize = 16;

/// Bytes of a participant name.
pub const PARTICIPANT_LEN: usize = 32;

/// Bytes of a human-readable message ([`WelcomeV1::message`], [`StatusV1::last_error`]).
pub const TEXT_LEN: usize = 128;

/// Every flag bit v1 defines; a message with any other bit set is rejected.
pub const DEFINED_FLAGS: u16 =
    flag::FINAL | flag::INITIAL | flag::REPEAT | flag::EXTRAPOLATED | flag::ABORT;

/// Largest |Σ phase fraction − 1| (and |Σ holdup − 1|) accepted: f32 fractions rounded to six
/// digits sum to within 1e-6, so 1e-4 passes honest rounding and catches a missing phase.
pub const PHASE_FRACTION_SUM_TOLERANCE: f64 = 1e-4;

/// Largest relative difference between a partner's and the case's phase density accepted at
/// handshake: 1 % passes 998.2 against 1000 kg/m³ and catches swapped phases.
pub const DENSITY_REL_TOLERANCE: f64 = 1e-2;

/// Largest relative difference accepted between the pipe diameters of partner and case.
pub const DIAMETER_REL_TOLERANCE: f64 = 1e-6;

/// Largest difference between a message's window times and `t_start_s + k · window_dt_s`,
/// as a fraction of `window_dt_s`.
pub const WINDOW_TIME_TOLERANCE: f64 = 1e-6;

/// Relative slack on the coordinate ranges (r/R ≤ 1 + this, |y/D| ≤ ½ (1 + this), ...).
pub const COORD_TOLERANCE: f64 = 1e-6;

/// The iceoryx2 version every side must use, exactly (`iceoryx2 = "=0.10.0"`,
/// `iceoryx2==0.10.0`).
pub const ICEORYX2_VERSION: &str = "0.10.0";

/// Keys of the service attributes the solver sets on every service. Openers require
/// `SCHEMA` and `UNITS` (a mismatch fails `open` with `IncompatibleAttributes`).
pub mod attribute {
    /// Schema major version as decimal text, `"1"` (the minor is not in the attribute, so that
    /// minor versions can open each other's services).
    pub const SCHEMA: &str = "pipesph.schema";
    /// Unit system, `"SI"`.
    pub const UNITS: &str = "pipesph.units";
    /// The case name of the run.
    pub const CASE: &str = "pipesph.case";
    /// The sync mode the case is configured for, by name (`"lock_step"`, `"parallel"`,
    /// `"free_running"`); it fixes the services' overflow behaviour.
    pub const SYNC_MODE: &str = "pipesph.sync_mode";
    /// The profile coordinate kind, by name (`"r_over_r"`, `"y_over_d"`, ...).
    pub const COORD: &str = "pipesph.coord";
    /// The value of [`SCHEMA`]: the schema major version as decimal text.
    pub const SCHEMA_VALUE: &str = "1";
}

/// Defines the enum-like constant groups and [`ENUMS`], the table of all of them.
macro_rules! enums {
    ($(
        $(#[$meta:meta])*
        pub mod $group:ident : $ty:ty {
            $( $(#[$value_meta:meta])* $name:ident = $value:expr, )*
        }
    )*) => {
        $(
            $(#[$meta])*
            pub mod $group {
                $( $(#[$value_meta])* pub const $name: $ty = $value; )*
                /// Every value of this group with its name, in declaration order.
                pub const ALL: &[(&str, $ty)] = &[ $( (stringify!($name), $name), )* ];
            }
        )*

        /// Every constant group as (group, [(name, value)]): the C header names a value
        /// `PIPESPH_<GROUP>_<NAME>`, the Python module `<GROUP>_<NAME>`, the JSON
        /// `enums.<group>.<NAME>`.
        pub const ENUMS: &[(&str, &[(&str, u64)])] = &[
            $( (stringify!($group), &[ $( (stringify!($name), $group::$name as u64), )* ]), )*
        ];
    };
}

enums! {
    /// [`MsgHeaderV1::kind`]: what the payload is.
    pub mod kind: u16 {
        /// A `[ProfilePointV1]` slice.
        PROFILE = 1,
        /// A `BulkStateV1`.
        BULK = 2,
        /// A `StatusV1`.
        STATUS = 3,
    }

    /// [`MsgHeaderV1::flags`] bits.
    pub mod flag: u16 {
        /// The sender's last message; the receiver finishes this window and ends.
        FINAL = 1 << 0,
        /// Initial data at the first window's start (`t_begin_s = t_end_s = t_k`).
        INITIAL = 1 << 1,
        /// No new data: the values of the previous window, repeated (hold).
        REPEAT = 1 << 2,
        /// Values extrapolated by the sender, not computed.
        EXTRAPOLATED = 1 << 3,
        /// The sender aborts the run; the payload carries no data (empty slice or zeroed) and
        /// is not validated beyond the header's schema and kind.
        ABORT = 1 << 4,
    }

    /// [`HelloV1::role`], [`StatusV1::role`]: what a participant does (bits 0 and 1 combine).
    pub mod role: u16 {
        /// Publishes the inflow (`inlet/profile` or `inlet/bulk`).
        INLET_PROVIDER = 1,
        /// Subscribes to the outflow (`outlet/profile`, `outlet/bulk`).
        OUTLET_CONSUMER = 2,
        /// Both (a two-way coupled 1-D model).
        BOTH = 3,
        /// The solver itself (status only).
        SOLVER = 4,
    }

    /// [`HelloV1::sync_mode`], [`WelcomeV1::sync_mode`].
    pub mod sync_mode: u16 {
        /// Serial explicit, the partner leads: it publishes window k, the solver computes k.
        LOCK_STEP = 0,
        /// Parallel explicit: both compute window k from the other's window k − 1.
        PARALLEL = 1,
        /// The solver never waits; it uses the newest inflow and holds it when data is late.
        FREE_RUNNING = 2,
    }

    /// [`HelloV1::units`].
    pub mod units: u16 {
        /// SI units as in the field names.
        SI = 1,
    }

    /// [`HelloV1::coord_kind`]: meaning of [`ProfilePointV1::coord`].
    pub mod coord_kind: u16 {
        /// r/R ∈ [0, 1], axisymmetric (coord[1] = 0).
        R_OVER_R = 0,
        /// y/D ∈ [−½, ½] along the vertical through the axis (coord[1] = 0); in 2-D D is the
        /// channel height.
        Y_OVER_D = 1,
        /// (y, z)/D inside the disc of radius ½: points across the section.
        YZ_OVER_D = 2,
        /// y [m] from the axis, |y| ≤ D/2 (coord[1] = 0).
        Y_M = 3,
        /// (y, z) [m] from the axis, inside the disc of radius D/2.
        YZ_M = 4,
    }

    /// [`HelloV1::inflow_kind`]: what a partner publishes as inflow.
    pub mod inflow_kind: u16 {
        /// No inflow (an outlet consumer).
        NONE = 0,
        /// Profiles on `inlet/profile`.
        PROFILE = 1,
        /// Bulk states on `inlet/bulk`, spread into a profile by the solver.
        BULK = 2,
    }

    /// [`HelloV1::profile_model`], [`WelcomeV1::profile_model`]: how the solver spreads a bulk
    /// inflow into a profile.
    pub mod profile_model: u16 {
        /// The case file's inflow profile (request only; the Welcome names the model).
        CASE = 0,
        /// Uniform velocity of each phase.
        UNIFORM = 1,
        /// Laminar parabola with the phase's mean velocity.
        PARABOLIC = 2,
        /// Turbulent power law (exponent from the case file).
        POWER_LAW = 3,
        /// Layers by holdup, heaviest at the bottom, each with its phase velocity.
        STRATIFIED = 4,
    }

    /// [`BulkStateV1::flow_basis`]: which per-phase array defines the flow.
    pub mod flow_basis: u16 {
        /// `mass_flow_kg_s`.
        MASS_FLOW = 1,
        /// `vol_flow_m3_s`.
        VOL_FLOW = 2,
        /// `phase_vel_m_s`.
        PHASE_VEL = 3,
    }

    /// [`BulkStateV1::regime`]: flow regime (informative).
    pub mod regime: u16 {
        /// Not known.
        UNKNOWN = 0,
        /// Stratified (smooth or wavy).
        STRATIFIED = 1,
        /// Slug.
        SLUG = 2,
        /// Annular.
        ANNULAR = 3,
        /// Dispersed bubble.
        DISPERSED_BUBBLE = 4,
        /// Churn.
        CHURN = 5,
        /// One phase only.
        SINGLE_PHASE = 6,
    }

    /// [`WelcomeV1::reason`]: why a Hello was rejected.
    pub mod welcome_reason: u16 {
        /// Accepted.
        OK = 0,
        /// Schema major version differs.
        SCHEMA = 1,
        /// Units are not SI.
        UNITS = 2,
        /// Coordinate kind unknown or not supported by the case.
        COORD = 3,
        /// Phase count, names or densities differ from the case.
        PHASES = 4,
        /// Window length below the solver's minimum, not a multiple of its quantum, or not a
        /// whole fraction of the run.
        WINDOW = 5,
        /// Start or end time invalid or not the case's.
        TIME_RANGE = 6,
        /// Role unknown, taken, or inconsistent with the inflow kind.
        ROLE = 7,
        /// Sync mode unknown or not the case's.
        SYNC_MODE = 8,
        /// `max_points` beyond `MAX_PROFILE_POINTS` or zero for a profile provider.
        CAPACITY = 9,
        /// Pipe diameter differs from the case.
        GEOMETRY = 10,
        /// A field is not finite, out of range, or not valid text.
        MALFORMED = 11,
        /// The solver already has a partner in this role.
        BUSY = 12,
    }

    /// [`StatusV1::state`].
    pub mod state: u16 {
        /// Process started, services being created or opened.
        STARTING = 1,
        /// Waiting for or performing the handshake.
        HANDSHAKE = 2,
        /// Exchanging the initial data.
        INITIAL = 3,
        /// Computing a window.
        RUNNING = 4,
        /// Waiting for the peer's window data.
        WAITING = 5,
        /// Peer lost, continuing with the last data (`peer_loss = HOLD`).
        HOLDING = 6,
        /// Ended cleanly (FINAL sent or received).
        FINISHED = 7,
        /// Ended by an abort.
        ABORTED = 8,
    }

    /// [`WelcomeV1::peer_loss`]: what the solver does when the peer is lost.
    pub mod peer_loss: u16 {
        /// Write a checkpoint and a final snapshot, publish ABORT, exit non-zero.
        ABORT = 0,
        /// Continue with the last inflow data, flagged in the output.
        HOLD = 1,
        /// Keep waiting, with a warning every window timeout.
        WAIT = 2,
    }

    /// Event ids on the event service that shares each pub-sub or control service's name.
    pub mod event_id: usize {
        /// A notifier was created (`notifier_created_event`).
        CONNECTED = 0,
        /// A notifier was dropped (`notifier_dropped_event`): the peer left cleanly.
        DISCONNECTED = 1,
        /// A dead peer's notifier was cleaned up (`notifier_dead_event`).
        DIED = 2,
        /// A new sample was published on the service of the same name.
        DATA = 3,
        /// The receiver consumed a window's sample.
        ACK = 4,
        /// The sender published its FINAL message.
        FINAL = 5,
        /// The sender aborts.
        ABORT = 6,
    }

    /// [`StatusV1::last_rejection`]: the code of each [`validate::Rejection`].
    pub mod rejection_code: u16 {
        /// No rejection.
        NONE = 0,
        /// Schema major version differs.
        SCHEMA_MAJOR = 1,
        /// Wrong `kind` for the service.
        KIND = 2,
        /// Undefined flag bits set.
        UNKNOWN_FLAGS = 3,
        /// Flags that exclude each other.
        CONFLICTING_FLAGS = 4,
        /// Non-zero implicit iteration.
        ITERATION = 5,
        /// A header time is NaN or infinite.
        NON_FINITE_TIME = 6,
        /// `t_end_s < t_begin_s`.
        TIME_REVERSED = 7,
        /// Window times differ from the agreed window grid.
        WINDOW_TIME = 8,
        /// A window before the expected one (duplicate or stale).
        WINDOW_DUPLICATE = 9,
        /// A window after the expected one (one was skipped).
        WINDOW_OUT_OF_ORDER = 10,
        /// Initial data expected and not flagged, or flagged and not expected.
        INITIAL = 11,
        /// More points than announced or than fit.
        TOO_MANY_POINTS = 12,
        /// Header `n_points` differs from the payload's length.
        POINT_COUNT = 13,
        /// An empty profile.
        NO_POINTS = 14,
        /// A value is NaN or infinite.
        NON_FINITE = 15,
        /// A coordinate outside the section.
        COORD_RANGE = 16,
        /// Coordinates not strictly increasing.
        NON_MONOTONE = 17,
        /// A phase fraction or holdup outside [0, 1].
        FRACTION_RANGE = 18,
        /// Phase fractions or holdups not summing to 1.
        FRACTION_SUM = 19,
        /// An entry that must be 0 is not (a phase beyond `n_phases`, an unused coordinate).
        UNUSED_NON_ZERO = 20,
        /// A temperature that is negative or not finite.
        TEMPERATURE = 21,
        /// An unknown enum value in the payload.
        UNKNOWN_VALUE = 22,
        /// A phase with zero holdup carries flow.
        FLOW_WITHOUT_HOLDUP = 23,
        /// A window that ends after the run's end.
        WINDOW_AFTER_END = 24,
        /// A text field that is not NUL-padded UTF-8.
        TEXT = 25,
    }
}

/// Quality of service the solver creates each service with. Openers should `open()` without
/// QoS requirements; if they state any, they must not exceed these, and the overflow setting
/// must match exactly.
pub mod qos {
    /// `history_size` of the data services: a late subscriber gets the last sample.
    pub const DATA_HISTORY_SIZE: usize = 1;
    /// `subscriber_max_buffer_size` of the data services in lock-step and parallel mode: the
    /// partner may run at most this many windows ahead.
    pub const DATA_BUFFER_WINDOWS: usize = 4;
    /// `subscriber_max_buffer_size` of the data services in free-running mode (newest wins).
    pub const FREE_RUNNING_BUFFER: usize = 1;
    /// `max_publishers` of each data service.
    pub const DATA_MAX_PUBLISHERS: usize = 1;
    /// `max_subscribers` of each data service.
    pub const DATA_MAX_SUBSCRIBERS: usize = 4;
    /// `history_size` of the status service.
    pub const STATUS_HISTORY_SIZE: usize = 1;
    /// `subscriber_max_buffer_size` of the status service.
    pub const STATUS_BUFFER: usize = 1;
    /// `max_publishers` of the status service (the solver and up to three partners).
    pub const STATUS_MAX_PUBLISHERS: usize = 4;
    /// `max_subscribers` of the status service.
    pub const STATUS_MAX_SUBSCRIBERS: usize = 8;
    /// `max_servers` of the control service (the solver).
    pub const CONTROL_MAX_SERVERS: usize = 1;
    /// `max_clients` of the control service.
    pub const CONTROL_MAX_CLIENTS: usize = 4;
}

/// Default timeouts [s], used where a Hello leaves a timeout at 0.
pub mod timeouts {
    /// How long a partner retries opening the services and the solver waits for a Hello.
    pub const HANDSHAKE_S: f64 = 120.0;
    /// How long a side waits for the peer's data of one window before the peer-loss policy.
    pub const WINDOW_S: f64 = 300.0;
    /// How long a blocked send waits (backpressure handler) before it fails.
    pub const SEND_S: f64 = 10.0;
    /// Heartbeat period on the status service.
    pub const HEARTBEAT_PERIOD_S: f64 = 1.0;
    /// Heartbeat silence after which the peer is checked for death (`Node::list`).
    pub const HEARTBEAT_TIMEOUT_S: f64 = 10.0;
}

/// Every numeric constant of the protocol as (name, value), for bindings and the layout test.
/// The C header names them `PIPESPH_<NAME>`, the Python module `<NAME>`.
pub const NUMBERS: &[(&str, f64)] = &[
    ("SCHEMA_MAJOR", SCHEMA_MAJOR as f64),
    ("SCHEMA_MINOR", SCHEMA_MINOR as f64),
    ("MAX_PHASES", MAX_PHASES as f64),
    ("MAX_PROFILE_POINTS", MAX_PROFILE_POINTS as f64),
    ("PHASE_NAME_LEN", PHASE_NAME_LEN as f64),
    ("PARTICIPANT_LEN", PARTICIPANT_LEN as f64),
    ("TEXT_LEN", TEXT_LEN as f64),
    ("DEFINED_FLAGS", DEFINED_FLAGS as f64),
    ("PHASE_FRACTION_SUM_TOLERANCE", PHASE_FRACTION_SUM_TOLERANCE),
    ("DENSITY_REL_TOLERANCE", DENSITY_REL_TOLERANCE),
    ("DIAMETER_REL_TOLERANCE", DIAMETER_REL_TOLERANCE),
    ("WINDOW_TIME_TOLERANCE", WINDOW_TIME_TOLERANCE),
    ("COORD_TOLERANCE", COORD_TOLERANCE),
    ("QOS_DATA_HISTORY_SIZE", qos::DATA_HISTORY_SIZE as f64),
    ("QOS_DATA_BUFFER_WINDOWS", qos::DATA_BUFFER_WINDOWS as f64),
    ("QOS_FREE_RUNNING_BUFFER", qos::FREE_RUNNING_BUFFER as f64),
    ("QOS_DATA_MAX_PUBLISHERS", qos::DATA_MAX_PUBLISHERS as f64),
    ("QOS_DATA_MAX_SUBSCRIBERS", qos::DATA_MAX_SUBSCRIBERS as f64),
    ("QOS_STATUS_HISTORY_SIZE", qos::STATUS_HISTORY_SIZE as f64),
    ("QOS_STATUS_BUFFER", qos::STATUS_BUFFER as f64),
    (
        "QOS_STATUS_MAX_PUBLISHERS",
        qos::STATUS_MAX_PUBLISHERS as f64,
    ),
    (
        "QOS_STATUS_MAX_SUBSCRIBERS",
        qos::STATUS_MAX_SUBSCRIBERS as f64,
    ),
    ("QOS_CONTROL_MAX_SERVERS", qos::CONTROL_MAX_SERVERS as f64),
    ("QOS_CONTROL_MAX_CLIENTS", qos::CONTROL_MAX_CLIENTS as f64),
    ("TIMEOUT_HANDSHAKE_S", timeouts::HANDSHAKE_S),
    ("TIMEOUT_WINDOW_S", timeouts::WINDOW_S),
    ("TIMEOUT_SEND_S", timeouts::SEND_S),
    ("TIMEOUT_HEARTBEAT_PERIOD_S", timeouts::HEARTBEAT_PERIOD_S),
    ("TIMEOUT_HEARTBEAT_TIMEOUT_S", timeouts::HEARTBEAT_TIMEOUT_S),
    ("MAX_CASE_NAME_LEN", MAX_CASE_NAME_LEN as f64),
];

/// Every text constant of the protocol as (name, value), for bindings and the layout test.
/// The C header names them `PIPESPH_<NAME>`, the Python module `<NAME>`.
pub const STRINGS: &[(&str, &str)] = &[
    ("UNITS", UNITS),
    ("ICEORYX2_VERSION", ICEORYX2_VERSION),
    ("SERVICE_PREFIX", SERVICE_PREFIX),
    ("ATTR_SCHEMA", attribute::SCHEMA),
    ("ATTR_SCHEMA_VALUE", attribute::SCHEMA_VALUE),
    ("ATTR_UNITS", attribute::UNITS),
    ("ATTR_CASE", attribute::CASE),
    ("ATTR_SYNC_MODE", attribute::SYNC_MODE),
    ("ATTR_COORD", attribute::COORD),
    ("CHANNEL_CONTROL", Channel::Control.path()),
    ("CHANNEL_INLET_PROFILE", Channel::InletProfile.path()),
    ("CHANNEL_INLET_BULK", Channel::InletBulk.path()),
    ("CHANNEL_OUTLET_PROFILE", Channel::OutletProfile.path()),
    ("CHANNEL_OUTLET_BULK", Channel::OutletBulk.path()),
    ("CHANNEL_STATUS", Channel::Status.path()),
];

/// First part of every service name: `pipesph/<case>/v1/<channel>`.
pub const SERVICE_PREFIX: &str = "pipesph/";

/// One service of a coupled run; its name is `pipesph/<case>/v1/<path>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Request-response `HelloV1` → `WelcomeV1`; the partner is the client.
    Control,
    /// Pub-sub `[ProfilePointV1]` with `MsgHeaderV1`, partner → solver.
    InletProfile,
    /// Pub-sub `BulkStateV1` with `MsgHeaderV1`, partner → solver.
    InletBulk,
    /// Pub-sub `[ProfilePointV1]` with `MsgHeaderV1`, solver → partners.
    OutletProfile,
    /// Pub-sub `BulkStateV1` with `MsgHeaderV1`, solver → partners.
    OutletBulk,
    /// Pub-sub `StatusV1` with `MsgHeaderV1`, every participant publishes its heartbeat.
    Status,
}

impl Channel {
    /// Every channel, in the order of the protocol document.
    pub const ALL: [Channel; 6] = [
        Channel::Control,
        Channel::InletProfile,
        Channel::InletBulk,
        Channel::OutletProfile,
        Channel::OutletBulk,
        Channel::Status,
    ];

    /// The channel's part of the service name, e.g. `inlet/profile`.
    pub const fn path(self) -> &'static str {
        match self {
            Channel::Control => "control",
            Channel::InletProfile => "inlet/profile",
            Channel::InletBulk => "inlet/bulk",
            Channel::OutletProfile => "outlet/profile",
            Channel::OutletBulk => "outlet/bulk",
            Channel::Status => "status",
        }
    }
}

/// Longest case name accepted in a service name.
pub const MAX_CASE_NAME_LEN: usize = 64;

/// A case name that cannot be part of a service name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CaseNameError {
    /// The offending case name.
    pub case: String,
}

impl core::fmt::Display for CaseNameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "case name {:?} cannot name a coupling service: use 1 to {MAX_CASE_NAME_LEN} \
             characters from A-Z a-z 0-9 _ - .",
            self.case
        )
    }
}

impl std::error::Error for CaseNameError {}

/// The iceoryx2 service name of `channel` for the run of `case`: `pipesph/<case>/v1/<channel>`.
/// The event service that wakes the peer has the same name.
///
/// ```
/// use pipesph_interfaces::{service_name, Channel};
/// assert_eq!(
///     service_name("pipe_a", Channel::InletProfile).unwrap(),
///     "pipesph/pipe_a/v1/inlet/profile"
/// );
/// assert!(service_name("a/b", Channel::Status).is_err());
/// ```
pub fn service_name(case: &str, channel: Channel) -> Result<String, CaseNameError> {
    let ok = !case.is_empty()
        && case.len() <= MAX_CASE_NAME_LEN
        && case
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'));
    if !ok {
        return Err(CaseNameError {
            case: case.to_owned(),
        });
    }
    Ok(format!(
        "{SERVICE_PREFIX}{case}/v{SCHEMA_MAJOR}/{}",
        channel.path()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_names_follow_the_scheme() {
        let names: Vec<String> = Channel::ALL
            .iter()
            .map(|&c| service_name("pipe-1.a", c).unwrap())
            .collect();
        assert_eq!(
            names,
            [
                "pipesph/pipe-1.a/v1/control",
                "pipesph/pipe-1.a/v1/inlet/profile",
                "pipesph/pipe-1.a/v1/inlet/bulk",
                "pipesph/pipe-1.a/v1/outlet/profile",
                "pipesph/pipe-1.a/v1/outlet/bulk",
                "pipesph/pipe-1.a/v1/status",
            ]
        );
        let long = "x".repeat(MAX_CASE_NAME_LEN);
        assert!(service_name(&long, Channel::Control).unwrap().len() < 255);
        for bad in ["", "a/b", "a b", "ä", &"x".repeat(MAX_CASE_NAME_LEN + 1)] {
            let err = service_name(bad, Channel::Control).unwrap_err();
            assert!(err.to_string().contains("cannot name"), "{err}");
        }
    }

    #[test]
    fn enum_values_are_unique_within_each_group() {
        for (group, values) in ENUMS {
            for (i, (name, value)) in values.iter().enumerate() {
                for (other, other_value) in &values[i + 1..] {
                    assert_ne!(value, other_value, "{group}: {name} and {other}");
                }
            }
        }
        assert_eq!(DEFINED_FLAGS, 0b1_1111);
        assert_eq!(attribute::SCHEMA_VALUE, SCHEMA_MAJOR.to_string());
    }
}
