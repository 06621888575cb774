/*
 * pipesph coupling interface, schema v1: C declarations of the iceoryx2 payloads.
 *
 * The protocol (services, QoS, state machine, timeouts, versioning) is in interfaces/README.md;
 * interfaces/pipesph-coupling-v1.json says the same for machines. Every struct here is laid out
 * exactly like its Rust original in the pipesph-interfaces crate (fixed-width fields, no implicit
 * padding: explicit reserved fields instead); the static assertions below and the layout test
 * of the pipesph test suite check size, alignment and every offset.
 *
 * Units: SI, with the unit in the field name (_s, _m, _m_s, _pa, _kg_m3, _kg_s, _m3_s, _k, _ns);
 * pressures are gauge pressures relative to the p_ref_pa agreed in the handshake.
 * Text fields (char arrays) hold UTF-8, NUL-padded, without a terminator when full.
 *
 * With the iceoryx2 C binding (exactly iceoryx2 0.10.0), pass the type details explicitly, e.g.
 *   iox2_service_builder_pub_sub_set_payload_type_details(&builder, iox2_type_variant_e_DYNAMIC,
 *       PIPESPH_PROFILE_POINT_V1_TYPE_NAME, strlen(PIPESPH_PROFILE_POINT_V1_TYPE_NAME),
 *       sizeof(pipesph_ProfilePointV1), alignof(pipesph_ProfilePointV1));
 * and the same for the MsgHeaderV1 user header (FIXED_SIZE).
 */
#ifndef PIPESPH_COUPLING_V1_H
#define PIPESPH_COUPLING_V1_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
#define PIPESPH_STATIC_ASSERT(cond, msg) static_assert(cond, msg)
#define PIPESPH_ALIGNOF(type) alignof(type)
#else
#define PIPESPH_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#define PIPESPH_ALIGNOF(type) _Alignof(type)
#endif

/* ---- Numbers ---------------------------------------------------------------------------- */

/* Schema major version. A breaking change bumps it, together with the `V1` suffix of every type
 * name and the `/v1/` in every service name, so that old and new peers fail at `open`.
 */
#define PIPESPH_SCHEMA_MAJOR 1u
/* Schema minor version. A minor version only gives meaning to `reserved` fields or adds optional
 * services; a receiver accepts every minor of its major.
 */
#define PIPESPH_SCHEMA_MINOR 0u
/* Most phases a message can describe (the length of every per-phase array). */
#define PIPESPH_MAX_PHASES 4u
/* Most points in one profile: a D/dx = 100 pipe section has about 7,850 rows of particles. */
#define PIPESPH_MAX_PROFILE_POINTS 16384u
/* Bytes of one phase name in `HelloV1::phase_names`. */
#define PIPESPH_PHASE_NAME_LEN 16u
/* Bytes of a participant name. */
#define PIPESPH_PARTICIPANT_LEN 32u
/* Bytes of a human-readable message (`WelcomeV1::message`, `StatusV1::last_error`). */
#define PIPESPH_TEXT_LEN 128u
/* Every flag bit v1 defines; a message with any other bit set is rejected. */
#define PIPESPH_DEFINED_FLAGS 31u
/* Largest |Σ phase fraction − 1| (and |Σ holdup − 1|) accepted: f32 fractions rounded to six
 * digits sum to within 1e-6, so 1e-4 passes honest rounding and catches a missing phase.
 */
#define PIPESPH_PHASE_FRACTION_SUM_TOLERANCE 0.0001
/* Largest relative difference between a partner's and the case's phase density accepted at
 * handshake: 1 % passes 998.2 against 1000 kg/m³ and catches swapped phases.
 */
#define PIPESPH_DENSITY_REL_TOLERANCE 0.01
/* Largest relative difference accepted between the pipe diameters of partner and case. */
#define PIPESPH_DIAMETER_REL_TOLERANCE 1e-06
/* Largest difference between a message's window times and `t_start_s + k · window_dt_s`, as a
 * fraction of `window_dt_s`.
 */
#define PIPESPH_WINDOW_TIME_TOLERANCE 1e-06
/* Relative slack on the coordinate ranges (r/R ≤ 1 + this, |y/D| ≤ ½ (1 + this), ...). */
#define PIPESPH_COORD_TOLERANCE 1e-06
/* `history_size` of the data services: a late subscriber gets the last sample. */
#define PIPESPH_QOS_DATA_HISTORY_SIZE 1u
/* `subscriber_max_buffer_size` of the data services in lock-step and parallel mode: the partner
 * may run at most this many windows ahead.
 */
