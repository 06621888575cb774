//! Physics and solver tests: SIMD against scalar references, conservation, thread-count
//! determinism, and the Poiseuille validation with its convergence trend.

use crate::common::resolve;
use crate::common::solver;
use pipesph::boundaries::walls::{self, WallInputs};
use pipesph::case::ResolvedCase;
use pipesph::diagnostics::{fluid_mass, fluid_momentum};
use pipesph::physics::pairs::{prepare_records, RateInputs};
use pipesph::physics::rates::{
    compute_rates, compute_rates_and_shift_sums, compute_rates_and_shift_sums_scalar,
    compute_rates_scalar,
};
use pipesph::physics::turbulence;
use pipesph::physics::viscosity;
use pipesph::run::{self, poiseuille_reference, RunOptions};
use pipesph::setup;
use pipesph::solver::Solver;

const POISEUILLE_2D: &str = include_str!("../../cases/poiseuille_2d.toml");
const POISEUILLE_3D: &str = include_str!("../../cases/poiseuille_3d.toml");
const HAGEN_POISEUILLE: &str = include_str!("../../cases/pipe/hagen_poiseuille.toml");
const HYDROSTATIC: &str = include_str!("../../cases/hydrostatic_two_layer.toml");

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// Jitters fluid positions and velocities so every term of the rates is exercised.
fn perturb<const D: usize>(s: &mut Solver<D>, seed: u64, dx: f64, u: f64) {
    let mut rng = Lcg(seed);
    let p = &mut s.particles;
    for i in 0..p.len() {
        if p.kind[i] != 0 {
            continue;
        }
        for a in 0..D {
            p.pos_m[a][i] += 0.2 * dx * rng.next();
            p.vel_m_s[a][i] += u * rng.next();
        }
        p.rho_kg_m3[i] *= 1.0 + 0.002 * rng.next();
    }
    pipesph::integrate::refresh_pressure(&mut s.particles, &s.model);
}

/// The shifting sums as lists: ∇C, ∇c, kernel sums, ∇u, ∇p.
fn shift_fields<const D: usize>(
    x: &pipesph::physics::shifting::ShiftSums<f32, D>,
) -> [Vec<f32>; 5] {
    [
        x.grad_c.to_vec(),
        x.grad_colour.to_vec(),
        vec![x.w_own, x.w_all],
        x.grad_u.iter().flatten().copied().collect(),
        x.grad_p.to_vec(),
    ]
}

/// Neighbour records with the walls' states applied, as a step's evaluation prepares them.
struct WallPass<const D: usize> {
    records: Vec<pipesph::physics::pairs::NeighbourRecord<D>>,
    wall_ids: Vec<u32>,
    /// SIMD wall states.
    states: Vec<pipesph::boundaries::walls::WallState<D>>,
    by_phase: Vec<pipesph::physics::WallPhaseState>,
    /// Interface distances (empty unless the distance-weighted interface viscosity).
    distances_m: Vec<f32>,
}

/// Builds the rows, the records and the (SIMD) wall states of the current state.
fn wall_pass<const D: usize>(s: &mut Solver<D>) -> WallPass<D> {
    s.build_neighbours();
    let mut records = Vec::new();
    prepare_records(&s.particles, &s.model, &mut records);
    let wall_ids: Vec<u32> = (0..s.particles.len() as u32)
        .filter(|&i| s.particles.kind[i as usize] == 1)
        .collect();
    let mut states = Vec::new();
    walls::wall_states(&wall_inputs(s, &records), &wall_ids, &mut states);
    let mut by_phase = Vec::new();
    let phases = s.model.phases.len();
    walls::apply(
        &mut s.particles,
        &mut records,
        &wall_ids,
        &states,
        phases,
        &mut by_phase,
    );
    let mut distances_m = Vec::new();
    if s.model.interface_distance_weighted() {
        viscosity::interface_distances(&wall_inputs(s, &records), &mut distances_m);
    }
    WallPass {
        records,
        wall_ids,
        states,
        by_phase,
        distances_m,
    }
}

fn wall_inputs<'a, const D: usize>(
    s: &'a Solver<D>,
    records: &'a [pipesph::physics::pairs::NeighbourRecord<D>],
) -> WallInputs<'a, D> {
    WallInputs {
        particles: &s.particles,
        records,
        neighbours: s.neighbours(),
        periodicity: &s.periodicity,
        model: &s.model,
    }
}

fn rate_inputs<'a, const D: usize>(s: &'a Solver<D>, w: &'a WallPass<D>) -> RateInputs<'a, D> {
    RateInputs {
        particles: &s.particles,
        records: &w.records,
        neighbours: s.neighbours(),
        periodicity: &s.periodicity,
        model: &s.model,
        wall_by_phase: &w.by_phase,
        interface_by_phase: &[],
        turbulent_diffusivity: s.les_fields().density_diffusivity_m2_s.as_slice(),
        interface_distance_m: &w.distances_m,
    }
}

