//! Reference solutions and the metrics that compare a run against them.

pub mod co_current;
pub mod poiseuille;

/// One entry of `summary.json`'s `validation` list.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ValidationEntry {
    /// What is compared (e.g. `poiseuille_steady`).
    pub name: String,
    /// The metric (e.g. `relative_l2_velocity`).
    pub metric: String,
    /// Measured value.
    pub value: f64,
    /// Largest acceptable value.
    pub tolerance: f64,
    /// `value <= tolerance`.
    pub passed: bool,
}