#define PIPESPH_QOS_DATA_BUFFER_WINDOWS 4u
/* `subscriber_max_buffer_size` of the data services in free-running mode (newest wins). */
#define PIPESPH_QOS_FREE_RUNNING_BUFFER 1u
/* `max_publishers` of each data service. */
#define PIPESPH_QOS_DATA_MAX_PUBLISHERS 1u
/* `max_subscribers` of each data service. */
#define PIPESPH_QOS_DATA_MAX_SUBSCRIBERS 4u
/* `history_size` of the status service. */
#define PIPESPH_QOS_STATUS_HISTORY_SIZE 1u
/* `subscriber_max_buffer_size` of the status service. */
#define PIPESPH_QOS_STATUS_BUFFER 1u
/* `max_publishers` of the status service (the solver and up to three partners). */
#define PIPESPH_QOS_STATUS_MAX_PUBLISHERS 4u
/* `max_subscribers` of the status service. */
#define PIPESPH_QOS_STATUS_MAX_SUBSCRIBERS 8u
/* `max_servers` of the control service (the solver). */
#define PIPESPH_QOS_CONTROL_MAX_SERVERS 1u
/* `max_clients` of the control service. */
#define PIPESPH_QOS_CONTROL_MAX_CLIENTS 4u
/* How long a partner retries opening the services and the solver waits for a Hello. */
#define PIPESPH_TIMEOUT_HANDSHAKE_S 120.0
/* How long a side waits for the peer's data of one window before the peer-loss policy. */
#define PIPESPH_TIMEOUT_WINDOW_S 300.0
/* How long a blocked send waits (backpressure handler) before it fails. */
#define PIPESPH_TIMEOUT_SEND_S 10.0
/* Heartbeat period on the status service. */
#define PIPESPH_TIMEOUT_HEARTBEAT_PERIOD_S 1.0
/* Heartbeat silence after which the peer is checked for death (`Node::list`). */
#define PIPESPH_TIMEOUT_HEARTBEAT_TIMEOUT_S 10.0
/* Longest case name accepted in a service name. */
#define PIPESPH_MAX_CASE_NAME_LEN 64u

/* ---- Text ------------------------------------------------------------------------------- */

/* Units used by every coupling field, as in the case files. */
#define PIPESPH_UNITS "SI"
/* The iceoryx2 version every side must use, exactly (`iceoryx2 = "=0.10.0"`, `iceoryx2==0.10.0`).
 */
#define PIPESPH_ICEORYX2_VERSION "0.10.0"
/* First part of every service name: `pipesph/<case>/v1/<channel>`. */
#define PIPESPH_SERVICE_PREFIX "pipesph/"
/* Schema major version as decimal text, `"1"` (the minor is not in the attribute, so that minor
 * versions can open each other's services).
 */
#define PIPESPH_ATTR_SCHEMA "pipesph.schema"
/* The value of `SCHEMA`: the schema major version as decimal text. */
#define PIPESPH_ATTR_SCHEMA_VALUE "1"
/* Unit system, `"SI"`. */
#define PIPESPH_ATTR_UNITS "pipesph.units"
/* The case name of the run. */
#define PIPESPH_ATTR_CASE "pipesph.case"
/* The sync mode the case is configured for, by name (`"lock_step"`, `"parallel"`,
 * `"free_running"`); it fixes the services' overflow behaviour.
 */
#define PIPESPH_ATTR_SYNC_MODE "pipesph.sync_mode"
/* The profile coordinate kind, by name (`"r_over_r"`, `"y_over_d"`, ...). */
#define PIPESPH_ATTR_COORD "pipesph.coord"
/* Channel part of the service name `pipesph/<case>/v1/<channel>`. */
#define PIPESPH_CHANNEL_CONTROL "control"
/* Channel part of the service name `pipesph/<case>/v1/<channel>`. */
#define PIPESPH_CHANNEL_INLET_PROFILE "inlet/profile"
/* Channel part of the service name `pipesph/<case>/v1/<channel>`. */
#define PIPESPH_CHANNEL_INLET_BULK "inlet/bulk"
/* Channel part of the service name `pipesph/<case>/v1/<channel>`. */
#define PIPESPH_CHANNEL_OUTLET_PROFILE "outlet/profile"
/* Channel part of the service name `pipesph/<case>/v1/<channel>`. */
#define PIPESPH_CHANNEL_OUTLET_BULK "outlet/bulk"
/* Channel part of the service name `pipesph/<case>/v1/<channel>`. */
#define PIPESPH_CHANNEL_STATUS "status"

/* ---- Enums (u16 fields; event ids are iceoryx2 EventId values) -------------------------- */

/* kind: `MsgHeaderV1::kind`: what the payload is. */
/* A `[ProfilePointV1]` slice. */
#define PIPESPH_KIND_PROFILE 1u
/* A `BulkStateV1`. */
#define PIPESPH_KIND_BULK 2u
/* A `StatusV1`. */
#define PIPESPH_KIND_STATUS 3u

/* flag: `MsgHeaderV1::flags` bits. */
/* The sender's last message; the receiver finishes this window and ends. */
#define PIPESPH_FLAG_FINAL 1u
/* Initial data at the first window's start (`t_begin_s = t_end_s = t_k`). */
#define PIPESPH_FLAG_INITIAL 2u
/* No new data: the values of the previous window, repeated (hold). */
#define PIPESPH_FLAG_REPEAT 4u
/* Values extrapolated by the sender, not computed. */
#define PIPESPH_FLAG_EXTRAPOLATED 8u
/* The sender aborts the run; the payload carries no data (empty slice or zeroed) and is not
 * validated beyond the header's schema and kind.
 */
#define PIPESPH_FLAG_ABORT 16u

/* role: `HelloV1::role`, `StatusV1::role`: what a participant does (bits 0 and 1 combine). */
/* Publishes the inflow (`inlet/profile` or `inlet/bulk`). */
#define PIPESPH_ROLE_INLET_PROVIDER 1u
/* Subscribes to the outflow (`outlet/profile`, `outlet/bulk`). */
#define PIPESPH_ROLE_OUTLET_CONSUMER 2u
/* Both (a two-way coupled 1-D model). */
#define PIPESPH_ROLE_BOTH 3u
/* The solver itself (status only). */
#define PIPESPH_ROLE_SOLVER 4u

