//! The log-law wall function (method.md J.4, `physics.wall_function`): Spalding's law and its
//! inversion, the laminar limit on the Poiseuille case, the wall stress of a high-Reynolds
//! plug flow, the untouched default path, and the refused inputs.

use crate::common;
use crate::common::{pipesph, repo, resolve};
use pipesph::particles::Kind;
use pipesph::physics::wall_function::Spalding;
use pipesph::run;
use pipesph::solver::Solver;

const POISEUILLE_2D: &str = include_str!("../../cases/poiseuille_2d.toml");
const LOG_LAW: &str = "physics.wall_function={kind=\"log_law\"}";
const EXIT_BAD_INPUT: i32 = 2;

// ---------------------------------------------------------------------------------------------
// (a) The law.

#[test]
fn spalding_is_linear_in_the_sublayer() {
    let law = Spalding::default();
    for y_plus in [1e-9, 1e-6, 1e-3, 0.1, 0.5, 0.99] {
        let u_plus = law.u_plus(y_plus);
        assert!(
            (u_plus / y_plus - 1.0).abs() < 0.01,
            "u+ = {u_plus} at y+ = {y_plus}"
        );
    }
    // Laminar limit of the wall viscosity ratio y+/u+.
    assert_eq!(law.wall_viscosity_ratio(0.0), 1.0);
    assert!((law.wall_viscosity_ratio(1e-8) - 1.0).abs() < 1e-12);
}

#[test]
fn spalding_follows_the_log_law_far_from_the_wall() {
    let law = Spalding::default();
    let (kappa, b) = (law.von_karman_constant, law.log_law_intercept);
    for y_plus in [1e3f64, 1e4, 1e6] {
        let log_law = y_plus.ln() / kappa + b;
        let u_plus = law.u_plus(y_plus);
        eprintln!("y+ = {y_plus:e}: Spalding u+ = {u_plus:.4}, log law {log_law:.4}");
        assert!(
            (u_plus / log_law - 1.0).abs() < 0.02,
            "u+ = {u_plus} against the log law {log_law} at y+ = {y_plus}"
        );
    }
}

#[test]
fn spalding_inversion_round_trips_from_tiny_to_huge_y_plus() {
    let law = Spalding {
        von_karman_constant: 0.384,
        log_law_intercept: 4.3,
    };
    for u_plus in [0.0, 1e-4, 0.5, 3.0, 11.0, 20.0, 35.0, 60.0] {
        let back = law.u_plus(law.y_plus(u_plus));
        assert!(
            (back - u_plus).abs() <= 1e-10 * u_plus.max(1.0),
            "u+ {u_plus} → y+ → {back}"
        );
    }
    for k in -12..=12 {
        let y_plus = 10f64.powi(k);
        let u_plus = law.u_plus(y_plus);
        let back = law.y_plus(u_plus);
        assert!(
            u_plus.is_finite() && (back / y_plus - 1.0).abs() < 1e-9,
            "y+ {y_plus:e} → u+ {u_plus} → {back:e}"
        );
        // The Reynolds-number form: u+ y+(u+) = Re_y, with y+/u+ its viscosity ratio.
        let reynolds = 10f64.powi(k);
        let u = law.u_plus_from_reynolds(reynolds);
        assert!(
            ((u * law.y_plus(u)) / reynolds - 1.0).abs() < 1e-9,
            "Re {reynolds:e}"
        );
        let ratio = law.wall_viscosity_ratio(reynolds);
        assert!(ratio >= 1.0 && (ratio / (law.y_plus(u) / u) - 1.0).abs() < 1e-9);
    }
}