fn simd_matches_scalar<const D: usize>(text: &str, overrides: &[&str]) {
    let case = resolve(text, overrides);
    let mut s = solver::<D>(&case);
    perturb(&mut s, 42, case.dx_m, 1e-5);
    let w = wall_pass(&mut s);
    // Wall rows hold fluid neighbours only, so the applied wall states do not change them.
    let lanes = &w.states;
    let mut scalar = Vec::new();
    walls::wall_states_scalar(&wall_inputs(&s, &w.records), &w.wall_ids, &mut scalar);
    assert!(!lanes.is_empty());
    // Sums of f32 terms in a different order: compare against the largest magnitude.
    let p_scale = scalar.iter().map(|w| w.p.abs()).fold(0.0, f32::max);
    assert!(p_scale > 0.0);
    for (a, b) in lanes.iter().zip(&scalar) {
        assert!((a.p - b.p).abs() <= 1e-4 * p_scale, "{a:?} {b:?}");
        assert!((a.rho - b.rho).abs() <= 1e-5 * a.rho.abs());
        for k in 0..D {
            assert!(
                (a.ghost_vel[k] - b.ghost_vel[k]).abs()
                    <= 1e-5 * 1e-5 + 1e-4 * b.ghost_vel[k].abs()
            );
        }
    }
    for (a, b) in lanes.iter().zip(&scalar) {
        for k in 0..s.model.phases.len() {
            let (pa, pb) = (a.by_phase[k][0], b.by_phase[k][0]);
            assert!((pa - pb).abs() <= 1e-4 * p_scale, "phase {k}: {pa} vs {pb}");
        }
    }
    assert_eq!(w.by_phase.is_empty(), s.model.phases.len() == 1);
    let inputs = rate_inputs(&s, &w);
    let (mut fast, mut reference) = (Vec::new(), Vec::new());
    compute_rates(&inputs, &mut fast);
    compute_rates_scalar(&inputs, &mut reference);
    // The fused rate + shifting pass gives the same rates and matching shift sums.
    let (mut fused, mut fused_ref, mut sums, mut sums_ref) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    compute_rates_and_shift_sums(&inputs, &mut fused, &mut sums);
    compute_rates_and_shift_sums_scalar(&inputs, &mut fused_ref, &mut sums_ref);
    assert_eq!(fused, fast);
    assert_eq!(fused_ref, reference);
    let fields_ref: Vec<[Vec<f32>; 5]> = sums_ref.iter().map(shift_fields).collect();
    for k in 0..5 {
        let s = fields_ref
            .iter()
            .flat_map(|f| f[k].iter().map(|x| x.abs()))
            .fold(f32::MIN_POSITIVE, f32::max);
        for (a, b) in sums.iter().map(shift_fields).zip(&fields_ref) {
            for (x, y) in a[k].iter().zip(&b[k]) {
                assert!(
                    (x - y).abs() <= 1e-4 * s,
                    "field {k}: {x} vs {y} (scale {s})"
                );
            }
        }
    }
    let acc_scale = reference
        .iter()
        .flat_map(|r| r.acc)
        .map(f32::abs)
        .fold(0.0, f32::max);
    let drho_scale = reference.iter().map(|r| r.drho.abs()).fold(0.0, f32::max);
    assert!(acc_scale > 0.0 && drho_scale > 0.0);
    for (a, b) in fast.iter().zip(&reference) {
        for k in 0..D {
            assert!(
                (a.acc[k] - b.acc[k]).abs() <= 1e-4 * acc_scale,
                "{a:?} vs {b:?}"
            );
        }
        assert!(
            (a.drho - b.drho).abs() <= 1e-4 * drho_scale,
            "{a:?} vs {b:?}"
        );
    }
    // The δ-LES velocity gradient: the lane loop against its scalar reference.
    let grad = turbulence::GradientInputs {
        particles: &s.particles,
        records: &w.records,
        neighbours: s.neighbours(),
        periodicity: &s.periodicity,
        model: &s.model,
    };
    let pairs: Vec<_> = (0..s.particles.len())
        .filter(|&i| s.particles.kind[i] != 1)
        .map(|i| (grad.velocity_gradient(i), grad.velocity_gradient_scalar(i)))
        .collect();
    let grad_scale = pairs
        .iter()
        .flat_map(|(_, b)| b.iter().flatten().map(|x| x.abs()))
        .fold(0.0, f64::max);
    assert!(grad_scale > 0.0);
    for (a, b) in &pairs {
        for r in 0..D {
            for c in 0..D {
                assert!(
                    (a[r][c] - b[r][c]).abs() <= 1e-4 * grad_scale,
                    "∇u {a:?} vs {b:?}"
                );
            }
        }
    }
}

#[test]
fn simd_rates_and_walls_match_scalar_reference_2d() {
    simd_matches_scalar::<2>(POISEUILLE_2D, &["particles.smoothing_length_ratio=1.3"]);
    simd_matches_scalar::<2>(POISEUILLE_2D, &["particles.smoothing_length_ratio=2.0"]);
    // Two phases at 1:1000 under gravity: per-phase walls and the hydrostatic terms.
    simd_matches_scalar::<2>(HYDROSTATIC, &["physics.pressure_gradient=hu_adams"]);
    simd_matches_scalar::<2>(HYDROSTATIC, &[]);
    // The gauge pressure with tensile-instability control (owners below p_b flip their sign).
    simd_matches_scalar::<2>(
        HYDROSTATIC,
        &[
            "physics.momentum_pressure=gauge",
            "physics.tensile_instability_control=true",
        ],
    );
    // The wall function's instantiation of the loop and its shear pass.
    simd_matches_scalar::<2>(POISEUILLE_2D, &["physics.wall_function={kind=\"log_law\"}"]);
    // Two phases at 1:1000 across flat interfaces: the distance-weighted interface viscosity.
    simd_matches_scalar::<2>(
        CORE_ANNULAR_1000,
        &["physics.interface_viscosity=distance_weighted"],
    );
    // The interface Riemann state, with gravity, and with the gauge pressure's flips.
    simd_matches_scalar::<2>(HYDROSTATIC, &["physics.interface_state=riemann"]);
    simd_matches_scalar::<2>(
        HYDROSTATIC,
        &[
            "physics.interface_state=riemann",
            "physics.momentum_pressure=gauge",
            "physics.tensile_instability_control=true",
        ],
    );
    simd_matches_scalar::<2>(CORE_ANNULAR_1000, &["physics.interface_state=riemann"]);
}

/// The interface Riemann state (`physics.interface_state = "riemann"`, method.md C.6) changes
/// only the rates of particles with a neighbour of another phase, and those it changes; at
/// rest under gravity it keeps the layered densities as still as the plain pairs do.
#[test]
fn interface_riemann_changes_only_cross_phase_owners() {
    let rates = |extra: &[&str]| {
        let mut overrides = vec!["physics.momentum_pressure=gauge"];
        overrides.extend_from_slice(extra);
        let case = resolve(HYDROSTATIC, &overrides);
        let mut s = solver::<2>(&case);
        perturb(&mut s, 7, case.dx_m, 1e-4);
        let w = wall_pass(&mut s);
        let mut out = Vec::new();
        compute_rates(&rate_inputs(&s, &w), &mut out);
        let cross: Vec<bool> = (0..s.particles.len())
            .map(|i| {
                let p = &s.particles;
                // A row also holds candidates beyond the support (the Verlet skin).
                let support = s.model.kernel.support_m();
                s.neighbours().row(i).iter().any(|&j| {
                    let j = j as usize;
                    let r2: f64 = (0..2)
                        .map(|a| s.periodicity.delta(p.pos_m[a][i], p.pos_m[a][j], a).powi(2))
                        .sum();
                    p.kind[j] != 1 && p.phase[j] != p.phase[i] && r2 < support * support
                })
            })
            .collect();
        (out, cross, s.particles.kind.clone())
    };
    let (plain, cross, kind) = rates(&[]);
    let (riemann, _, _) = rates(&["physics.interface_state=riemann"]);
    let (mut same, mut changed, mut crossing) = (0, 0, 0);
    for i in 0..plain.len() {
        if kind[i] != 0 {
            continue;
        }
        if cross[i] {
            crossing += 1;
            changed += usize::from(plain[i] != riemann[i]);
        } else {
            assert_eq!(
                plain[i], riemann[i],
                "particle {i} has no cross-phase neighbour"
            );
            same += 1;
        }
    }
    assert!(same > 0 && crossing > 0);
    assert_eq!(changed, crossing, "every cross-phase owner's rate changes");
    // At rest (velocities perturbed by 1e-4 m/s only), the continuity's pressure term sees the
    // pair's difference less its hydrostatic part: the cross-phase owners' density rates stay of the
    // plain pairs' order, not of the hydrostatic difference over the light impedance.
    let drho_cross = |r: &[pipesph::physics::pairs::Rate<2>]| {
        (0..r.len())
            .filter(|&i| kind[i] == 0 && cross[i])
            .map(|i| r[i].drho.abs())
            .fold(0.0f32, f32::max)
    };
    let (a, b) = (drho_cross(&plain), drho_cross(&riemann));
    assert!(b <= 10.0 * a, "Riemann |dρ/dt| {b} against plain {a}");
}