/* sync_mode: `HelloV1::sync_mode`, `WelcomeV1::sync_mode`. */
/* Serial explicit, the partner leads: it publishes window k, the solver computes k. */
#define PIPESPH_SYNC_MODE_LOCK_STEP 0u
/* Parallel explicit: both compute window k from the other's window k − 1. */
#define PIPESPH_SYNC_MODE_PARALLEL 1u
/* The solver never waits; it uses the newest inflow and holds it when data is late. */
#define PIPESPH_SYNC_MODE_FREE_RUNNING 2u

/* units: `HelloV1::units`. */
/* SI units as in the field names. */
#define PIPESPH_UNITS_SI 1u

/* coord_kind: `HelloV1::coord_kind`: meaning of `ProfilePointV1::coord`. */
/* r/R ∈ [0, 1], axisymmetric (coord[1] = 0). */
#define PIPESPH_COORD_KIND_R_OVER_R 0u
/* y/D ∈ [−½, ½] along the vertical through the axis (coord[1] = 0); in 2-D D is the channel
 * height.
 */
#define PIPESPH_COORD_KIND_Y_OVER_D 1u
/* (y, z)/D inside the disc of radius ½: points across the section. */
#define PIPESPH_COORD_KIND_YZ_OVER_D 2u
/* y [m] from the axis, |y| ≤ D/2 (coord[1] = 0). */
#define PIPESPH_COORD_KIND_Y_M 3u
/* (y, z) [m] from the axis, inside the disc of radius D/2. */
#define PIPESPH_COORD_KIND_YZ_M 4u

/* inflow_kind: `HelloV1::inflow_kind`: what a partner publishes as inflow. */
/* No inflow (an outlet consumer). */
#define PIPESPH_INFLOW_KIND_NONE 0u
/* Profiles on `inlet/profile`. */
#define PIPESPH_INFLOW_KIND_PROFILE 1u
/* Bulk states on `inlet/bulk`, spread into a profile by the solver. */
#define PIPESPH_INFLOW_KIND_BULK 2u

/* profile_model: `HelloV1::profile_model`, `WelcomeV1::profile_model`: how the solver spreads a
 * bulk inflow into a profile.
 */
/* The case file's inflow profile (request only; the Welcome names the model). */
#define PIPESPH_PROFILE_MODEL_CASE 0u
/* Uniform velocity of each phase. */
#define PIPESPH_PROFILE_MODEL_UNIFORM 1u
/* Laminar parabola with the phase's mean velocity. */
#define PIPESPH_PROFILE_MODEL_PARABOLIC 2u
/* Turbulent power law (exponent from the case file). */
#define PIPESPH_PROFILE_MODEL_POWER_LAW 3u
/* Layers by holdup, heaviest at the bottom, each with its phase velocity. */
#define PIPESPH_PROFILE_MODEL_STRATIFIED 4u

/* flow_basis: `BulkStateV1::flow_basis`: which per-phase array defines the flow. */
/* `mass_flow_kg_s`. */
#define PIPESPH_FLOW_BASIS_MASS_FLOW 1u
/* `vol_flow_m3_s`. */
#define PIPESPH_FLOW_BASIS_VOL_FLOW 2u
/* `phase_vel_m_s`. */
#define PIPESPH_FLOW_BASIS_PHASE_VEL 3u

/* regime: `BulkStateV1::regime`: flow regime (informative). */
/* Not known. */
#define PIPESPH_REGIME_UNKNOWN 0u
/* Stratified (smooth or wavy). */
#define PIPESPH_REGIME_STRATIFIED 1u
/* Slug. */
#define PIPESPH_REGIME_SLUG 2u
/* Annular. */
#define PIPESPH_REGIME_ANNULAR 3u
/* Dispersed bubble. */
#define PIPESPH_REGIME_DISPERSED_BUBBLE 4u
/* Churn. */
#define PIPESPH_REGIME_CHURN 5u
/* One phase only. */
#define PIPESPH_REGIME_SINGLE_PHASE 6u

/* welcome_reason: `WelcomeV1::reason`: why a Hello was rejected. */
/* Accepted. */
#define PIPESPH_WELCOME_REASON_OK 0u
/* Schema major version differs. */
#define PIPESPH_WELCOME_REASON_SCHEMA 1u
/* Units are not SI. */
#define PIPESPH_WELCOME_REASON_UNITS 2u
/* Coordinate kind unknown or not supported by the case. */
#define PIPESPH_WELCOME_REASON_COORD 3u
/* Phase count, names or densities differ from the case. */
#define PIPESPH_WELCOME_REASON_PHASES 4u
/* Window length below the solver's minimum, not a multiple of its quantum, or not a whole fraction
 * of the run.
 */
