"""pipesph coupling interface, schema v1: ctypes declarations of the iceoryx2 payloads.

The protocol (services, QoS, state machine, timeouts, versioning) is in interfaces/README.md;
interfaces/pipesph-coupling-v1.json says the same for machines. Every structure here is laid out
exactly like its Rust original in the pipesph-interfaces crate; the layout test of the pipesph
test suite checks size, alignment, every field offset and every constant against Rust, the C
header and the JSON.

Use it with the iceoryx2 Python binding, exactly version 0.10.0 (``pip install iceoryx2==0.10.0``)::

    import iceoryx2 as iox2
    import pipesph_coupling_v1 as pc

    name = iox2.ServiceName.new(pc.service_name("my_case", pc.CHANNEL_INLET_PROFILE))
    service = (node.service_builder(name)
               .publish_subscribe(iox2.Slice[pc.ProfilePointV1])
               .user_header(pc.MsgHeaderV1)
               .open())

Each structure's ``type_name()`` is the iceoryx2 type name (``pipesph_<Name>V1``), so a service
opened with these classes matches the solver's Rust types.

Units: SI, with the unit in the field name (_s, _m, _m_s, _pa, _kg_m3, _kg_s, _m3_s, _k, _ns);
pressures are gauge pressures relative to the p_ref_pa agreed in the handshake.

Text fields are ``c_char`` arrays holding UTF-8, NUL-padded. Write them with ``set_text`` and
read them with ``get_text``: plain assignment (``hello.participant = b"..."``) leaves the old
bytes after the new NUL, and the solver rejects such a field.

numpy is optional: it is imported only by ``profile_point_dtype`` and the array helpers.

iceoryx2 0.10.0 bug (eclipse-iceoryx/iceoryx2 issue #1533): for slices the Python binding
reports the payload length in bytes, not elements. Never use ``len(sample.payload())`` or an
unbounded ``as_memory_view()``: take the element count from ``sample.header.number_of_elements``
(``received_points``) and pass ``count=n`` to numpy (``loaned_points_array``).
"""

import ctypes

# ---- Numbers -------------------------------------------------------------------------------------
# Schema major version. A breaking change bumps it, together with the `V1` suffix of every type
# name and the `/v1/` in every service name, so that old and new peers fail at `open`.
SCHEMA_MAJOR = 1
# Schema minor version. A minor version only gives meaning to `reserved` fields or adds optional
# services; a receiver accepts every minor of its major.
SCHEMA_MINOR = 0
# Most phases a message can describe (the length of every per-phase array).
MAX_PHASES = 4
# Most points in one profile: a D/dx = 100 pipe section has about 7,850 rows of particles.
MAX_PROFILE_POINTS = 16384
# Bytes of one phase name in `HelloV1::phase_names`.
PHASE_NAME_LEN = 16
# Bytes of a participant name.
PARTICIPANT_LEN = 32
# Bytes of a human-readable message (`WelcomeV1::message`, `StatusV1::last_error`).
TEXT_LEN = 128
# Every flag bit v1 defines; a message with any other bit set is rejected.
DEFINED_FLAGS = 31
# Largest |Σ phase fraction − 1| (and |Σ holdup − 1|) accepted: f32 fractions rounded to six
# digits sum to within 1e-6, so 1e-4 passes honest rounding and catches a missing phase.
PHASE_FRACTION_SUM_TOLERANCE = 0.0001
# Largest relative difference between a partner's and the case's phase density accepted at
# handshake: 1 % passes 998.2 against 1000 kg/m³ and catches swapped phases.
DENSITY_REL_TOLERANCE = 0.01
# Largest relative difference accepted between the pipe diameters of partner and case.
DIAMETER_REL_TOLERANCE = 1e-06
# Largest difference between a message's window times and `t_start_s + k · window_dt_s`, as a
# fraction of `window_dt_s`.
WINDOW_TIME_TOLERANCE = 1e-06
# Relative slack on the coordinate ranges (r/R ≤ 1 + this, |y/D| ≤ ½ (1 + this), ...).
COORD_TOLERANCE = 1e-06
# `history_size` of the data services: a late subscriber gets the last sample.
QOS_DATA_HISTORY_SIZE = 1
# `subscriber_max_buffer_size` of the data services in lock-step and parallel mode: the partner
# may run at most this many windows ahead.
QOS_DATA_BUFFER_WINDOWS = 4
# `subscriber_max_buffer_size` of the data services in free-running mode (newest wins).
QOS_FREE_RUNNING_BUFFER = 1
# `max_publishers` of each data service.
QOS_DATA_MAX_PUBLISHERS = 1
# `max_subscribers` of each data service.
QOS_DATA_MAX_SUBSCRIBERS = 4
# `history_size` of the status service.
QOS_STATUS_HISTORY_SIZE = 1
# `subscriber_max_buffer_size` of the status service.
QOS_STATUS_BUFFER = 1
# `max_publishers` of the status service (the solver and up to three partners).
QOS_STATUS_MAX_PUBLISHERS = 4
# `max_subscribers` of the status service.
QOS_STATUS_MAX_SUBSCRIBERS = 8
# `max_servers` of the control service (the solver).
QOS_CONTROL_MAX_SERVERS = 1
# `max_clients` of the control service.
QOS_CONTROL_MAX_CLIENTS = 4
# How long a partner retries opening the services and the solver waits for a Hello.
TIMEOUT_HANDSHAKE_S = 120.0
# How long a side waits for the peer's data of one window before the peer-loss policy.
TIMEOUT_WINDOW_S = 300.0
# How long a blocked send waits (backpressure handler) before it fails.
TIMEOUT_SEND_S = 10.0
# Heartbeat period on the status service.
TIMEOUT_HEARTBEAT_PERIOD_S = 1.0
# Heartbeat silence after which the peer is checked for death (`Node::list`).
TIMEOUT_HEARTBEAT_TIMEOUT_S = 10.0
# Longest case name accepted in a service name.
MAX_CASE_NAME_LEN = 64

