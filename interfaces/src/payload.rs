//! The v1 payload types: `#[repr(C)]`, [`ZeroCopySend`], with an explicit iceoryx2 type name
//! `pipesph_<Name>V1` on each.
//!
//! Every struct is built from fixed-width integers and IEEE floats only, ordered so that no
//! field needs padding: where alignment would otherwise insert bytes, an explicit `reserved*`
//! field stands instead. A compile-time assertion next to each struct checks that its size is
//! the sum of its fields' sizes, and [`Payload::FIELDS`] lists every field with its offset, so
//! that the layout test compares Rust against the C header, the Python module and the JSON
//! description field by field.
//!
//! Units are SI and stand in the field name (`_s`, `_m`, `_m_s`, `_pa`, `_kg_m3`, `_kg_s`,
//! `_m3_s`, `_k`, `_ns`); a field without a suffix is dimensionless, a count, an enum or text.
//! Text fields are UTF-8, NUL-padded, without a terminator when full (see [`crate::text`]).
//! `reserved*` fields are written as zero and ignored on receipt, so a minor schema version can
//! give them a meaning without breaking a v1.0 peer.

use crate::{MAX_PHASES, PARTICIPANT_LEN, PHASE_NAME_LEN, SCHEMA_MAJOR, SCHEMA_MINOR, TEXT_LEN};
use iceoryx2::prelude::ZeroCopySend;

/// One field of a payload struct, as the layout test and the bindings see it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldLayout {
    /// Field name, identical in Rust, C, Python and the JSON description.
    pub name: &'static str,
    /// Byte offset from the start of the struct.
    pub offset: usize,
    /// Size in bytes (the whole array for array fields).
    pub size: usize,
    /// The Rust type as written, e.g. `u16`, `[f32; 3]`, `[[u8; 16]; 4]`.
    pub rust_type: &'static str,
}

/// A v1 payload type: its cross-language identity and its field layout.
pub trait Payload: ZeroCopySend + Copy + Default + 'static {
    /// Struct name without the `pipesph_` prefix, e.g. `MsgHeaderV1` (the C typedef is
    /// `pipesph_MsgHeaderV1`, the Python class `MsgHeaderV1`).
    const NAME: &'static str;
    /// The iceoryx2 type name (`#[type_name]`), e.g. `pipesph_MsgHeaderV1`. A service is
    /// identified by this name together with size and alignment.
    const TYPE_NAME: &'static str;
    /// Every field in declaration order, with offsets that tile the struct without gaps.
    const FIELDS: &'static [FieldLayout];

    /// The C layout's bytes (little-endian), field by field: what the struct holds in shared
    /// memory on a little-endian machine, written without `unsafe`.
    fn to_le_bytes(&self) -> Vec<u8>;
    /// The struct back from [`to_le_bytes`](Self::to_le_bytes); `None` unless `bytes` holds
    /// exactly `size_of::<Self>()` bytes.
    fn from_le_bytes(bytes: &[u8]) -> Option<Self>;
    /// One name per scalar of the struct, with the field it belongs to: the field name for a
    /// scalar field, `field_i` for an array (`field_i_j` nested), in declaration order.
    fn value_names() -> Vec<(String, &'static str)>;
    /// Appends every scalar as an `f64`, in [`value_names`](Self::value_names) order (exact for
    /// every field type except `u64` values above 2^53, which round to the nearest `f64`).
    fn to_values(&self, out: &mut Vec<f64>);
    /// The struct back from [`to_values`](Self::to_values); `None` unless `values` holds
    /// exactly one value per scalar and every integer field's value is a whole number in its
    /// type's range.
    fn from_values(values: &[f64]) -> Option<Self>;
}

/// Zero value of a field type, for the all-zero default of every payload.
trait Zero {
    const ZERO: Self;
}

macro_rules! impl_zero {
    ($($t:ty),*) => { $(impl Zero for $t { const ZERO: Self = 0 as $t; })* };
}
impl_zero!(u8, u16, u32, u64, f32, f64);