#define PIPESPH_WELCOME_REASON_WINDOW 5u
/* Start or end time invalid or not the case's. */
#define PIPESPH_WELCOME_REASON_TIME_RANGE 6u
/* Role unknown, taken, or inconsistent with the inflow kind. */
#define PIPESPH_WELCOME_REASON_ROLE 7u
/* Sync mode unknown or not the case's. */
#define PIPESPH_WELCOME_REASON_SYNC_MODE 8u
/* `max_points` beyond `MAX_PROFILE_POINTS` or zero for a profile provider. */
#define PIPESPH_WELCOME_REASON_CAPACITY 9u
/* Pipe diameter differs from the case. */
#define PIPESPH_WELCOME_REASON_GEOMETRY 10u
/* A field is not finite, out of range, or not valid text. */
#define PIPESPH_WELCOME_REASON_MALFORMED 11u
/* The solver already has a partner in this role. */
#define PIPESPH_WELCOME_REASON_BUSY 12u

/* state: `StatusV1::state`. */
/* Process started, services being created or opened. */
#define PIPESPH_STATE_STARTING 1u
/* Waiting for or performing the handshake. */
#define PIPESPH_STATE_HANDSHAKE 2u
/* Exchanging the initial data. */
#define PIPESPH_STATE_INITIAL 3u
/* Computing a window. */
#define PIPESPH_STATE_RUNNING 4u
/* Waiting for the peer's window data. */
#define PIPESPH_STATE_WAITING 5u
/* Peer lost, continuing with the last data (`peer_loss = HOLD`). */
#define PIPESPH_STATE_HOLDING 6u
/* Ended cleanly (FINAL sent or received). */
#define PIPESPH_STATE_FINISHED 7u
/* Ended by an abort. */
#define PIPESPH_STATE_ABORTED 8u

/* peer_loss: `WelcomeV1::peer_loss`: what the solver does when the peer is lost. */
/* Write a checkpoint and a final snapshot, publish ABORT, exit non-zero. */
#define PIPESPH_PEER_LOSS_ABORT 0u
/* Continue with the last inflow data, flagged in the output. */
#define PIPESPH_PEER_LOSS_HOLD 1u
/* Keep waiting, with a warning every window timeout. */
#define PIPESPH_PEER_LOSS_WAIT 2u

/* event_id: Event ids on the event service that shares each pub-sub or control service's name. */
/* A notifier was created (`notifier_created_event`). */
#define PIPESPH_EVENT_ID_CONNECTED 0u
/* A notifier was dropped (`notifier_dropped_event`): the peer left cleanly. */
#define PIPESPH_EVENT_ID_DISCONNECTED 1u
/* A dead peer's notifier was cleaned up (`notifier_dead_event`). */
#define PIPESPH_EVENT_ID_DIED 2u
/* A new sample was published on the service of the same name. */
#define PIPESPH_EVENT_ID_DATA 3u
/* The receiver consumed a window's sample. */
#define PIPESPH_EVENT_ID_ACK 4u
/* The sender published its FINAL message. */
#define PIPESPH_EVENT_ID_FINAL 5u
/* The sender aborts. */
#define PIPESPH_EVENT_ID_ABORT 6u

/* rejection_code: `StatusV1::last_rejection`: the code of each `validate::Rejection`. */
/* No rejection. */
#define PIPESPH_REJECTION_CODE_NONE 0u
/* Schema major version differs. */
#define PIPESPH_REJECTION_CODE_SCHEMA_MAJOR 1u
/* Wrong `kind` for the service. */
#define PIPESPH_REJECTION_CODE_KIND 2u
/* Undefined flag bits set. */
#define PIPESPH_REJECTION_CODE_UNKNOWN_FLAGS 3u
/* Flags that exclude each other. */
#define PIPESPH_REJECTION_CODE_CONFLICTING_FLAGS 4u
/* Non-zero implicit iteration. */
#define PIPESPH_REJECTION_CODE_ITERATION 5u
/* A header time is NaN or infinite. */
#define PIPESPH_REJECTION_CODE_NON_FINITE_TIME 6u
/* `t_end_s < t_begin_s`. */
#define PIPESPH_REJECTION_CODE_TIME_REVERSED 7u
/* Window times differ from the agreed window grid. */
#define PIPESPH_REJECTION_CODE_WINDOW_TIME 8u
/* A window before the expected one (duplicate or stale). */
#define PIPESPH_REJECTION_CODE_WINDOW_DUPLICATE 9u
/* A window after the expected one (one was skipped). */
#define PIPESPH_REJECTION_CODE_WINDOW_OUT_OF_ORDER 10u
/* Initial data expected and not flagged, or flagged and not expected. */
#define PIPESPH_REJECTION_CODE_INITIAL 11u
/* More points than announced or than fit. */
#define PIPESPH_REJECTION_CODE_TOO_MANY_POINTS 12u
/* Header `n_points` differs from the payload's length. */
#define PIPESPH_REJECTION_CODE_POINT_COUNT 13u
/* An empty profile. */
#define PIPESPH_REJECTION_CODE_NO_POINTS 14u
/* A value is NaN or infinite. */
#define PIPESPH_REJECTION_CODE_NON_FINITE 15u
/* A coordinate outside the section. */
#define PIPESPH_REJECTION_CODE_COORD_RANGE 16u
/* Coordinates not strictly increasing. */
#define PIPESPH_REJECTION_CODE_NON_MONOTONE 17u
/* A phase fraction or holdup outside [0, 1]. */
#define PIPESPH_REJECTION_CODE_FRACTION_RANGE 18u
/* Phase fractions or holdups not summing to 1. */
#define PIPESPH_REJECTION_CODE_FRACTION_SUM 19u
/* An entry that must be 0 is not (a phase beyond `n_phases`, an unused coordinate). */
#define PIPESPH_REJECTION_CODE_UNUSED_NON_ZERO 20u
/* A temperature that is negative or not finite. */
#define PIPESPH_REJECTION_CODE_TEMPERATURE 21u
/* An unknown enum value in the payload. */
#define PIPESPH_REJECTION_CODE_UNKNOWN_VALUE 22u
/* A phase with zero holdup carries flow. */
#define PIPESPH_REJECTION_CODE_FLOW_WITHOUT_HOLDUP 23u
/* A window that ends after the run's end. */
#define PIPESPH_REJECTION_CODE_WINDOW_AFTER_END 24u
/* A text field that is not NUL-padded UTF-8. */
#define PIPESPH_REJECTION_CODE_TEXT 25u

