//! Open boundaries along +x: inflow, buffer, outflow (method.md F; the paper's §II-B).
//!
//! ```text
//!  x_in0 ── inflow ── x_in1 ── buffer ── x_b1 ──── fluid ──── x_o0 ── outflow ── x_max
//!          (N_in Δx)          (L_buf)              (L_fluid)          (L_out)
//! ```
//!
//! * **Inflow** particles carry the prescribed state: u = (u_in(y) f(t), 0), and p from the
//!   case or, by default, extrapolated from the fluid by the mirrored first-order
//!   interpolation of Tafuni et al. 2018 (ghost r_g = r_i mirrored in the plane x = x_in1,
//!   the Liu & Liu 2006 corrected system at r_g, then p_i = p_g + (r_i − r_g)·∇p_g; Shepard
//!   where |det| < [`FIRST_ORDER_DETERMINANT`]); ρ = EoS⁻¹(p). They move along x only, so
//!   each lattice row stays a lattice.
//! * **Absorbing inlet** (`acoustics = absorbing`, not in the paper): a prescribed velocity
//!   reflects an acoustic wave arriving from the fluid whole (u' = 0, so p' doubles), and
//!   between it and a pressure outlet a wave's energy leaves only through the fluid's own
//!   dissipation. Holding the incoming characteristic u + p/Z instead of u (Thompson 1987,
//!   Poinsot & Lele 1992) lets the wave leave: the inflow particles' velocity and the
//!   buffer's relaxation target become u_in(y) f(t) − (p − p̄)/Z, with p the row's plane
//!   pressure (inflow particles) or the Shepard mean pressure around the particle (buffer),
//!   Z = max_k ρ0_k c_k (the heaviest phase's impedance: its waves carry the energy, and a
//!   light phase's own ρc would give it velocities ρ0_max/ρ0_k times larger), and p̄ the
//!   plane's mean pressure averaged over `mean_time_s`, p̄ += (1 − e^(−Δt/T)) (p_plane − p̄),
//!   so the mean inflow stays the prescribed one and only the fluctuation about it is passed.
//!   (Measured at 1:1000: it does not remove the level's oscillation there, which the
//!   pressure outlet drives; docs/validation.md, "The turbulent two-layer pipe".)
//! * **Recycling** (F.2): an inflow particle reaching x_in1 spawns a buffer particle (a copy,
//!   with a new id) and jumps back by the zone length N_in Δx; only there its phase is
//!   re-assigned from the inflow phase map, more than 2h upstream of the fluid, and its mass
//!   set to ρ Δx^D of its new state.
//! * **Buffer** particles are fluid. After each step their velocity relaxes towards the
//!   target, u ← u + α (u_target − u), α = α0 ((x_b1 − x)/L_buf)² (zero at the buffer
//!   threshold, so no jump at the hand-over; Zhang et al. 2023), and their density by the
//!   paper's eq. (3), ρ ← κ ρ + (1 − κ) ρ_ref, κ = exp(−Δt/τ) or fixed per step, its rate
//!   1 − κ ramped like α. ρ_ref is by default the local mean (the density of the Shepard mean
//!   pressure of the particle and its neighbours): it damps the particle-scale fluctuation and
//!   keeps the level and gradient the flow sets. The alternative, `reference`, is EoS⁻¹(p_in)
//!   of the row's inflow pressure (method.md F.3), which pins the inlet against the outlet's
//!   level (measured: the developed channel filled at 0.35 % of its particles per second).
//!   By default the mass stays fixed (the paper's eq. 3); with `keep = "volume"` it follows the
//!   density (m ← m ρ_new/ρ_old, the volume m/ρ kept).
//! * **Outflow** particles (F.4–F.6) keep the velocity they had at x_o0 and move with it;
//!   their density is the one they had (`frozen`, the paper), that of the outlet pressure
//!   p_b + gauge (`uniform`: a pressure outlet, the pressure reference a velocity inlet lacks),
//!   or that of p_own + w (p_b + gauge − p_own) (`relaxed`, 0 < w < 1): a partially reflecting
//!   outlet. A fixed-pressure outlet reflects an acoustic wave whole (p' = 0 there) and puts
//!   the step between the fluid's level and p_b on every new outflow particle; w < 1 lets
//!   most of a wave leave and still pulls the level towards p_b, like the relaxation
//!   coefficient of a partially non-reflecting characteristic outlet (Poinsot & Lele 1992).
//!   A step Δp accelerates the fluid next to the threshold to about sqrt(2Δp/ρ), so with
//!   `density_weighted` phase k takes only w ρ0_k/ρ0_max of it: every phase then sees the
//!   heaviest one's velocity scale, and the heaviest still references the level (measured at
//!   1:100, D/dx = 50, with the cases' buffer: outflow maximum 2.26 U_in against the full
//!   step's 2.34, no gain). `extrapolated` recomputes every outflow particle's pressure each
//!   step as p_f + w (p_b + gauge − p_f), p_f the fluid's pressure at x_o0 by the mirrored
//!   first-order extrapolation of the inflow (Tafuni et al. 2018) with mirror plane x_o0: a
//!   zero-gradient outlet at w = 0. The velocity may be extrapolated the same way every step
//!   (`velocity = "extrapolated"`) instead of frozen.
//!   A frozen transverse velocity that would carry a particle to within Δx/2 of a wall before
//!   the outlet is dropped (a frozen particle no longer feels the wall). Their shift's axial
//!   component is damped by eq. (4), δr_x ← δr_x χ ((x_max − x)/L_out)², χ = L_out/L_fluid
//!   (`paper`) or 1 (`continuous`); they are deleted at x_max.
//! * **Transitions** once per step, after the corrector (F.7): inflow → spawn + recycle;
//!   buffer → fluid; fluid → outflow; outflow past x_max → deleted; fluid or buffer upstream
//!   of x_in1 → deleted (backflow); an outflow particle carried back upstream of x_o0 is
//!   fluid again (its frozen velocity pointed upstream).
//! * **Pool**: the store is reserved with room for the zone's churn at setup; a spawned
//!   particle takes the slot of a deleted one, remaining holes are closed by moving the last
//!   particle in, so the store stays compact (and is Morton-sorted at the next sort). Ids come
//!   from a counter and are never reused.

use super::profile::{CrossSection, TimeFunction, VelocityProfile};
use crate::neighbours::{NeighbourList, NeighbourSearch, Periodicity};
use crate::particles::{Kind, ParticleRecord, Particles};
use crate::physics::eos::Eos;
use crate::physics::shifting::Shift;
use crate::physics::Model;
use rayon::prelude::*;

/// Below this |det| of the first-order system the extrapolation falls back to Shepard
/// (DualSPHysics `determlimit`, method.md F.2).
pub const FIRST_ORDER_DETERMINANT: f64 = 1e-3;

/// Bisections of the fraction of a transverse shift an outflow particle in a pipe may take
/// (2⁻⁴⁰ of the shift: far below a float's resolution of a position).
const SHIFT_BISECTIONS: usize = 40;

/// Positions of the zone boundaries along x [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// Upstream end of the inflow zone.
    pub x_in0_m: f64,
    /// Inflow threshold (start of the buffer).
    pub x_in1_m: f64,
    /// Buffer threshold (start of the fluid region).
    pub x_b1_m: f64,
    /// Outflow threshold.
    pub x_o0_m: f64,
    /// Outlet.
    pub x_max_m: f64,
}

impl Layout {
    /// N_in Δx [m].
    pub fn inflow_length_m(&self) -> f64 {
        self.x_in1_m - self.x_in0_m
    }
    /// L_buf [m].
    pub fn buffer_length_m(&self) -> f64 {
        self.x_b1_m - self.x_in1_m
    }
    /// L_fluid [m].
    pub fn fluid_length_m(&self) -> f64 {
        self.x_o0_m - self.x_b1_m
    }
    /// L_out [m].
    pub fn outflow_length_m(&self) -> f64 {
        self.x_max_m - self.x_o0_m
    }

    /// The kind of a fluid particle created at `x` (initial fill).
    pub fn kind_at(&self, x: f64) -> Kind {
        if x < self.x_in1_m {
            Kind::Inflow
        } else if x < self.x_b1_m {
            Kind::Buffer
        } else if x < self.x_o0_m {
            Kind::Fluid
        } else {
            Kind::Outflow
        }
    }
}

