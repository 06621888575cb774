//! Initial particles and model constants from a resolved case.
//!
//! Fluid particles sit at lattice cell centres `lower + (i + ½)Δx` inside the domain (the
//! first fill region containing a point decides its phase and velocity; without fills the
//! first phase fills the domain) and inside every wall surface. Face walls are the lattice
//! points of the domain box grown by each wall's layer count on its face that lie outside the
//! domain, so corners between two walled faces are filled; the wall surface is half a spacing
//! beyond the outermost fluid row. A pipe's wall is the lattice points within its layer count
//! of spacings beyond r = R, over the domain's x range: the section is staircased on the
//! Cartesian lattice, so the surface lies between the last fluid and the first wall particle
//! only on average (docs/method.md E.1).

use crate::boundaries::open::section_point;
use crate::case::schema::{
    DiffusionSpec, EosSpec, InitialPressure, InterfaceStateSpec, InterfaceViscositySpec,
    MomentumPressureSpec, PressureGradientSpec, ShiftingKindSpec, TurbulenceSpec, WallApproachSpec,
    WallFunctionSpec,
};
use crate::case::ResolvedCase;
use crate::geometry::{Surface, Wall};
use crate::kernels::WendlandC2;
use crate::neighbours::Periodicity;
use crate::particles::{Kind, ParticleRecord, Particles};
use crate::physics::body_force::BodyForce;
use crate::physics::eos::{Eos, EosKind};
use crate::physics::interface::InterfaceRiemann;
use crate::physics::pressure::PressureGradient;
use crate::physics::shifting::{Shifting, ShiftingKind};
use crate::physics::turbulence::Les;
use crate::physics::viscosity::InterfaceViscosity;
use crate::physics::wall_function::{Spalding, WallFunction, MIN_WALL_DISTANCE_OVER_DX};
use crate::physics::{DensityDiffusion, Model, Phase};

/// Everything a solver starts from.
#[derive(Clone, Debug)]
pub struct Setup<const D: usize> {
    /// Initial particles.
    pub particles: Particles<D>,
    /// Model constants.
    pub model: Model<D>,
    /// Periodic axes.
    pub periodicity: Periodicity<D>,
    /// Box that every particle must stay in: the domain grown by the wall layers [m].
    pub bounds_lower_m: [f64; D],
    /// Upper corner of that box [m].
    pub bounds_upper_m: [f64; D],
    /// Open boundaries, if any.
    pub open: Option<crate::boundaries::open::OpenBoundary>,
}

/// The model constants of a resolved case.
pub fn model<const D: usize>(case: &ResolvedCase) -> Model<D> {
    let pb = case.file.physics.background_pressure_pa as f32;
    let phases: Vec<Phase> = case
        .phases
        .iter()
        .map(|p| Phase {
            name: p.name.clone(),
            eos: Eos {
                kind: match p.eos {
                    EosSpec::Linear => EosKind::Linear,
                    EosSpec::Tait { gamma } => EosKind::Tait {
                        gamma: gamma as f32,
                    },
                },
                rest_density_kg_m3: p.rest_density_kg_m3 as f32,
                sound_speed_m_s: p.sound_speed_m_s as f32,
                background_pressure_pa: pb,
            },
            dynamic_viscosity_pa_s: p.dynamic_viscosity_pa_s as f32,
        })
        .collect();
    Model {
        kernel: WendlandC2::new(case.h_m, D),
        dx_m: case.dx_m,
        interface_riemann: match case.file.physics.interface_state {
            InterfaceStateSpec::Riemann if phases.len() > 1 => Some(InterfaceRiemann::new(&phases)),
            _ => None,
        },
        phases,
        body_force: BodyForce {
            per_phase_m_s2: case
                .phases
                .iter()
                .map(|p| std::array::from_fn(|a| p.body_acceleration_m_s2[a] as f32))
                .collect(),
        },
        density_diffusion: match case.file.physics.density_diffusion {
            DiffusionSpec::None => DensityDiffusion::None,
            DiffusionSpec::ZhengChen {
                delta,
                hydrostatic_correction,
            } => DensityDiffusion::ZhengChen {
                delta,
                hydrostatic_correction,
            },
            DiffusionSpec::MolteniColagrossi { delta } => {
                DensityDiffusion::MolteniColagrossi { delta }
            }
        },
        wall_volume: case.dx_m.powi(D as i32) as f32,
        pressure_gradient: match case.file.physics.pressure_gradient {
            PressureGradientSpec::Sum => PressureGradient::Sum,
            PressureGradientSpec::HuAdams => PressureGradient::HuAdams,
        },
        momentum_reference_pa: match case.file.physics.momentum_pressure {
            MomentumPressureSpec::Absolute => 0.0,
            MomentumPressureSpec::Gauge => case.file.physics.background_pressure_pa as f32,
        },
        tensile_instability_control: case.file.physics.tensile_instability_control,
        shifting: shifting(case),
        hydrostatic_interface: case.file.physics.hydrostatic_interface,
        interface_extrapolation: case.file.physics.interface_extrapolation,
        interface_viscosity: match case.file.physics.interface_viscosity {
            InterfaceViscositySpec::Harmonic => InterfaceViscosity::Harmonic,
            InterfaceViscositySpec::DistanceWeighted => InterfaceViscosity::DistanceWeighted,
        },
        turbulence: match case.file.physics.turbulence {
            TurbulenceSpec::None => None,
            TurbulenceSpec::DeltaLes {
                smagorinsky_constant,
                diffusivity_constant,
                filter_length_ratio,
            } => Some(Les {
                smagorinsky_constant,
                diffusivity_constant,
                filter_length_m: filter_length_ratio * case.h_m,
            }),
        },
        wall_function: wall_function(case),
        wall_approach: case.file.physics.wall_approach_pressure == WallApproachSpec::Riemann,
        walls: walls(case),
        gravity_m_s2: std::array::from_fn(|a| {
            case.file
                .physics
                .gravity_m_s2
                .as_ref()
                .and_then(|g| g.get(a))
                .copied()
                .unwrap_or(0.0) as f32
        }),
    }
}