/// The wall approach pressure (`physics.wall_approach_pressure = "riemann"`): the SIMD wall pass
/// matches its scalar reference, and the pressure each phase sees on a wall only rises, by the
/// approach of its own particles, where they move towards it.
#[test]
fn wall_approach_pressure_matches_scalar_and_only_raises_the_wall_pressure() {
    let case = resolve(HYDROSTATIC, &["physics.wall_approach_pressure=riemann"]);
    let mut s = solver::<2>(&case);
    // Approach speeds of 0.5 m/s: the term is ~10³ Pa in the water, far above round-off.
    perturb(&mut s, 7, case.dx_m, 0.5);
    assert!(s.model.wall_approach);
    let with = wall_pass(&mut s);
    let mut scalar = Vec::new();
    walls::wall_states_scalar(&wall_inputs(&s, &with.records), &with.wall_ids, &mut scalar);
    let p_scale = scalar.iter().map(|w| w.p.abs()).fold(0.0, f32::max);
    for (a, b) in with.states.iter().zip(&scalar) {
        for k in 0..s.model.phases.len() {
            let (pa, pb) = (a.by_phase[k][0], b.by_phase[k][0]);
            assert!((pa - pb).abs() <= 1e-4 * p_scale, "phase {k}: {pa} vs {pb}");
        }
    }
    s.model.wall_approach = false;
    let without = wall_pass(&mut s);
    let mut raised = 0;
    for (a, b) in with.states.iter().zip(&without.states) {
        for k in 0..s.model.phases.len() {
            let rise = a.by_phase[k][0] - b.by_phase[k][0];
            assert!(rise >= -1e-4 * p_scale, "phase {k}: lowered by {rise} Pa");
            raised += usize::from(rise > 1.0);
        }
    }
    assert!(raised > 0, "no wall pressure rose by more than 1 Pa");
}

/// The 1000:1 core-annular case (a file: it names a base case).
const CORE_ANNULAR_1000: &str = "cases/co_current/core_annular_force1_ratio1000.toml";

/// On the layered lattice of the core-annular case the interface distances of the rows next
/// to each flat interface are 0.5 Δx, 1.5 Δx, ... (as far as the kernel support reaches the
/// other phase; infinite beyond), and the pair mean of a film row 1.5 Δx from the interface
/// with a core row beyond it is the series viscosity.
#[test]
fn interface_distances_of_a_layered_lattice() {
    for ratio in ["1.5", "2.0"] {
        let h = format!("particles.smoothing_length_ratio={ratio}");
        let case = resolve(
            CORE_ANNULAR_1000,
            &[&h, "physics.interface_viscosity=distance_weighted"],
        );
        let mut s = solver::<2>(&case);
        assert!(s.model.interface_distance_weighted());
        let w = wall_pass(&mut s);
        let dx = case.dx_m;
        let support = s.model.kernel.support_m();
        let interfaces = [0.25e-3, 0.75e-3];
        let p = &s.particles;
        let mut checked = 0;
        for i in 0..p.len() {
            if p.kind[i] != 0 {
                assert!(w.distances_m[i].is_infinite());
                continue;
            }
            let y = p.pos_m[1][i];
            let delta = interfaces
                .iter()
                .map(|yi| (y - yi).abs())
                .fold(f64::INFINITY, f64::min);
            // The nearest particle of the other phase lies Δx/2 beyond the interface.
            let expected = if delta + 0.5 * dx < support * (1.0 - 1e-6) {
                delta
            } else {
                f64::INFINITY
            };
            let d = w.distances_m[i] as f64;
            if expected.is_finite() {
                assert!(
                    (d - expected).abs() <= 1e-4 * dx,
                    "y = {y}: {d} vs {expected}"
                );
                checked += 1;
            } else {
                assert!(
                    d.is_infinite() || d >= support - 0.5 * dx - 1e-4 * dx,
                    "y = {y}: {d}"
                );
            }
        }
        // Both sides of both interfaces, at least two rows each, 10 particles a row.
        assert!(checked >= 2 * 2 * 2 * 10, "{checked}");
        // A film row 1.5 Δx from the interface and a core row 0.5 Δx beyond it: the series
        // viscosity (2 Δx)/(1.5 Δx/μ_2 + 0.5 Δx/μ_1).
        let (mu_1, mu_2) = (s.model.viscosity(0), s.model.viscosity(1));
        let weight = viscosity::pair_weight((1.5 * dx) as f32, (0.5 * dx) as f32);
        let series = 2.0 / (1.5 / mu_2 + 0.5 / mu_1);
        let mean = viscosity::weighted_mean(mu_2, mu_1, weight);
        assert!((mean - series).abs() <= 1e-5 * series, "{mean} vs {series}");
    }
}

#[test]
fn simd_rates_and_walls_match_scalar_reference_3d() {
    simd_matches_scalar::<3>(
        POISEUILLE_3D,
        &[
            "particles.spacing_m=5e-5",
            "domain.upper_m=[4e-4, 1e-3, 4e-4]",
        ],
    );
    simd_matches_scalar::<3>(
        POISEUILLE_3D,
        &[
            "particles.spacing_m=5e-5",
            "domain.upper_m=[4e-4, 1e-3, 4e-4]",
            "physics.wall_function={kind=\"log_law\"}",
        ],
    );
}

/// A fully periodic box without walls or body force, random velocities.
const PERIODIC_BOX: &str = r#"
name = "periodic_box"
dimension = 2
[domain]
lower_m = [0.0, 0.0]
upper_m = [0.02, 0.02]
periodic = [true, true]
[particles]
spacing_m = 1.0e-3
[[phase]]
name = "water"
rest_density_kg_m3 = 1000.0
dynamic_viscosity_pa_s = 1.0e-3
[physics]
reference_velocity_m_s = 0.01
background_pressure_pa = 1.0
[time]
end_s = 1.0
output_interval_s = 1.0
"#;

/// Accelerations of the periodic box with jittered positions (and, with `perturb_density`,
/// jittered densities and velocities) under `overrides`.
fn box_accelerations(overrides: &[&str], perturb_density: bool) -> Vec<[f32; 2]> {
    let case = resolve(PERIODIC_BOX, overrides);
    let mut s = solver::<2>(&case);
    if perturb_density {
        perturb(&mut s, 11, case.dx_m, 0.01);
    } else {
        jitter_positions(&mut s, 11, 0.2 * case.dx_m);
    }
    let w = wall_pass(&mut s);
    let mut rates = Vec::new();
    compute_rates(&rate_inputs(&s, &w), &mut rates);
    rates.iter().map(|r| r.acc).collect()
}