/// Inflow pressure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InflowPressure {
    /// Mirrored first-order extrapolation from the fluid.
    Extrapolated,
    /// p = p_b + gauge [Pa].
    Uniform {
        /// Gauge pressure [Pa].
        gauge_pa: f64,
    },
}

/// What the inlet does to an acoustic wave arriving from the fluid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InflowAcoustics {
    /// The prescribed velocity is held (the wave is reflected).
    Reflecting,
    /// The incoming characteristic is held: targets u_in − (p − p̄)/Z (module docs).
    Absorbing {
        /// Time constant T of the running mean p̄ [s].
        mean_time_s: f64,
    },
}

/// Buffer density relaxation, the paper's eq. (3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DensityRelaxation {
    /// None.
    Off,
    /// κ per step.
    PerStep {
        /// κ.
        kappa: f64,
        /// The mass follows the density (volume m/ρ kept) instead of staying fixed.
        keep_volume: bool,
        /// Relax towards the local (Shepard) mean pressure's density, not ρ_ref.
        local: bool,
    },
    /// κ = exp(−Δt/τ).
    TimeConstant {
        /// τ [s].
        tau_s: f64,
        /// The mass follows the density (volume m/ρ kept) instead of staying fixed.
        keep_volume: bool,
        /// Relax towards the local (Shepard) mean pressure's density, not ρ_ref.
        local: bool,
    },
}

/// The density an outflow particle carries (method.md F.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OutflowPressure {
    /// The density it had at x_o0 (the paper).
    Frozen,
    /// The density of p = p_own + w (p_b + gauge − p_own): w = 1 is a pressure outlet, the
    /// level reference a velocity inlet lacks; 0 < w < 1 a partially reflecting one.
    Uniform {
        /// Gauge pressure [Pa].
        gauge_pa: f64,
        /// w, the fraction of the step to the outlet pressure taken at the threshold.
        weight: f64,
        /// Phase k takes w ρ0_k / ρ0_max: the step's velocity scale sqrt(2Δp/ρ0) is then the
        /// heaviest phase's in every phase.
        density_weighted: bool,
    },
    /// Every step, the density of p = p_f + w (p_b + gauge − p_f), p_f the fluid's pressure
    /// continued to the outflow threshold by the mirrored first-order extrapolation (as at
    /// the inflow, mirror plane x_o0): the outflow particles carry the fluid's smooth field
    /// instead of the frozen particle-scale noise, and w < 1 of the fluid's offset from the
    /// outlet pressure pulls its level towards p_b.
    Extrapolated {
        /// Gauge pressure [Pa].
        gauge_pa: f64,
        /// w in [0, 1]: 0 is a zero-gradient outlet (no level reference), 1 a uniform one.
        weight: f64,
        /// Phase k takes w ρ0_k / ρ0_max.
        density_weighted: bool,
    },
}

impl OutflowPressure {
    /// The pressure p + w_k (p_b + gauge − p) an outflow particle of the phase with `eos`
    /// takes from `p_pa` (its own or the fluid's at the threshold), w_k = w, or w ρ0_k/ρ0_max
    /// when density-weighted (`heaviest_kg_m3` = ρ0_max); `p_pa` itself for the frozen outlet.
    fn pulled_to_outlet(&self, p_pa: f64, eos: &Eos, heaviest_kg_m3: f64) -> f64 {
        let (gauge_pa, weight, density_weighted) = match *self {
            OutflowPressure::Frozen => return p_pa,
            OutflowPressure::Uniform {
                gauge_pa,
                weight,
                density_weighted,
            }
            | OutflowPressure::Extrapolated {
                gauge_pa,
                weight,
                density_weighted,
            } => (gauge_pa, weight, density_weighted),
        };
        let weight = if density_weighted {
            weight * eos.rest_density_kg_m3 as f64 / heaviest_kg_m3
        } else {
            weight
        };
        let p_outlet = eos.background_pressure_pa as f64 + gauge_pa;
        // This form is exactly p_outlet at w = 1 (the pressure outlet).
        (1.0 - weight) * p_pa + weight * p_outlet
    }
}

/// The velocity outflow particles move with (method.md F.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutflowVelocity {
    /// The velocity each had at x_o0 (the paper).
    Frozen,
    /// Every step, the fluid's velocity continued to x_o0 by the mirrored first-order
    /// extrapolation (zero gradient beyond it): the zone moves with the fluid's smooth field,
    /// not with the particle-scale fluctuation each particle froze in.
    Extrapolated,
}

/// Outflow shifting damping, the paper's eq. (4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShiftingDamping {
    /// χ = L_out/L_fluid.
    Paper,
    /// χ = 1.
    Continuous,
    /// No damping.
    Off,
}

/// A band `lower ≤ y < upper` of the inflow phase map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseBand {
    /// Lower y [m].
    pub lower_m: f64,
    /// Upper y [m].
    pub upper_m: f64,
    /// Phase index.
    pub phase: u8,
}

/// The resolved open-boundary model.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenBoundary {
    /// Zone boundaries.
    pub layout: Layout,
    /// The section the zones span.
    pub section: CrossSection,
    /// Δx [m].
    pub dx_m: f64,
    /// Axial inflow velocity profile.
    pub velocity: VelocityProfile,
    /// Its time factor.
    pub time_function: TimeFunction,
    /// Inflow pressure.
    pub pressure: InflowPressure,
    /// The inlet's acoustic behaviour.
    pub acoustics: InflowAcoustics,
    /// Inflow phase map (empty: the first phase).
    pub phase_bands: Vec<PhaseBand>,
    /// α0 of the buffer's velocity relaxation.
    pub velocity_relaxation: f64,
    /// α ramps quadratically to zero at the buffer threshold.
    pub quadratic_ramp: bool,
    /// The transverse velocity is relaxed towards zero too.
    pub relax_transverse: bool,
    /// The density relaxation's rate ramps quadratically to zero at the buffer threshold.
    pub density_ramp: bool,
    /// Buffer density relaxation.
    pub density_relaxation: DensityRelaxation,
    /// Density of the outflow particles.
    pub outflow_pressure: OutflowPressure,
    /// Velocity of the outflow particles.
    pub outflow_velocity: OutflowVelocity,
    /// Outflow shifting damping.
    pub shifting_damping: ShiftingDamping,
    /// The inflow a coupled partner prescribes (replaces the profile and its time factor, and
    /// the phase map), if any.
    pub coupled: Option<super::profile::CoupledInflow>,
}

/// The section coordinates (y, z) of particle `i` (z = 0 in 2D).
pub fn section_point<const D: usize>(field: &[Vec<f64>; D], i: usize) -> [f64; 2] {
    [field[1][i], if D > 2 { field[2][i] } else { 0.0 }]
}

impl OpenBoundary {
    /// The section's lowest y [m].
    pub fn y0_m(&self) -> f64 {
        self.section.y_extent_m().0
    }

    /// The section's extent along y [m]: the channel height H or the pipe's diameter.
    pub fn height_m(&self) -> f64 {
        self.section.y_extent_m().1
    }

    /// The transverse axes a wall bounds: y in a channel (a 3D channel's z is periodic), y
    /// and z in a pipe.
    pub fn walled_axes(&self) -> std::ops::Range<usize> {
        match self.section {
            CrossSection::Channel { .. } => 1..2,
            CrossSection::Circle { .. } => 1..3,
        }
    }

    /// Target axial velocity u_in(y, z) f(t) at the section point `point` [m/s].
    pub fn inflow_velocity(&self, point: [f64; 2], t_s: f64) -> f64 {
        if let Some(c) = &self.coupled {
            return c.velocity(point, t_s);
        }
        self.velocity.at(point, &self.section) * self.time_function.at(t_s)
    }