/* ---- Payloads --------------------------------------------------------------------------- */

/**
 * User header of every publish-subscribe sample (56 bytes, align 8). Window `k` covers
 * `[t_begin_s, t_end_s]` = `[t_k, t_{k+1}]` with `t_k = t_start_s + k · window_dt_s` from the
 * handshake; the data is valid at `t_end_s`. An `INITIAL` message carries the data at `t_k` of the
 * first window, with `t_begin_s = t_end_s = t_k`.
 */
typedef struct pipesph_MsgHeaderV1 {
    /* Schema major version, `SCHEMA_MAJOR` (1). A receiver rejects any other value. Offset 0. */
    uint16_t schema_major;
    /* Schema minor version of the sender; a receiver accepts any minor of its major. Offset 2. */
    uint16_t schema_minor;
    /* What the payload is: `kind` (`PROFILE`, `BULK`, `STATUS`). Offset 4. */
    uint16_t kind;
    /* Bit set of `flag` (`FINAL`, `INITIAL`, `REPEAT`, `EXTRAPOLATED`, `ABORT`); undefined bits
     * must be zero. Offset 6.
     */
    uint16_t flags;
    /* Coupling window index k (the first one is `WelcomeV1::first_window`). Offset 8. */
    uint64_t window;
    /* Implicit-coupling iteration within the window; always 0 in v1. Offset 16. */
    uint32_t iteration;
    /* Number of `ProfilePointV1` elements in the slice; 0 for fixed-size payloads. Offset 20. */
    uint32_t n_points;
    /* Window start time t_k [s], on the coupled run's clock (`t_start_s` of the handshake).
     * Offset 24.
     */
    double t_begin_s;
    /* Window end time t_{k+1} [s]; the data is valid at this time. Offset 32. */
    double t_end_s;
    /* The sender's own simulation time when it published [s] (diagnostic). Offset 40. */
    double sender_time_s;
    /* Wall-clock time of publishing [ns since the Unix epoch] (diagnostic, data age). Offset
     * 48.
     */
    uint64_t wall_clock_ns;
} pipesph_MsgHeaderV1;
#define PIPESPH_MSG_HEADER_V1_TYPE_NAME "pipesph_MsgHeaderV1"
PIPESPH_STATIC_ASSERT(sizeof(pipesph_MsgHeaderV1) == 56, "MsgHeaderV1 size");
PIPESPH_STATIC_ASSERT(PIPESPH_ALIGNOF(pipesph_MsgHeaderV1) == 8, "MsgHeaderV1 alignment");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, schema_major) == 0, "MsgHeaderV1.schema_major");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, schema_minor) == 2, "MsgHeaderV1.schema_minor");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, kind) == 4, "MsgHeaderV1.kind");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, flags) == 6, "MsgHeaderV1.flags");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, window) == 8, "MsgHeaderV1.window");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, iteration) == 16, "MsgHeaderV1.iteration");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, n_points) == 20, "MsgHeaderV1.n_points");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, t_begin_s) == 24, "MsgHeaderV1.t_begin_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, t_end_s) == 32, "MsgHeaderV1.t_end_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, sender_time_s) == 40, "MsgHeaderV1.sender_time_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_MsgHeaderV1, wall_clock_ns) == 48, "MsgHeaderV1.wall_clock_ns");

/**
 * One point of a profile across the pipe section (48 bytes, align 4); sent as a slice
 * `[ProfilePointV1]` with a `MsgHeaderV1` user header. Points are ordered by strictly increasing
 * coordinate (lexicographically `(coord[0], coord[1])` for the two-dimensional coordinate kinds).
 */