/// `physics.momentum_pressure = "gauge"`: the background pressure adds no force. At rest
/// density in a disordered lattice the absolute form pushes each particle by 2 p_b Σ∇W V_j / ρ
/// (the kernel sum's zero-order error) and the gauge form not at all; with perturbed densities
/// the gauge form at p_b = 1 kPa gives the absolute form's accelerations at p_b = 0.
#[test]
fn gauge_momentum_pressure_removes_the_background_push() {
    let largest = |acc: &[[f32; 2]]| acc.iter().map(|a| a[0].hypot(a[1])).fold(0.0f32, f32::max);
    let background = "physics.background_pressure_pa=1.0e3";
    let gauge = "physics.momentum_pressure=gauge";
    let absolute = largest(&box_accelerations(&[background], false));
    assert!(
        absolute > 1.0,
        "absolute form at rest: max |a| = {absolute} m/s²"
    );
    let gauged = largest(&box_accelerations(&[background, gauge], false));
    assert_eq!(gauged, 0.0, "gauge form at rest: max |a| = {gauged} m/s²");

    let zero = box_accelerations(&["physics.background_pressure_pa=0.0"], true);
    let shifted = box_accelerations(&[background, gauge], true);
    let scale = largest(&zero);
    assert!(scale > 0.0);
    for (a, b) in zero.iter().zip(&shifted) {
        for k in 0..2 {
            // p = p_b + c²δρ rounds at p_b's magnitude in f32: compare to the largest term.
            assert!(
                (a[k] - b[k]).abs() <= 1e-3 * scale,
                "{a:?} vs {b:?} (scale {scale})"
            );
        }
    }
}

#[test]
fn mass_is_exact_and_momentum_is_conserved_in_a_periodic_box() {
    // The scheme itself conserves momentum; the Taylor correction of shifting does not (it
    // re-interpolates velocities), so it is off here.
    let case = resolve(PERIODIC_BOX, &["physics.shifting.kind=none"]);
    let mut s = solver::<2>(&case);
    perturb(&mut s, 7, case.dx_m, 0.01);
    let mass0 = fluid_mass(&s.particles);
    let p0 = fluid_momentum(&s.particles);
    let scale: f64 = (0..s.particles.len())
        .map(|i| {
            s.particles.mass_kg[i] as f64
                * (s.particles.vel_m_s[0][i].abs() + s.particles.vel_m_s[1][i].abs())
        })
        .sum();
    let n0 = s.particles.len();
    for _ in 0..200 {
        s.step(f64::INFINITY).unwrap_or_else(|u| panic!("{u}"));
    }
    assert_eq!(s.particles.len(), n0);
    assert_eq!(fluid_mass(&s.particles), mass0, "mass must be exact");
    let p1 = fluid_momentum(&s.particles);
    for a in 0..2 {
        assert!(
            (p1[a] - p0[a]).abs() < 1e-5 * scale,
            "momentum {a}: {} -> {} (scale {scale})",
            p0[a],
            p1[a]
        );
    }
    // The flow did change: the test is not vacuous.
    let moved = (0..s.particles.len()).any(|i| (s.particles.vel_m_s[0][i]).abs() > 0.0);
    assert!(moved);
}

fn state_after<const D: usize>(case: &ResolvedCase, threads: usize, steps: usize) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    pool.install(|| {
        let mut s = solver::<D>(case);
        perturb(&mut s, 3, case.dx_m, 1e-5);
        for _ in 0..steps {
            s.step(f64::INFINITY).unwrap_or_else(|u| panic!("{u}"));
        }
        s.particles.state_bytes()
    })
}

#[test]
fn results_are_bit_identical_for_one_and_two_threads() {
    // Enough particles that every parallel loop splits into several chunks.
    let case = resolve(
        POISEUILLE_2D,
        &["particles.spacing_m=1e-5", "domain.upper_m=[2e-4, 1e-3]"],
    );
    let one = state_after::<2>(&case, 1, 25);
    let two = state_after::<2>(&case, 2, 25);
    assert_eq!(one.len(), two.len());
    assert!(one == two, "state differs between 1 and 2 threads");
    let case3 = resolve(
        POISEUILLE_3D,
        &[
            "particles.spacing_m=5e-5",
            "domain.upper_m=[4e-4, 1e-3, 4e-4]",
        ],
    );
    assert!(state_after::<3>(&case3, 1, 10) == state_after::<3>(&case3, 2, 10));
}

