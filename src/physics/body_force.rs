//! Body force per unit mass (METHOD C.3): a gravity shared by all phases plus an optional
//! driving acceleration per phase (for a force acting on one phase only, G_k = ρ_k g_k).

/// The body acceleration [m/s²] of each phase in `D` dimensions.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyForce<const D: usize> {
    /// Acceleration of each phase, indexed by phase.
    pub per_phase_m_s2: Vec<[f32; D]>,
}

impl<const D: usize> BodyForce<D> {
    /// Acceleration of `phase` (zero for an unknown phase).
    #[inline]
    pub fn of(&self, phase: u8) -> [f32; D] {
        self.per_phase_m_s2
            .get(phase as usize)
            .copied()
            .unwrap_or([0.0; D])
    }

    /// Largest magnitude over all phases [m/s²].
    pub fn max_magnitude(&self) -> f64 {
        self.per_phase_m_s2
            .iter()
            .map(|g| g.iter().map(|&x| (x as f64).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max)
    }
}
