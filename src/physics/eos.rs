//! Equations of state per phase (method.md C.4).
//!
//! ```text
//! linear:  p = c² (ρ − ρ0) + p_b                  ρ = ρ0 + (p − p_b)/c²
//! Tait:    p = B [(ρ/ρ0)^γ − 1] + p_b,  B = ρ0 c²/γ   ρ = ρ0 [1 + (p − p_b)/B]^{1/γ}
//! ```
//!
//! One background pressure `p_b` is shared by all phases, so pressure is continuous across an
//! interface at rest. The linear form is the default (Morris 1997: more accurate at low Re, and
//! its inverse is exact).

/// Which relation between density and pressure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EosKind {
    /// p = c² (ρ − ρ0) + p_b.
    Linear,
    /// Tait (Cole) with exponent γ.
    Tait {
        /// Polytropic exponent γ (7 for liquids, 1.4 for gases).
        gamma: f32,
    },
}

/// The equation of state of one phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eos {
    /// Linear or Tait.
    pub kind: EosKind,
    /// Rest density ρ0 [kg/m^3].
    pub rest_density_kg_m3: f32,
    /// Artificial sound speed c [m/s].
    pub sound_speed_m_s: f32,
    /// Background pressure p_b [Pa], shared by all phases.
    pub background_pressure_pa: f32,
}

impl Eos {
    /// Pressure [Pa] at density `rho` [kg/m^3]. Evaluated in f64: a light phase's density
    /// increments (10⁻⁵ ρ0 for air over a 5 cm water column) are below f32 resolution.
    #[inline]
    pub fn pressure(&self, rho: f64) -> f64 {
        let c = self.sound_speed_m_s as f64;
        let rho0 = self.rest_density_kg_m3 as f64;
        let p_b = self.background_pressure_pa as f64;
        match self.kind {
            EosKind::Linear => c * c * (rho - rho0) + p_b,
            EosKind::Tait { gamma } => {
                let gamma = gamma as f64;
                let b = rho0 * c * c / gamma;
                b * ((rho / rho0).powf(gamma) - 1.0) + p_b
            }
        }
    }

    /// Density [kg/m^3] at pressure `p` [Pa] (the exact inverse of [`Eos::pressure`]).
    #[inline]
    pub fn density(&self, p: f64) -> f64 {
        let c = self.sound_speed_m_s as f64;
        let rho0 = self.rest_density_kg_m3 as f64;
        let dp = p - self.background_pressure_pa as f64;
        match self.kind {
            EosKind::Linear => rho0 + dp / (c * c),
            EosKind::Tait { gamma } => {
                let gamma = gamma as f64;
                let b = rho0 * c * c / gamma;
                rho0 * (1.0 + dp / b).max(0.0).powf(1.0 / gamma)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_round_trips_and_rest_state_gives_background_pressure() {
        for kind in [EosKind::Linear, EosKind::Tait { gamma: 7.0 }] {
            let eos = Eos {
                kind,
                rest_density_kg_m3: 1000.0,
                sound_speed_m_s: 20.0,
                background_pressure_pa: 1.0e4,
            };
            assert_eq!(eos.pressure(1000.0), 1.0e4);
            for rho in [990.0f64, 999.0, 1000.5, 1010.0] {
                let back = eos.density(eos.pressure(rho));
                assert!((back - rho).abs() < 1e-9, "{kind:?}: {rho} -> {back}");
            }
            // Near rest both forms have dp/dρ = c².
            let slope = (eos.pressure(1000.01) - eos.pressure(999.99)) / 0.02;
            assert!((slope / 400.0 - 1.0).abs() < 1e-2, "{kind:?} slope {slope}");
            // A density increment of 10⁻⁶ ρ0 still resolves (f32 would round it away).
            let light = Eos {
                rest_density_kg_m3: 1.0,
                ..eos
            };
            let dp = light.pressure(1.0 + 1e-9) - light.pressure(1.0);
            assert!((dp / (400.0 * 1e-9) - 1.0).abs() < 1e-3, "{kind:?} dp {dp}");
        }
    }
}