    /// Phase of the inflow at the section point `point` (y, z) and time `t_s`, among the
    /// case's `phases` (the bands of the phase map are over y).
    pub fn phase_at(&self, point: [f64; 2], t_s: f64, phases: usize) -> u8 {
        if let Some(c) = &self.coupled {
            return c.phase(point, t_s, phases);
        }
        let y_m = point[0];
        self.phase_bands
            .iter()
            .find(|b| y_m >= b.lower_m && y_m < b.upper_m)
            .or(self.phase_bands.last().filter(|b| y_m >= b.upper_m))
            .or(self.phase_bands.first())
            .map_or(0, |b| b.phase)
    }

    /// ((x_b1 − x)/L_buf)², the buffer ramp: 1 at the inflow threshold, 0 at the buffer's.
    fn ramp(&self, x_m: f64) -> f64 {
        let l = &self.layout;
        let s = ((l.x_b1_m - x_m) / l.buffer_length_m()).clamp(0.0, 1.0);
        s * s
    }

    /// Whether a particle freezing at (x, `point`) with axial velocity u and transverse
    /// velocity `transverse` (v, w) would drift to within Δx/2 of a wall before the outlet.
    /// A frozen particle no longer feels the wall's pressure, so a transverse velocity frozen
    /// in at the threshold (the start-up transient gives the rows next to the walls v ≈ ±0.25
    /// u) would carry it through the wall: such a particle keeps its axial velocity and loses
    /// the transverse one.
    pub fn drifts_into_a_wall(
        &self,
        x_m: f64,
        point: [f64; 2],
        u_m_s: f64,
        transverse_m_s: [f64; 2],
    ) -> bool {
        let margin = self.wall_margin_m();
        match self.section {
            CrossSection::Channel { .. } => {
                let (lo, hi) = self.clear_of_walls_m();
                let v = transverse_m_s[0];
                let end = self.drift_end(x_m, point, u_m_s, transverse_m_s)[0];
                (v < 0.0 && end <= lo) || (v > 0.0 && end >= hi)
            }
            CrossSection::Circle { .. } => {
                transverse_m_s != [0.0; 2]
                    && self.section.wall_distance_m(self.drift_end(
                        x_m,
                        point,
                        u_m_s,
                        transverse_m_s,
                    )) <= margin
            }
        }
    }

    /// The nearest a frozen particle may come to a wall before the outlet, Δx/2 [m].
    fn wall_margin_m(&self) -> f64 {
        0.5 * self.dx_m
    }

    /// The heights [m] between which a particle is no nearer than Δx/2 to a channel's wall.
    fn clear_of_walls_m(&self) -> (f64, f64) {
        let margin = self.wall_margin_m();
        (self.y0_m() + margin, self.y0_m() + self.height_m() - margin)
    }

    /// The section point at which a particle at (x, `point`), frozen at (u, v, w), reaches the
    /// outlet: `point` without transverse velocity, ±∞ when it moves upstream with one.
    fn drift_end(
        &self,
        x_m: f64,
        point: [f64; 2],
        u_m_s: f64,
        transverse_m_s: [f64; 2],
    ) -> [f64; 2] {
        if transverse_m_s == [0.0; 2] {
            return point;
        }
        let to_outlet_s = (self.layout.x_max_m - x_m).max(0.0) / u_m_s.max(f64::MIN_POSITIVE);
        [0, 1].map(|a| point[a] + transverse_m_s[a] * to_outlet_s)
    }

    /// The transverse shift `shift` (dy, dz) of an outflow particle at (x, `point`), frozen at
    /// (u, v, w), cut so that its straight drift to the outlet stays no nearer than Δx/2 to a
    /// wall (never moving it towards a wall that drift already comes nearer to). A frozen
    /// particle feels no wall pressure, so nothing else would stop it: the check at the
    /// threshold ([`Self::drifts_into_a_wall`]) clears the drift alone, and the shifts of the
    /// steps to the outlet must not use up that clearance (they did: a light particle at
    /// 1:1000 that froze with its drift ending 0.8 mm short of the band went through the upper
    /// wall).
    pub fn transverse_shift_clear_of_walls(
        &self,
        x_m: f64,
        point: [f64; 2],
        u_m_s: f64,
        transverse_m_s: [f64; 2],
        shift: [f64; 2],
    ) -> [f64; 2] {
        let end = self.drift_end(x_m, point, u_m_s, transverse_m_s);
        match self.section {
            CrossSection::Channel { .. } => {
                let (lo, hi) = self.clear_of_walls_m();
                let (y, dy) = (point[0], shift[0]);
                // The path runs straight from y to its end: its extremes are the two.
                let cut = if dy < 0.0 {
                    dy.max((lo - y.min(end[0])).min(0.0))
                } else {
                    dy.min((hi - y.max(end[0])).max(0.0))
                };
                [cut, shift[1]]
            }
            CrossSection::Circle { .. } => {
                // The circle is convex: the path's nearest approach to the wall is at one of
                // its ends, and the clearance min over both ends is concave in the shift's
                // fraction s, so it crosses the margin at most once on the way.
                let margin = self.wall_margin_m();
                let clearance = |s: f64| {
                    let at = |p: [f64; 2]| {
                        self.section
                            .wall_distance_m([p[0] + s * shift[0], p[1] + s * shift[1]])
                    };
                    at(point).min(at(end))
                };
                let (c0, c1) = (clearance(0.0), clearance(1.0));
                if c1 >= margin || c1 >= c0 {
                    return shift;
                }
                if c0 <= margin {
                    return [0.0; 2];
                }
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..SHIFT_BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    if clearance(mid) >= margin {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                shift.map(|d| lo * d)
            }
        }
    }

    /// Lattice rows across the channel (the inflow plane's and the outflow profile's bins).
    pub fn rows(&self) -> usize {
        ((self.height_m() / self.dx_m).round() as usize).max(1)
    }

    /// The outflow profile's row (of [`Self::rows`] equal bins across the section) holding
    /// height `y_m`, clamped into the section.
    pub fn profile_row(&self, y_m: f64) -> usize {
        let bins = self.rows();
        let (y0, height) = self.section.y_extent_m();
        let dy = height / bins as f64;
        (((y_m - y0) / dy).floor().max(0.0) as usize).min(bins - 1)
    }

    /// Lattice row (of `rows` across the channel) holding height `y_m`.
    pub fn row_of(&self, y_m: f64, rows: usize) -> usize {
        (((y_m - self.y0_m()) / self.dx_m).floor().max(0.0) as usize).min(rows - 1)
    }

    /// α of the buffer's velocity relaxation at `x_m`.
    pub fn buffer_alpha(&self, x_m: f64) -> f64 {
        if self.quadratic_ramp {
            self.velocity_relaxation * self.ramp(x_m)
        } else {
            self.velocity_relaxation
        }
    }

    /// κ of the buffer's density relaxation for a step `dt_s`, at the inflow threshold.
    pub fn kappa(&self, dt_s: f64) -> f64 {
        match self.density_relaxation {
            DensityRelaxation::Off => 1.0,
            DensityRelaxation::PerStep { kappa, .. } => kappa,
            DensityRelaxation::TimeConstant { tau_s, .. } => (-dt_s / tau_s).exp(),
        }
    }

    /// The density relaxation keeps each particle's volume (its mass follows the density).
    pub fn relaxation_keeps_volume(&self) -> bool {
        match self.density_relaxation {
            DensityRelaxation::Off => false,
            DensityRelaxation::PerStep { keep_volume, .. }
            | DensityRelaxation::TimeConstant { keep_volume, .. } => keep_volume,
        }
    }

    /// The density relaxation targets the local mean (not ρ_ref).
    pub fn relaxation_is_local(&self) -> bool {
        match self.density_relaxation {
            DensityRelaxation::Off => false,
            DensityRelaxation::PerStep { local, .. }
            | DensityRelaxation::TimeConstant { local, .. } => local,
        }
    }

    /// κ at `x_m`: with the ramp, 1 − (1 − κ) ((x_b1 − x)/L_buf)².
    pub fn kappa_at(&self, kappa: f64, x_m: f64) -> f64 {
        if self.density_ramp {
            1.0 - (1.0 - kappa) * self.ramp(x_m)
        } else {
            kappa
        }
    }

    /// Factor on the axial shift of an outflow particle at `x_m` (eq. 4).
    pub fn outflow_shift_factor(&self, x_m: f64) -> f64 {
        let l = &self.layout;
        let chi = match self.shifting_damping {
            ShiftingDamping::Off => return 1.0,
            ShiftingDamping::Paper => l.outflow_length_m() / l.fluid_length_m(),
            ShiftingDamping::Continuous => 1.0,
        };
        let s = ((l.x_max_m - x_m) / l.outflow_length_m()).clamp(0.0, 1.0);
        chi * s * s
    }
}

/// What crossed the boundaries so far (cumulative, per phase where it matters).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoundaryTotals {
    /// Mass that entered the buffer from the inflow zone, per phase [kg].
    pub mass_in_kg: Vec<f64>,
    /// Mass that crossed the buffer threshold into the fluid region, per phase [kg].
    pub mass_into_fluid_kg: Vec<f64>,
    /// Mass that crossed the outflow threshold (net of re-entries), per phase [kg].
    pub mass_out_kg: Vec<f64>,
    /// Mass deleted at the outlet, per phase [kg].
    pub mass_outlet_kg: Vec<f64>,
    /// Buffer particles spawned.
    pub spawned: u64,
    /// Outflow particles deleted at the outlet.
    pub deleted_outlet: u64,
    /// Fluid or buffer particles deleted upstream of the inflow threshold.
    pub deleted_backflow: u64,
    /// Buffer particles that became fluid.
    pub buffer_to_fluid: u64,
    /// Fluid particles that became outflow.
    pub fluid_to_outflow: u64,
    /// New outflow particles whose frozen transverse velocity was dropped because it would
    /// have carried them into a wall before the outlet.
    pub outflow_wall_stops: u64,
    /// Outflow particles carried back upstream of x_o0 (fluid again).
    pub outflow_to_fluid: u64,
    /// Inflow particles whose pressure came from the first-order extrapolation (per step).
    pub extrapolated_first_order: u64,
    /// ... from the zeroth-order (Shepard) fallback.
    pub extrapolated_zeroth_order: u64,
    /// ... without any fluid support (pressure kept).
    pub extrapolated_unsupported: u64,
}