# ---- Text ----------------------------------------------------------------------------------------
# Units used by every coupling field, as in the case files.
UNITS = "SI"
# The iceoryx2 version every side must use, exactly (`iceoryx2 = "=0.10.0"`, `iceoryx2==0.10.0`).
ICEORYX2_VERSION = "0.10.0"
# First part of every service name: `pipesph/<case>/v1/<channel>`.
SERVICE_PREFIX = "pipesph/"
# Schema major version as decimal text, `"1"` (the minor is not in the attribute, so that minor
# versions can open each other's services).
ATTR_SCHEMA = "pipesph.schema"
# The value of `SCHEMA`: the schema major version as decimal text.
ATTR_SCHEMA_VALUE = "1"
# Unit system, `"SI"`.
ATTR_UNITS = "pipesph.units"
# The case name of the run.
ATTR_CASE = "pipesph.case"
# The sync mode the case is configured for, by name (`"lock_step"`, `"parallel"`,
# `"free_running"`); it fixes the services' overflow behaviour.
ATTR_SYNC_MODE = "pipesph.sync_mode"
# The profile coordinate kind, by name (`"r_over_r"`, `"y_over_d"`, ...).
ATTR_COORD = "pipesph.coord"
# Channel part of the service name `pipesph/<case>/v1/<channel>`.
CHANNEL_CONTROL = "control"
# Channel part of the service name `pipesph/<case>/v1/<channel>`.
CHANNEL_INLET_PROFILE = "inlet/profile"
# Channel part of the service name `pipesph/<case>/v1/<channel>`.
CHANNEL_INLET_BULK = "inlet/bulk"
# Channel part of the service name `pipesph/<case>/v1/<channel>`.
CHANNEL_OUTLET_PROFILE = "outlet/profile"
# Channel part of the service name `pipesph/<case>/v1/<channel>`.
CHANNEL_OUTLET_BULK = "outlet/bulk"
# Channel part of the service name `pipesph/<case>/v1/<channel>`.
CHANNEL_STATUS = "status"

# ---- Enums (u16 fields; event ids are iceoryx2 EventId values) -----------------------------------

# kind: `MsgHeaderV1::kind`: what the payload is.
# A `[ProfilePointV1]` slice.
KIND_PROFILE = 1
# A `BulkStateV1`.
KIND_BULK = 2
# A `StatusV1`.
KIND_STATUS = 3

# flag: `MsgHeaderV1::flags` bits.
# The sender's last message; the receiver finishes this window and ends.
FLAG_FINAL = 1
# Initial data at the first window's start (`t_begin_s = t_end_s = t_k`).
FLAG_INITIAL = 2
# No new data: the values of the previous window, repeated (hold).
FLAG_REPEAT = 4
# Values extrapolated by the sender, not computed.
FLAG_EXTRAPOLATED = 8
# The sender aborts the run; the payload carries no data (empty slice or zeroed) and is not
# validated beyond the header's schema and kind.
FLAG_ABORT = 16

# role: `HelloV1::role`, `StatusV1::role`: what a participant does (bits 0 and 1 combine).
# Publishes the inflow (`inlet/profile` or `inlet/bulk`).
ROLE_INLET_PROVIDER = 1
# Subscribes to the outflow (`outlet/profile`, `outlet/bulk`).
ROLE_OUTLET_CONSUMER = 2
# Both (a two-way coupled 1-D model).
ROLE_BOTH = 3
# The solver itself (status only).
ROLE_SOLVER = 4