#[test]
fn friction_velocity_is_safe_at_rest_and_matches_the_law() {
    let law = Spalding::default();
    let nu = 1e-6;
    assert_eq!(law.friction_velocity(0.0, 1e-3, nu), 0.0);
    // The turbulent pipe's first particle (method.md J.1): 2 m/s at 0.5 mm.
    for (speed, y) in [(2.0, 5e-4), (1e-9, 5e-4), (50.0, 1.0)] {
        let u_tau = law.friction_velocity(speed, y, nu);
        let (u_plus, y_plus) = (speed / u_tau, y * u_tau / nu);
        assert!(
            (law.y_plus(u_plus) / y_plus - 1.0).abs() < 1e-9,
            "|u_t| = {speed}, y = {y}: u_τ = {u_tau}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// (b) The laminar limit: Poiseuille, first particle at y+ ≈ 1e-7.

/// Relative L2 errors of the Poiseuille profile with `overrides` against the series solution,
/// during the start-up (t = 0.1 s, u at 0.6 of its final value) and at the end (t = 1 s).
fn poiseuille_errors(overrides: &[&str]) -> (f64, f64) {
    let case = resolve(POISEUILLE_2D, overrides);
    let (reference, _) = run::poiseuille_reference(&case).expect("a Poiseuille case");
    let mut s = common::solver::<2>(&case);
    let mut error_at = |t_s: f64| {
        while s.time_s < t_s {
            s.step(t_s).unwrap_or_else(|u| panic!("{u:?}"));
        }
        reference.relative_l2(&reference.profile(&s.particles, case.dx_m), s.time_s)
    };
    let transient = error_at(0.1);
    (transient, error_at(case.file.time.end_s))
}

#[test]
fn in_the_sublayer_the_wall_function_is_the_no_slip_wall() {
    let (t_off, s_off) = poiseuille_errors(&[]);
    let (t_on, s_on) = poiseuille_errors(&[LOG_LAW]);
    eprintln!(
        "Poiseuille 2D, 40 across: no-slip {t_off:.4e} at 0.1 s, {s_off:.4e} at 1 s; \
         log law {t_on:.4e} at 0.1 s, {s_on:.4e} at 1 s"
    );
    // The case's own targets (tests/integration/physics.rs), and within a quarter of the no-slip errors.
    assert!(s_on <= 0.01 && t_on <= 0.03, "{s_on} {t_on}");
    assert!(
        (s_on - s_off).abs() <= 0.25 * s_off && (t_on - t_off).abs() <= 0.25 * t_off,
        "steady {s_on} vs {s_off}, transient {t_on} vs {t_off}"
    );
}

// ---------------------------------------------------------------------------------------------
// (c) The wall stress at a high Reynolds number.

/// The Poiseuille channel (Δx = 25 µm, H = 1 mm) with ν = 1e-9 m²/s and no body force: a
/// plug of 1 m/s puts the first particle at y+ ≈ 570.
const PLUG: [&str; 3] = [
    "phase.0.dynamic_viscosity_pa_s=1.0e-6",
    "phase.0.body_acceleration_m_s2=[0.0, 0.0]",
    "physics.reference_velocity_m_s=1.0",
];

/// The Poiseuille channel without its validation (the Couette variant moves one wall, where
/// the Poiseuille reference does not hold and is refused).
fn channel_without_validation() -> &'static str {
    POISEUILLE_2D
        .split("\n[validation]")
        .next()
        .expect("a case text")
}

/// One evaluation of a uniform velocity (U, 0) in the fluid, at rest density.
fn plug_rates(overrides: &[&str], speed_m_s: f32) -> Solver<2> {
    let mut s = common::solver::<2>(&resolve(channel_without_validation(), overrides));
    let p = &mut s.particles;
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid as u8 {
            p.vel_m_s[0][i] = speed_m_s as f64;
        }
    }
    s.build_neighbours();
    s.evaluate();
    s
}

#[test]
fn a_plug_flow_feels_the_log_law_wall_stress() {
    fn with<'a>(extra: &[&'a str]) -> Vec<&'a str> {
        let mut v = PLUG.to_vec();
        v.push(LOG_LAW);
        v.extend_from_slice(extra);
        v
    }
    let (fast, slow) = (1.0f32, 1e-9f32);
    let s = plug_rates(&with(&[]), fast);
    let laminar = plug_rates(&with(&[]), slow);
    let law = s.model.wall_function.as_ref().expect("on").law;
    let (dx, support, height) = (s.model.dx_m, s.model.kernel.support_m(), 1.0e-3);
    let length = 2.5e-4;
    let nu = s.model.viscosity(0) as f64 / 1000.0;
    let p = &s.particles;
    // Σ_i V_i a_x,i / u_τ,i² over the lower band: −(wall length) when each particle's share
    // of the wall stress is ρ u_τ² (the column identity of the module docs).
    let (mut column, mut first_layer) = (0.0, Vec::new());
    for i in 0..p.len() {
        if p.kind[i] != Kind::Fluid as u8 {
            continue;
        }
        let y = p.pos_m[1][i];
        let wall_distance = y.min(height - y);
        let a = s.rates()[i].acc;
        if wall_distance >= support {
            assert_eq!(a, [0.0, 0.0], "a bulk particle at y = {y} feels the wall");
            continue;
        }
        assert_eq!(a[1], 0.0, "the wall stress is tangential: {a:?}");
        if wall_distance > support - dx {
            // The nearest wall particle sits at (or beyond) the edge of the support.
            assert!(a[0] <= 0.0, "{a:?} at y = {y}");
            continue;
        }
        assert!(
            a[0] < 0.0,
            "the wall stress must oppose the flow: {a:?} at y = {y}"
        );
        // Per particle: the ratio to the laminar limit is the law's y+/u+ at Re_y = y U/ν.
        let ratio = (a[0] / fast) as f64 / (laminar.rates()[i].acc[0] / slow) as f64;
        let expected = law.wall_viscosity_ratio(wall_distance * fast as f64 / nu);
        assert!(
            (ratio / expected - 1.0).abs() < 1e-4,
            "y = {y}: y+/u+ {ratio} against the law's {expected}"
        );
        let u_tau = law.friction_velocity(fast as f64, wall_distance, nu);
        if y < 0.5 * height {
            column += p.mass_kg[i] as f64 / p.rho_kg_m3[i] * a[0] as f64 / (u_tau * u_tau);
        }
        if wall_distance < dx {
            // J.4's simple form: −τ_w/(ρ Δx) on the first layer, up to a factor of order 1.
            first_layer.push((
                a[0] as f64 * dx / (u_tau * u_tau),
                wall_distance * u_tau / nu,
            ));
        }
    }
    let share = -column / length;
    let (scaled, y_plus) = first_layer[0];
    eprintln!(
        "plug 1 m/s, ν = 1e-9: Σ V a/u_τ² = {share:.4} × wall length; first layer \
         a Δx/u_τ² = {scaled:.4} at y+ = {y_plus:.1}"
    );
    // Without the factor 2 of the module docs the share would be ½.
    assert!((share - 1.0).abs() < 0.03, "wall stress share {share}");
    assert_eq!(first_layer.len(), 20, "both walls' first layers");
    for &(scaled, y_plus) in &first_layer {
        assert!((-1.0..=-0.7).contains(&scaled), "a Δx/u_τ² = {scaled}");
        assert!(
            y_plus > 100.0,
            "y+ = {y_plus}: the case must be in the log layer"
        );
    }

    // With the δ-LES closure: the eddy viscosity the ghost velocity's jump gives the
    // near-wall particles enters no wall pair (τ_w is the total wall stress), so the rates are
    // those without the closure, bit for bit; without the wall function it stiffens the
    // no-slip wall term.
    let les = "physics.turbulence={model=\"delta_les\"}";
    let closure = plug_rates(&with(&[les]), fast);
    let nu_t_max = closure
        .les_fields()
        .eddy_viscosity_m2_s
        .iter()
        .fold(0.0f32, |m, &x| m.max(x));
    assert!(nu_t_max as f64 > 10.0 * nu, "ν_t = {nu_t_max}");
    assert_eq!(closure.rates(), s.rates());
    let no_slip = plug_rates(&PLUG, fast);
    let no_slip_les = plug_rates(&[&PLUG[..], &[les]].concat(), fast);
    assert_ne!(no_slip.rates(), no_slip_les.rates());

    // A lid moving with the plug: no slip relative to it, no stress from it.
    let couette = plug_rates(&with(&["wall.1.velocity_m_s=[1.0, 0.0]"]), fast);
    let p = &couette.particles;
    for i in 0..p.len() {
        let y = p.pos_m[1][i];
        if p.kind[i] == Kind::Fluid as u8 && y > 0.5 * height {
            assert_eq!(couette.rates()[i].acc, [0.0, 0.0], "y = {y}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// (d) The default path.

/// Deterministic small velocity noise on the fluid, then `steps` steps.
fn noisy_run(overrides: &[&str], steps: usize) -> Solver<2> {
    let mut s = common::solver::<2>(&resolve(POISEUILLE_2D, overrides));
    let p = &mut s.particles;
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid as u8 {
            let phase = i as f64 * 0.618_034;
            p.vel_m_s[0][i] += 2e-6 * phase.sin();
            p.vel_m_s[1][i] += 2e-6 * (1.7 * phase).cos();
        }
    }
    for _ in 0..steps {
        s.step(1.0).unwrap();
    }
    s
}

fn acceleration_bits(s: &Solver<2>) -> Vec<[u32; 2]> {
    s.rates().iter().map(|r| r.acc.map(f32::to_bits)).collect()
}

#[test]
fn the_default_is_the_no_slip_path_bit_for_bit() {
    let default = noisy_run(&[], 10);
    let explicit = noisy_run(&["physics.wall_function={kind=\"none\"}"], 10);
    assert!(default.model.wall_function.is_none());
    assert_eq!(acceleration_bits(&default), acceleration_bits(&explicit));
    // With the law on, particles without a wall neighbour see exactly the same rates in the
    // first evaluation; those with one do not.
    let mut off = noisy_run(&[], 0);
    let mut on = noisy_run(&[LOG_LAW], 0);
    off.build_neighbours();
    off.evaluate();
    on.build_neighbours();
    on.evaluate();
    let p = &on.particles;
    let (mut same, mut changed) = (0, 0);
    for i in 0..p.len() {
        if p.kind[i] != Kind::Fluid as u8 {
            continue;
        }
        let walled = on
            .neighbours()
            .row(i)
            .iter()
            .any(|&j| p.kind[j as usize] == Kind::Wall as u8);
        let (a, b) = (on.rates()[i], off.rates()[i]);
        if walled {
            changed += usize::from(a != b);
        } else {
            assert_eq!(a, b, "particle {i} has no wall neighbour");
            same += 1;
        }
    }
    assert!(
        same > 0 && changed > 0,
        "{same} unchanged, {changed} changed"
    );
}

// ---------------------------------------------------------------------------------------------
// (e) Bad input, through the binary.

fn check(sets: &[&str]) -> common::Run {
    let case = repo().join("cases").join("poiseuille_2d.toml");
    let case = case.to_string_lossy().into_owned();
    let mut args = vec!["check", case.as_str()];
    for s in sets {
        args.extend(["--set", s]);
    }
    pipesph(&args)
}

#[test]
fn bad_wall_function_and_closure_inputs_are_refused() {
    let shown = "poiseuille_2d.toml";
    check(&[LOG_LAW]).expect_code(0);
    check(&[LOG_LAW, "wall=[]"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[shown, "physics.wall_function", "wall"]);
    for (set, key) in [
        (
            "physics.wall_function={kind=\"log_law\",von_karman_constant=0.7}",
            "physics.wall_function.von_karman_constant",
        ),
        (
            "physics.wall_function={kind=\"log_law\",von_karman_constant=0.2}",
            "physics.wall_function.von_karman_constant",
        ),
        (
            "physics.wall_function={kind=\"log_law\",log_law_intercept=-1.0}",
            "physics.wall_function.log_law_intercept",
        ),
        (
            "physics.wall_function={kind=\"log_law\",log_law_intercept=12.0}",
            "physics.wall_function.log_law_intercept",
        ),
        (
            "physics.turbulence={model=\"delta_les\",smagorinsky_constant=1.5}",
            "physics.turbulence.smagorinsky_constant",
        ),
        (
            "physics.turbulence={model=\"delta_les\",diffusivity_constant=0.0}",
            "physics.turbulence.diffusivity_constant",
        ),
    ] {
        check(&[set])
            .expect_code(EXIT_BAD_INPUT)
            .expect_error(&[shown, key, "must lie in"]);
    }
    check(&["physics.wall_function={kind=\"log_law\",kappa=0.4}"])
        .expect_code(EXIT_BAD_INPUT)
        .expect_error(&[shown, "kappa"]);
}