/// The outflow state: profiles over y at the outflow threshold (particles within Δx of
/// x_o0), averaged per lattice row. Computed every step; the coupling publishes it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OutflowProfile {
    /// Bin centres [m].
    pub y_m: Vec<f64>,
    /// Bin centres' z [m] of cells across a pipe's section (empty for rows and rings).
    pub z_m: Vec<f64>,
    /// Mean height of the particles sampled per bin [m] (NaN for an empty bin): where the
    /// bin's means are located when the particles do not sit on the lattice rows.
    pub y_mean_m: Vec<f64>,
    /// Mean axial velocity per bin [m/s] (NaN for an empty bin).
    pub u_m_s: Vec<f64>,
    /// Mean pressure per bin [Pa].
    pub p_pa: Vec<f64>,
    /// Mean density per bin [kg/m³].
    pub rho_kg_m3: Vec<f64>,
    /// Volume fraction of each phase per bin (`alpha[bin][phase]`).
    pub alpha: Vec<Vec<f64>>,
    /// Particles sampled per bin.
    pub samples: Vec<u32>,
}

/// Sums over particles of one bin.
#[derive(Clone, Debug, Default)]
struct BinSums {
    y: f64,
    u: f64,
    p: f64,
    rho: f64,
    count: u32,
    phase_count: [u32; crate::physics::MAX_PHASES],
}

/// Open-boundary state owned by the solver.
#[derive(Clone, Debug)]
pub struct OpenState<const D: usize> {
    /// The model.
    pub boundary: OpenBoundary,
    /// Next free particle id.
    pub next_id: i64,
    /// Cumulative crossings.
    pub totals: BoundaryTotals,
    /// Outflow state of the last step, over lattice rows across y.
    pub outflow: OutflowProfile,
    /// The same over rings of Δx about a pipe's axis (`y_m` the rings' mid radii, `y_mean_m`
    /// the particles' mean radius; empty in a channel): a coupled partner's axisymmetric
    /// outflow.
    pub outflow_radial: OutflowProfile,
    /// The same over square cells of Δx across a pipe's section, row by row (y, then z),
    /// when [`Self::outflow_cells_wanted`] (empty otherwise): a coupled partner's outflow over
    /// (y, z).
    pub outflow_cells: OutflowProfile,
    /// Whether [`Self::update_outflow_profile`] bins the cells too (a pipe's coupled outflow
    /// over (y, z)).
    pub outflow_cells_wanted: bool,
    mirror: MirrorSearch<D>,
    inflow: Vec<u32>,
    pressures: Vec<f64>,
    /// Outflow particles (extrapolated outlet only).
    outflow_ids: Vec<u32>,
    /// Pressure extrapolated to the inflow plane x_in1, per lattice row (y0 + (k + ½)Δx),
    /// averaged over the row's ghosts [Pa]: the buffer's density relaxation target when the
    /// inflow pressure is extrapolated. (The particles' own values, continued up to N_in Δx
    /// upstream, would feed the buffer's gradient back into itself and run away.)
    row_pressure_pa: Vec<f64>,
    /// Local mean pressure of each particle (buffer particles only) [Pa].
    local_p: Vec<f64>,
    /// The absorbing inlet's running mean p̄ of the plane pressure and the time it was last
    /// updated (NaN before the first step) [Pa, s].
    inlet_mean: InletMean,
}

/// The running mean p̄ of the inflow plane's pressure (absorbing inlet).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InletMean {
    /// p̄ [Pa] (NaN before the first update).
    pub pressure_pa: f64,
    /// Time of the last update [s] (NaN before the first).
    pub time_s: f64,
}

impl Default for InletMean {
    fn default() -> Self {
        Self {
            pressure_pa: f64::NAN,
            time_s: f64::NAN,
        }
    }
}

impl InletMean {
    /// Takes in the plane pressure `p_pa` at `t_s` with time constant `mean_time_s`; the
    /// first value starts the mean. A repeated time (a restart's first step) changes nothing.
    pub fn update(&mut self, p_pa: f64, t_s: f64, mean_time_s: f64) {
        if !p_pa.is_finite() {
            return;
        }
        if !self.pressure_pa.is_finite() {
            self.pressure_pa = p_pa;
        } else {
            let weight = 1.0 - (-(t_s - self.time_s).max(0.0) / mean_time_s).exp();
            self.pressure_pa += weight * (p_pa - self.pressure_pa);
        }
        self.time_s = t_s;
    }
}

/// Extrapolated value at a ghost point, by the order used.
enum Extrapolated<const D: usize> {
    FirstOrder { value: f64, gradient: [f64; D] },
    ZerothOrder(f64),
    Unsupported,
}

impl<const D: usize> OpenState<D> {
    /// The inflow plane's row pressures of the last step [Pa] (checkpoints).
    pub fn row_pressures_pa(&self) -> &[f64] {
        &self.row_pressure_pa
    }

    /// Restores the row pressures from a checkpoint.
    pub fn set_row_pressures_pa(&mut self, rows: Vec<f64>) {
        self.row_pressure_pa = rows;
    }

    /// The plane pressure of the lattice row at height `y_m` [Pa], if that row had ghosts.
    fn row_pressure_at(&self, y_m: f64) -> Option<f64> {
        let rows = &self.row_pressure_pa;
        rows.get(self.boundary.row_of(y_m, rows.len().max(1)))
            .copied()
            .filter(|p| p.is_finite())
    }

    /// The absorbing inlet's running mean (checkpoints).
    pub fn inlet_mean(&self) -> InletMean {
        self.inlet_mean
    }

    /// Restores the absorbing inlet's running mean from a checkpoint.
    pub fn set_inlet_mean(&mut self, mean: InletMean) {
        self.inlet_mean = mean;
    }

    /// The absorbing inlet's velocity correction −(p − p̄)/Z at pressure `p_pa` [m/s]; zero
    /// for a reflecting inlet or before p̄ exists.
    fn inlet_correction_m_s(&self, p_pa: f64, impedance_kg_m2_s: f64) -> f64 {
        match self.boundary.acoustics {
            InflowAcoustics::Reflecting => 0.0,
            InflowAcoustics::Absorbing { .. } => {
                let c = -(p_pa - self.inlet_mean.pressure_pa) / impedance_kg_m2_s;
                if c.is_finite() {
                    c
                } else {
                    0.0
                }
            }
        }
    }