typedef struct pipesph_ProfilePointV1 {
    /* Section coordinate; `HelloV1::coord_kind` sets its meaning and unit (`coord_kind`):
     * `R_OVER_R` r/R ∈ [0, 1] and `Y_OVER_D` y/D ∈ [−½, ½] use `coord[0]` only (`coord[1]` =
     * 0); `YZ_OVER_D` (y, z)/D inside the disc of radius ½; `Y_M` y [m] and `YZ_M` (y, z) [m]
     * from the pipe axis. Dimensionless or m. Offset 0.
     */
    float coord[2];
    /* Velocity [m/s] in the pipe frame: axial (flow direction), transverse y (vertical, up),
     * transverse z. Offset 8.
     */
    float vel_m_s[3];
    /* Static pressure relative to the agreed `WelcomeV1::p_ref_pa` [Pa] (absolute = `p_ref_pa +
     * p_gauge_pa`). Relative, so that an f32 resolves the small differences across a section:
     * its step is at most 1e-3 Pa below 8 kPa, against 8e-3 Pa at an absolute 1 bar. Offset 20.
     */
    float p_gauge_pa;
    /* Volume fraction of each phase, dimensionless, in [0, 1], summing to 1 within
     * `PHASE_FRACTION_SUM_TOLERANCE`; entries from `n_phases` on are 0. Offset 24.
     */
    float phase_fraction[4];
    /* Temperature [K]; 0 when not given (the solver is isothermal). Offset 40. */
    float temperature_k;
    /* Written as 0, ignored on receipt. Offset 44. */
    float reserved;
} pipesph_ProfilePointV1;
#define PIPESPH_PROFILE_POINT_V1_TYPE_NAME "pipesph_ProfilePointV1"
PIPESPH_STATIC_ASSERT(sizeof(pipesph_ProfilePointV1) == 48, "ProfilePointV1 size");
PIPESPH_STATIC_ASSERT(PIPESPH_ALIGNOF(pipesph_ProfilePointV1) == 4, "ProfilePointV1 alignment");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_ProfilePointV1, coord) == 0, "ProfilePointV1.coord");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_ProfilePointV1, vel_m_s) == 8, "ProfilePointV1.vel_m_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_ProfilePointV1, p_gauge_pa) == 20, "ProfilePointV1.p_gauge_pa");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_ProfilePointV1, phase_fraction) == 24, "ProfilePointV1.phase_fraction");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_ProfilePointV1, temperature_k) == 40, "ProfilePointV1.temperature_k");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_ProfilePointV1, reserved) == 44, "ProfilePointV1.reserved");

/**
 * Area-averaged state of the pipe section (152 bytes, align 8), with a `MsgHeaderV1` user header
 * (`kind = BULK`, `n_points = 0`). As inflow, the solver spreads it into a profile with the
 * profile model agreed in the handshake (`profile_model`); as outflow, the solver fills every
 * field. Per-phase arrays use entries `0..n_phases`; the others are 0.
 */
typedef struct pipesph_BulkStateV1 {
    /* Mean static pressure over the section relative to the agreed `WelcomeV1::p_ref_pa` [Pa].
     * Offset 0.
     */
    double p_mean_gauge_pa;
    /* Mass flow rate of each phase through the section [kg/s] (positive downstream). Offset 8. */
    double mass_flow_kg_s[4];
    /* Volume flow rate of each phase at local conditions [m³/s] (positive downstream). Offset
     * 40.
     */
    double vol_flow_m3_s[4];
    /* Holdup of each phase: its share of the section area, dimensionless, in [0, 1], summing to
     * 1 within `PHASE_FRACTION_SUM_TOLERANCE`. Offset 72.
     */
    double holdup[4];
    /* Area-averaged axial velocity of each phase [m/s] (positive downstream). Offset 104. */
    double phase_vel_m_s[4];
    /* Mean temperature [K]; 0 when not given. Offset 136. */
    double temperature_k;
    /* Flow regime, `regime` (informative). Offset 144. */
    uint16_t regime;
    /* Which per-phase array defines the flow, `flow_basis`; the other two are informative (0
     * when unknown). Offset 146.
     */
    uint16_t flow_basis;
    /* Written as 0, ignored on receipt. Offset 148. */
    uint32_t reserved;
} pipesph_BulkStateV1;
#define PIPESPH_BULK_STATE_V1_TYPE_NAME "pipesph_BulkStateV1"
PIPESPH_STATIC_ASSERT(sizeof(pipesph_BulkStateV1) == 152, "BulkStateV1 size");
PIPESPH_STATIC_ASSERT(PIPESPH_ALIGNOF(pipesph_BulkStateV1) == 8, "BulkStateV1 alignment");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, p_mean_gauge_pa) == 0, "BulkStateV1.p_mean_gauge_pa");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, mass_flow_kg_s) == 8, "BulkStateV1.mass_flow_kg_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, vol_flow_m3_s) == 40, "BulkStateV1.vol_flow_m3_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, holdup) == 72, "BulkStateV1.holdup");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, phase_vel_m_s) == 104, "BulkStateV1.phase_vel_m_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, temperature_k) == 136, "BulkStateV1.temperature_k");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, regime) == 144, "BulkStateV1.regime");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, flow_basis) == 146, "BulkStateV1.flow_basis");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_BulkStateV1, reserved) == 148, "BulkStateV1.reserved");

/**
 * Handshake request of a partner on the `control` service (240 bytes, align 8). Everything a
 * partner assumes about the coupled run; the solver answers with `WelcomeV1`. Timeouts of 0 ask
 * for the solver's defaults.
 */