/// The wall function of a resolved case.
fn wall_function<const D: usize>(case: &ResolvedCase) -> Option<WallFunction<D>> {
    let WallFunctionSpec::LogLaw {
        von_karman_constant,
        log_law_intercept,
    } = case.file.physics.wall_function
    else {
        return None;
    };
    Some(WallFunction {
        law: Spalding {
            von_karman_constant,
            log_law_intercept,
        },
        min_wall_distance_m: MIN_WALL_DISTANCE_OVER_DX * case.dx_m,
    })
}

/// The walls of a resolved case: the walled faces of the domain box (the wall surface is the
/// domain face), in `walls` order, then the pipe (its axis through the centre of the domain's
/// y–z section).
pub fn walls<const D: usize>(case: &ResolvedCase) -> Vec<Wall<D>> {
    let faces = case
        .file
        .walls
        .iter()
        .zip(&case.wall_layers)
        .map(|(w, &layers)| {
            let axis = w.face.axis();
            let v = w.velocity_m_s.clone().unwrap_or_default();
            Wall {
                surface: Surface::Plane {
                    axis,
                    inward_sign: if w.face.is_upper() { -1.0 } else { 1.0 },
                    plane_m: if w.face.is_upper() {
                        case.upper_m[axis]
                    } else {
                        case.lower_m[axis]
                    },
                },
                velocity_m_s: std::array::from_fn(|a| v.get(a).copied().unwrap_or(0.0)),
                name: w.face.name(),
                layers,
            }
        });
    let pipe = case.file.pipe.iter().map(|pipe| Wall {
        surface: Surface::Pipe {
            centre_m: case.pipe_axis_m(),
            radius_m: pipe.radius_m,
        },
        velocity_m_s: std::array::from_fn(|a| if a == 0 { pipe.axial_velocity_m_s } else { 0.0 }),
        name: "pipe",
        layers: pipe.layers.map_or(0, |l| l as usize),
    });
    faces.chain(pipe).collect()
}

