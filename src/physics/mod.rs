//! Physics of the weakly-compressible model: one file per term, composed in [`rates`].
//!
//! Every term is a pure pair function generic over [`Real`](crate::simd::Real), so the same
//! formula runs in the scalar reference loop and in the SIMD loop. [`Model`] holds the
//! resolved constants; phases are rows of a table, never copies of a loop.

pub mod body_force;
pub mod continuity;
pub mod density_diffusion;
pub mod eos;
pub mod interface;
pub mod pairs;
pub mod pressure;
pub mod rates;
pub mod shifting;
pub mod turbulence;
pub mod viscosity;
pub mod wall_function;

use crate::kernels::WendlandC2;
use body_force::BodyForce;
use eos::Eos;

/// What a pass over the neighbour rows reads: the store, the neighbour records, the rows, the
/// periodic axes and the model. The wall pass ([`crate::boundaries::walls::WallInputs`]) and
/// the turbulence closure ([`turbulence::GradientInputs`]) are this type under their names.
pub struct NeighbourPass<'a, const D: usize> {
    /// The particle store.
    pub particles: &'a crate::particles::Particles<D>,
    /// Neighbour records (for the closure: walls completed with their ghost velocity).
    pub records: &'a [pairs::NeighbourRecord<D>],
    /// Neighbour rows (wall rows hold fluid-like neighbours only).
    pub neighbours: &'a crate::neighbours::NeighbourList,
    /// Periodic axes.
    pub periodicity: &'a crate::neighbours::Periodicity<D>,
    /// Model constants.
    pub model: &'a Model<D>,
}

/// Most phases a case may define (the per-phase wall states are fixed-size arrays).
pub const MAX_PHASES: usize = 4;

/// `[p_w^(k), ρ_w^(k)]` for each phase k [Pa, kg/m^3], as a wall particle shows them to a fluid
/// particle of phase k ([`crate::boundaries::walls`]); phases without neighbours of the wall
/// take the mixed state.
pub type WallPhaseState = [[f32; 2]; MAX_PHASES];

/// Material constants of one phase.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase {
    /// Name from the case file.
    pub name: String,
    /// Equation of state (rest density, sound speed, background pressure).
    pub eos: Eos,
    /// Dynamic viscosity μ [Pa s].
    pub dynamic_viscosity_pa_s: f32,
}

/// Density-diffusion choice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DensityDiffusion {
    /// No diffusion term.
    None,
    /// Molteni & Colagrossi δ-SPH on ρ itself, across phases too.
    MolteniColagrossi {
        /// δ (0.1 by default).
        delta: f64,
    },
    /// Zheng & Chen: δ-SPH on the EoS density increment (the paper's eq. 1).
    ZhengChen {
        /// δ (0.1 by default).
        delta: f64,
        /// Subtract each pair's hydrostatic pressure difference ρ̄_ij g·r_ji first.
        hydrostatic_correction: bool,
    },
}

/// The resolved model constants used by the rate and boundary kernels.
#[derive(Clone, Debug)]
pub struct Model<const D: usize> {
    /// Smoothing kernel.
    pub kernel: WendlandC2,
    /// Initial particle spacing Δx [m].
    pub dx_m: f64,
    /// Phase table, indexed by the `phase` column.
    pub phases: Vec<Phase>,
    /// Body acceleration per phase.
    pub body_force: BodyForce<D>,
    /// Density diffusion.
    pub density_diffusion: DensityDiffusion,
    /// Fixed volume of a wall particle, Δx^D [m^D] (avoids phase-dependent wall mass).
    pub wall_volume: f32,
    /// Pressure-gradient form.
    pub pressure_gradient: pressure::PressureGradient,
    /// Pressure subtracted from every pressure in the pressure gradient [Pa]: 0 for
    /// `physics.momentum_pressure = "absolute"`, p_b for `"gauge"` (see [`pressure`]).
    pub momentum_reference_pa: f32,
    /// Tensile-instability control: owners with p − p_ref < 0 use (p_j − p_i).
    pub tensile_instability_control: bool,
    /// Gravity shared by all phases [m/s²] (the hydrostatic correction of the diffusion).
    pub gravity_m_s2: [f32; D],
    /// Particle shifting.
    pub shifting: shifting::Shifting,
    /// Continue a cross-phase neighbour's pressure hydrostatically in the pressure gradient.
    pub hydrostatic_interface: bool,
    /// Show a cross-phase neighbour's pressure continued through the owner's phase from the
    /// interface (see [`crate::boundaries::walls::interface_states`]).
    pub interface_extrapolation: bool,
    /// Pair viscosity of cross-phase fluid pairs (see [`viscosity`]).
    pub interface_viscosity: viscosity::InterfaceViscosity,
    /// The Riemann state of cross-phase fluid pairs (None: the plain pair; see
    /// [`interface`]).
    pub interface_riemann: Option<interface::InterfaceRiemann>,
    /// δ-LES closure (None: laminar, no closure pass).
    pub turbulence: Option<turbulence::Les>,
    /// Log-law wall function (None: the paper's no-slip walls, no wall-shear pass).
    pub wall_function: Option<wall_function::WallFunction<D>>,
    /// Wall approach pressure (false: Adami's extrapolation alone; see
    /// [`crate::boundaries::walls`]).
    pub wall_approach: bool,
    /// The walls: box faces and pipe surfaces (what the wall function, the approach pressure
    /// and the health check ask of the geometry).
    pub walls: Vec<crate::geometry::Wall<D>>,
}