typedef struct pipesph_HelloV1 {
    /* Schema major version of the partner, `SCHEMA_MAJOR`. Offset 0. */
    uint16_t schema_major;
    /* Schema minor version of the partner. Offset 2. */
    uint16_t schema_minor;
    /* What the partner does, `role`. Offset 4. */
    uint16_t role;
    /* Requested synchronisation, `sync_mode`. Offset 6. */
    uint16_t sync_mode;
    /* Unit system, `units` (`SI` only). Offset 8. */
    uint16_t units;
    /* Meaning of `ProfilePointV1::coord`, `coord_kind`. Offset 10. */
    uint16_t coord_kind;
    /* Number of phases, 1..=`MAX_PHASES`; must match the case. Offset 12. */
    uint16_t n_phases;
    /* What the partner publishes as inflow, `inflow_kind`. Offset 14. */
    uint16_t inflow_kind;
    /* Requested model to spread a bulk inflow into a profile, `profile_model`. Offset 16. */
    uint16_t profile_model;
    /* Written as 0, ignored on receipt. Offset 18. */
    uint16_t reserved0;
    /* Largest inflow profile the partner will send (points); 0 when it sends none. Offset 20. */
    uint32_t max_points;
    /* Coupling window length [s]. Offset 24. */
    double window_dt_s;
    /* Start time of the coupled run [s] (t_0 of window 0). Offset 32. */
    double t_start_s;
    /* End time of the coupled run [s]; a whole number of windows after `t_start_s`. Offset 40. */
    double t_end_s;
    /* Pipe diameter (channel height in 2-D) [m], a consistency check against the case. Offset
     * 48.
     */
    double pipe_diameter_m;
    /* Absolute pressure the partner's gauge pressures refer to [Pa] (a proposal: the Welcome's
     * value is the one both sides use). Offset 56.
     */
    double p_ref_pa;
    /* How long to wait for a window's data before the peer-loss policy applies [s]. Offset 64. */
    double window_timeout_s;
    /* How long a blocked send may wait for a full queue to drain [s]. Offset 72. */
    double send_timeout_s;
    /* Period of the partner's `StatusV1` heartbeat [s]. Offset 80. */
    double heartbeat_period_s;
    /* Heartbeat silence after which the peer is checked for death [s]. Offset 88. */
    double heartbeat_timeout_s;
    /* Reference density of each phase [kg/m³], checked against the case within
     * `DENSITY_REL_TOLERANCE`. Offset 96.
     */
    double phase_density_kg_m3[4];
    /* Name of each phase as in the case file (text, `PHASE_NAME_LEN` bytes each). Offset 128. */
    char phase_names[4][16];
    /* Name of the partner, for logs and status (text, `PARTICIPANT_LEN` bytes). Offset 192. */
    char participant[32];
    /* Written as 0, ignored on receipt. Offset 224. */
    uint32_t reserved[4];
} pipesph_HelloV1;
#define PIPESPH_HELLO_V1_TYPE_NAME "pipesph_HelloV1"
PIPESPH_STATIC_ASSERT(sizeof(pipesph_HelloV1) == 240, "HelloV1 size");
PIPESPH_STATIC_ASSERT(PIPESPH_ALIGNOF(pipesph_HelloV1) == 8, "HelloV1 alignment");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, schema_major) == 0, "HelloV1.schema_major");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, schema_minor) == 2, "HelloV1.schema_minor");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, role) == 4, "HelloV1.role");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, sync_mode) == 6, "HelloV1.sync_mode");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, units) == 8, "HelloV1.units");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, coord_kind) == 10, "HelloV1.coord_kind");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, n_phases) == 12, "HelloV1.n_phases");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, inflow_kind) == 14, "HelloV1.inflow_kind");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, profile_model) == 16, "HelloV1.profile_model");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, reserved0) == 18, "HelloV1.reserved0");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, max_points) == 20, "HelloV1.max_points");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, window_dt_s) == 24, "HelloV1.window_dt_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, t_start_s) == 32, "HelloV1.t_start_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, t_end_s) == 40, "HelloV1.t_end_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, pipe_diameter_m) == 48, "HelloV1.pipe_diameter_m");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, p_ref_pa) == 56, "HelloV1.p_ref_pa");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, window_timeout_s) == 64, "HelloV1.window_timeout_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, send_timeout_s) == 72, "HelloV1.send_timeout_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, heartbeat_period_s) == 80, "HelloV1.heartbeat_period_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, heartbeat_timeout_s) == 88, "HelloV1.heartbeat_timeout_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, phase_density_kg_m3) == 96, "HelloV1.phase_density_kg_m3");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, phase_names) == 128, "HelloV1.phase_names");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, participant) == 192, "HelloV1.participant");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_HelloV1, reserved) == 224, "HelloV1.reserved");

/**
 * The solver's answer to `HelloV1` on the `control` service (240 bytes, align 8). When `accepted`
 * is 1 its values are binding for both sides; when 0, `reason` and `message` say why and the
 * partner must not publish.
 */
