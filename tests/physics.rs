//! Physics and solver tests: SIMD against scalar references, conservation, thread-count
//! determinism, and the Poiseuille validation with its convergence trend.

use pipesph::boundaries::walls::{self, WallInputs};
use pipesph::case::{self, ResolvedCase};
use pipesph::diagnostics::{fluid_mass, fluid_momentum};
use pipesph::physics::rates::{compute_rates, compute_rates_scalar, prepare_records, RateInputs};
use pipesph::run::{self, poiseuille_reference, Progress, RunOptions};
use pipesph::setup;
use pipesph::solver::Solver;
use std::path::{Path, PathBuf};

const POISEUILLE_2D: &str = include_str!("../cases/poiseuille_2d.toml");
const POISEUILLE_3D: &str = include_str!("../cases/poiseuille_3d.toml");

fn resolve(text: &str, overrides: &[&str]) -> ResolvedCase {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let path = Path::new("test.toml");
    let file = case::parse(text, path, &overrides).unwrap_or_else(|e| panic!("{e}"));
    case::resolve(file, path).unwrap_or_else(|e| panic!("{e}"))
}

fn solver<const D: usize>(case: &ResolvedCase) -> Solver<D> {
    let s = setup::build::<D>(case);
    let opts = run::solver_options(case, &s);
    Solver::new(s, opts)
}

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
            p.vel_m_s[a][i] += (u * rng.next()) as f32;
        }
        p.rho_kg_m3[i] *= 1.0 + 0.002 * rng.next() as f32;
    }
    pipesph::integrate::refresh_pressure(&mut s.particles, &s.model);
}

fn simd_matches_scalar<const D: usize>(text: &str, overrides: &[&str]) {
    let case = resolve(text, overrides);
    let mut s = solver::<D>(&case);
    perturb(&mut s, 42, case.dx_m, 1e-5);
    s.build_neighbours();
    let mut records = Vec::new();
    prepare_records(&s.particles, &s.model, &mut records);
    let wall_ids: Vec<u32> = (0..s.particles.len() as u32)
        .filter(|&i| s.particles.kind[i as usize] == 1)
        .collect();
    let (mut lanes, mut scalar) = (Vec::new(), Vec::new());
    {
        let inputs = WallInputs {
            particles: &s.particles,
            records: &records,
            neighbours: s.neighbours(),
            periodicity: &s.periodicity,
            model: &s.model,
        };
        walls::wall_states(&inputs, &wall_ids, &mut lanes);
        walls::wall_states_scalar(&inputs, &wall_ids, &mut scalar);
    }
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
    let neighbours = s.neighbours().clone();
    walls::apply(&mut s.particles, &mut records, &wall_ids, &lanes);
    let inputs = RateInputs {
        particles: &s.particles,
        records: &records,
        neighbours: &neighbours,
        periodicity: &s.periodicity,
        model: &s.model,
    };
    let (mut fast, mut reference) = (Vec::new(), Vec::new());
    compute_rates(&inputs, &mut fast);
    compute_rates_scalar(&inputs, &mut reference);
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
}

#[test]
fn simd_rates_and_walls_match_scalar_reference_2d() {
    simd_matches_scalar::<2>(POISEUILLE_2D, &["particles.smoothing_length_ratio=1.3"]);
    simd_matches_scalar::<2>(POISEUILLE_2D, &["particles.smoothing_length_ratio=2.0"]);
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

#[test]
fn mass_is_exact_and_momentum_is_conserved_in_a_periodic_box() {
    let case = resolve(PERIODIC_BOX, &[]);
    let mut s = solver::<2>(&case);
    perturb(&mut s, 7, case.dx_m, 0.01);
    let mass0 = fluid_mass(&s.particles);
    let p0 = fluid_momentum(&s.particles);
    let scale: f64 = (0..s.particles.len())
        .map(|i| {
            s.particles.mass_kg[i] as f64
                * (s.particles.vel_m_s[0][i].abs() + s.particles.vel_m_s[1][i].abs()) as f64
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

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pipesph-physics-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs a Poiseuille case and returns (transient max, steady max) relative L2 errors.
fn poiseuille_errors(text: &str, overrides: &[&str], name: &str) -> (f64, f64) {
    let case = resolve(text, overrides);
    assert!(poiseuille_reference(&case).is_some());
    let options = RunOptions {
        out_dir: out_dir(name),
        threads: None,
        progress: Progress::Quiet,
    };
    let summary = run::run(&case, &options).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_dir_all(&options.out_dir);
    let get = |n: &str| {
        summary
            .validation
            .iter()
            .find(|v| v.name == n)
            .map(|v| v.value)
            .unwrap_or_else(|| panic!("no {n} in summary"))
    };
    (
        get("poiseuille_transient_max"),
        get("poiseuille_steady_max"),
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

const CO_CURRENT_1000: &str = include_str!("../cases/co_current/stacked_force1_ratio1000.toml");

#[test]
fn co_current_at_density_ratio_1000_matches_the_analytic_profiles() {
    let case = resolve(CO_CURRENT_1000, &[]);
    let options = RunOptions {
        out_dir: out_dir("cc1000"),
        threads: None,
        progress: Progress::Quiet,
    };
    let summary = run::run(&case, &options).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_dir_all(&options.out_dir);
    let entries: Vec<_> = summary
        .validation
        .iter()
        .filter(|v| v.name.starts_with("co_current_"))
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
    let options = RunOptions {
        out_dir: out_dir("cc1000_mc"),
        threads: None,
        progress: Progress::Quiet,
    };
    let result = run::run(&case, &options);
    let _ = std::fs::remove_dir_all(&options.out_dir);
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
    let text = include_str!("../cases/hydrostatic_two_layer.toml");
    let case = resolve(text, &[]);
    let s = setup::build::<2>(&case);
    let (g, h, h1, pb) = (9.81, 0.1, 0.05, 2000.0);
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
        assert!((eos.pressure(s.particles.rho_kg_m3[i]) - p as f32).abs() < 1e-3 * p as f32);
        checked += 1;
    }
    assert_eq!(checked, 1600);
}