    /// State for `boundary`, ids continuing after `next_id`.
    pub fn new(boundary: OpenBoundary, next_id: i64, support_m: f64, phases: usize) -> Self {
        Self {
            boundary,
            next_id,
            totals: BoundaryTotals {
                mass_in_kg: vec![0.0; phases],
                mass_into_fluid_kg: vec![0.0; phases],
                mass_out_kg: vec![0.0; phases],
                mass_outlet_kg: vec![0.0; phases],
                ..BoundaryTotals::default()
            },
            outflow: OutflowProfile::default(),
            outflow_radial: OutflowProfile::default(),
            outflow_cells: OutflowProfile::default(),
            outflow_cells_wanted: false,
            mirror: MirrorSearch {
                search: NeighbourSearch::new(support_m, Periodicity::none()),
                rows: NeighbourList::default(),
                query_pos: std::array::from_fn(|_| Vec::new()),
                candidates: Vec::new(),
                ghosts: 0,
            },
            inflow: Vec::new(),
            pressures: Vec::new(),
            outflow_ids: Vec::new(),
            row_pressure_pa: Vec::new(),
            local_p: Vec::new(),
            inlet_mean: InletMean::default(),
        }
    }

    /// Sets every inflow particle to the prescribed state at `t_s`: velocity from the profile,
    /// pressure prescribed or extrapolated from the fluid, density from the phase's EoS.
    pub fn prescribe_inflow(&mut self, particles: &mut Particles<D>, model: &Model<D>, t_s: f64) {
        self.inflow.clear();
        self.inflow.extend(
            (0..particles.len() as u32)
                .filter(|&i| particles.kind[i as usize] == Kind::Inflow as u8),
        );
        match self.boundary.pressure {
            InflowPressure::Uniform { gauge_pa } => {
                self.pressures.clear();
                self.pressures.extend(self.inflow.iter().map(|&i| {
                    model
                        .eos(particles.phase[i as usize])
                        .background_pressure_pa as f64
                        + gauge_pa
                }));
            }
            InflowPressure::Extrapolated => self.extrapolate_pressure(particles, model),
        }
        if let InflowAcoustics::Absorbing { mean_time_s } = self.boundary.acoustics {
            let (sum, n) = self
                .row_pressure_pa
                .iter()
                .filter(|p| p.is_finite())
                .fold((0.0, 0usize), |(s, n), p| (s + p, n + 1));
            let plane = if n > 0 { sum / n as f64 } else { f64::NAN };
            self.inlet_mean.update(plane, t_s, mean_time_s);
        }
        let impedance = model.max_impedance_kg_m2_s();
        let b = &self.boundary;
        for (k, &i) in self.inflow.iter().enumerate() {
            let i = i as usize;
            let point = section_point(&particles.pos_m, i);
            let p_row = self.row_pressure_at(point[0]).unwrap_or(self.pressures[k]);
            let u = b.inflow_velocity(point, t_s) + self.inlet_correction_m_s(p_row, impedance);
            particles.vel_m_s[0][i] = u;
            for a in 1..D {
                particles.vel_m_s[a][i] = 0.0;
            }
            let eos = model.eos(particles.phase[i]);
            let rho = eos.density(self.pressures[k]);
            particles.rho_kg_m3[i] = rho;
            particles.p_pa[i] = eos.pressure(rho) as f32;
        }
    }

    /// Sets every outflow particle's density (extrapolated outlet) and velocity (extrapolated
    /// velocity) from the fluid's at the outflow threshold; with the paper's outlet both stay
    /// frozen and this does nothing.
    pub fn prescribe_outflow(&mut self, particles: &mut Particles<D>, model: &Model<D>) {
        let outlet = self.boundary.outflow_pressure;
        let pressure = matches!(outlet, OutflowPressure::Extrapolated { .. });
        let velocity = self.boundary.outflow_velocity == OutflowVelocity::Extrapolated;
        if !pressure && !velocity {
            return;
        }
        let l = self.boundary.layout;
        self.outflow_ids.clear();
        self.outflow_ids.extend(
            (0..particles.len() as u32)
                .filter(|&i| particles.kind[i as usize] == Kind::Outflow as u8),
        );
        // The ghosts lie within L_out upstream of x_o0; their neighbours one support further.
        let reach = l.x_o0_m - l.outflow_length_m() - model.kernel.support_m();
        self.mirror
            .build(particles, &self.outflow_ids, l.x_o0_m, (reach, l.x_o0_m));
        // The extrapolated value continued from the ghost to the threshold (halfway between
        // it and the particle: r_i − r_g = (2 (x_i − x_o0), 0, ..)), None without support.
        let at_threshold = |r: Extrapolated<D>, x_m: f64| match r {
            Extrapolated::FirstOrder { value, gradient } => {
                Some(value + (x_m - l.x_o0_m) * gradient[0])
            }
            Extrapolated::ZerothOrder(v) => Some(v),
            Extrapolated::Unsupported => None,
        };
        if pressure {
            let results = self
                .mirror
                .extrapolate(particles, model, |j| particles.p_pa[j] as f64);
            let heaviest = model.heaviest_rest_density();
            for (k, r) in results.into_iter().enumerate() {
                let i = self.outflow_ids[k] as usize;
                let Some(p_fluid) = at_threshold(r, particles.pos_m[0][i]) else {
                    continue;
                };
                let eos = model.eos(particles.phase[i]);
                let rho = eos.density(outlet.pulled_to_outlet(p_fluid, eos, heaviest));
                particles.rho_kg_m3[i] = rho;
                particles.p_pa[i] = eos.pressure(rho) as f32;
            }
        }
        if velocity {
            for a in 0..D {
                let results = self
                    .mirror
                    .extrapolate(particles, model, |j| particles.vel_m_s[a][j]);
                for (k, r) in results.into_iter().enumerate() {
                    let i = self.outflow_ids[k] as usize;
                    if let Some(u) = at_threshold(r, particles.pos_m[0][i]) {
                        particles.vel_m_s[a][i] = u;
                    }
                }
            }
            // As at the threshold: no transverse velocity that would carry a particle, which
            // feels no wall, to within Δx/2 of one before the outlet.
            let b = &self.boundary;
            for &i in &self.outflow_ids {
                let i = i as usize;
                let v = &particles.vel_m_s;
                let drifts = b.drifts_into_a_wall(
                    particles.pos_m[0][i],
                    section_point(&particles.pos_m, i),
                    v[0][i],
                    section_point(v, i),
                );
                if drifts {
                    for a in b.walled_axes() {
                        particles.vel_m_s[a][i] = 0.0;
                    }
                }
            }
        }
    }

    /// Pressure of every inflow particle in `self.inflow` into `self.pressures`: mirrored
    /// first-order interpolation over the fluid and buffer particles near the ghost points.
    fn extrapolate_pressure(&mut self, particles: &Particles<D>, model: &Model<D>) {
        let l = self.boundary.layout;
        let reach = l.x_in1_m + l.inflow_length_m() + model.kernel.support_m();
        self.mirror.build(
            particles,
            &self.inflow,
            l.x_in1_m,
            (f64::NEG_INFINITY, reach),
        );
        let results = self
            .mirror
            .extrapolate(particles, model, |j| particles.p_pa[j] as f64);
        self.pressures.clear();
        let b = &self.boundary;
        let rows = b.rows();
        let mut plane = vec![(0.0f64, 0usize); rows];
        for (k, r) in results.into_iter().enumerate() {
            let i = self.inflow[k] as usize;
            let x_i = particles.pos_m[0][i];
            let (p, at_plane) = match r {
                Extrapolated::FirstOrder { value, gradient } => {
                    // r_i − r_g = (2 (x_i − x_in1), 0, ..): the mirror moves x only; the
                    // plane x_in1 lies halfway.
                    self.totals.extrapolated_first_order += 1;
                    let offset = x_i - l.x_in1_m;
                    (
                        value + 2.0 * offset * gradient[0],
                        value + offset * gradient[0],
                    )
                }
                Extrapolated::ZerothOrder(p) => {
                    self.totals.extrapolated_zeroth_order += 1;
                    (p, p)
                }
                Extrapolated::Unsupported => {
                    self.totals.extrapolated_unsupported += 1;
                    (particles.p_pa[i] as f64, f64::NAN)
                }
            };
            self.pressures.push(p);
            if at_plane.is_finite() {
                let r = &mut plane[b.row_of(particles.pos_m[1][i], rows)];
                r.0 += at_plane;
                r.1 += 1;
            }
        }
        self.row_pressure_pa.clear();
        self.row_pressure_pa.extend(
            plane
                .iter()
                .map(|&(s, n)| if n > 0 { s / n as f64 } else { f64::NAN }),
        );
    }