typedef struct pipesph_WelcomeV1 {
    /* 1 accepted, 0 rejected. Offset 0. */
    uint16_t accepted;
    /* `welcome_reason`; `OK` when accepted. Offset 2. */
    uint16_t reason;
    /* The solver's schema major version. Offset 4. */
    uint16_t schema_major;
    /* The solver's schema minor version. Offset 6. */
    uint16_t schema_minor;
    /* Agreed synchronisation, `sync_mode`. Offset 8. */
    uint16_t sync_mode;
    /* What the solver does when the peer is lost, `peer_loss`. Offset 10. */
    uint16_t peer_loss;
    /* Model the solver uses to spread a bulk inflow, `profile_model`. Offset 12. */
    uint16_t profile_model;
    /* Written as 0, ignored on receipt. Offset 14. */
    uint16_t reserved0;
    /* First window the partner publishes (non-zero on a restart). Offset 16. */
    uint64_t first_window;
    /* Agreed window length [s]. Offset 24. */
    double window_dt_s;
    /* Agreed start time [s]. Offset 32. */
    double t_start_s;
    /* Agreed end time [s]. Offset 40. */
    double t_end_s;
    /* Absolute pressure every gauge pressure refers to [Pa]. Offset 48. */
    double p_ref_pa;
    /* Agreed window timeout [s]. Offset 56. */
    double window_timeout_s;
    /* Agreed send timeout [s]. Offset 64. */
    double send_timeout_s;
    /* Agreed heartbeat period [s]. Offset 72. */
    double heartbeat_period_s;
    /* Agreed heartbeat timeout [s]. Offset 80. */
    double heartbeat_timeout_s;
    /* Largest inflow profile the solver accepts (points): the publisher's
     * `initial_max_slice_len`. Offset 88.
     */
    uint32_t max_points;
    /* Points in every outflow profile the solver publishes. Offset 92. */
    uint32_t outlet_points;
    /* Human-readable reason or remark (text, `TEXT_LEN` bytes). Offset 96. */
    char message[128];
    /* Written as 0, ignored on receipt. Offset 224. */
    uint32_t reserved[4];
} pipesph_WelcomeV1;
#define PIPESPH_WELCOME_V1_TYPE_NAME "pipesph_WelcomeV1"
PIPESPH_STATIC_ASSERT(sizeof(pipesph_WelcomeV1) == 240, "WelcomeV1 size");
PIPESPH_STATIC_ASSERT(PIPESPH_ALIGNOF(pipesph_WelcomeV1) == 8, "WelcomeV1 alignment");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, accepted) == 0, "WelcomeV1.accepted");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, reason) == 2, "WelcomeV1.reason");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, schema_major) == 4, "WelcomeV1.schema_major");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, schema_minor) == 6, "WelcomeV1.schema_minor");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, sync_mode) == 8, "WelcomeV1.sync_mode");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, peer_loss) == 10, "WelcomeV1.peer_loss");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, profile_model) == 12, "WelcomeV1.profile_model");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, reserved0) == 14, "WelcomeV1.reserved0");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, first_window) == 16, "WelcomeV1.first_window");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, window_dt_s) == 24, "WelcomeV1.window_dt_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, t_start_s) == 32, "WelcomeV1.t_start_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, t_end_s) == 40, "WelcomeV1.t_end_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, p_ref_pa) == 48, "WelcomeV1.p_ref_pa");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, window_timeout_s) == 56, "WelcomeV1.window_timeout_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, send_timeout_s) == 64, "WelcomeV1.send_timeout_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, heartbeat_period_s) == 72, "WelcomeV1.heartbeat_period_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, heartbeat_timeout_s) == 80, "WelcomeV1.heartbeat_timeout_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, max_points) == 88, "WelcomeV1.max_points");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, outlet_points) == 92, "WelcomeV1.outlet_points");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, message) == 96, "WelcomeV1.message");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_WelcomeV1, reserved) == 224, "WelcomeV1.reserved");

/**
 * Heartbeat of each participant on the `status` service (192 bytes, align 8), with a `MsgHeaderV1`
 * user header (`kind = STATUS`, `window` = the window being worked on, `sender_time_s` =
 * simulation time, `n_points = 0`).
 */
typedef struct pipesph_StatusV1 {
    /* Who sends it, `role` (`SOLVER` for the solver). Offset 0. */
    uint16_t role;
    /* `state` of the sender. Offset 2. */
    uint16_t state;
    /* `rejection_code` of the last message the sender rejected; 0 if none. Offset 4. */
    uint16_t last_rejection;
    /* Written as 0, ignored on receipt. Offset 6. */
    uint16_t reserved0;
    /* Messages the sender has rejected so far. Offset 8. */
    uint32_t rejected_count;
    /* Written as 0, ignored on receipt. Offset 12. */
    uint32_t reserved1;
    /* Time steps the sender has taken. Offset 16. */
    uint64_t steps;
    /* Age of the inflow data in use [s] (simulation time since its `t_end_s`; 0 in lock-step).
     * Offset 24.
     */
    double data_age_s;
    /* Last error or rejection, human-readable (text, `TEXT_LEN` bytes). Offset 32. */
    char last_error[128];
    /* Name of the sender (text, `PARTICIPANT_LEN` bytes). Offset 160. */
    char participant[32];
} pipesph_StatusV1;
#define PIPESPH_STATUS_V1_TYPE_NAME "pipesph_StatusV1"
PIPESPH_STATIC_ASSERT(sizeof(pipesph_StatusV1) == 192, "StatusV1 size");
PIPESPH_STATIC_ASSERT(PIPESPH_ALIGNOF(pipesph_StatusV1) == 8, "StatusV1 alignment");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, role) == 0, "StatusV1.role");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, state) == 2, "StatusV1.state");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, last_rejection) == 4, "StatusV1.last_rejection");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, reserved0) == 6, "StatusV1.reserved0");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, rejected_count) == 8, "StatusV1.rejected_count");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, reserved1) == 12, "StatusV1.reserved1");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, steps) == 16, "StatusV1.steps");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, data_age_s) == 24, "StatusV1.data_age_s");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, last_error) == 32, "StatusV1.last_error");
PIPESPH_STATIC_ASSERT(offsetof(pipesph_StatusV1, participant) == 160, "StatusV1.participant");

#endif /* PIPESPH_COUPLING_V1_H */