/// Shifting constants of a resolved case.
fn shifting(case: &ResolvedCase) -> Shifting {
    let spec = &case.file.physics.shifting;
    let kernel = WendlandC2::new(case.h_m, case.dimension);
    Shifting {
        kind: match spec.kind {
            ShiftingKindSpec::None => ShiftingKind::None,
            ShiftingKindSpec::Lind => ShiftingKind::Lind,
            ShiftingKindSpec::DeltaPlus => ShiftingKind::DeltaPlus,
            ShiftingKindSpec::Adaptive => ShiftingKind::Adaptive,
        },
        r: spec.r as f32,
        n: spec.exponent,
        inv_w_dx: 1.0 / kernel.w(case.dx_m as f32),
        velocity_factor: spec.velocity_factor as f32,
        velocity_floor_m_s: (spec.velocity_floor_ratio * case.file.physics.reference_velocity_m_s)
            as f32,
        interface_exponent: spec.interface_exponent as i32,
        interface_treatment: spec.interface_treatment,
        interface_threshold_1_m: (INTERFACE_COLOUR_THRESHOLD / case.h_m) as f32,
        max_displacement_m: (spec.max_displacement_ratio * case.dx_m) as f32,
        correct_velocity: spec.correct_velocity,
        correct_pressure: spec.correct_pressure,
        interval_steps: u64::from(spec.interval_steps),
        inv_volume_relaxation_time_1_s: spec.volume_relaxation_time_s.map_or(0.0, |t| 1.0 / t)
            as f32,
        lattice_sum: kernel.lattice_sum(case.dx_m) as f32,
    }
}

/// |∇c| h above which a particle counts as an interface particle (method.md D.4).
const INTERFACE_COLOUR_THRESHOLD: f64 = 0.1;

/// One site of the initial lattice that holds a particle.
enum Site<const D: usize> {
    /// A fluid particle of `phase` moving with `vel` [m/s].
    Fluid { phase: u8, vel: [f64; D] },
    /// A wall particle moving with `vel` [m/s].
    Wall { vel: [f64; D] },
}

/// The lattice of a case grown by its wall layers: the extra layers below and above each axis.
fn growth<const D: usize>(model: &Model<D>) -> ([usize; D], [usize; D]) {
    let mut grow_lo = [0usize; D];
    let mut grow_hi = [0usize; D];
    for wall in &model.walls {
        match wall.surface {
            Surface::Plane {
                axis, inward_sign, ..
            } if inward_sign < 0.0 => grow_hi[axis] = wall.layers,
            Surface::Plane { axis, .. } => grow_lo[axis] = wall.layers,
            Surface::Pipe { .. } => {
                for a in 1..D {
                    (grow_lo[a], grow_hi[a]) = (wall.layers, wall.layers);
                }
            }
        }
    }
    (grow_lo, grow_hi)
}

/// Walks the case's lattice (axis 0 fastest) and calls `visit` at every site that holds a
/// particle: the one walk that both [`build`] and [`counts`] take, so a count is what a build
/// places.
fn walk_lattice<const D: usize>(
    case: &ResolvedCase,
    model: &Model<D>,
    mut visit: impl FnMut([f64; D], Site<D>),
) {
    let dx = case.dx_m;
    let lower: [f64; D] = std::array::from_fn(|a| case.lower_m[a]);
    let upper: [f64; D] = std::array::from_fn(|a| case.upper_m[a]);
    let walls = &model.walls;
    let (grow_lo, grow_hi) = growth(model);
    let n_in: [usize; D] = std::array::from_fn(|a| ((upper[a] - lower[a]) / dx).round() as usize);
    let lo_idx: [i64; D] = std::array::from_fn(|a| -(grow_lo[a] as i64));
    let hi_idx: [i64; D] = std::array::from_fn(|a| (n_in[a] + grow_hi[a]) as i64);
    let mut idx = lo_idx;
    'lattice: loop {
        let x: [f64; D] = std::array::from_fn(|a| lower[a] + (idx[a] as f64 + 0.5) * dx);
        let in_box = (0..D).all(|a| idx[a] >= 0 && (idx[a] as usize) < n_in[a]);
        if in_box && walls.iter().all(|w| w.distance_m(&x) > 0.0) {
            if let Some((phase, vel)) = fill_at(case, &x) {
                visit(x, Site::Fluid { phase, vel });
            }
        } else if let Some(vel) = wall_velocity(case, walls, &idx, &n_in, &x) {
            visit(x, Site::Wall { vel });
        }
        // Next lattice index (axis 0 fastest).
        for a in 0..D {
            idx[a] += 1;
            if idx[a] < hi_idx[a] {
                continue 'lattice;
            }
            idx[a] = lo_idx[a];
        }
        break;
    }
}