    /// Relaxes every buffer particle's velocity towards the target and its density towards
    /// the reference (method.md F.3), then p = EoS(ρ).
    pub fn relax_buffer(
        &mut self,
        particles: &mut Particles<D>,
        model: &Model<D>,
        neighbours: &NeighbourList,
        periodicity: &Periodicity<D>,
        t_s: f64,
        dt_s: f64,
    ) {
        let absorbing = matches!(self.boundary.acoustics, InflowAcoustics::Absorbing { .. });
        if absorbing || (self.boundary.relaxation_is_local() && self.boundary.kappa(dt_s) < 1.0) {
            local_mean_pressure(particles, model, neighbours, periodicity, &mut self.local_p);
        }
        let impedance = model.max_impedance_kg_m2_s();
        let this = &*self;
        let b = &self.boundary;
        let local_p = &self.local_p;
        let kappa = b.kappa(dt_s);
        let keep_volume = b.relaxation_keeps_volume();
        let Particles {
            pos_m,
            vel_m_s,
            rho_kg_m3,
            p_pa,
            mass_kg,
            phase,
            kind,
            ..
        } = particles;
        let buffer = Kind::Buffer as u8;
        let axes = if b.relax_transverse { D } else { 1 };
        for a in 0..axes {
            vel_m_s[a].par_iter_mut().enumerate().for_each(|(i, v)| {
                if kind[i] != buffer {
                    return;
                }
                let alpha = b.buffer_alpha(pos_m[0][i]);
                let target = if a == 0 {
                    let correction = if absorbing {
                        let p = local_p
                            .get(i)
                            .copied()
                            .filter(|p| p.is_finite())
                            .unwrap_or(p_pa[i] as f64);
                        this.inlet_correction_m_s(p, impedance)
                    } else {
                        0.0
                    };
                    b.inflow_velocity(section_point(pos_m, i), t_s) + correction
                } else {
                    0.0
                };
                *v += alpha * (target - *v);
            });
        }
        if kappa < 1.0 {
            rho_kg_m3
                .par_iter_mut()
                .zip(p_pa.par_iter_mut())
                .zip(mass_kg.par_iter_mut())
                .enumerate()
                .for_each(|(i, ((rho, p), m))| {
                    if kind[i] != buffer {
                        return;
                    }
                    let eos = model.eos(phase[i]);
                    let p_ref = match b.pressure {
                        InflowPressure::Uniform { gauge_pa } => {
                            eos.background_pressure_pa as f64 + gauge_pa
                        }
                        InflowPressure::Extrapolated => this
                            .row_pressure_at(pos_m[1][i])
                            .unwrap_or(eos.background_pressure_pa as f64),
                    };
                    let local = local_p.get(i).copied().filter(|p| p.is_finite());
                    let p_ref = match local {
                        Some(p) if b.relaxation_is_local() => p,
                        _ => p_ref,
                    };
                    let rho_ref = eos.density(p_ref);
                    let kappa = b.kappa_at(kappa, pos_m[0][i]);
                    let relaxed = kappa * *rho + (1.0 - kappa) * rho_ref;
                    if keep_volume {
                        *m = (*m as f64 * relaxed / *rho) as f32;
                    }
                    *rho = relaxed;
                    *p = eos.pressure(*rho) as f32;
                });
        }
    }

    /// Damps the axial shift of outflow particles (eq. 4); their frozen velocity and density
    /// take no Taylor correction. Returns the largest shift left, over all particles [m].
    pub fn damp_outflow_shifts(&self, particles: &Particles<D>, shifts: &mut [Shift<D>]) -> f64 {
        let outflow = Kind::Outflow as u8;
        shifts
            .par_iter_mut()
            .enumerate()
            .map(|(i, s)| {
                if particles.kind[i] == outflow {
                    s.dr[0] *= self.boundary.outflow_shift_factor(particles.pos_m[0][i]) as f32;
                    if D > 1 {
                        let v = &particles.vel_m_s;
                        let shift = [s.dr[1] as f64, if D > 2 { s.dr[2] as f64 } else { 0.0 }];
                        let cut = self.boundary.transverse_shift_clear_of_walls(
                            particles.pos_m[0][i] + s.dr[0] as f64,
                            section_point(&particles.pos_m, i),
                            v[0][i],
                            section_point(v, i),
                            shift,
                        );
                        s.dr[1] = cut[0] as f32;
                        if D > 2 {
                            s.dr[2] = cut[1] as f32;
                        }
                    }
                    s.du = [0.0; D];
                    s.dp = 0.0;
                }
                s.dr.iter().map(|d| d * d).sum::<f32>().sqrt() as f64
            })
            .reduce(|| 0.0, f64::max)
    }

