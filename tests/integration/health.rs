//! The per-step health checks of issue 7 that need a running solver: a particle inside a wall
//! and the particle count of an open-boundary run (NaN, density and domain checks are covered
//! by `tests/integration/cli.rs` and `tests/integration/physics.rs`).

use crate::common::{resolve, solver};
use pipesph::particles::Kind;

const POISEUILLE_2D: &str = include_str!("../../cases/poiseuille_2d.toml");
const CHANNEL: &str = include_str!("../../cases/channel_inflow_outflow.toml");
const PIPE: &str = include_str!("../../cases/pipe/hagen_poiseuille.toml");

/// Moves the fluid particle nearest the lower wall to `depth_m` below the wall's surface
/// (y = 0); returns its stable id.
fn push_into_lower_wall(s: &mut pipesph::solver::Solver<2>, depth_m: f64) -> i64 {
    let p = &mut s.particles;
    let i = (0..p.len())
        .filter(|&i| p.kind[i] == Kind::Fluid as u8)
        .min_by(|&a, &b| p.pos_m[1][a].total_cmp(&p.pos_m[1][b]))
        .expect("a fluid particle");
    p.pos_m[1][i] = -depth_m;
    p.vel_m_s[1][i] = 0.0;
    p.id[i]
}

#[test]
fn a_particle_beyond_a_wall_surface_stops_the_step_with_its_id_and_face() {
    let case = resolve(POISEUILLE_2D, &[]);
    let dx = case.file.particles.spacing_m;
    let mut s = solver::<2>(&case);
    s.step(f64::INFINITY).expect("a healthy first step");
    // A quarter spacing into the wall: inside the domain grown by the wall layers, so only the
    // wall check can see it.
    let id = push_into_lower_wall(&mut s, 0.25 * dx);
    let u = s.step(f64::INFINITY).expect_err("the wall check must trip");
    assert_eq!(u.particle_id, id, "{u}");
    assert_eq!(u.field, "pos_m", "{u}");
    assert!(u.value < 0.0, "{u}");
    assert_eq!(u.reason, "inside the wall on face y-", "{u}");
    assert_eq!(u.step, 2);
}

#[test]
fn with_the_wall_check_off_the_same_particle_does_not_stop_the_run() {
    let case = resolve(POISEUILLE_2D, &["health.stop_on_wall_penetration=false"]);
    let dx = case.file.particles.spacing_m;
    let mut s = solver::<2>(&case);
    s.step(f64::INFINITY).expect("a healthy first step");
    push_into_lower_wall(&mut s, 0.25 * dx);
    s.step(f64::INFINITY)
        .expect("no stop: the crossing is left to the validation");
}

#[test]
fn an_open_boundary_count_outside_its_band_stops_the_run_with_the_count() {
    // A healthy channel's count moves by a few particles as rows enter and leave: a band of
    // 1e-9 must trip at the first change, and name the count.
    let case = resolve(CHANNEL, &["health.max_particle_count_drift=1e-9"]);
    let mut s = solver::<2>(&case);
    let n0 = s
        .particles
        .kind
        .iter()
        .filter(|&&k| k != Kind::Wall as u8)
        .count();
    let u = loop {
        match s.step(f64::INFINITY) {
            Ok(()) => assert!(s.step < 20_000, "the count never changed"),
            Err(u) => break u,
        }
    };
    assert_eq!(u.field, "particle_count", "{u}");
    assert_eq!(u.particle_id, -1, "{u}");
    assert_ne!(u.value, n0 as f64, "{u}");
    assert!(u.reason.contains("drifted"), "{u}");
    // The default band lets the same steps through.
    let case = resolve(CHANNEL, &[]);
    let mut s = solver::<2>(&case);
    for _ in 0..u.step {
        s.step(f64::INFINITY).expect("within the default band");
    }
}

#[test]
fn a_count_drift_band_outside_0_1_is_refused_with_the_key() {
    for bad in ["0", "1", "-0.1", "nan"] {
        let over = format!("health.max_particle_count_drift={bad}");
        let path = std::path::Path::new("test.toml");
        let file = pipesph::case::parse(CHANNEL, path, std::slice::from_ref(&over));
        let err = file
            .and_then(|f| pipesph::case::resolve(f, path))
            .expect_err(&over)
            .to_string();
        assert!(
            err.contains("health.max_particle_count_drift") && err.contains("test.toml"),
            "{over}: {err}"
        );
    }
}

/// Moves the fluid particle farthest from the pipe's axis radially to `beyond_m` outside its
/// wall surface r = R, at rest; returns its stable id.
fn push_into_the_pipe_wall(
    s: &mut pipesph::solver::Solver<3>,
    radius_m: f64,
    beyond_m: f64,
) -> i64 {
    let p = &mut s.particles;
    let r = |p: &pipesph::particles::Particles<3>, i: usize| p.pos_m[1][i].hypot(p.pos_m[2][i]);
    let i = (0..p.len())
        .filter(|&i| p.kind[i] == Kind::Fluid as u8)
        .max_by(|&a, &b| r(p, a).total_cmp(&r(p, b)))
        .expect("a fluid particle");
    let scale = (radius_m + beyond_m) / r(p, i);
    for a in 1..3 {
        p.pos_m[a][i] *= scale;
        p.vel_m_s[a][i] = 0.0;
    }
    p.id[i]
}

#[test]
fn a_particle_half_a_spacing_beyond_a_pipe_wall_stops_the_step() {
    // The pipe's axis is y = z = 0 in this case. A lattice resolves the round surface to about
    // half a spacing (method.md E.1): a tenth of a spacing beyond r = R passes, more than half
    // a spacing stops the step with the particle and the reason.
    let case = resolve(PIPE, &[]);
    let (dx, radius) = (case.file.particles.spacing_m, 5.0e-4);
    let mut s = solver::<3>(&case);
    s.step(f64::INFINITY).expect("a healthy first step");
    push_into_the_pipe_wall(&mut s, radius, 0.1 * dx);
    s.step(f64::INFINITY)
        .expect("a tenth of a spacing is within the staircase");
    let id = push_into_the_pipe_wall(&mut s, radius, 0.6 * dx);
    let u = s.step(f64::INFINITY).expect_err("the wall check must trip");
    assert_eq!(u.particle_id, id, "{u}");
    assert_eq!(u.field, "pos_m", "{u}");
    assert!(u.value > radius + 0.5 * dx, "{u}");
    assert!(u.reason.starts_with("inside the pipe wall"), "{u}");
}
