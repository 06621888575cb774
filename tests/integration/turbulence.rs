//! δ-LES closure (method.md G): the renormalised velocity gradient and the eddy viscosity it
//! gives, the wall's ghost velocity in it, and that a laminar case pays nothing for it.

use crate::common;
use crate::common::resolve;
use pipesph::case::{self, ResolvedCase};
use pipesph::particles::Kind;
use pipesph::solver::Solver;
use std::path::Path;

const POISEUILLE_2D: &str = include_str!("../../cases/poiseuille_2d.toml");
const LES: &str = "physics.turbulence={model=\"delta_les\"}";

fn solver(case: &ResolvedCase) -> Solver<2> {
    common::solver::<2>(case)
}

/// Gives every fluid particle u = (γ (y − H/2), 0), a shear with zero mean (the plates at
/// rest see it as a no-slip jump, which their ghost velocity carries).
fn impose_shear(s: &mut Solver<2>, rate_1_s: f64, height_m: f64) {
    let p = &mut s.particles;
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid as u8 {
            p.vel_m_s[0][i] = rate_1_s * (p.pos_m[1][i] - 0.5 * height_m);
            p.vel_m_s[1][i] = 0.0;
        }
    }
}

#[test]
fn eddy_viscosity_of_a_uniform_shear_is_exact_in_the_bulk() {
    let case = resolve(POISEUILLE_2D, &[LES]);
    let mut s = solver(&case);
    let (height, rate) = (1.0e-3, 40.0);
    impose_shear(&mut s, rate, height);
    s.build_neighbours();
    s.evaluate();
    let les = s.model.turbulence.expect("closure on");
    let support = s.model.kernel.support_m();
    let fields = s.les_fields();
    let expected = les.viscosity_scale_m2() * rate;
    let mut bulk = 0;
    for i in 0..s.particles.len() {
        let y = s.particles.pos_m[1][i];
        if s.particles.kind[i] != Kind::Fluid as u8 {
            assert_eq!(fields.eddy_viscosity_m2_s[i], 0.0, "walls carry none");
            continue;
        }
        let strain = fields.strain_rate_1_s[i] as f64;
        if y > support && y < height - support {
            bulk += 1;
            // Renormalised: exact for a linear field (f32 records, f64 sums).
            assert!(
                (strain / rate - 1.0).abs() < 1e-4,
                "‖D‖ = {strain} at y = {y}"
            );
            let nu_t = fields.eddy_viscosity_m2_s[i] as f64;
            assert!((nu_t / expected - 1.0).abs() < 1e-4, "ν_t = {nu_t}");
            let nu_d = fields.density_diffusivity_m2_s[i] as f64;
            assert!((nu_d / (les.diffusivity_scale_m2() * rate) - 1.0).abs() < 1e-4);
        } else {
            // Near a plate at rest the ghost velocity adds the no-slip jump: more strain.
            assert!(strain > 0.9 * rate, "‖D‖ = {strain} at y = {y}");
        }
    }
    assert!(bulk > 100, "{bulk} bulk particles");
}

#[test]
fn the_closure_speeds_up_the_decay_of_a_shear_wave() {
    // u = U sin(π y/H) between plates at rest, no body force, ν = 1e-9 m²/s: the laminar
    // kinetic energy decays at 2νk²; the eddy viscosity (C_S l)² |γ| ≈ 8ν at U = 0.032 m/s
    // must make the decay several times faster.
    let (height, u_peak, end_s) = (1.0e-3, 0.032, 2.0e-3);
    let base = [
        "phase.0.dynamic_viscosity_pa_s=1.0e-6",
        "phase.0.body_acceleration_m_s2=[0.0, 0.0]",
        "physics.reference_velocity_m_s=0.032",
    ];
    let decay = |les: bool| {
        let mut over: Vec<&str> = base.to_vec();
        if les {
            over.push(LES);
        }
        let mut s = solver(&resolve(POISEUILLE_2D, &over));
        let p = &mut s.particles;
        for i in 0..p.len() {
            if p.kind[i] == Kind::Fluid as u8 {
                let eta = p.pos_m[1][i] / height;
                p.vel_m_s[0][i] = u_peak * (std::f64::consts::PI * eta).sin();
            }
        }
        let energy = |s: &Solver<2>| {
            let p = &s.particles;
            (0..p.len())
                .filter(|&i| p.kind[i] == Kind::Fluid as u8)
                .map(|i| p.vel_m_s[0][i].powi(2))
                .sum::<f64>()
        };
        let e0 = energy(&s);
        while s.time_s < end_s {
            s.step(end_s).unwrap();
        }
        1.0 - energy(&s) / e0
    };
    let laminar = decay(false);
    eprintln!("laminar {laminar}");
    let les = decay(true);
    assert!(
        les > 3.0 * laminar && les > 0.0,
        "kinetic-energy decay over {end_s} s: laminar {laminar:.3e}, with the closure {les:.3e}"
    );
}

#[test]
fn a_laminar_case_runs_no_closure_pass() {
    let case = resolve(POISEUILLE_2D, &[]);
    let mut s = solver(&case);
    assert!(s.model.turbulence.is_none());
    for _ in 0..5 {
        s.step(1.0).unwrap();
    }
    assert_eq!(s.stage_times.turbulence_s, 0.0);
    assert!(s.les_fields().eddy_viscosity_m2_s.is_empty());
}