    /// The kind transitions of method.md F.7 and the pool bookkeeping. Kind changes in place
    /// (buffer → fluid, fluid ⇄ outflow) happen at every call; the exchanges that change the
    /// store (inflow → spawn + recycle, deletion at the outlet and of backflow) only with
    /// `exchange`, which the solver passes when it rebuilds the neighbour rows anyway, so
    /// the open boundaries add no rebuild of their own. Until then a crossing inflow particle
    /// stays a prescribed inflow particle and a finished outflow particle keeps drifting
    /// (both already in every row that needs them). Returns how far the farthest pending
    /// exchange has overshot its threshold [m] (0 after an exchange).
    pub fn transitions(
        &mut self,
        particles: &mut Particles<D>,
        model: &Model<D>,
        t_s: f64,
        exchange: bool,
    ) -> f64 {
        let l = self.boundary.layout;
        let events: Vec<u32> = (0..particles.len() as u32)
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&i| {
                let i = i as usize;
                let x = particles.pos_m[0][i];
                match Kind::from_code(particles.kind[i]) {
                    Some(Kind::Inflow) => x >= l.x_in1_m,
                    Some(Kind::Buffer) => x >= l.x_b1_m || x < l.x_in1_m,
                    Some(Kind::Fluid) => x >= l.x_o0_m || x < l.x_in1_m,
                    Some(Kind::Outflow) => x > l.x_max_m || x < l.x_o0_m,
                    _ => false,
                }
            })
            .collect();
        if !exchange {
            let mut overshoot = 0.0f64;
            for &i in &events {
                let i = i as usize;
                let x = particles.pos_m[0][i];
                let pending = match Kind::from_code(particles.kind[i]) {
                    Some(Kind::Inflow) => x - l.x_in1_m,
                    Some(Kind::Buffer | Kind::Fluid) if x < l.x_in1_m => l.x_in1_m - x,
                    Some(Kind::Outflow) if x > l.x_max_m => x - l.x_max_m,
                    _ => -1.0,
                };
                if pending >= 0.0 {
                    overshoot = overshoot.max(pending);
                } else {
                    self.flip_kind(particles, model, i);
                }
            }
            return overshoot;
        }
        let volume = model.dx_m.powi(D as i32);
        let mut spawns: Vec<ParticleRecord<D>> = Vec::new();
        let mut deletions: Vec<usize> = Vec::new();
        for &i in &events {
            let i = i as usize;
            let x = particles.pos_m[0][i];
            let phase = particles.phase[i] as usize;
            let mass = particles.mass_kg[i] as f64;
            let totals = &mut self.totals;
            match Kind::from_code(particles.kind[i]) {
                Some(Kind::Inflow) => {
                    let mut copy = particles.record(i);
                    copy.kind = Kind::Buffer as u8;
                    copy.id = self.next_id;
                    self.next_id += 1;
                    totals.mass_in_kg[phase] += mass;
                    totals.spawned += 1;
                    spawns.push(copy);
                    // Recycle: back by one zone length, phase from the map, prescribed state.
                    particles.pos_m[0][i] = x - l.inflow_length_m();
                    let point = section_point(&particles.pos_m, i);
                    let new_phase = self.boundary.phase_at(point, t_s, model.phases.len());
                    let eos = model.eos(new_phase);
                    let rho = eos.density(particles.p_pa[i] as f64);
                    particles.phase[i] = new_phase;
                    particles.rho_kg_m3[i] = rho;
                    particles.p_pa[i] = eos.pressure(rho) as f32;
                    // Mass ρ Δx^D: the particle's volume matches the lattice spacing. (The
                    // reference mass ρ_ref Δx^D was tried: it did not stop the pressure level's
                    // drift, +0.06 Pa/s against +0.07, and gave volumes 5 % off the spacing
                    // once the level had drifted.)
                    particles.mass_kg[i] = (rho * volume) as f32;
                    let point = section_point(&particles.pos_m, i);
                    particles.vel_m_s[0][i] = self.boundary.inflow_velocity(point, t_s);
                }
                Some(Kind::Buffer | Kind::Fluid) if x < l.x_in1_m => {
                    totals.deleted_backflow += 1;
                    deletions.push(i);
                }
                Some(Kind::Outflow) if x > l.x_max_m => {
                    totals.mass_outlet_kg[phase] += mass;
                    totals.deleted_outlet += 1;
                    deletions.push(i);
                }
                _ => self.flip_kind(particles, model, i),
            }
        }
        // Pool: spawned particles take deleted slots first, then the end of the store; the
        // remaining holes are closed from the end (largest index first, so a moved particle
        // is never one still to be deleted).
        let reused = spawns.len().min(deletions.len());
        for (slot, record) in deletions.drain(..reused).zip(spawns.drain(..reused)) {
            particles.set(slot, record);
        }
        for record in spawns {
            particles.push(record);
        }
        for &slot in deletions.iter().rev() {
            particles.swap_remove(slot);
        }
        0.0
    }

    /// The in-place kind changes of particle `i` (buffer → fluid, fluid ⇄ outflow), with
    /// the mass crossing the buffer and outflow thresholds. A pressure outlet gives a new
    /// outflow particle the outlet's density (its mass kept).
    fn flip_kind(&mut self, particles: &mut Particles<D>, model: &Model<D>, i: usize) {
        let l = self.boundary.layout;
        let x = particles.pos_m[0][i];
        let phase = particles.phase[i] as usize;
        let mass = particles.mass_kg[i] as f64;
        let totals = &mut self.totals;
        match Kind::from_code(particles.kind[i]) {
            Some(Kind::Buffer) if x >= l.x_b1_m => {
                particles.kind[i] = Kind::Fluid as u8;
                totals.mass_into_fluid_kg[phase] += mass;
                totals.buffer_to_fluid += 1;
            }
            Some(Kind::Fluid) if x >= l.x_o0_m => {
                particles.kind[i] = Kind::Outflow as u8;
                totals.mass_out_kg[phase] += mass;
                totals.fluid_to_outflow += 1;
                let outlet = self.boundary.outflow_pressure;
                if let OutflowPressure::Uniform { .. } = outlet {
                    let eos = model.eos(particles.phase[i]);
                    let p_own = eos.pressure(particles.rho_kg_m3[i]);
                    let p = outlet.pulled_to_outlet(p_own, eos, model.heaviest_rest_density());
                    particles.rho_kg_m3[i] = eos.density(p);
                    particles.p_pa[i] = eos.pressure(particles.rho_kg_m3[i]) as f32;
                }
                let b = &self.boundary;
                let v = &particles.vel_m_s;
                if b.drifts_into_a_wall(
                    x,
                    section_point(&particles.pos_m, i),
                    v[0][i],
                    section_point(v, i),
                ) {
                    totals.outflow_wall_stops += 1;
                    for a in b.walled_axes() {
                        particles.vel_m_s[a][i] = 0.0;
                    }
                }
            }
            Some(Kind::Outflow) if x < l.x_o0_m => {
                particles.kind[i] = Kind::Fluid as u8;
                totals.mass_out_kg[phase] -= mass;
                totals.outflow_to_fluid += 1;
            }
            _ => {}
        }
    }

    /// Recomputes the outflow state (profiles over y at the outflow threshold, and in a pipe
    /// over rings about its axis and, when wanted, over cells across its section), in one
    /// pass over the particles.
    pub fn update_outflow_profile(&mut self, particles: &Particles<D>, phases: usize) {
        let b = &self.boundary;
        let bins = b.rows();
        let (y0, height) = b.section.y_extent_m();
        let dy = height / bins as f64;
        let x0 = b.layout.x_o0_m;
        let dx = b.dx_m;
        // Rings of Δx out to R (none in a channel).
        let (centre, rings) = match b.section {
            CrossSection::Circle { centre_m, radius_m } => {
                (centre_m, ((radius_m / dx).round() as usize).max(1))
            }
            CrossSection::Channel { .. } => ([0.0; 2], 0),
        };
        let cells = self.outflow_cells_wanted && rings > 0;
        let empty = || {
            (
                vec![BinSums::default(); bins],
                vec![BinSums::default(); rings],
                Vec::new(),
            )
        };
        let (rows, radial, mut threshold) = (0..particles.len())
            .into_par_iter()
            .with_min_len(4096)
            .fold(empty, |mut acc, i| {
                let k = Kind::from_code(particles.kind[i]);
                let x = particles.pos_m[0][i];
                if matches!(k, Some(Kind::Fluid | Kind::Outflow)) && (x - x0).abs() < dx {
                    let [y, z] = section_point(&particles.pos_m, i);
                    acc.0[b.profile_row(y)].add(particles, i, y);
                    if rings > 0 {
                        let r = (y - centre[0]).hypot(z - centre[1]);
                        let ring = ((r / dx).floor() as usize).min(rings - 1);
                        acc.1[ring].add(particles, i, r);
                    }
                    if cells {
                        acc.2.push(i as u32);
                    }
                }
                acc
            })
            .reduce(empty, |mut a, b| {
                for (x, y) in a.0.iter_mut().zip(&b.0).chain(a.1.iter_mut().zip(&b.1)) {
                    x.merge(y);
                }
                a.2.extend(b.2);
                a
            });
        self.outflow = BinSums::profile(&rows, |k| y0 + (k as f64 + 0.5) * dy, phases);
        self.outflow_radial = BinSums::profile(&radial, |k| (k as f64 + 0.5) * dx, phases);
        self.outflow_cells = OutflowProfile::default();
        if cells {
            // Columns across z as the rows across y (the section's square about the axis),
            // summed in index order whatever the threads.
            let z0 = centre[1] - 0.5 * height;
            let col = |z: f64| (((z - z0) / dy).floor().max(0.0) as usize).min(bins - 1);
            threshold.sort_unstable();
            let mut sums = vec![BinSums::default(); bins * bins];
            for &i in &threshold {
                let [y, z] = section_point(&particles.pos_m, i as usize);
                sums[b.profile_row(y) * bins + col(z)].add(particles, i as usize, y);
            }
            let mut p = BinSums::profile(&sums, |k| y0 + ((k / bins) as f64 + 0.5) * dy, phases);
            p.z_m = (0..sums.len())
                .map(|k| z0 + ((k % bins) as f64 + 0.5) * dy)
                .collect();
            self.outflow_cells = p;
        }
    }
}

impl BinSums {
    /// Adds particle `i` at the bin coordinate `coord_m`.
    fn add<const D: usize>(&mut self, particles: &Particles<D>, i: usize, coord_m: f64) {
        self.y += coord_m;
        self.u += particles.vel_m_s[0][i];
        self.p += particles.p_pa[i] as f64;
        self.rho += particles.rho_kg_m3[i];
        self.count += 1;
        self.phase_count[particles.phase[i] as usize] += 1;
    }

    fn merge(&mut self, other: &Self) {
        self.y += other.y;
        self.u += other.u;
        self.p += other.p;
        self.rho += other.rho;
        self.count += other.count;
        for k in 0..self.phase_count.len() {
            self.phase_count[k] += other.phase_count[k];
        }
    }

