//! Coupling interface of pipesph.
//!
//! This crate will hold the `#[repr(C)]` payload types exchanged with a partner process over
//! shared memory (iceoryx2), so that a partner never compiles the solver. The payloads
//! themselves arrive with the coupling work; what is fixed now is the schema version that
//! every payload will carry and the unit convention.

/// Version of the coupling schema. A partner whose version differs is rejected at handshake.
pub const SCHEMA_VERSION: u32 = 0;

/// Units used by every coupling field: SI, with the unit suffix in the field name
/// (`_m`, `_s`, `_m_s`, `_pa`, `_kg_m3`), exactly as in the case files.
pub const UNITS: &str = "SI";
