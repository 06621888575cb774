//! Body force per unit mass (method.md C.3): a gravity shared by all phases plus an optional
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
}