/// The flat encodings of one field type, for [`Payload`]'s byte and value codecs.
trait FieldCodec: Zero + Copy {
    fn put_le(&self, out: &mut Vec<u8>);
    fn take_le(bytes: &mut &[u8]) -> Option<Self>;
    fn put_values(&self, out: &mut Vec<f64>);
    fn take_values(values: &mut &[f64]) -> Option<Self>;
    fn names(name: String, field: &'static str, out: &mut Vec<(String, &'static str)>);
}

/// Splits the first `n` items off `items`.
fn split<'a, T>(items: &mut &'a [T], n: usize) -> Option<&'a [T]> {
    if items.len() < n {
        return None;
    }
    let (head, tail) = items.split_at(n);
    *items = tail;
    Some(head)
}

/// The scalar codecs; `$from` turns a recorded `f64` back into the type (`None`: it cannot be
/// one).
macro_rules! impl_codec {
    ($($t:ty => $from:expr),* $(,)?) => { $(
        impl FieldCodec for $t {
            fn put_le(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn take_le(bytes: &mut &[u8]) -> Option<Self> {
                Some(<$t>::from_le_bytes(split(bytes, size_of::<$t>())?.try_into().ok()?))
            }
            fn put_values(&self, out: &mut Vec<f64>) {
                out.push(*self as f64);
            }
            fn take_values(values: &mut &[f64]) -> Option<Self> {
                let from: fn(f64) -> Option<$t> = $from;
                from(split(values, 1)?[0])
            }
            fn names(name: String, field: &'static str, out: &mut Vec<(String, &'static str)>) {
                out.push((name, field));
            }
        }
    )* };
}

/// An integer field takes a whole number in its range (`MAX as f64` rounds up for `u64`: `<`
/// keeps the cast in range).
macro_rules! whole {
    ($t:ty) => {
        |v| (v.fract() == 0.0 && v >= 0.0 && v < <$t>::MAX as f64 + 1.0).then(|| v as $t)
    };
}

impl_codec!(
    u8 => whole!(u8),
    u16 => whole!(u16),
    u32 => whole!(u32),
    u64 => whole!(u64),
    f32 => |v| Some(v as f32),
    f64 => Some,
);

impl<T: FieldCodec, const N: usize> FieldCodec for [T; N] {
    fn put_le(&self, out: &mut Vec<u8>) {
        self.iter().for_each(|x| x.put_le(out));
    }
    fn take_le(bytes: &mut &[u8]) -> Option<Self> {
        let mut array = [T::ZERO; N];
        for x in &mut array {
            *x = T::take_le(bytes)?;
        }
        Some(array)
    }
    fn put_values(&self, out: &mut Vec<f64>) {
        self.iter().for_each(|x| x.put_values(out));
    }
    fn take_values(values: &mut &[f64]) -> Option<Self> {
        let mut array = [T::ZERO; N];
        for x in &mut array {
            *x = T::take_values(values)?;
        }
        Some(array)
    }
    fn names(name: String, field: &'static str, out: &mut Vec<(String, &'static str)>) {
        for i in 0..N {
            T::names(format!("{name}_{i}"), field, out);
        }
    }
}

impl<T: Zero + Copy, const N: usize> Zero for [T; N] {
    const ZERO: Self = [T::ZERO; N];
}