# sync_mode: `HelloV1::sync_mode`, `WelcomeV1::sync_mode`.
# Serial explicit, the partner leads: it publishes window k, the solver computes k.
SYNC_MODE_LOCK_STEP = 0
# Parallel explicit: both compute window k from the other's window k − 1.
SYNC_MODE_PARALLEL = 1
# The solver never waits; it uses the newest inflow and holds it when data is late.
SYNC_MODE_FREE_RUNNING = 2

# units: `HelloV1::units`.
# SI units as in the field names.
UNITS_SI = 1

# coord_kind: `HelloV1::coord_kind`: meaning of `ProfilePointV1::coord`.
# r/R ∈ [0, 1], axisymmetric (coord[1] = 0).
COORD_KIND_R_OVER_R = 0
# y/D ∈ [−½, ½] along the vertical through the axis (coord[1] = 0); in 2-D D is the channel
# height.
COORD_KIND_Y_OVER_D = 1
# (y, z)/D inside the disc of radius ½: points across the section.
COORD_KIND_YZ_OVER_D = 2
# y [m] from the axis, |y| ≤ D/2 (coord[1] = 0).
COORD_KIND_Y_M = 3
# (y, z) [m] from the axis, inside the disc of radius D/2.
COORD_KIND_YZ_M = 4

# inflow_kind: `HelloV1::inflow_kind`: what a partner publishes as inflow.
# No inflow (an outlet consumer).
INFLOW_KIND_NONE = 0
# Profiles on `inlet/profile`.
INFLOW_KIND_PROFILE = 1
# Bulk states on `inlet/bulk`, spread into a profile by the solver.
INFLOW_KIND_BULK = 2

# profile_model: `HelloV1::profile_model`, `WelcomeV1::profile_model`: how the solver spreads a
# bulk inflow into a profile.
# The case file's inflow profile (request only; the Welcome names the model).
PROFILE_MODEL_CASE = 0
# Uniform velocity of each phase.
PROFILE_MODEL_UNIFORM = 1
# Laminar parabola with the phase's mean velocity.
PROFILE_MODEL_PARABOLIC = 2
# Turbulent power law (exponent from the case file).
PROFILE_MODEL_POWER_LAW = 3
# Layers by holdup, heaviest at the bottom, each with its phase velocity.
PROFILE_MODEL_STRATIFIED = 4

# flow_basis: `BulkStateV1::flow_basis`: which per-phase array defines the flow.
# `mass_flow_kg_s`.
FLOW_BASIS_MASS_FLOW = 1
# `vol_flow_m3_s`.
FLOW_BASIS_VOL_FLOW = 2
# `phase_vel_m_s`.
FLOW_BASIS_PHASE_VEL = 3

# regime: `BulkStateV1::regime`: flow regime (informative).
# Not known.
REGIME_UNKNOWN = 0
# Stratified (smooth or wavy).
REGIME_STRATIFIED = 1
# Slug.
REGIME_SLUG = 2
# Annular.
REGIME_ANNULAR = 3
# Dispersed bubble.
REGIME_DISPERSED_BUBBLE = 4
# Churn.
REGIME_CHURN = 5
# One phase only.
REGIME_SINGLE_PHASE = 6

# welcome_reason: `WelcomeV1::reason`: why a Hello was rejected.
# Accepted.
WELCOME_REASON_OK = 0
# Schema major version differs.
WELCOME_REASON_SCHEMA = 1
# Units are not SI.
WELCOME_REASON_UNITS = 2
# Coordinate kind unknown or not supported by the case.
WELCOME_REASON_COORD = 3
# Phase count, names or densities differ from the case.
WELCOME_REASON_PHASES = 4
# Window length below the solver's minimum, not a multiple of its quantum, or not a whole
# fraction of the run.
WELCOME_REASON_WINDOW = 5
# Start or end time invalid or not the case's.
WELCOME_REASON_TIME_RANGE = 6
# Role unknown, taken, or inconsistent with the inflow kind.
WELCOME_REASON_ROLE = 7
# Sync mode unknown or not the case's.
WELCOME_REASON_SYNC_MODE = 8
# `max_points` beyond `MAX_PROFILE_POINTS` or zero for a profile provider.
WELCOME_REASON_CAPACITY = 9
# Pipe diameter differs from the case.
WELCOME_REASON_GEOMETRY = 10
# A field is not finite, out of range, or not valid text.
WELCOME_REASON_MALFORMED = 11
# The solver already has a partner in this role.
WELCOME_REASON_BUSY = 12