    /// The profile of `sums`, bin k centred at `centre(k)`.
    fn profile(sums: &[Self], centre: impl Fn(usize) -> f64, phases: usize) -> OutflowProfile {
        let mean = |s: f64, n: u32| if n > 0 { s / n as f64 } else { f64::NAN };
        OutflowProfile {
            y_m: (0..sums.len()).map(centre).collect(),
            z_m: Vec::new(),
            y_mean_m: sums.iter().map(|s| mean(s.y, s.count)).collect(),
            u_m_s: sums.iter().map(|s| mean(s.u, s.count)).collect(),
            p_pa: sums.iter().map(|s| mean(s.p, s.count)).collect(),
            rho_kg_m3: sums.iter().map(|s| mean(s.rho, s.count)).collect(),
            alpha: sums
                .iter()
                .map(|s| {
                    (0..phases)
                        .map(|k| mean(s.phase_count[k] as f64, s.count))
                        .collect()
                })
                .collect(),
            samples: sums.iter().map(|s| s.count).collect(),
        }
    }
}

/// The neighbour search of the mirrored extrapolations (inflow and extrapolated outlet): ghost
/// points and the fluid and buffer particles around them.
#[derive(Clone, Debug)]
struct MirrorSearch<const D: usize> {
    search: NeighbourSearch<D>,
    rows: NeighbourList,
    query_pos: [Vec<f64>; D],
    candidates: Vec<u32>,
    /// Ghost rows of the last build (the first rows of `query_pos`).
    ghosts: usize,
}

impl<const D: usize> MirrorSearch<D> {
    /// Finds, for each of `targets` (the ghost rows), the integrated (fluid and buffer)
    /// particles with `x_range.0 <= x < x_range.1` around its ghost point, its position
    /// mirrored in the plane x = `plane_x_m`.
    fn build(
        &mut self,
        particles: &Particles<D>,
        targets: &[u32],
        plane_x_m: f64,
        x_range: (f64, f64),
    ) {
        self.candidates.clear();
        self.candidates
            .extend((0..particles.len() as u32).filter(|&i| {
                let i = i as usize;
                let x = particles.pos_m[0][i];
                Kind::from_code(particles.kind[i]).is_some_and(Kind::is_integrated)
                    && x >= x_range.0
                    && x < x_range.1
            }));
        let n_ghost = targets.len();
        self.ghosts = n_ghost;
        for a in 0..D {
            let q = &mut self.query_pos[a];
            q.clear();
            q.extend(targets.iter().map(|&i| {
                let x = particles.pos_m[a][i as usize];
                if a == 0 {
                    2.0 * plane_x_m - x
                } else {
                    x
                }
            }));
            q.extend(
                self.candidates
                    .iter()
                    .map(|&j| particles.pos_m[a][j as usize]),
            );
        }
        self.search.build(
            &self.query_pos,
            |i, j| i < n_ghost && j >= n_ghost,
            &mut self.rows,
        );
    }

    /// `field(j)` of the particles extrapolated at each ghost point of the last
    /// [`build`](Self::build).
    fn extrapolate(
        &self,
        particles: &Particles<D>,
        model: &Model<D>,
        field: impl Fn(usize) -> f64 + Sync,
    ) -> Vec<Extrapolated<D>> {
        let kernel = &model.kernel;
        let n_ghost = self.ghosts;
        let (rows, pos, cand) = (&self.rows, &self.query_pos, &self.candidates);
        (0..n_ghost)
            .into_par_iter()
            .map(|g| {
                let nb = rows.row(g).iter().map(|&q| {
                    let j = cand[q as usize - n_ghost] as usize;
                    let r_jg: [f64; D] = std::array::from_fn(|a| pos[a][q as usize] - pos[a][g]);
                    (j, r_jg)
                });
                extrapolate_at::<D>(nb, kernel, |j| {
                    let vol = particles.mass_kg[j] as f64 / particles.rho_kg_m3[j];
                    (field(j), vol)
                })
            })
            .collect()
    }
}

/// Kernel-weighted (Shepard) mean pressure over each buffer particle and its fluid-like
/// neighbours, Σ p_j W_ij V_j / Σ W_ij V_j with the particle itself included (NaN for other
/// kinds, and before the first neighbour build).
fn local_mean_pressure<const D: usize>(
    particles: &Particles<D>,
    model: &Model<D>,
    neighbours: &NeighbourList,
    periodicity: &Periodicity<D>,
    out: &mut Vec<f64>,
) {
    let p = particles;
    let kernel = &model.kernel;
    let w0 = kernel.w(0.0f32) as f64;
    out.clear();
    out.par_extend((0..p.len()).into_par_iter().map(|i| {
        if p.kind[i] != Kind::Buffer as u8 || i >= neighbours.len() {
            return f64::NAN;
        }
        let vol_i = p.mass_kg[i] as f64 / p.rho_kg_m3[i];
        let (mut num, mut den) = (p.p_pa[i] as f64 * w0 * vol_i, w0 * vol_i);
        for &j in neighbours.row(i) {
            let j = j as usize;
            if p.kind[j] == Kind::Wall as u8 {
                continue;
            }
            let r2: f64 = (0..D)
                .map(|a| periodicity.delta(p.pos_m[a][i], p.pos_m[a][j], a).powi(2))
                .sum();
            let w = kernel.w(r2.sqrt() as f32) as f64 * p.mass_kg[j] as f64 / p.rho_kg_m3[j];
            num += p.p_pa[j] as f64 * w;
            den += w;
        }
        num / den
    }));
}

/// Mirrored extrapolation at a ghost point from its neighbours `(j, r_j − r_g)`; `field(j)`
/// gives (f_j, V_j). First order (the value at the ghost and its gradient) where the
/// corrected system is well conditioned, Shepard otherwise.
fn extrapolate_at<const D: usize>(
    neighbours: impl Iterator<Item = (usize, [f64; D])>,
    kernel: &crate::kernels::WendlandC2,
    field: impl Fn(usize) -> (f64, f64),
) -> Extrapolated<D> {
    // Unknowns [f_g, ∂_0 f, .., ∂_{D−1} f]; rows: W-weighted, then ∂_a W-weighted sums of
    // the Taylor expansion f_j = f_g + r_jg·∇f_g.
    let n = D + 1;
    let mut m = [[0.0f64; 4]; 4];
    let mut rhs = [0.0f64; 4];
    for (j, r_jg) in neighbours {
        let r = r_jg.iter().map(|x| x * x).sum::<f64>().sqrt();
        let w = kernel.w(r as f32) as f64;
        // ∇_g W(r_g − r_j) = F(r) (r_g − r_j) = −F(r) r_jg.
        let f_r = kernel.grad_factor(r as f32) as f64;
        let (f, vol) = field(j);
        let mut weights = [0.0f64; 4];
        weights[0] = w * vol;
        for a in 0..D {
            weights[1 + a] = -f_r * r_jg[a] * vol;
        }
        for row in 0..n {
            m[row][0] += weights[row];
            for b in 0..D {
                m[row][1 + b] += r_jg[b] * weights[row];
            }
            rhs[row] += f * weights[row];
        }
    }
    if m[0][0] <= 0.0 {
        return Extrapolated::Unsupported;
    }
    match solve(&m, &rhs, n) {
        Some((x, det)) if det.abs() >= FIRST_ORDER_DETERMINANT => Extrapolated::FirstOrder {
            value: x[0],
            gradient: std::array::from_fn(|a| x[1 + a]),
        },
        _ => Extrapolated::ZerothOrder(rhs[0] / m[0][0]),
    }
}

/// Gaussian elimination with partial pivoting on the leading `n × n` block; the solution
/// and the determinant, or None if singular.
fn solve(m: &[[f64; 4]; 4], rhs: &[f64; 4], n: usize) -> Option<([f64; 4], f64)> {
    let mut a = *m;
    let mut b = *rhs;
    let mut det = 1.0;
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c] == 0.0 {
            return None;
        }
        if p != c {
            a.swap(p, c);
            b.swap(p, c);
            det = -det;
        }
        det *= a[c][c];
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 4];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| a[c][k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c][c];
    }
    Some((x, det))
}