/// Runs `case` into a fresh scratch folder named after `name` and removes the folder.
fn run_scratch(case: &ResolvedCase, name: &str) -> Result<run::Summary, run::RunError> {
    let dir = std::env::temp_dir().join(format!("pipesph-physics-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let result = run::run(case, &RunOptions::new(&dir));
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// The validation entry `name` of a run's summary; panics with the entries there are.
fn entry<'a>(summary: &'a run::Summary, name: &str) -> &'a pipesph::validation::ValidationEntry {
    summary
        .validation
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no {name} in {:?}", summary.validation))
}

/// Runs a Poiseuille case and returns (transient max, steady max) relative L2 errors.
fn poiseuille_errors(text: &str, overrides: &[&str], name: &str) -> (f64, f64) {
    let case = resolve(text, overrides);
    let key = poiseuille_reference(&case)
        .expect("a Poiseuille case")
        .0
        .name();
    let summary = run_scratch(&case, name).unwrap_or_else(|e| panic!("{e}"));
    (
        entry(&summary, &format!("{key}_transient_max")).value,
        entry(&summary, &format!("{key}_steady_max")).value,
    )
}

#[test]
fn poiseuille_2d_meets_targets_and_converges() {
    let (t40, s40) = poiseuille_errors(POISEUILLE_2D, &[], "p2d40");
    assert!(s40 <= 0.01, "steady error at 40 across: {s40}");
    assert!(t40 <= 0.03, "transient error at 40 across: {t40}");
    let (_, s10) = poiseuille_errors(
        POISEUILLE_2D,
        &["particles.spacing_m=1e-4", "domain.upper_m=[1e-3, 1e-3]"],
        "p2d10",
    );
    let (_, s20) = poiseuille_errors(
        POISEUILLE_2D,
        &["particles.spacing_m=5e-5", "domain.upper_m=[5e-4, 1e-3]"],
        "p2d20",
    );
    assert!(
        s20 < s10 && s40 < s20,
        "error must fall with resolution: {s10} (10), {s20} (20), {s40} (40)"
    );
}

#[test]
fn poiseuille_3d_coarse_converges() {
    let (t10, s10) = poiseuille_errors(
        POISEUILLE_3D,
        &[
            "particles.spacing_m=1e-4",
            "domain.upper_m=[8e-4, 1e-3, 8e-4]",
        ],
        "p3d10",
    );
    let (t20, s20) = poiseuille_errors(
        POISEUILLE_3D,
        &[
            "particles.spacing_m=5e-5",
            "domain.upper_m=[4e-4, 1e-3, 4e-4]",
        ],
        "p3d20",
    );
    assert!(
        s20 < s10,
        "3D error must fall with resolution: {s10} (10) vs {s20} (20)"
    );
    // At 20 across the 3D profile is already well within the 40-across targets.
    assert!(
        s20 <= 0.01 && t20 <= 0.03,
        "3D at 20 across: steady {s20}, transient {t20} (10 across: {t10})"
    );
}

/// Gravity in any direction: the pipe of `hagen_poiseuille.toml` inclined at 45°, driven by
/// gravity's axial component alone, its transverse component (in no axis of the section)
/// balanced by the hydrostatic start, meets the level pipe's targets (measured 0.69 % steady,
/// 1.34 % transient against 0.65 % and 1.34 %).
#[test]
fn an_inclined_pipe_driven_by_gravity_meets_the_level_targets() {
    let (transient, steady) =
        poiseuille_errors("cases/pipe/hagen_poiseuille_inclined.toml", &[], "hpincl");
    assert!(
        steady <= 0.01 && transient <= 0.03,
        "inclined pipe at D/dx = 20: steady {steady}, transient {transient}"
    );
}

/// The round pipe at D/dx = 20 (the case file) meets issue 31's targets, and the error falls
/// from D/dx = 10.
#[test]
fn hagen_poiseuille_pipe_meets_targets_and_converges() {
    let (t20, s20) = poiseuille_errors(HAGEN_POISEUILLE, &[], "hp20");
    assert!(
        s20 <= 0.01 && t20 <= 0.03,
        "pipe at D/dx = 20: steady {s20}, transient {t20}"
    );
    let (t10, s10) = poiseuille_errors(
        HAGEN_POISEUILLE,
        &[
            "particles.spacing_m=1e-4",
            "domain.upper_m=[8e-4, 5e-4, 5e-4]",
        ],
        "hp10",
    );
    assert!(
        s20 < s10 && t20 < t10,
        "the pipe's error must fall with resolution: steady {s10} -> {s20}, transient {t10} -> {t20}"
    );
}

/// The stratified pipe's reference at D/dx = 20 for 0.2 s: each phase gets its section-profile
/// and flow-rate entries, finite and below 1 (the targets hold at the file's D/dx = 40, in the
/// slow tier).
#[test]
fn stratified_pipe_reports_each_phase_against_the_section_reference() {
    let case = resolve(
        "cases/pipe/stratified_ratio1000_h03.toml",
        &[
            "particles.spacing_m=5e-5",
            "time.end_s=0.2",
            "validation.steady_from_s=0.1",
        ],
    );
    let summary = run_scratch(&case, "stratified20").unwrap_or_else(|e| panic!("{e}"));
    for phase in ["water", "light"] {
        for key in ["", "_flow_rate"] {
            let name = format!("stratified_pipe_{phase}{key}_steady_max");
            let v = entry(&summary, &name);
            assert!(v.value.is_finite() && v.value < 1.0, "{name}: {}", v.value);
        }
    }
}

/// The 1000:1 stacked case (a file: it names a base case).
const CO_CURRENT_1000: &str = "cases/co_current/stacked_force1_ratio1000.toml";

#[test]
fn co_current_at_density_ratio_1000_matches_the_analytic_profiles() {
    let case = resolve(CO_CURRENT_1000, &[]);
    let summary = run_scratch(&case, "cc1000").unwrap_or_else(|e| panic!("{e}"));
    let entries: Vec<_> = summary
        .validation
        .iter()
        .filter(|v| v.name.starts_with("co_current_") && v.name.ends_with("_steady_max"))
        .collect();
    assert_eq!(
        entries.len(),
        2,
        "one entry per phase: {:?}",
        summary.validation
    );
    for v in entries {
        assert!(v.value <= 0.02, "{}: {}", v.name, v.value);
    }
    // Each phase's window is measured as steady: drift and precision band both judged.
    assert_eq!(summary.steady_state.len(), 2, "{:?}", summary.steady_state);
    for v in summary
        .validation
        .iter()
        .filter(|v| v.name.ends_with("_steady_drift") || v.name.ends_with("_precision_band"))
    {
        assert!(v.passed, "{}: {} (limit {})", v.name, v.value, v.tolerance);
    }
}

/// Largest |du/dt| [m/s²] of the light particles of the tank case at t = 0 (hydrostatic
/// pressure on the lattice), with `overrides`.
fn tank_light_acceleration_at_rest(overrides: &[&str]) -> f32 {
    let case = resolve(HYDROSTATIC, overrides);
    let mut s = solver::<2>(&case);
    s.build_neighbours();
    s.evaluate();
    let p = &s.particles;
    (0..p.len())
        .filter(|&i| p.kind[i] == 0 && p.phase[i] == 1)
        .map(|i| s.rates()[i].acc.iter().map(|a| a * a).sum::<f32>().sqrt())
        .fold(0.0, f32::max)
}

#[test]
fn interface_continuation_from_the_interface_balances_the_tank_at_rest() {
    // At h/Δx = 2 the light rows' pairs with the second and third water rows do not straddle
    // the interface symmetrically, so the midpoint continuation misplaces their pressure by up
    // to (ρ1 − ρ2) g Δx; continued from the interface (`interface_extrapolation`) they are
    // exact. Measured: 778 m/s² on the first light row against 1.1 m/s² (a pressure-gradient
    // residual of 1.1 Pa/m, 10⁻⁴ of the water's ρ g).
    let h = "particles.smoothing_length_ratio=2.0";
    let midpoint = tank_light_acceleration_at_rest(&[h, "physics.interface_extrapolation=false"]);
    let continued = tank_light_acceleration_at_rest(&[h, "physics.interface_extrapolation=true"]);
    let g = 9.81;
    assert!(continued < 0.2 * g, "continued: |a| = {continued} m/s²");
    assert!(midpoint > 50.0 * g, "midpoint: |a| = {midpoint} m/s²");
}

#[test]
fn plain_delta_sph_across_phases_fails_at_density_ratio_1000() {
    // Where the simpler method fails: diffusing ρ itself across a 1000:1 interface pulls the
    // light phase's density towards the heavy one's within a few steps.
    let case = resolve(
        CO_CURRENT_1000,
        &[
            "physics.density_diffusion={kind=\"molteni_colagrossi\"}",
            "time.end_s=0.01",
        ],
    );
    let result = run_scratch(&case, "cc1000_mc");
    match result {
        Err(run::RunError::Diverged(u)) => {
            assert_eq!(u.field, "rho_kg_m3");
            assert!(u.step < 100, "diverged late: {u}");
        }
        other => panic!("expected a diverged run, got {other:?}"),
    }
}

#[test]
fn hydrostatic_initial_pressure_matches_the_two_layer_solution() {
    let text = include_str!("../../cases/hydrostatic_two_layer.toml");
    let case = resolve(text, &[]);
    let s = setup::build::<2>(&case);
    let (g, h, h1) = (9.81, 0.1, 0.05);
    let pb = case.file.physics.background_pressure_pa;
    let (rho1, rho2) = (1000.0, 1.0);
    let mut checked = 0;
    for i in 0..s.particles.len() {
        if s.particles.kind[i] != 0 {
            continue;
        }
        let y = s.particles.pos_m[1][i];
        let exact = if y >= h1 {
            pb + rho2 * g * (h - y)
        } else {
            pb + rho2 * g * (h - h1) + rho1 * g * (h1 - y)
        };
        let p = s.particles.p_pa[i] as f64;
        assert!(
            (p - exact).abs() < 1e-4 * rho1 * g * h1,
            "y = {y}: p = {p}, exact {exact}"
        );
        // Density from each phase's own equation of state.
        let eos = s.model.eos(s.particles.phase[i]);
        assert!((eos.pressure(s.particles.rho_kg_m3[i]) - p).abs() < 1e-3 * p);
        checked += 1;
    }
    assert_eq!(checked, 1600);
}

/// Two phases at 1000:1, stacked at y = 1 mm in a periodic-x channel, at rest, no body force.
const TWO_LAYERS_AT_REST: &str = r#"
name = "two_layers_at_rest"
dimension = 2
[domain]
lower_m = [0.0, 0.0]
upper_m = [2.0e-3, 2.0e-3]
periodic = [true, false]
[particles]
spacing_m = 1.0e-4
smoothing_length_ratio = 1.5
[[phase]]
name = "heavy"
rest_density_kg_m3 = 1000.0
dynamic_viscosity_pa_s = 1.0e-3
[[phase]]
name = "light"
rest_density_kg_m3 = 1.0
dynamic_viscosity_pa_s = 1.0e-5
[[fill]]
phase = "heavy"
region = { shape = "box", lower_m = [0.0, 0.0], upper_m = [2.0e-3, 1.0e-3] }
[[fill]]
phase = "light"
region = { shape = "box", lower_m = [0.0, 1.0e-3], upper_m = [2.0e-3, 2.0e-3] }
[[wall]]
face = "y-"
[[wall]]
face = "y+"
[physics]
reference_velocity_m_s = 1.0e-2
background_pressure_pa = 0.05
[time]
end_s = 1.0
output_interval_s = 1.0
"#;

/// Jitters fluid positions only (the state stays at rest).
fn jitter_positions<const D: usize>(s: &mut Solver<D>, seed: u64, amplitude_m: f64) {
    let mut rng = Lcg(seed);
    let p = &mut s.particles;
    for i in 0..p.len() {
        if p.kind[i] == 0 {
            for a in 0..D {
                p.pos_m[a][i] += amplitude_m * rng.next();
            }
        }
    }
}

/// The shifts of the current state, as the solver computes them in a step's first pass.
fn shifts_of(s: &mut Solver<2>, dt_s: f32) -> Vec<pipesph::physics::shifting::Shift<2>> {
    let w = wall_pass(s);
    let inputs = rate_inputs(s, &w);
    let (mut rates, mut sums, mut shifts) = (Vec::new(), Vec::new(), Vec::new());
    compute_rates_and_shift_sums(&inputs, &mut rates, &mut sums);
    let step = pipesph::physics::shifting::StepState {
        dt_s,
        u_max_m_s: 1.0e-2,
        h_m: s.model.kernel.h_m as f32,
    };
    pipesph::physics::shifting::compute(&s.particles, &s.model, &sums, &step, &mut shifts);
    shifts
}

#[test]
fn shifting_removes_the_interface_normal_component() {
    // A jittered flat interface: the interface particles' shifts along the normal (y) vanish
    // with the D.4 treatment and are of the same size as the tangential ones without it.
    let mut y_with = 0.0f64;
    let mut y_without = 0.0f64;
    let mut tangential = 0.0f64;
    let mut interface_count = 0;
    for treatment in [true, false] {
        let case = resolve(
            TWO_LAYERS_AT_REST,
            &[
                "physics.shifting.kind=lind",
                &format!("physics.shifting.interface_treatment={treatment}"),
            ],
        );
        let mut s = solver::<2>(&case);
        jitter_positions(&mut s, 11, 0.2 * case.dx_m);
        let shifts = shifts_of(&mut s, 1e-5);
        let p = &s.particles;
        for (i, sh) in shifts.iter().enumerate() {
            let near_interface = p.kind[i] == 0 && (p.pos_m[1][i] - 1.0e-3).abs() < 0.6 * case.dx_m;
            if !near_interface {
                continue;
            }
            if treatment {
                assert!(
                    sh.interface,
                    "particle at y = {} not flagged",
                    p.pos_m[1][i]
                );
                y_with += sh.dr[1].abs() as f64;
                tangential += sh.dr[0].abs() as f64;
                interface_count += 1;
            } else {
                y_without += sh.dr[1].abs() as f64;
            }
        }
    }
    assert!(
        interface_count >= 40,
        "{interface_count} interface particles"
    );
    assert!(tangential > 0.0 && y_without > 0.0);
    assert!(
        y_with < 0.1 * y_without,
        "normal shift with the treatment {y_with:e} m vs without {y_without:e} m"
    );
}

#[test]
fn flat_interface_at_1000_to_1_stays_at_rest_with_shifting() {
    // Jittered two-layer state at rest: shifting re-orders the particles, the interface stays
    // flat and unmixed, and no spurious current grows.
    let case = resolve(TWO_LAYERS_AT_REST, &[]);
    let mut s = solver::<2>(&case);
    jitter_positions(&mut s, 5, 0.05 * case.dx_m);
    let interface = 1.0e-3;
    let side = |s: &Solver<2>| -> Vec<bool> {
        (0..s.particles.len())
            .map(|i| s.particles.pos_m[1][i] < interface)
            .collect()
    };
    let before = side(&s);
    let c = s.model.max_sound_speed();
    for _ in 0..400 {
        s.step(f64::INFINITY).unwrap_or_else(|u| panic!("{u}"));
    }
    let p = &s.particles;
    let mut top_heavy = f64::NEG_INFINITY;
    let mut bottom_light = f64::INFINITY;
    let mut max_speed = 0.0f64;
    for i in 0..p.len() {
        if p.kind[i] != 0 {
            continue;
        }
        let y = p.pos_m[1][i];
        if p.phase[i] == 0 {
            top_heavy = top_heavy.max(y);
        } else {
            bottom_light = bottom_light.min(y);
        }
        max_speed = max_speed.max(p.vel_m_s[0][i].hypot(p.vel_m_s[1][i]));
    }
    assert_eq!(side(&s), before, "a particle crossed the interface");
    assert!(
        top_heavy < interface && bottom_light > interface,
        "mixed: heavy up to {top_heavy}, light down to {bottom_light}"
    );
    assert!(
        max_speed < 1e-3 * c,
        "spurious current {max_speed} m/s (c = {c} m/s)"
    );
}

#[test]
fn damped_start_removes_kinetic_energy_at_its_rate() {
    let kinetic = |s: &Solver<2>| -> f64 {
        let p = &s.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == 0)
            .map(|i| {
                let (u, v) = (p.vel_m_s[0][i], p.vel_m_s[1][i]);
                0.5 * p.mass_kg[i] as f64 * (u * u + v * v)
            })
            .sum()
    };
    let tau = 0.3;
    let mut energies = Vec::new();
    let mut elapsed = 0.0;
    for damped in [false, true] {
        let tau_set = format!("time.damping_time_constant_s={tau}");
        let sets: Vec<&str> = if damped {
            vec!["time.damping_until_s=0.9", &tau_set]
        } else {
            vec![]
        };
        let case = resolve(PERIODIC_BOX, &sets);
        let mut s = solver::<2>(&case);
        perturb(&mut s, 3, case.dx_m, 0.01);
        for _ in 0..100 {
            s.step(f64::INFINITY).unwrap_or_else(|u| panic!("{u}"));
        }
        elapsed = s.time_s;
        energies.push(kinetic(&s));
    }
    let expected = (-2.0 * elapsed / tau).exp();
    let ratio = energies[1] / energies[0];
    assert!(
        ratio > 0.2 * expected && ratio < 5.0 * expected,
        "damped/undamped kinetic energy {ratio:e}, exp(-2t/τ) = {expected:e} at t = {elapsed:e} s"
    );
}