# state: `StatusV1::state`.
# Process started, services being created or opened.
STATE_STARTING = 1
# Waiting for or performing the handshake.
STATE_HANDSHAKE = 2
# Exchanging the initial data.
STATE_INITIAL = 3
# Computing a window.
STATE_RUNNING = 4
# Waiting for the peer's window data.
STATE_WAITING = 5
# Peer lost, continuing with the last data (`peer_loss = HOLD`).
STATE_HOLDING = 6
# Ended cleanly (FINAL sent or received).
STATE_FINISHED = 7
# Ended by an abort.
STATE_ABORTED = 8

# peer_loss: `WelcomeV1::peer_loss`: what the solver does when the peer is lost.
# Write a checkpoint and a final snapshot, publish ABORT, exit non-zero.
PEER_LOSS_ABORT = 0
# Continue with the last inflow data, flagged in the output.
PEER_LOSS_HOLD = 1
# Keep waiting, with a warning every window timeout.
PEER_LOSS_WAIT = 2

# event_id: Event ids on the event service that shares each pub-sub or control service's name.
# A notifier was created (`notifier_created_event`).
EVENT_ID_CONNECTED = 0
# A notifier was dropped (`notifier_dropped_event`): the peer left cleanly.
EVENT_ID_DISCONNECTED = 1
# A dead peer's notifier was cleaned up (`notifier_dead_event`).
EVENT_ID_DIED = 2
# A new sample was published on the service of the same name.
EVENT_ID_DATA = 3
# The receiver consumed a window's sample.
EVENT_ID_ACK = 4
# The sender published its FINAL message.
EVENT_ID_FINAL = 5
# The sender aborts.
EVENT_ID_ABORT = 6

# rejection_code: `StatusV1::last_rejection`: the code of each `validate::Rejection`.
# No rejection.
REJECTION_CODE_NONE = 0
# Schema major version differs.
REJECTION_CODE_SCHEMA_MAJOR = 1
# Wrong `kind` for the service.
REJECTION_CODE_KIND = 2
# Undefined flag bits set.
REJECTION_CODE_UNKNOWN_FLAGS = 3
# Flags that exclude each other.
REJECTION_CODE_CONFLICTING_FLAGS = 4
# Non-zero implicit iteration.
REJECTION_CODE_ITERATION = 5
# A header time is NaN or infinite.
REJECTION_CODE_NON_FINITE_TIME = 6
# `t_end_s < t_begin_s`.
REJECTION_CODE_TIME_REVERSED = 7
# Window times differ from the agreed window grid.
REJECTION_CODE_WINDOW_TIME = 8
# A window before the expected one (duplicate or stale).
REJECTION_CODE_WINDOW_DUPLICATE = 9
# A window after the expected one (one was skipped).
REJECTION_CODE_WINDOW_OUT_OF_ORDER = 10
# Initial data expected and not flagged, or flagged and not expected.
REJECTION_CODE_INITIAL = 11
# More points than announced or than fit.
REJECTION_CODE_TOO_MANY_POINTS = 12
# Header `n_points` differs from the payload's length.
REJECTION_CODE_POINT_COUNT = 13
# An empty profile.
REJECTION_CODE_NO_POINTS = 14
# A value is NaN or infinite.
REJECTION_CODE_NON_FINITE = 15
# A coordinate outside the section.
REJECTION_CODE_COORD_RANGE = 16
# Coordinates not strictly increasing.
REJECTION_CODE_NON_MONOTONE = 17
# A phase fraction or holdup outside [0, 1].
REJECTION_CODE_FRACTION_RANGE = 18
# Phase fractions or holdups not summing to 1.
REJECTION_CODE_FRACTION_SUM = 19
# An entry that must be 0 is not (a phase beyond `n_phases`, an unused coordinate).
REJECTION_CODE_UNUSED_NON_ZERO = 20
# A temperature that is negative or not finite.
REJECTION_CODE_TEMPERATURE = 21
# An unknown enum value in the payload.
REJECTION_CODE_UNKNOWN_VALUE = 22
# A phase with zero holdup carries flow.
REJECTION_CODE_FLOW_WITHOUT_HOLDUP = 23
# A window that ends after the run's end.
REJECTION_CODE_WINDOW_AFTER_END = 24
# A text field that is not NUL-padded UTF-8.
REJECTION_CODE_TEXT = 25


# ---- Payloads ------------------------------------------------------------------------------------