/// Defines a payload struct from one field list: the struct itself (with `ZeroCopySend` and the
/// given type name), its [`Payload`] impl with the field table, an all-zero `Default`, and the
/// compile-time check that the struct has no implicit padding.
macro_rules! payload {
    (
        $(#[$meta:meta])*
        type_name = $type_name:tt;
        pub struct $name:ident {
            $( $(#[$field_meta:meta])* pub $field:ident : $ty:ty, )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
        #[type_name($type_name)]
        #[repr(C)]
        pub struct $name {
            $( $(#[$field_meta])* pub $field: $ty, )*
        }

        const _: () = assert!(
            core::mem::size_of::<$name>() == 0 $( + core::mem::size_of::<$ty>() )*,
            concat!(stringify!($name), " has implicit padding")
        );

        impl Payload for $name {
            const NAME: &'static str = stringify!($name);
            const TYPE_NAME: &'static str = $type_name;
            const FIELDS: &'static [FieldLayout] = &[
                $( FieldLayout {
                    name: stringify!($field),
                    offset: core::mem::offset_of!($name, $field),
                    size: core::mem::size_of::<$ty>(),
                    rust_type: stringify!($ty),
                }, )*
            ];

            fn to_le_bytes(&self) -> Vec<u8> {
                let mut out = Vec::with_capacity(size_of::<Self>());
                $( FieldCodec::put_le(&self.$field, &mut out); )*
                out
            }

            fn from_le_bytes(bytes: &[u8]) -> Option<Self> {
                if bytes.len() != size_of::<Self>() {
                    return None;
                }
                let mut rest = bytes;
                Some(Self { $( $field: <$ty as FieldCodec>::take_le(&mut rest)?, )* })
            }

            fn value_names() -> Vec<(String, &'static str)> {
                let mut out = Vec::new();
                $( <$ty as FieldCodec>::names(stringify!($field).to_owned(), stringify!($field), &mut out); )*
                out
            }

            fn to_values(&self, out: &mut Vec<f64>) {
                $( FieldCodec::put_values(&self.$field, out); )*
            }

            fn from_values(values: &[f64]) -> Option<Self> {
                let mut rest = values;
                let value = Self { $( $field: <$ty as FieldCodec>::take_values(&mut rest)?, )* };
                rest.is_empty().then_some(value)
            }
        }

        impl $name {
            /// Every field zero (text empty); what `Default` returns.
            pub const ZEROED: Self = Self { $( $field: <$ty as Zero>::ZERO, )* };
        }

        impl Default for $name {
            fn default() -> Self {
                Self::ZEROED
            }
        }
    };
}

payload! {
    /// User header of every publish-subscribe sample (56 bytes, align 8).
    ///
    /// Window `k` covers `[t_begin_s, t_end_s]` = `[t_k, t_{k+1}]` with
    /// `t_k = t_start_s + k · window_dt_s` from the handshake; the data is valid at `t_end_s`.
    /// An `INITIAL` message carries the data at `t_k` of the first window, with
    /// `t_begin_s = t_end_s = t_k`.
    type_name = "pipesph_MsgHeaderV1";
    pub struct MsgHeaderV1 {
        /// Schema major version, [`SCHEMA_MAJOR`] (1). A receiver rejects any other value.
        pub schema_major: u16,
        /// Schema minor version of the sender; a receiver accepts any minor of its major.
        pub schema_minor: u16,
        /// What the payload is: [`crate::kind`] (`PROFILE`, `BULK`, `STATUS`).
        pub kind: u16,
        /// Bit set of [`crate::flag`] (`FINAL`, `INITIAL`, `REPEAT`, `EXTRAPOLATED`, `ABORT`);
        /// undefined bits must be zero.
        pub flags: u16,
        /// Coupling window index k (the first one is `WelcomeV1::first_window`).
        pub window: u64,
        /// Implicit-coupling iteration within the window; always 0 in v1.
        pub iteration: u32,
        /// Number of `ProfilePointV1` elements in the slice; 0 for fixed-size payloads.
        pub n_points: u32,
        /// Window start time t_k [s], on the coupled run's clock (`t_start_s` of the handshake).
        pub t_begin_s: f64,
        /// Window end time t_{k+1} [s]; the data is valid at this time.
        pub t_end_s: f64,
        /// The sender's own simulation time when it published [s] (diagnostic).
        pub sender_time_s: f64,
        /// Wall-clock time of publishing [ns since the Unix epoch] (diagnostic, data age).
        pub wall_clock_ns: u64,
    }
}

payload! {
    /// One point of a profile across the pipe section (48 bytes, align 4); sent as a slice
    /// `[ProfilePointV1]` with a [`MsgHeaderV1`] user header.
    ///
    /// Points are ordered by strictly increasing coordinate (lexicographically `(coord[0],
    /// coord[1])` for the two-dimensional coordinate kinds).
    type_name = "pipesph_ProfilePointV1";
    pub struct ProfilePointV1 {
        /// Section coordinate; `HelloV1::coord_kind` sets its meaning and unit
        /// ([`crate::coord_kind`]): `R_OVER_R` r/R ∈ [0, 1] and `Y_OVER_D` y/D ∈ [−½, ½] use
        /// `coord[0]` only (`coord[1]` = 0); `YZ_OVER_D` (y, z)/D inside the disc of radius ½;
        /// `Y_M` y [m] and `YZ_M` (y, z) [m] from the pipe axis. Dimensionless or m.
        pub coord: [f32; 2],
        /// Velocity [m/s] in the pipe frame: axial (flow direction), transverse y (vertical,
        /// up), transverse z.
        pub vel_m_s: [f32; 3],
        /// Static pressure relative to the agreed `WelcomeV1::p_ref_pa` [Pa] (absolute =
        /// `p_ref_pa + p_gauge_pa`). Relative, so that an f32 resolves the small differences
        /// across a section: its step is at most 1e-3 Pa below 8 kPa, against 8e-3 Pa at an
        /// absolute 1 bar.
        pub p_gauge_pa: f32,
        /// Volume fraction of each phase, dimensionless, in [0, 1], summing to 1 within
        /// [`crate::PHASE_FRACTION_SUM_TOLERANCE`]; entries from `n_phases` on are 0.
        pub phase_fraction: [f32; 4],
        /// Temperature [K]; 0 when not given (the solver is isothermal).
        pub temperature_k: f32,
        /// Written as 0, ignored on receipt.
        pub reserved: f32,
    }
}

payload! {
    /// Area-averaged state of the pipe section (152 bytes, align 8), with a [`MsgHeaderV1`] user
    /// header (`kind = BULK`, `n_points = 0`).
    ///
    /// As inflow, the solver spreads it into a profile with the profile model agreed in the
    /// handshake ([`crate::profile_model`]); as outflow, the solver fills every field.
    /// Per-phase arrays use entries `0..n_phases`; the others are 0.
    type_name = "pipesph_BulkStateV1";
    pub struct BulkStateV1 {
        /// Mean static pressure over the section relative to the agreed `WelcomeV1::p_ref_pa`
        /// [Pa].
        pub p_mean_gauge_pa: f64,
        /// Mass flow rate of each phase through the section [kg/s] (positive downstream).
        pub mass_flow_kg_s: [f64; 4],
        /// Volume flow rate of each phase at local conditions [m³/s] (positive downstream).
        pub vol_flow_m3_s: [f64; 4],
        /// Holdup of each phase: its share of the section area, dimensionless, in [0, 1],
        /// summing to 1 within [`crate::PHASE_FRACTION_SUM_TOLERANCE`].
        pub holdup: [f64; 4],
        /// Area-averaged axial velocity of each phase [m/s] (positive downstream).
        pub phase_vel_m_s: [f64; 4],
        /// Mean temperature [K]; 0 when not given.
        pub temperature_k: f64,
        /// Flow regime, [`crate::regime`] (informative).
        pub regime: u16,
        /// Which per-phase array defines the flow, [`crate::flow_basis`]; the other two are
        /// informative (0 when unknown).
        pub flow_basis: u16,
        /// Written as 0, ignored on receipt.
        pub reserved: u32,
    }
}

payload! {
    /// Handshake request of a partner on the `control` service (240 bytes, align 8).
    ///
    /// Everything a partner assumes about the coupled run; the solver answers with
    /// [`WelcomeV1`]. Timeouts of 0 ask for the solver's defaults.
    type_name = "pipesph_HelloV1";
    pub struct HelloV1 {
        /// Schema major version of the partner, [`SCHEMA_MAJOR`].
        pub schema_major: u16,
        /// Schema minor version of the partner.
        pub schema_minor: u16,
        /// What the partner does, [`crate::role`].
        pub role: u16,
        /// Requested synchronisation, [`crate::sync_mode`].
        pub sync_mode: u16,
        /// Unit system, [`crate::units`] (`SI` only).
        pub units: u16,
        /// Meaning of `ProfilePointV1::coord`, [`crate::coord_kind`].
        pub coord_kind: u16,
        /// Number of phases, 1..=[`MAX_PHASES`]; must match the case.
        pub n_phases: u16,
        /// What the partner publishes as inflow, [`crate::inflow_kind`].
        pub inflow_kind: u16,
        /// Requested model to spread a bulk inflow into a profile, [`crate::profile_model`].
        pub profile_model: u16,
        /// Written as 0, ignored on receipt.
        pub reserved0: u16,
        /// Largest inflow profile the partner will send (points); 0 when it sends none.
        pub max_points: u32,
        /// Coupling window length [s].
        pub window_dt_s: f64,
        /// Start time of the coupled run [s] (t_0 of window 0).
        pub t_start_s: f64,
        /// End time of the coupled run [s]; a whole number of windows after `t_start_s`.
        pub t_end_s: f64,
        /// Pipe diameter (channel height in 2-D) [m], a consistency check against the case.
        pub pipe_diameter_m: f64,
        /// Absolute pressure the partner's gauge pressures refer to [Pa] (a proposal: the
        /// Welcome's value is the one both sides use).
        pub p_ref_pa: f64,
        /// How long to wait for a window's data before the peer-loss policy applies [s].
        pub window_timeout_s: f64,
        /// How long a blocked send may wait for a full queue to drain [s].
        pub send_timeout_s: f64,
        /// Period of the partner's `StatusV1` heartbeat [s].
        pub heartbeat_period_s: f64,
        /// Heartbeat silence after which the peer is checked for death [s].
        pub heartbeat_timeout_s: f64,
        /// Reference density of each phase [kg/m³], checked against the case within
        /// [`crate::DENSITY_REL_TOLERANCE`].
        pub phase_density_kg_m3: [f64; 4],
        /// Name of each phase as in the case file (text, [`PHASE_NAME_LEN`] bytes each).
        pub phase_names: [[u8; 16]; 4],
        /// Name of the partner, for logs and status (text, [`PARTICIPANT_LEN`] bytes).
        pub participant: [u8; 32],
        /// Written as 0, ignored on receipt.
        pub reserved: [u32; 4],
    }
}

payload! {
    /// The solver's answer to [`HelloV1`] on the `control` service (240 bytes, align 8).
    ///
    /// When `accepted` is 1 its values are binding for both sides; when 0, `reason` and
    /// `message` say why and the partner must not publish.
    type_name = "pipesph_WelcomeV1";
    pub struct WelcomeV1 {
        /// 1 accepted, 0 rejected.
        pub accepted: u16,
        /// [`crate::welcome_reason`]; `OK` when accepted.
        pub reason: u16,
        /// The solver's schema major version.
        pub schema_major: u16,
        /// The solver's schema minor version.
        pub schema_minor: u16,
        /// Agreed synchronisation, [`crate::sync_mode`].
        pub sync_mode: u16,
        /// What the solver does when the peer is lost, [`crate::peer_loss`].
        pub peer_loss: u16,
        /// Model the solver uses to spread a bulk inflow, [`crate::profile_model`].
        pub profile_model: u16,
        /// Written as 0, ignored on receipt.
        pub reserved0: u16,
        /// First window the partner publishes (non-zero on a restart).
        pub first_window: u64,
        /// Agreed window length [s].
        pub window_dt_s: f64,
        /// Agreed start time [s].
        pub t_start_s: f64,
        /// Agreed end time [s].
        pub t_end_s: f64,
        /// Absolute pressure every gauge pressure refers to [Pa].
        pub p_ref_pa: f64,
        /// Agreed window timeout [s].
        pub window_timeout_s: f64,
        /// Agreed send timeout [s].
        pub send_timeout_s: f64,
        /// Agreed heartbeat period [s].
        pub heartbeat_period_s: f64,
        /// Agreed heartbeat timeout [s].
        pub heartbeat_timeout_s: f64,
        /// Largest inflow profile the solver accepts (points): the publisher's
        /// `initial_max_slice_len`.
        pub max_points: u32,
        /// Points in every outflow profile the solver publishes.
        pub outlet_points: u32,
        /// Human-readable reason or remark (text, [`TEXT_LEN`] bytes).
        pub message: [u8; 128],
        /// Written as 0, ignored on receipt.
        pub reserved: [u32; 4],
    }
}

payload! {
    /// Heartbeat of each participant on the `status` service (192 bytes, align 8), with a
    /// [`MsgHeaderV1`] user header (`kind = STATUS`, `window` = the window being worked on,
    /// `sender_time_s` = simulation time, `n_points = 0`).
    type_name = "pipesph_StatusV1";
    pub struct StatusV1 {
        /// Who sends it, [`crate::role`] (`SOLVER` for the solver).
        pub role: u16,
        /// [`crate::state`] of the sender.
        pub state: u16,
        /// [`crate::rejection_code`] of the last message the sender rejected; 0 if none.
        pub last_rejection: u16,
        /// Written as 0, ignored on receipt.
        pub reserved0: u16,
        /// Messages the sender has rejected so far.
        pub rejected_count: u32,
        /// Written as 0, ignored on receipt.
        pub reserved1: u32,
        /// Time steps the sender has taken.
        pub steps: u64,
        /// Age of the inflow data in use [s] (simulation time since its `t_end_s`; 0 in
        /// lock-step).
        pub data_age_s: f64,
        /// Last error or rejection, human-readable (text, [`TEXT_LEN`] bytes).
        pub last_error: [u8; 128],
        /// Name of the sender (text, [`PARTICIPANT_LEN`] bytes).
        pub participant: [u8; 32],
    }
}

// The array lengths above are literals so that `FieldLayout::rust_type` spells them out; they
// must equal the named constants.
const _: () = {
    let h = HelloV1::ZEROED;
    assert!(h.phase_density_kg_m3.len() == MAX_PHASES);
    assert!(h.phase_names.len() == MAX_PHASES && h.phase_names[0].len() == PHASE_NAME_LEN);
    assert!(h.participant.len() == PARTICIPANT_LEN);
    assert!(WelcomeV1::ZEROED.message.len() == TEXT_LEN);
    assert!(StatusV1::ZEROED.last_error.len() == TEXT_LEN);
    assert!(ProfilePointV1::ZEROED.phase_fraction.len() == MAX_PHASES);
    assert!(BulkStateV1::ZEROED.holdup.len() == MAX_PHASES);
};

impl MsgHeaderV1 {
    /// A header of this schema version for `kind` and window `window` over
    /// `[t_begin_s, t_end_s]`; flags, iteration, point count and the diagnostic times are 0.
    pub const fn new(kind: u16, window: u64, t_begin_s: f64, t_end_s: f64) -> Self {
        Self {
            schema_major: SCHEMA_MAJOR,
            schema_minor: SCHEMA_MINOR,
            kind,
            window,
            t_begin_s,
            t_end_s,
            ..Self::ZEROED
        }
    }

    /// Whether every bit of `flag` is set in `flags`.
    pub const fn has(&self, flag: u16) -> bool {
        self.flags & flag == flag
    }
}

impl HelloV1 {
    /// The Hello of an inflow provider of this schema version: lock-step, SI units, profile
    /// coordinate y/D, profile inflow spread by the solver's case model, `phases` as (name,
    /// reference density [kg/m³]) in the solver's order (at most [`MAX_PHASES`]; names cut to
    /// [`PHASE_NAME_LEN`] − 1 bytes). Set the window, end time, diameter, point capacity and
    /// anything else with struct update: `HelloV1 { max_points: 64, ..HelloV1::inlet_provider(..) }`.
    pub fn inlet_provider(participant: &str, phases: &[(&str, f64)]) -> Self {
        let mut hello = Self {
            schema_major: SCHEMA_MAJOR,
            schema_minor: SCHEMA_MINOR,
            role: crate::role::INLET_PROVIDER,
            sync_mode: crate::sync_mode::LOCK_STEP,
            units: crate::units::SI,
            coord_kind: crate::coord_kind::Y_OVER_D,
            n_phases: phases.len().min(MAX_PHASES) as u16,
            inflow_kind: crate::inflow_kind::PROFILE,
            profile_model: crate::profile_model::CASE,
            participant: crate::text::text_field(participant),
            ..Self::ZEROED
        };
        for (k, (name, rho)) in phases.iter().take(MAX_PHASES).enumerate() {
            hello.phase_names[k] = crate::text::text_field(name);
            hello.phase_density_kg_m3[k] = *rho;
        }
        hello
    }
}

/// Layout of every v1 payload type, in the order of the protocol document.
pub fn all_layouts() -> [PayloadLayout; 6] {
    [
        PayloadLayout::of::<MsgHeaderV1>(),
        PayloadLayout::of::<ProfilePointV1>(),
        PayloadLayout::of::<BulkStateV1>(),
        PayloadLayout::of::<HelloV1>(),
        PayloadLayout::of::<WelcomeV1>(),
        PayloadLayout::of::<StatusV1>(),
    ]
}

/// Size, alignment and fields of one payload type, without the type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PayloadLayout {
    /// [`Payload::NAME`].
    pub name: &'static str,
    /// [`Payload::TYPE_NAME`].
    pub type_name: &'static str,
    /// `size_of` in bytes.
    pub size: usize,
    /// `align_of` in bytes.
    pub align: usize,
    /// [`Payload::FIELDS`].
    pub fields: &'static [FieldLayout],
}

impl PayloadLayout {
    /// The layout of `T`.
    pub fn of<T: Payload>() -> Self {
        Self {
            name: T::NAME,
            type_name: T::TYPE_NAME,
            size: core::mem::size_of::<T>(),
            align: core::mem::align_of::<T>(),
            fields: T::FIELDS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// iceoryx2 identifies a service's payload by `ZeroCopySend::type_name()`: it must be the
    /// exported constant, `pipesph_` + the struct name.
    #[test]
    #[allow(unsafe_code)]
    fn iceoryx2_type_names_are_the_exported_constants() {
        fn check<T: Payload>() {
            // SAFETY: `type_name` only returns the string set by `#[type_name]`; the unsafe
            // contract (identical layouts across languages) is what the layout test checks.
            let registered = unsafe { <T as ZeroCopySend>::type_name() };
            assert_eq!(registered, T::TYPE_NAME);
            assert_eq!(registered, format!("pipesph_{}", T::NAME));
        }
        check::<MsgHeaderV1>();
        check::<ProfilePointV1>();
        check::<BulkStateV1>();
        check::<HelloV1>();
        check::<WelcomeV1>();
        check::<StatusV1>();
    }

    #[test]
    fn sizes_and_alignments() {
        let expected = [
            ("MsgHeaderV1", 56, 8),
            ("ProfilePointV1", 48, 4),
            ("BulkStateV1", 152, 8),
            ("HelloV1", 240, 8),
            ("WelcomeV1", 240, 8),
            ("StatusV1", 192, 8),
        ];
        for (layout, (name, size, align)) in all_layouts().iter().zip(expected) {
            assert_eq!(
                (layout.name, layout.size, layout.align),
                (name, size, align)
            );
        }
    }

    /// Fields tile the struct: each starts where the previous ends and the last ends at the
    /// size, so there is no implicit padding anywhere (the const assertion checks the total).
    #[test]
    fn fields_tile_every_struct_without_gaps() {
        for layout in all_layouts() {
            let mut end = 0;
            for field in layout.fields {
                assert_eq!(
                    field.offset, end,
                    "{}.{} leaves a gap",
                    layout.name, field.name
                );
                assert_eq!(
                    field.offset % natural_align(field.rust_type),
                    0,
                    "{}.{} misaligned",
                    layout.name,
                    field.name
                );
                end = field.offset + field.size;
            }
            assert_eq!(end, layout.size, "{} has tail padding", layout.name);
            assert_eq!(layout.size % layout.align, 0);
        }
    }

    fn natural_align(rust_type: &str) -> usize {
        let elem = rust_type
            .trim_start_matches('[')
            .split(';')
            .next()
            .unwrap_or("");
        match elem.trim() {
            "u8" => 1,
            "u16" => 2,
            "u32" | "f32" => 4,
            "u64" | "f64" => 8,
            other => panic!("unexpected element type {other}"),
        }
    }

    /// The byte codec writes each field where [`Payload::FIELDS`] places it, and both codecs
    /// give back what they were given.
    #[test]
    fn codecs_round_trip_and_follow_the_layout() {
        fn check<T: Payload + core::fmt::Debug + PartialEq>() {
            let names = T::value_names();
            // Distinct small whole numbers fit every field type.
            let values: Vec<f64> = (0..names.len()).map(|i| (i % 250 + 1) as f64).collect();
            let x = T::from_values(&values).expect("whole numbers in range");
            let mut back = Vec::new();
            x.to_values(&mut back);
            assert_eq!(back, values, "{}", T::NAME);
            let bytes = x.to_le_bytes();
            assert_eq!(bytes.len(), size_of::<T>(), "{}", T::NAME);
            assert_eq!(T::from_le_bytes(&bytes), Some(x), "{}", T::NAME);
            assert_eq!(T::from_le_bytes(&bytes[1..]), None);
            assert_eq!(T::from_values(&values[1..]), None);
            for field in T::FIELDS {
                let scalars = names.iter().filter(|(_, f)| *f == field.name).count();
                let elem = field.size / scalars;
                // Scalar j of the field is value number `first + j`: its first byte sits at
                // `offset + j * elem` (little-endian; every test value fits in that byte).
                let first = names.iter().position(|(_, f)| *f == field.name).unwrap();
                for j in 0..scalars {
                    let at = field.offset + j * elem;
                    let expected = values[first + j];
                    let got = match field.rust_type.trim_start_matches('[').split(';').next() {
                        Some("f32") => {
                            f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as f64
                        }
                        Some("f64") => f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()),
                        _ => bytes[at] as f64,
                    };
                    assert_eq!(got, expected, "{}.{} scalar {j}", T::NAME, field.name);
                }
            }
        }
        check::<MsgHeaderV1>();
        check::<ProfilePointV1>();
        check::<BulkStateV1>();
        check::<HelloV1>();
        check::<WelcomeV1>();
        check::<StatusV1>();
        // Integer fields refuse what they cannot hold.
        let mut values = vec![0.0; MsgHeaderV1::value_names().len()];
        values[0] = 1.5;
        assert_eq!(MsgHeaderV1::from_values(&values), None);
        values[0] = 65_536.0;
        assert_eq!(MsgHeaderV1::from_values(&values), None);
        values[0] = f64::NAN;
        assert_eq!(MsgHeaderV1::from_values(&values), None);
    }

    #[test]
    fn new_header_carries_the_schema_version() {
        let h = MsgHeaderV1::new(crate::kind::PROFILE, 3, 0.3, 0.4);
        assert_eq!(
            (h.schema_major, h.schema_minor),
            (SCHEMA_MAJOR, SCHEMA_MINOR)
        );
        assert_eq!(
            (h.kind, h.window, h.n_points, h.flags),
            (crate::kind::PROFILE, 3, 0, 0)
        );
        assert!(!h.has(crate::flag::FINAL));
    }
}