#[test]
fn cylinder_and_shell_regions_fill_a_3d_core_annular_layout() {
    // A core of radius 0.3 mm around the line (y, z) = (0.5 mm, 0.1 mm) along x, the rest of
    // the box in a shell around it: each particle's phase follows its distance from the axis.
    let text = format!(
        "{POISEUILLE_3D}\n{}",
        r#"
[[phase]]
name = "core"
rest_density_kg_m3 = 800.0
dynamic_viscosity_pa_s = 1.0e-3
[[fill]]
phase = "core"
region = { shape = "cylinder", axis = "x", centre_m = [5.0e-4, 1.0e-4], radius_m = 3.0e-4 }
[[fill]]
phase = "water"
region = { shape = "cylinder", axis = "x", centre_m = [5.0e-4, 1.0e-4], radius_m = 1.0, inner_radius_m = 3.0e-4 }
"#
    );
    let case = resolve(&text, &[]);
    let s = setup::build::<3>(&case);
    let p = &s.particles;
    let (mut core, mut water) = (0, 0);
    for i in (0..p.len()).filter(|&i| p.kind[i] == 0) {
        let r = (p.pos_m[1][i] - 5.0e-4).hypot(p.pos_m[2][i] - 1.0e-4);
        let want = if r < 3.0e-4 { 1 } else { 0 };
        assert_eq!(p.phase[i], want, "particle at r = {r} m");
        if want == 1 {
            core += 1;
        } else {
            water += 1;
        }
    }
    assert!(core > 0 && water > 0, "core {core}, water {water}");
}