impl<const D: usize> Model<D> {
    /// Equation of state of `phase` (the first phase for an unknown index).
    #[inline]
    pub fn eos(&self, phase: u8) -> &Eos {
        &self.phases[(phase as usize).min(self.phases.len() - 1)].eos
    }

    /// The largest rest density over the phases [kg/m³].
    pub fn heaviest_rest_density(&self) -> f64 {
        self.phases
            .iter()
            .map(|p| p.eos.rest_density_kg_m3 as f64)
            .fold(0.0, f64::max)
    }

    /// Dynamic viscosity of `phase` [Pa s].
    #[inline]
    pub fn viscosity(&self, phase: u8) -> f32 {
        self.phases[(phase as usize).min(self.phases.len() - 1)].dynamic_viscosity_pa_s
    }

    /// Density-diffusion coefficient 2 δ h c of `phase` (zero without diffusion).
    #[inline]
    pub fn diffusion_coefficient(&self, phase: u8) -> f32 {
        match self.density_diffusion {
            DensityDiffusion::None => 0.0,
            DensityDiffusion::MolteniColagrossi { delta }
            | DensityDiffusion::ZhengChen { delta, .. } => density_diffusion::coefficient(
                delta,
                self.kernel.h_m,
                self.eos(phase).sound_speed_m_s,
            ),
        }
    }

    /// How an owner of `phase` forms its neighbours' target densities.
    pub fn diffusion_form(&self, phase: u8) -> density_diffusion::Form {
        use density_diffusion::Form;
        match self.density_diffusion {
            DensityDiffusion::None | DensityDiffusion::MolteniColagrossi { .. } => Form::Density,
            DensityDiffusion::ZhengChen { .. } => Form::zheng_chen(self.eos(phase)),
        }
    }

    /// Whether gravity is non-zero.
    fn has_gravity(&self) -> bool {
        self.gravity_m_s2.iter().any(|&g| g != 0.0)
    }

    /// Gravity, if a hydrostatic correction uses it (each requires non-zero gravity): the
    /// diffusion's, the pressure gradient's, or the interface Riemann state's continuity.
    pub fn hydrostatic_gravity(&self) -> Option<[f32; D]> {
        let riemann = self.interface_riemann.is_some() && self.has_gravity();
        (self.diffusion_hydrostatic() || self.interface_hydrostatic() || riemann)
            .then_some(self.gravity_m_s2)
    }

    /// Whether the Zheng–Chen diffusion subtracts each pair's hydrostatic difference.
    pub fn diffusion_hydrostatic(&self) -> bool {
        matches!(
            self.density_diffusion,
            DensityDiffusion::ZhengChen {
                hydrostatic_correction: true,
                ..
            }
        ) && self.has_gravity()
    }

    /// Whether the pressure gradient continues cross-phase pressures hydrostatically (only
    /// with gravity and more than one phase).
    pub fn interface_hydrostatic(&self) -> bool {
        self.hydrostatic_interface && self.phases.len() > 1 && self.has_gravity()
    }

    /// Whether cross-phase neighbours are seen through the owner's phase's extrapolation
    /// (only with gravity and more than one phase).
    pub fn interface_extrapolated(&self) -> bool {
        self.interface_extrapolation && self.phases.len() > 1 && self.has_gravity()
    }

    /// Whether cross-phase fluid pairs use the distance-weighted viscosity (only with more
    /// than one phase; the rate loop then needs [`viscosity::interface_distances`]).
    pub fn interface_distance_weighted(&self) -> bool {
        self.interface_viscosity == viscosity::InterfaceViscosity::DistanceWeighted
            && self.phases.len() > 1
    }

    /// Largest acoustic impedance ρ0_k c_k over the phases [kg/(m² s)].
    pub fn max_impedance_kg_m2_s(&self) -> f64 {
        self.phases
            .iter()
            .map(|p| p.eos.rest_density_kg_m3 as f64 * p.eos.sound_speed_m_s as f64)
            .fold(0.0, f64::max)
    }

    /// Largest sound speed over all phases [m/s].
    pub fn max_sound_speed(&self) -> f64 {
        self.phases
            .iter()
            .map(|p| p.eos.sound_speed_m_s as f64)
            .fold(0.0, f64::max)
    }

    /// Largest kinematic viscosity μ/ρ0 over all phases [m²/s].
    pub fn max_kinematic_viscosity(&self) -> f64 {
        self.phases
            .iter()
            .map(|p| p.dynamic_viscosity_pa_s as f64 / p.eos.rest_density_kg_m3 as f64)
            .fold(0.0, f64::max)
    }
}