/// The initial particle counts of a resolved case by kind name, as [`build`] would place
/// them, without building the store (`pipesph check`).
pub fn counts(case: &ResolvedCase) -> std::collections::BTreeMap<String, usize> {
    match case.dimension {
        2 => counts_of::<2>(case),
        _ => counts_of::<3>(case),
    }
}

fn counts_of<const D: usize>(case: &ResolvedCase) -> std::collections::BTreeMap<String, usize> {
    let model = model::<D>(case);
    let mut by_kind = std::collections::BTreeMap::<String, usize>::new();
    walk_lattice(case, &model, |x, site| {
        let kind = match site {
            Site::Wall { .. } => Kind::Wall,
            Site::Fluid { .. } => case
                .open
                .as_ref()
                .map_or(Kind::Fluid, |o| o.layout.kind_at(x[0])),
        };
        *by_kind.entry(kind.name().to_string()).or_default() += 1;
    });
    by_kind
}

/// Builds the initial state of a resolved `D`-dimensional case.
pub fn build<const D: usize>(case: &ResolvedCase) -> Setup<D> {
    let model = model::<D>(case);
    let dx = case.dx_m;
    let lower: [f64; D] = std::array::from_fn(|a| case.lower_m[a]);
    let upper: [f64; D] = std::array::from_fn(|a| case.upper_m[a]);
    let (grow_lo, grow_hi) = growth(&model);
    let mut particles = Particles::<D>::default();
    let mut next_id = 0i64;
    let cell_volume = dx.powi(D as i32);
    walk_lattice(case, &model, |x, site| {
        let record = match site {
            Site::Fluid { phase, vel } => {
                let eos = &model.phases[phase as usize].eos;
                let p = eos.background_pressure_pa as f64 + initial_overpressure(case, &x);
                let rho = eos.density(p);
                ParticleRecord {
                    pos_m: x,
                    vel_m_s: vel,
                    rho_kg_m3: rho,
                    p_pa: eos.pressure(rho) as f32,
                    mass_kg: (rho * cell_volume) as f32,
                    phase,
                    kind: Kind::Fluid as u8,
                    id: next_id,
                }
            }
            Site::Wall { vel } => {
                let eos = model.phases[0].eos;
                ParticleRecord {
                    pos_m: x,
                    vel_m_s: vel,
                    rho_kg_m3: eos.rest_density_kg_m3 as f64,
                    p_pa: eos.background_pressure_pa,
                    mass_kg: (eos.rest_density_kg_m3 as f64 * cell_volume) as f32,
                    phase: 0,
                    kind: Kind::Wall as u8,
                    id: next_id,
                }
            }
        };
        particles.push(record);
        next_id += 1;
    });

    if let Some(open) = &case.open {
        open_zones(case, open, &mut particles);
    }

    let periodicity = Periodicity {
        periodic: std::array::from_fn(|a| case.periodic[a]),
        lower_m: lower,
        length_m: std::array::from_fn(|a| upper[a] - lower[a]),
    };
    let margin = 0.5 * dx;
    Setup {
        particles,
        model,
        periodicity,
        bounds_lower_m: std::array::from_fn(|a| lower[a] - grow_lo[a] as f64 * dx - margin),
        bounds_upper_m: std::array::from_fn(|a| upper[a] + grow_hi[a] as f64 * dx + margin),
        open: case.open.clone(),
    }
}

/// Spare slots reserved per inflow particle: a step spawns at most one buffer particle per
/// inflow particle while deleting about as many at the outlet, so two generations of spawns
/// cover the churn between compactions without a reallocation.
const POOL_SLOTS_PER_INFLOW_PARTICLE: usize = 2;

/// Assigns the zone kinds of an open-boundary case along x, optionally starts the fluid
/// from the inflow profile, and reserves the particle pool.
fn open_zones<const D: usize>(
    case: &ResolvedCase,
    open: &crate::boundaries::open::OpenBoundary,
    particles: &mut Particles<D>,
) {
    use crate::case::schema::InitialVelocitySpec;
    let from_profile = case
        .file
        .open_boundary
        .as_ref()
        .is_some_and(|o| o.initial_velocity == InitialVelocitySpec::InflowProfile);
    let mut inflow = 0;
    for i in 0..particles.len() {
        if particles.kind[i] != Kind::Fluid as u8 {
            continue;
        }
        let kind = open.layout.kind_at(particles.pos_m[0][i]);
        particles.kind[i] = kind as u8;
        inflow += usize::from(kind == Kind::Inflow);
        if from_profile {
            particles.vel_m_s[0][i] = open.inflow_velocity(section_point(&particles.pos_m, i), 0.0);
            for a in 1..D {
                particles.vel_m_s[a][i] = 0.0;
            }
        }
    }
    particles.reserve(POOL_SLOTS_PER_INFLOW_PARTICLE * inflow);
}