/// Largest |du_x/dt| over the film particles of the core-annular lattice carrying the analytic
/// steady profile (zero for an exact operator; the walls' ghost velocities from the profile).
fn core_annular_steady_residual(overrides: &[&str]) -> f32 {
    use pipesph::validation::co_current::{CoCurrent, Layout};
    let case = resolve(CORE_ANNULAR_1000, overrides);
    let mut s = solver::<2>(&case);
    let exact = CoCurrent {
        layout: Layout::CoreAnnular {
            core_half_width_m: 2.5e-4,
        },
        y0_m: 0.0,
        gap_m: 1e-3,
        force_n_m3: [1000.0 * 3.998001e-7, 0.0],
        mu_pa_s: [1e-3, 1e-6],
        rho_kg_m3: [1000.0, 1.0],
        frame_velocity_m_s: 0.0,
    };
    for i in 0..s.particles.len() {
        if s.particles.kind[i] == 0 {
            s.particles.vel_m_s[0][i] = exact.velocity(s.particles.pos_m[1][i]).0;
        }
    }
    let w = wall_pass(&mut s);
    let mut rates = Vec::new();
    compute_rates(&rate_inputs(&s, &w), &mut rates);
    let p = &s.particles;
    (0..p.len())
        .filter(|&i| p.kind[i] == 0 && p.phase[i] == 1)
        .map(|i| rates[i].acc[0].abs())
        .fold(0.0, f32::max)
}

/// The hypothesis behind the distance-weighted interface viscosity: with the harmonic mean the
/// film rows next to the interface are out of balance in the exact steady profile; the series
/// viscosity balances them better.
#[test]
fn distance_weighted_viscosity_reduces_the_film_residual_of_the_steady_profile() {
    for ratio in ["1.5", "2.0"] {
        let h = format!("particles.smoothing_length_ratio={ratio}");
        let harmonic = core_annular_steady_residual(&[&h, "physics.interface_viscosity=harmonic"]);
        let weighted =
            core_annular_steady_residual(&[&h, "physics.interface_viscosity=distance_weighted"]);
        println!("h/dx = {ratio}: film residual harmonic {harmonic:e}, distance_weighted {weighted:e} m/s2");
        assert!(harmonic > 0.0);
        assert!(weighted < 0.5 * harmonic, "{weighted} vs {harmonic}");
    }
}

/// The slow core of issue 28: the 1000:1 core-annular case with a thicker core (a = 0.3 mm) and
/// a more viscous light phase (5e-6 Pa s), the force scaled to keep the core at 2.5e-5 m/s. The
/// core relaxes on T = ρ1 a (b − a) / μ2 = 12 s while Δt = 3.5e-5 s: an f32 velocity update
/// rounds away every increment within ±ε T/Δt ≈ 4 % of equilibrium, an f64 one does not.
const SLOW_CORE: [&str; 7] = [
    "phase.1.dynamic_viscosity_pa_s=5e-6",
    "phase.0.body_acceleration_m_s2=[2.07555e-6, 0.0]",
    "fill.0.region.upper_m=[2.5e-4, 2e-4]",
    "fill.1.region.lower_m=[0.0, 2e-4]",
    "fill.1.region.upper_m=[2.5e-4, 8e-4]",
    "fill.2.region.lower_m=[0.0, 8e-4]",
    "validation.layout.core_half_width_m=3e-4",
];
/// Analytic relaxation time of that core [s].
const SLOW_CORE_RELAXATION_S: f64 = 1000.0 * 3e-4 * 2e-4 / 5e-6;
/// How long each run of it lasts [s].
const SLOW_CORE_RUN_S: f64 = 4.0;

/// Where the slow core stands: its signed offset from the analytic core velocity and each
/// phase's relative L2 error, all relative to the walls.
#[derive(Debug)]
struct CoreState {
    core_offset: f64,
    relative_l2: [f64; 2],
}

/// Runs the slow core for [`SLOW_CORE_RUN_S`] from the analytic profile scaled by
/// `1 + start_offset`, with both walls moving at `frame_m_s` (the fluid starts in that frame).
/// Returns the state at the start and at the end.
fn slow_core_run(start_offset: f64, frame_m_s: f64) -> (CoreState, CoreState) {
    let wall = format!("[{frame_m_s:e}, 0.0]");
    let walls = [
        format!("wall.0.velocity_m_s={wall}"),
        format!("wall.1.velocity_m_s={wall}"),
    ];
    let mut overrides: Vec<&str> = SLOW_CORE.to_vec();
    overrides.extend(walls.iter().map(String::as_str));
    let case = resolve(CORE_ANNULAR_1000, &overrides);
    let (reference, _, _) = run::co_current_reference(&case).expect("a co-current case");
    assert_eq!(reference.frame_velocity_m_s, frame_m_s);
    assert!((reference.relaxation_time_s() / SLOW_CORE_RELAXATION_S - 1.0).abs() < 0.02);
    let mut s = solver::<2>(&case);
    for i in 0..s.particles.len() {
        if s.particles.kind[i] == 0 {
            let u = reference.velocity(s.particles.pos_m[1][i]).0;
            s.particles.vel_m_s[0][i] = frame_m_s + (1.0 + start_offset) * u;
        }
    }
    let state = |s: &Solver<2>| {
        let profiles = reference.profiles(&s.particles, case.dx_m);
        CoreState {
            core_offset: reference.mean_offset(&profiles)[0],
            relative_l2: reference.relative_l2(&profiles),
        }
    };
    let start = state(&s);
    while s.time_s < SLOW_CORE_RUN_S {
        s.step(SLOW_CORE_RUN_S).unwrap_or_else(|u| panic!("{u}"));
    }
    (start, state(&s))
}