#[test]
fn bad_closure_constants_are_refused_with_the_key() {
    for (set, key) in [
        (
            "physics.turbulence={model=\"delta_les\",smagorinsky_constant=-0.1}",
            "physics.turbulence.smagorinsky_constant",
        ),
        (
            "physics.turbulence={model=\"delta_les\",filter_length_ratio=0.0}",
            "physics.turbulence.filter_length_ratio",
        ),
    ] {
        let path = Path::new("test.toml");
        let file = case::parse(POISEUILLE_2D, path, &[set.to_string()]).unwrap();
        let err = case::resolve(file, path).unwrap_err().to_string();
        assert!(err.contains(key), "{err}");
    }
}

/// Runs `cases/turbulent_pipe/ratio_3.toml` with the stability map's coarse overrides
/// (D/dx = 20) to t = 0.2 s on one thread, plus `extra` overrides; returns the parsed
/// `summary.json` and its text.
fn run_coarse_ratio_3(name: &str, extra: &[&str]) -> (serde_json::Value, String) {
    let case = common::repo().join("cases/turbulent_pipe/ratio_3.toml");
    let out = common::unique_dir("turbulence", name);
    let (case_s, out_s) = (case.display().to_string(), out.display().to_string());
    let mut args = vec!["run", &case_s, "--out", &out_s, "--quiet", "--threads", "1"];
    for s in [
        "particles.spacing_m=0.01",
        "open_boundary.outflow_length_m=0.05",
        "domain.upper_m=[1.05,0.2]",
        "time.end_s=0.2",
        "time.output_interval_s=0.2",
        "validation.steady_from_s=0.1",
        "output.snapshots=false",
        "output.charts=false",
    ]
    .iter()
    .chain(extra)
    {
        args.extend(["--set", s]);
    }
    common::pipesph(&args).expect_code(0);
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    (serde_json::from_str(&text).unwrap(), text)
}

/// The log-law wall function on the same coarse pipe (first particle at y⁺ ≈ 380): the wall
/// stress it applies is of the order of Dean's, so the mean pressure gradient is too. With the
/// no-slip wall the first layer's eddy viscosity enters the wall pairs at full strength and the
/// same run measures 18 times Dean's gradient and 0.055 ½ρU² of pressure noise (docs/notebook/turbulent_pipe.md
/// "Wall function"); with the wall function 0.63 times and 0.005 ½ρU².
#[test]
fn the_wall_function_puts_the_coarse_pipes_pressure_gradient_near_deans() {
    let (summary, text) = run_coarse_ratio_3(
        "wall_function3",
        &["physics.wall_function={kind=\"log_law\"}"],
    );
    assert_eq!(summary["status"], "completed", "{text}");
    let open = &summary["open_boundary"];
    assert_eq!(open["wall_crossings_max"].as_u64(), Some(0), "{open:#}");
    let gradient = summary["turbulence_reference"]["pressure_gradient_ratio"]
        .as_f64()
        .unwrap();
    assert!(gradient.abs() < 3.0, "dp/dx over Dean's = {gradient}");
    let noise = open["pressure_fluctuation_rms_over_dynamic"]
        .as_f64()
        .unwrap();
    assert!(noise < 0.02, "p' RMS over ½ρU² = {noise}");
}

/// CI smoke version of `cases/turbulent_pipe/ratio_3.toml` (issue #5): the case file with
/// the stability map's coarse overrides (D/dx = 20, `cases/studies/stability_turbulent.toml`)
/// to t = 0.2 s, half a flow-through of the fluid region, δ-LES on. It must complete with no
/// particle beyond a wall, the outflow zone within the paper's 1.5 U_in (Fig. 6), and the
/// particle count steady; the mass balance is not judged, the run is still the start-up.
#[test]
fn coarse_ratio_3_turbulent_pipe_runs_stably() {
    let (summary, text) = run_coarse_ratio_3("smoke3", &[]);
    assert_eq!(summary["status"], "completed", "{text}");
    let open = &summary["open_boundary"];
    assert_eq!(open["wall_crossings_max"].as_u64(), Some(0), "{open:#}");
    assert!(open["first_wall_crossing"].is_null(), "{open:#}");
    let speed = open["outflow_speed_ratio_max"].as_f64().unwrap();
    assert!(
        speed > 0.5 && speed <= 1.5,
        "outflow max |u|/U_in = {speed}"
    );
    let drift = open["particle_count_steady_drift_max"].as_f64().unwrap();
    assert!(drift < 0.01, "particle count drift {drift}");
    let rms = open["pressure_fluctuation_rms_pa"].as_f64().unwrap();
    assert!(rms.is_finite() && rms > 0.0, "pressure fluctuation {rms}");
    // The total is the sample-weighted RMS of the three zones, so it lies between them.
    let by_zone = &open["pressure_fluctuation_rms_by_zone_pa"];
    let zones: Vec<f64> = ["inflow", "buffer", "first_height"]
        .iter()
        .map(|z| by_zone[z].as_f64().unwrap_or(f64::NAN))
        .collect();
    assert!(
        zones.iter().all(|z| z.is_finite() && *z > 0.0),
        "{by_zone:#}"
    );
    let (lo, hi) = zones
        .iter()
        .fold((f64::MAX, 0.0f64), |(lo, hi), &z| (lo.min(z), hi.max(z)));
    assert!(
        lo <= rms * (1.0 + 1e-9) && rms <= hi * (1.0 + 1e-9),
        "{rms} not within {zones:?}"
    );
}