/// Initial pressure above p_b at `x` [Pa]: zero, or for `initial_pressure = "hydrostatic"` the
/// weight of the fluid between `x` and the domain boundary against gravity, summed over the
/// bounded axes: half a cell of the particle's own phase, then whole cells of whatever phase
/// fills them (midpoint rule on the lattice, exact for layers aligned with it).
fn initial_overpressure<const D: usize>(case: &ResolvedCase, x: &[f64; D]) -> f64 {
    if case.file.physics.initial_pressure != InitialPressure::Hydrostatic {
        return 0.0;
    }
    let dx = case.dx_m;
    let gravity = case.file.physics.gravity_m_s2.clone().unwrap_or_default();
    let mut p = 0.0;
    for a in 0..D {
        let g = gravity.get(a).copied().unwrap_or(0.0);
        if g == 0.0 || case.periodic[a] {
            continue;
        }
        // "Up" is against gravity: the column from x to the boundary on that side is the upper
        // half of x's own cell, then whole cells centred at x + m Δx.
        let up = -g.signum();
        let bound = if up > 0.0 {
            case.upper_m[a]
        } else {
            case.lower_m[a]
        };
        let whole = ((bound - x[a]) * up / dx - 0.5).round().max(0.0) as usize;
        let density_at = |offset: f64| {
            let mut y = *x;
            y[a] += up * offset;
            fill_at(case, &y).map_or(0.0, |(k, _)| case.phases[k as usize].rest_density_kg_m3)
        };
        p += density_at(0.0) * g.abs() * 0.5 * dx;
        for m in 1..=whole {
            p += density_at(m as f64 * dx) * g.abs() * dx;
        }
    }
    p
}

/// Phase and initial velocity of the fluid at `x`, if a fill region covers it.
fn fill_at<const D: usize>(case: &ResolvedCase, x: &[f64; D]) -> Option<(u8, [f64; D])> {
    if case.file.fills.is_empty() {
        return Some((0, [0.0; D]));
    }
    for fill in &case.file.fills {
        let covered = fill.region.as_ref().is_none_or(|r| r.contains(x));
        if covered {
            let phase = case.phases.iter().position(|p| p.name == fill.phase)? as u8;
            let vel = fill
                .velocity_m_s
                .as_ref()
                .map_or([0.0; D], |v| std::array::from_fn(|a| v[a]));
            return Some((phase, vel));
        }
    }
    None
}

/// Velocity of the wall owning the lattice point `x` (index `idx`) outside the fluid region, if
/// any wall does.
fn wall_velocity<const D: usize>(
    case: &ResolvedCase,
    walls: &[Wall<D>],
    idx: &[i64; D],
    n_in: &[usize; D],
    x: &[f64; D],
) -> Option<[f64; D]> {
    // A pipe (no walled face then): within its layers beyond r = R, along the domain's x.
    if let Some(pipe) = walls
        .iter()
        .find(|w| matches!(w.surface, Surface::Pipe { .. }))
    {
        let depth = -pipe.distance_m(x);
        let along = idx[0] >= 0 && (idx[0] as usize) < n_in[0];
        let within = depth >= 0.0 && depth < pipe.layers as f64 * case.dx_m;
        return (along && within).then_some(pipe.velocity_m_s);
    }
    // Otherwise the point must be outside the domain only across walled faces, within their
    // layers.
    let mut owner = None;
    for a in 0..D {
        let below = idx[a] < 0;
        let above = idx[a] >= n_in[a] as i64;
        if !(below || above) {
            continue;
        }
        let wall = case
            .file
            .walls
            .iter()
            .find(|w| w.face.axis() == a && w.face.is_upper() == above)?;
        owner.get_or_insert(wall);
    }
    let wall = owner?;
    let v = wall.velocity_m_s.clone().unwrap_or_default();
    Some(std::array::from_fn(|a| v.get(a).copied().unwrap_or(0.0)))
}