class MsgHeaderV1(ctypes.Structure):
    """
    User header of every publish-subscribe sample (56 bytes, align 8). Window `k` covers
    `[t_begin_s, t_end_s]` = `[t_k, t_{k+1}]` with `t_k = t_start_s + k · window_dt_s` from the
    handshake; the data is valid at `t_end_s`. An `INITIAL` message carries the data at `t_k` of
    the first window, with `t_begin_s = t_end_s = t_k`.

    Fields:
        schema_major: Schema major version, `SCHEMA_MAJOR` (1). A receiver rejects any other
            value.
        schema_minor: Schema minor version of the sender; a receiver accepts any minor of its
            major.
        kind: What the payload is: `kind` (`PROFILE`, `BULK`, `STATUS`).
        flags: Bit set of `flag` (`FINAL`, `INITIAL`, `REPEAT`, `EXTRAPOLATED`, `ABORT`);
            undefined bits must be zero.
        window: Coupling window index k (the first one is `WelcomeV1::first_window`).
        iteration: Implicit-coupling iteration within the window; always 0 in v1.
        n_points: Number of `ProfilePointV1` elements in the slice; 0 for fixed-size payloads.
        t_begin_s: Window start time t_k [s], on the coupled run's clock (`t_start_s` of the
            handshake).
        t_end_s: Window end time t_{k+1} [s]; the data is valid at this time.
        sender_time_s: The sender's own simulation time when it published [s] (diagnostic).
        wall_clock_ns: Wall-clock time of publishing [ns since the Unix epoch] (diagnostic,
            data age).
    """

    _fields_ = [
        ("schema_major", ctypes.c_uint16),
        ("schema_minor", ctypes.c_uint16),
        ("kind", ctypes.c_uint16),
        ("flags", ctypes.c_uint16),
        ("window", ctypes.c_uint64),
        ("iteration", ctypes.c_uint32),
        ("n_points", ctypes.c_uint32),
        ("t_begin_s", ctypes.c_double),
        ("t_end_s", ctypes.c_double),
        ("sender_time_s", ctypes.c_double),
        ("wall_clock_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name():
        """The iceoryx2 type name."""
        return "pipesph_MsgHeaderV1"


class ProfilePointV1(ctypes.Structure):
    """
    One point of a profile across the pipe section (48 bytes, align 4); sent as a slice
    `[ProfilePointV1]` with a `MsgHeaderV1` user header. Points are ordered by strictly increasing
    coordinate (lexicographically `(coord[0], coord[1])` for the two-dimensional coordinate kinds).

    Fields:
        coord: Section coordinate; `HelloV1::coord_kind` sets its meaning and unit
            (`coord_kind`): `R_OVER_R` r/R ∈ [0, 1] and `Y_OVER_D` y/D ∈ [−½, ½] use `coord[0]`
            only (`coord[1]` = 0); `YZ_OVER_D` (y, z)/D inside the disc of radius ½; `Y_M` y [m]
            and `YZ_M` (y, z) [m] from the pipe axis. Dimensionless or m.
        vel_m_s: Velocity [m/s] in the pipe frame: axial (flow direction), transverse y
            (vertical, up), transverse z.
        p_gauge_pa: Static pressure relative to the agreed `WelcomeV1::p_ref_pa` [Pa] (absolute
            = `p_ref_pa + p_gauge_pa`). Relative, so that an f32 resolves the small differences
            across a section: its step is at most 1e-3 Pa below 8 kPa, against 8e-3 Pa at an
            absolute 1 bar.
        phase_fraction: Volume fraction of each phase, dimensionless, in [0, 1], summing to 1
            within `PHASE_FRACTION_SUM_TOLERANCE`; entries from `n_phases` on are 0.
        temperature_k: Temperature [K]; 0 when not given (the solver is isothermal).
        reserved: Written as 0, ignored on receipt.
    """

    _fields_ = [
        ("coord", ctypes.c_float * 2),
        ("vel_m_s", ctypes.c_float * 3),
        ("p_gauge_pa", ctypes.c_float),
        ("phase_fraction", ctypes.c_float * 4),
        ("temperature_k", ctypes.c_float),
        ("reserved", ctypes.c_float),
    ]

    @staticmethod
    def type_name():
        """The iceoryx2 type name."""
        return "pipesph_ProfilePointV1"


class BulkStateV1(ctypes.Structure):
    """
    Area-averaged state of the pipe section (152 bytes, align 8), with a `MsgHeaderV1` user header
    (`kind = BULK`, `n_points = 0`). As inflow, the solver spreads it into a profile with the
    profile model agreed in the handshake (`profile_model`); as outflow, the solver fills every
    field. Per-phase arrays use entries `0..n_phases`; the others are 0.

    Fields:
        p_mean_gauge_pa: Mean static pressure over the section relative to the agreed
            `WelcomeV1::p_ref_pa` [Pa].
        mass_flow_kg_s: Mass flow rate of each phase through the section [kg/s] (positive
            downstream).
        vol_flow_m3_s: Volume flow rate of each phase at local conditions [m³/s] (positive
            downstream).
        holdup: Holdup of each phase: its share of the section area, dimensionless, in [0, 1],
            summing to 1 within `PHASE_FRACTION_SUM_TOLERANCE`.
        phase_vel_m_s: Area-averaged axial velocity of each phase [m/s] (positive downstream).
        temperature_k: Mean temperature [K]; 0 when not given.
        regime: Flow regime, `regime` (informative).
        flow_basis: Which per-phase array defines the flow, `flow_basis`; the other two are
            informative (0 when unknown).
        reserved: Written as 0, ignored on receipt.
    """

    _fields_ = [
        ("p_mean_gauge_pa", ctypes.c_double),
        ("mass_flow_kg_s", ctypes.c_double * 4),
        ("vol_flow_m3_s", ctypes.c_double * 4),
        ("holdup", ctypes.c_double * 4),
        ("phase_vel_m_s", ctypes.c_double * 4),
        ("temperature_k", ctypes.c_double),
        ("regime", ctypes.c_uint16),
        ("flow_basis", ctypes.c_uint16),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name():
        """The iceoryx2 type name."""
        return "pipesph_BulkStateV1"


class HelloV1(ctypes.Structure):
    """
    Handshake request of a partner on the `control` service (240 bytes, align 8). Everything a
    partner assumes about the coupled run; the solver answers with `WelcomeV1`. Timeouts of 0 ask
    for the solver's defaults.

    Fields:
        schema_major: Schema major version of the partner, `SCHEMA_MAJOR`.
        schema_minor: Schema minor version of the partner.
        role: What the partner does, `role`.
        sync_mode: Requested synchronisation, `sync_mode`.
        units: Unit system, `units` (`SI` only).
        coord_kind: Meaning of `ProfilePointV1::coord`, `coord_kind`.
        n_phases: Number of phases, 1..=`MAX_PHASES`; must match the case.
        inflow_kind: What the partner publishes as inflow, `inflow_kind`.
        profile_model: Requested model to spread a bulk inflow into a profile, `profile_model`.
        reserved0: Written as 0, ignored on receipt.
        max_points: Largest inflow profile the partner will send (points); 0 when it sends
            none.
        window_dt_s: Coupling window length [s].
        t_start_s: Start time of the coupled run [s] (t_0 of window 0).
        t_end_s: End time of the coupled run [s]; a whole number of windows after `t_start_s`.
        pipe_diameter_m: Pipe diameter (channel height in 2-D) [m], a consistency check against
            the case.
        p_ref_pa: Absolute pressure the partner's gauge pressures refer to [Pa] (a proposal:
            the Welcome's value is the one both sides use).
        window_timeout_s: How long to wait for a window's data before the peer-loss policy
            applies [s].
        send_timeout_s: How long a blocked send may wait for a full queue to drain [s].
        heartbeat_period_s: Period of the partner's `StatusV1` heartbeat [s].
        heartbeat_timeout_s: Heartbeat silence after which the peer is checked for death [s].
        phase_density_kg_m3: Reference density of each phase [kg/m³], checked against the case
            within `DENSITY_REL_TOLERANCE`.
        phase_names: Name of each phase as in the case file (text, `PHASE_NAME_LEN` bytes
            each).
        participant: Name of the partner, for logs and status (text, `PARTICIPANT_LEN` bytes).
        reserved: Written as 0, ignored on receipt.
    """

    _fields_ = [
        ("schema_major", ctypes.c_uint16),
        ("schema_minor", ctypes.c_uint16),
        ("role", ctypes.c_uint16),
        ("sync_mode", ctypes.c_uint16),
        ("units", ctypes.c_uint16),
        ("coord_kind", ctypes.c_uint16),
        ("n_phases", ctypes.c_uint16),
        ("inflow_kind", ctypes.c_uint16),
        ("profile_model", ctypes.c_uint16),
        ("reserved0", ctypes.c_uint16),
        ("max_points", ctypes.c_uint32),
        ("window_dt_s", ctypes.c_double),
        ("t_start_s", ctypes.c_double),
        ("t_end_s", ctypes.c_double),
        ("pipe_diameter_m", ctypes.c_double),
        ("p_ref_pa", ctypes.c_double),
        ("window_timeout_s", ctypes.c_double),
        ("send_timeout_s", ctypes.c_double),
        ("heartbeat_period_s", ctypes.c_double),
        ("heartbeat_timeout_s", ctypes.c_double),
        ("phase_density_kg_m3", ctypes.c_double * 4),
        ("phase_names", (ctypes.c_char * 16) * 4),
        ("participant", ctypes.c_char * 32),
        ("reserved", ctypes.c_uint32 * 4),
    ]

    @staticmethod
    def type_name():
        """The iceoryx2 type name."""
        return "pipesph_HelloV1"


class WelcomeV1(ctypes.Structure):
    """
    The solver's answer to `HelloV1` on the `control` service (240 bytes, align 8). When `accepted`
    is 1 its values are binding for both sides; when 0, `reason` and `message` say why and the
    partner must not publish.

    Fields:
        accepted: 1 accepted, 0 rejected.
        reason: `welcome_reason`; `OK` when accepted.
        schema_major: The solver's schema major version.
        schema_minor: The solver's schema minor version.
        sync_mode: Agreed synchronisation, `sync_mode`.
        peer_loss: What the solver does when the peer is lost, `peer_loss`.
        profile_model: Model the solver uses to spread a bulk inflow, `profile_model`.
        reserved0: Written as 0, ignored on receipt.
        first_window: First window the partner publishes (non-zero on a restart).
        window_dt_s: Agreed window length [s].
        t_start_s: Agreed start time [s].
        t_end_s: Agreed end time [s].
        p_ref_pa: Absolute pressure every gauge pressure refers to [Pa].
        window_timeout_s: Agreed window timeout [s].
        send_timeout_s: Agreed send timeout [s].
        heartbeat_period_s: Agreed heartbeat period [s].
        heartbeat_timeout_s: Agreed heartbeat timeout [s].
        max_points: Largest inflow profile the solver accepts (points): the publisher's
            `initial_max_slice_len`.
        outlet_points: Points in every outflow profile the solver publishes.
        message: Human-readable reason or remark (text, `TEXT_LEN` bytes).
        reserved: Written as 0, ignored on receipt.
    """

    _fields_ = [
        ("accepted", ctypes.c_uint16),
        ("reason", ctypes.c_uint16),
        ("schema_major", ctypes.c_uint16),
        ("schema_minor", ctypes.c_uint16),
        ("sync_mode", ctypes.c_uint16),
        ("peer_loss", ctypes.c_uint16),
        ("profile_model", ctypes.c_uint16),
        ("reserved0", ctypes.c_uint16),
        ("first_window", ctypes.c_uint64),
        ("window_dt_s", ctypes.c_double),
        ("t_start_s", ctypes.c_double),
        ("t_end_s", ctypes.c_double),
        ("p_ref_pa", ctypes.c_double),
        ("window_timeout_s", ctypes.c_double),
        ("send_timeout_s", ctypes.c_double),
        ("heartbeat_period_s", ctypes.c_double),
        ("heartbeat_timeout_s", ctypes.c_double),
        ("max_points", ctypes.c_uint32),
        ("outlet_points", ctypes.c_uint32),
        ("message", ctypes.c_char * 128),
        ("reserved", ctypes.c_uint32 * 4),
    ]

    @staticmethod
    def type_name():
        """The iceoryx2 type name."""
        return "pipesph_WelcomeV1"


class StatusV1(ctypes.Structure):
    """
    Heartbeat of each participant on the `status` service (192 bytes, align 8), with a
    `MsgHeaderV1` user header (`kind = STATUS`, `window` = the window being worked on,
    `sender_time_s` = simulation time, `n_points = 0`).

    Fields:
        role: Who sends it, `role` (`SOLVER` for the solver).
        state: `state` of the sender.
        last_rejection: `rejection_code` of the last message the sender rejected; 0 if none.
        reserved0: Written as 0, ignored on receipt.
        rejected_count: Messages the sender has rejected so far.
        reserved1: Written as 0, ignored on receipt.
        steps: Time steps the sender has taken.
        data_age_s: Age of the inflow data in use [s] (simulation time since its `t_end_s`; 0
            in lock-step).
        last_error: Last error or rejection, human-readable (text, `TEXT_LEN` bytes).
        participant: Name of the sender (text, `PARTICIPANT_LEN` bytes).
    """

    _fields_ = [
        ("role", ctypes.c_uint16),
        ("state", ctypes.c_uint16),
        ("last_rejection", ctypes.c_uint16),
        ("reserved0", ctypes.c_uint16),
        ("rejected_count", ctypes.c_uint32),
        ("reserved1", ctypes.c_uint32),
        ("steps", ctypes.c_uint64),
        ("data_age_s", ctypes.c_double),
        ("last_error", ctypes.c_char * 128),
        ("participant", ctypes.c_char * 32),
    ]

    @staticmethod
    def type_name():
        """The iceoryx2 type name."""
        return "pipesph_StatusV1"


# ---- Helpers -------------------------------------------------------------------------------------

#: Every payload structure, in the order of the protocol document.
STRUCTS = (MsgHeaderV1, ProfilePointV1, BulkStateV1, HelloV1, WelcomeV1, StatusV1)

#: Every channel, in the order of the protocol document.
CHANNELS = (
    CHANNEL_CONTROL,
    CHANNEL_INLET_PROFILE,
    CHANNEL_INLET_BULK,
    CHANNEL_OUTLET_PROFILE,
    CHANNEL_OUTLET_BULK,
    CHANNEL_STATUS,
)

_CASE_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-.")


def service_name(case, channel):
    """The iceoryx2 service name of ``channel`` for the run of ``case``:
    ``pipesph/<case>/v1/<channel>``. The event service that wakes the peer has the same name."""
    if not 1 <= len(case) <= MAX_CASE_NAME_LEN or not set(case) <= _CASE_CHARS:
        raise ValueError(
            f"case name {case!r} cannot name a coupling service: use 1 to "
            f"{MAX_CASE_NAME_LEN} characters from A-Z a-z 0-9 _ - ."
        )
    if channel not in CHANNELS:
        raise ValueError(f"unknown channel {channel!r}; one of {CHANNELS}")
    return f"{SERVICE_PREFIX}{case}/v{SCHEMA_MAJOR}/{channel}"


def encode_text(text, size):
    """``text`` as UTF-8, cut at a character boundary to at most ``size`` bytes."""
    raw = text.encode("utf-8")
    while len(raw) > size:
        text = text[:-1]
        raw = text.encode("utf-8")
    return raw


def _text_field(struct, field, index):
    """(address, size) of a text field, ``index`` selecting one entry of ``phase_names``."""
    descriptor = getattr(type(struct), field)
    address = ctypes.addressof(struct) + descriptor.offset
    size = descriptor.size
    if index is not None:
        count = len(getattr(struct, field))
        if not 0 <= index < count:
            raise IndexError(f"{field}[{index}] out of range 0..{count}")
        size //= count
        address += index * size
    return address, size


def set_text(struct, field, text, index=None):
    """Writes ``text`` into the text field ``field`` of ``struct`` (``index`` for
    ``phase_names``), NUL-padding the whole field; returns whether all of ``text`` fitted."""
    address, size = _text_field(struct, field, index)
    raw = encode_text(text, size)
    ctypes.memset(address, 0, size)
    ctypes.memmove(address, raw, len(raw))
    return len(raw) == len(text.encode("utf-8"))


def get_text(struct, field, index=None):
    """The text in field ``field`` of ``struct``; ``ValueError`` if it is not NUL-padded UTF-8."""
    address, size = _text_field(struct, field, index)
    raw = ctypes.string_at(address, size)
    text, _, rest = raw.partition(b"\0")
    if rest.strip(b"\0"):
        raise ValueError(f"{field}: non-NUL bytes after the end of the text")
    return text.decode("utf-8")


def make_header(kind, window, t_begin_s, t_end_s, n_points=0, flags=0):
    """A ``MsgHeaderV1`` of this schema version."""
    return MsgHeaderV1(
        schema_major=SCHEMA_MAJOR,
        schema_minor=SCHEMA_MINOR,
        kind=kind,
        flags=flags,
        window=window,
        n_points=n_points,
        t_begin_s=t_begin_s,
        t_end_s=t_end_s,
    )


def profile_point_dtype():
    """The numpy dtype of ``ProfilePointV1`` (48 bytes, same field names). Needs numpy."""
    import numpy as np

    return np.dtype(
        [
            ("coord", "<f4", (2,)),
            ("vel_m_s", "<f4", (3,)),
            ("p_gauge_pa", "<f4"),
            ("phase_fraction", "<f4", (4,)),
            ("temperature_k", "<f4"),
            ("reserved", "<f4"),
        ]
    )


def received_points(sample):
    """The points of a received ``[ProfilePointV1]`` sample as a ctypes array, sized by
    ``sample.header.number_of_elements`` (bug #1533: the payload's own length is in bytes).
    The array aliases the sample's shared memory: copy what you keep before releasing it."""
    n = sample.header.number_of_elements
    if n > MAX_PROFILE_POINTS:
        raise ValueError(f"{n} points, more than MAX_PROFILE_POINTS = {MAX_PROFILE_POINTS}")
    return (ProfilePointV1 * n).from_address(sample.payload().as_ptr())


def received_points_array(sample):
    """``received_points`` as a numpy structured array (a view, no copy). Needs numpy."""
    import numpy as np

    return np.frombuffer(received_points(sample), dtype=profile_point_dtype())


def loaned_points_array(loaned, n):
    """A writable numpy view of the ``n`` points of a slice loaned with
    ``publisher.loan_slice_uninit(n)``; ``count=n`` because ``as_memory_view()`` is too long
    (bug #1533). Needs numpy."""
    import numpy as np

    return np.frombuffer(loaned.payload().as_memory_view(), dtype=profile_point_dtype(), count=n)