/// The slow core started 1 % ahead with the walls at rest, shared by the two tests below.
fn slow_core_ahead_at_rest() -> &'static (CoreState, CoreState) {
    static RUN: std::sync::OnceLock<(CoreState, CoreState)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| slow_core_run(0.01, 0.0))
}

/// The slow tier: validation runs of minutes each (the hydrostatic tank's first 0.1 s, three
/// 4 s runs of the slow core). The default `cargo test` lists them as ignored; `.ci/run` runs
/// them after it: `cargo test --test integration -- --ignored slow_tier::`.
mod slow_tier {
    use super::*;

    #[test]
    #[ignore = "slow tier: cargo test --test integration -- --ignored slow_tier::"]
    fn hydrostatic_tank_at_1000_to_1_keeps_its_layers() {
        // The first 0.1 s of cases/hydrostatic_two_layer.toml (about 33,000 steps; the full second
        // is a documented command): the layers stay unmixed and flat, each phase's mass is exact.
        let case = resolve(
            HYDROSTATIC,
            &["time.end_s=0.1", "time.output_interval_s=0.1"],
        );
        let summary = run_scratch(&case, "hydrostatic_short").unwrap_or_else(|e| panic!("{e}"));
        for name in [
            "hydrostatic_mixed_particles",
            "hydrostatic_interface_flatness",
            "mass_water",
            "mass_light",
        ] {
            let v = entry(&summary, name);
            assert!(v.passed, "{name}: {} (tolerance {})", v.value, v.tolerance);
        }
        // Not judged at 0.1 s (the acoustic start-up has not died out), but bounded.
        let p = entry(&summary, "hydrostatic_pressure_profile").value;
        assert!(
            p < 0.05,
            "binned pressure error {p} of rho_1 g H_1 at 0.1 s"
        );
    }

    /// Issue 28 (1): started 1 % ahead (and 1 % behind), the slow core relaxes toward its own
    /// equilibrium with the analytic time constant; with f32 velocities it stayed frozen at its
    /// start. The equilibrium is measured, not assumed: relaxation is linear in the offset, so two
    /// starts give both the decay factor q over the run and the equilibrium e∞.
    #[test]
    #[ignore = "slow tier: cargo test --test integration -- --ignored slow_tier::"]
    fn a_slow_core_relaxes_with_its_analytic_time_constant() {
        let (start_a, end_a) = slow_core_ahead_at_rest();
        let (start_b, end_b) = slow_core_run(-0.01, 0.0);
        let q =
            (end_a.core_offset - end_b.core_offset) / (start_a.core_offset - start_b.core_offset);
        let equilibrium = (end_a.core_offset - q * start_a.core_offset) / (1.0 - q);
        let decay = (-SLOW_CORE_RUN_S / SLOW_CORE_RELAXATION_S).exp();
        println!(
            "slow core: decay over {SLOW_CORE_RUN_S} s {q:.4} (analytic {decay:.4}), equilibrium \
             {:+.4} %",
            100.0 * equilibrium
        );
        // Both starts, each against its own prediction: a state frozen at one start would make
        // that start its own "equilibrium" and pass alone, never both.
        for (start, end) in [(start_a, end_a), (&start_b, &end_b)] {
            let predicted = equilibrium + (start.core_offset - equilibrium) * decay;
            println!(
                "  start {:+.4} %, after {SLOW_CORE_RUN_S} s {:+.4} %, predicted {:+.4} %",
                100.0 * start.core_offset,
                100.0 * end.core_offset,
                100.0 * predicted
            );
            assert!(
                (end.core_offset - predicted).abs() < 0.001,
                "core started {:+.4} % is at {:+.4} %, the analytic time constant predicts {:+.4} %",
                100.0 * start.core_offset,
                100.0 * end.core_offset,
                100.0 * predicted
            );
        }
    }

    /// Issue 28 (2): the same case with both walls moving at −U (the core near rest in the lab
    /// frame) gives the same core and film errors as the case at rest, within 0.05 points.
    #[test]
    #[ignore = "slow tier: cargo test --test integration -- --ignored slow_tier::"]
    fn the_slow_core_is_galilean_invariant() {
        let u_core = 2.5e-5;
        let (_, rest) = slow_core_ahead_at_rest();
        let (_, moving) = slow_core_run(0.01, -u_core);
        println!("walls at rest {rest:?}, walls at -U {moving:?}");
        for (k, phase) in ["core", "film"].iter().enumerate() {
            let gap = (rest.relative_l2[k] - moving.relative_l2[k]).abs();
            assert!(
                gap < 5e-4,
                "{phase} error {:.4} % at rest, {:.4} % with the walls at -U",
                100.0 * rest.relative_l2[k],
                100.0 * moving.relative_l2[k]
            );
        }
    }

    /// Issue 31: the developing plane channel at Re_H = 80 (cases/developing_channel_re80.toml,
    /// at its coarse H/dx = 10; validation.md): with the volume relaxation (method.md D.7) the
    /// profile at the outflow threshold is within the 2 % target; without it the particles'
    /// volumes drift from the space they fill and the profile is measurably worse.
    #[test]
    #[ignore = "slow tier: cargo test --test integration -- --ignored slow_tier::"]
    fn a_developing_channel_profile_needs_the_volume_relaxation() {
        let profile = |extra: Option<&str>, tag: &str| {
            let mut overrides = vec![
                "particles.spacing_m=1e-4",
                "domain.upper_m=[6.9e-3, 5e-4]",
                "open_boundary.outflow_length_m=5e-4",
                "time.output_interval_s=0.46",
            ];
            overrides.extend(extra);
            let case = resolve("cases/developing_channel_re80.toml", &overrides);
            let summary = run_scratch(&case, tag).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                entry(&summary, "open_mass_balance").passed,
                "{tag}: mass balance"
            );
            entry(&summary, "open_profile").value
        };
        let relaxed = profile(None, "developing_relaxed");
        let drifting = profile(Some("physics.shifting={}"), "developing_drifting");
        println!(
            "developing channel profile: relaxed {relaxed:.4}, without relaxation {drifting:.4}"
        );
        assert!(
            relaxed < 0.02,
            "profile {relaxed} with the volume relaxation"
        );
        assert!(
            drifting > 1.25 * relaxed,
            "without the relaxation {drifting}, with it {relaxed}"
        );
    }

    /// The stratified pipes at their files' D/dx = 40: every entry passes (each phase's section
    /// profile and flow rate within 3 % of the Stokes reference, every window steady).
    #[test]
    #[ignore = "slow tier: cargo test --test integration -- --ignored slow_tier::"]
    fn stratified_pipes_at_1000_to_1_match_the_section_reference() {
        for file in [
            "cases/pipe/stratified_ratio1000_h03.toml",
            "cases/pipe/stratified_ratio1000_h05.toml",
        ] {
            let case = resolve(file, &[]);
            let summary = run_scratch(&case, "stratified_pipe").unwrap_or_else(|e| panic!("{e}"));
            assert!(summary.validation.len() >= 8, "{:?}", summary.validation);
            for v in &summary.validation {
                assert!(
                    v.passed,
                    "{file}: {} = {} (tolerance {})",
                    v.name, v.value, v.tolerance
                );
            }
        }
    }
}
