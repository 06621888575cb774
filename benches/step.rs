//! Benchmark of one full time step (`Solver::step`: Verlet-skin check, [Morton sort +]
//! neighbour rebuild when the skin is used up, two evaluations, predictor, corrector, health
//! check).
//!
//! * `poiseuille_2d`: `cases/poiseuille_2d.toml` refined to Δx = 2.5 µm (400 particles
//!   across the 1 mm gap, 250 spacings along the periodic x axis): 100 000 fluid + 1 500 wall
//!   particles, on 1 and 2 threads.
//! * `poiseuille_3d`: `cases/poiseuille_3d.toml` widened to 33 spacings along the periodic x
//!   and z axes (33 × 40 × 33 at Δx = 25 µm): 43 560 fluid + 6 534 wall particles, on 1 and
//!   2 threads.
//!
//! * `pipe_3d`: `cases/pipe/hagen_poiseuille.toml` at Δx = 25 µm (R = 20 Δx), 30 spacings
//!   along the periodic x axis: 37 920 fluid + 12 000 wall particles (49 920; the plates have
//!   50 094), for the cost of a pipe step per particle.
//!
//! * `co_current_2d`: the two-phase 1:1000 stacked case
//!   (`cases/co_current/stacked_force1_ratio1000.toml`) at the 2D Poiseuille bench's
//!   resolution and size, for the cost of a multiphase step against `poiseuille_2d`.
//! * `poiseuille_2d_no_shifting`: `poiseuille_2d` with `physics.shifting.kind = "none"`, for
//!   the cost of particle shifting (its sums ride in the first rate pass of each step).
//! * `poiseuille_2d_shift_interval_4`: `poiseuille_2d` with `physics.shifting.interval_steps =
//!   4`; a sample is the four steps of one shifting cycle (items: particles × 4).
//!
//! * `channel_open_2d`: `cases/channel_inflow_outflow.toml` (inflow, buffer, outflow, uniform
//!   inflow) refined to Δx = 62.5 µm (160 across, 596 spacings along x, zones kept at 4, 20
//!   and 5 spacings): 95 360 fluid-like + 3 576 wall particles; `channel_periodic_2d` is the
//!   same channel with a periodic x axis and no open boundary, for the cost of the open
//!   boundaries per particle (target: at most 15 % more). Both are warmed up for 200 steps
//!   so the inflow has spawned and the outlet deleted particles.
//!
//! Each Poiseuille case has a `_rebuild` twin with `numerics.neighbour_skin_ratio = 0`: rows rebuilt every
//! step, the store re-sorted one step in 20 (the median is a step without the sort, the mean
//! includes it). With the default skin these slow flows (u·Δt ~ 1e-5 Δx) never rebuild while
//! benched, so the plain benches measure the step without the neighbour stage.
//!
//! Items = particles (walls included) per step, so the throughput is particle-steps per
//! second; per core = total / threads. Each sample is one step.
//!
//! After the benches, `cargo bench --bench step` also prints the share of each stage
//! (`Solver::stage_times`) over `PIPESPH_STAGE_STEPS` steps (default 50; 0 skips it) per case
//! and thread count.

mod common;

use common::{pool, THREADS};
use divan::counter::ItemsCount;
use divan::Bencher;
use pipesph::solver::{Solver, StageTimes};
use std::path::Path;
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

fn main() {
    divan::main();
    let args: Vec<String> = std::env::args().collect();
    let benching =
        args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test" || a == "--list");
    let steps = std::env::var("PIPESPH_STAGE_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(50usize);
    if benching && steps > 0 {
        stage_breakdown(steps);
    }
}

/// The 2D Poiseuille case.
const POISEUILLE_2D: &str = include_str!("../cases/poiseuille_2d.toml");

/// Overrides for the 2D step: Δx = 2.5 µm, x = 250 Δx (periodic), y = the 1 mm gap.
const OVERRIDES_2D: &[&str] = &[
    "particles.spacing_m=2.5e-6",
    "domain.upper_m=[6.25e-4, 1.0e-3]",
];

/// The 3D Poiseuille case (periodic in x and z).
const POISEUILLE_3D: &str = include_str!("../cases/poiseuille_3d.toml");

/// Overrides for the 3D step: Δx = 25 µm as in the case file, x and z = 33 Δx (periodic).
const OVERRIDES_3D: &[&str] = &["domain.upper_m=[8.25e-4, 1.0e-3, 8.25e-4]"];

/// Steps taken when a fixture is built (grows every buffer; the first step also sorts).
const WARM_STEPS: usize = 2;

fn solver<const D: usize>(name: &str, text: &str, overrides: &[&str]) -> Solver<D> {
    let path = Path::new(name);
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let file = pipesph::case::parse(text, path, &overrides).expect("the case parses");
    let case = pipesph::case::resolve(file, path).expect("the case resolves");
    assert_eq!(case.dimension, D);
    let setup = pipesph::setup::build::<D>(&case);
    let options = pipesph::run::solver_options(&case, &setup);
    let mut solver = Solver::new(setup, options);
    for _ in 0..WARM_STEPS {
        solver.step(f64::INFINITY).expect("the state stays healthy");
    }
    solver
}

/// The two-phase 1:1000 stacked co-current case.
const CO_CURRENT_2D: &str = include_str!("../cases/co_current/stacked_force1_ratio1000.toml");

/// The two layers over the widened domain (phase 1 below y = 0.5 mm).
const CO_CURRENT_FILLS: &[&str] = &[
    "fill.0.region={ shape = \"box\", lower_m = [0.0, 0.0], upper_m = [6.25e-4, 5.0e-4] }",
    "fill.1.region={ shape = \"box\", lower_m = [0.0, 5.0e-4], upper_m = [6.25e-4, 1.0e-3] }",
];

/// The laminar open channel.
const CHANNEL_2D: &str = include_str!("../cases/channel_inflow_outflow.toml");

/// The channel at Δx = 62.5 µm with the zones kept at 4, 20 and 5 spacings.
const CHANNEL_OVERRIDES: &[&str] = &[
    "particles.spacing_m=6.25e-5",
    "open_boundary.buffer_length_m=1.25e-3",
    "open_boundary.outflow_length_m=3.125e-4",
];

/// The same channel periodic in x: the case without its `[open_boundary]` tables and
/// validation.
fn periodic_channel_text() -> String {
    let head = CHANNEL_2D
        .split("[open_boundary]")
        .next()
        .expect("case head");
    let physics = CHANNEL_2D.find("[physics]").expect("a [physics] table");
    let tail = &CHANNEL_2D[physics..];
    let tail = tail.split("[validation]").next().expect("case tail");
    format!("{head}{tail}")
}

/// Steps taken before the channel benches (the zones exchange particles).
const CHANNEL_WARM_STEPS: usize = 200;

/// Override that switches particle shifting off.
const NO_SHIFTING: &str = "physics.shifting.kind=none";

/// Steps from one shift to the next in the `_shift_interval_4` bench.
const SHIFT_INTERVAL_STEPS: usize = 4;

/// Override that shifts every [`SHIFT_INTERVAL_STEPS`] steps.
const SHIFT_INTERVAL: &str = "physics.shifting.interval_steps=4";

/// Override that turns the Verlet skin off: neighbour rows are rebuilt every step.
const NO_SKIN: &str = "numerics.neighbour_skin_ratio=0.0";

fn with(overrides: &[&'static str], rebuild: bool) -> Vec<&'static str> {
    let mut v = overrides.to_vec();
    if rebuild {
        v.push(NO_SKIN);
    }
    v
}

/// The 2D solver; `rebuild` turns the skin off.
fn solver_2d(rebuild: bool) -> &'static Mutex<Solver<2>> {
    static SKIN: OnceLock<Mutex<Solver<2>>> = OnceLock::new();
    static REBUILD: OnceLock<Mutex<Solver<2>>> = OnceLock::new();
    let cell = if rebuild { &REBUILD } else { &SKIN };
    cell.get_or_init(|| {
        let o = with(OVERRIDES_2D, rebuild);
        Mutex::new(solver("cases/poiseuille_2d.toml", POISEUILLE_2D, &o))
    })
}

/// The 2D two-phase solver at the 2D Poiseuille bench's resolution and size.
fn solver_co_current() -> &'static Mutex<Solver<2>> {
    static CELL: OnceLock<Mutex<Solver<2>>> = OnceLock::new();
    CELL.get_or_init(|| {
        let mut o = with(OVERRIDES_2D, false);
        o.extend(CO_CURRENT_FILLS);
        Mutex::new(solver(
            "cases/co_current/stacked_force1_ratio1000.toml",
            CO_CURRENT_2D,
            &o,
        ))
    })
}

/// The 2D Poiseuille solver with one more override.
fn solver_2d_with(
    cell: &'static OnceLock<Mutex<Solver<2>>>,
    extra: &'static str,
) -> &'static Mutex<Solver<2>> {
    cell.get_or_init(|| {
        let mut o = with(OVERRIDES_2D, false);
        o.push(extra);
        Mutex::new(solver("cases/poiseuille_2d.toml", POISEUILLE_2D, &o))
    })
}

/// The 2D Poiseuille solver without particle shifting.
fn solver_2d_no_shifting() -> &'static Mutex<Solver<2>> {
    static CELL: OnceLock<Mutex<Solver<2>>> = OnceLock::new();
    solver_2d_with(&CELL, NO_SHIFTING)
}

/// The 2D Poiseuille solver shifting every [`SHIFT_INTERVAL_STEPS`] steps.
fn solver_2d_shift_interval() -> &'static Mutex<Solver<2>> {
    static CELL: OnceLock<Mutex<Solver<2>>> = OnceLock::new();
    solver_2d_with(&CELL, SHIFT_INTERVAL)
}

/// The 3D solver; `rebuild` turns the skin off.
fn solver_3d(rebuild: bool) -> &'static Mutex<Solver<3>> {
    static SKIN: OnceLock<Mutex<Solver<3>>> = OnceLock::new();
    static REBUILD: OnceLock<Mutex<Solver<3>>> = OnceLock::new();
    let cell = if rebuild { &REBUILD } else { &SKIN };
    cell.get_or_init(|| {
        let o = with(OVERRIDES_3D, rebuild);
        Mutex::new(solver("cases/poiseuille_3d.toml", POISEUILLE_3D, &o))
    })
}

/// The round pipe.
const HAGEN_POISEUILLE: &str = include_str!("../cases/pipe/hagen_poiseuille.toml");

/// Overrides for the pipe step: Δx = 25 µm as the 3D plates (R = 20 Δx), 30 spacings along
/// the periodic x axis, so the particle count (walls included) is the plates' within 1 %.
const OVERRIDES_PIPE: &[&str] = &[
    "particles.spacing_m=2.5e-5",
    "domain.upper_m=[7.5e-4, 5.0e-4, 5.0e-4]",
];

/// The 3D pipe solver (default Verlet skin).
fn solver_pipe() -> &'static Mutex<Solver<3>> {
    static CELL: OnceLock<Mutex<Solver<3>>> = OnceLock::new();
    CELL.get_or_init(|| {
        Mutex::new(solver(
            "cases/pipe/hagen_poiseuille.toml",
            HAGEN_POISEUILLE,
            OVERRIDES_PIPE,
        ))
    })
}

/// The open channel (`periodic = false`) or its periodic twin.
fn solver_channel(periodic: bool) -> &'static Mutex<Solver<2>> {
    static OPEN: OnceLock<Mutex<Solver<2>>> = OnceLock::new();
    static PERIODIC: OnceLock<Mutex<Solver<2>>> = OnceLock::new();
    let cell = if periodic { &PERIODIC } else { &OPEN };
    cell.get_or_init(|| {
        let mut s = if periodic {
            let o = [
                "particles.spacing_m=6.25e-5",
                "domain.periodic=[true,false]",
            ];
            solver("channel_periodic.toml", &periodic_channel_text(), &o)
        } else {
            solver(
                "cases/channel_inflow_outflow.toml",
                CHANNEL_2D,
                CHANNEL_OVERRIDES,
            )
        };
        for _ in 0..CHANNEL_WARM_STEPS {
            s.step(f64::INFINITY).expect("the state stays healthy");
        }
        Mutex::new(s)
    })
}

fn bench_step<const D: usize>(bencher: Bencher, solver: &Mutex<Solver<D>>, threads: usize) {
    bench_steps(bencher, solver, threads, 1);
}

/// `steps` steps per sample (a whole cycle of a step pattern, so the median is one cycle).
fn bench_steps<const D: usize>(
    bencher: Bencher,
    solver: &Mutex<Solver<D>>,
    threads: usize,
    steps: usize,
) {
    let mut guard = solver.lock().expect("fixture solver");
    let solver = &mut *guard;
    let pool = pool(threads);
    let n = solver.particles.len();
    bencher.counter(ItemsCount::new(n * steps)).bench_local(|| {
        pool.install(|| {
            for _ in 0..steps {
                solver.step(f64::INFINITY)?;
            }
            Ok::<(), pipesph::diagnostics::Unphysical>(())
        })
        .expect("the state stays healthy");
    });
}

/// One step of the 2D Poiseuille case at ~100k particles (default Verlet skin).
#[divan::bench(args = THREADS, sample_count = 40, sample_size = 1)]
fn poiseuille_2d(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_2d(false), threads);
}

/// The same with the skin off: sort (1 step in 20) + neighbour rebuild every step.
#[divan::bench(args = THREADS, sample_count = 20, sample_size = 1)]
fn poiseuille_2d_rebuild(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_2d(true), threads);
}

/// One step of the two-phase 1:1000 case at the same resolution as `poiseuille_2d`.
#[divan::bench(args = THREADS, sample_count = 40, sample_size = 1)]
fn co_current_2d(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_co_current(), threads);
}

/// `poiseuille_2d` without particle shifting.
#[divan::bench(args = THREADS, sample_count = 40, sample_size = 1)]
fn poiseuille_2d_no_shifting(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_2d_no_shifting(), threads);
}

/// `poiseuille_2d` shifting every fourth step; a sample is four steps (one shifting cycle).
#[divan::bench(args = THREADS, sample_count = 20, sample_size = 1)]
fn poiseuille_2d_shift_interval_4(bencher: Bencher, threads: usize) {
    bench_steps(
        bencher,
        solver_2d_shift_interval(),
        threads,
        SHIFT_INTERVAL_STEPS,
    );
}

/// One step of the open-boundary channel (inflow, buffer, outflow).
#[divan::bench(args = THREADS, sample_count = 40, sample_size = 1)]
fn channel_open_2d(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_channel(false), threads);
}

/// The same channel, periodic in x.
#[divan::bench(args = THREADS, sample_count = 40, sample_size = 1)]
fn channel_periodic_2d(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_channel(true), threads);
}

/// One step of the 3D Poiseuille case at ~50k particles (default Verlet skin).
#[divan::bench(args = THREADS, sample_count = 20, sample_size = 1)]
fn poiseuille_3d(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_3d(false), threads);
}

/// The same with the skin off.
#[divan::bench(args = THREADS, sample_count = 10, sample_size = 1)]
fn poiseuille_3d_rebuild(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_3d(true), threads);
}

/// One step of the round pipe (`cases/pipe/hagen_poiseuille.toml` at Δx = 25 µm) at the 3D
/// plates' particle count: a pipe step per particle against `poiseuille_3d` (issue 31: at
/// most 1.3 times).
#[divan::bench(args = THREADS, sample_count = 20, sample_size = 1)]
fn pipe_3d(bencher: Bencher, threads: usize) {
    bench_step(bencher, solver_pipe(), threads);
}

/// Runs `steps` steps per case and thread count and prints each stage's share of the wall
/// time (`other` is what no stage timer covers, e.g. the Verlet skin check).
fn stage_breakdown(steps: usize) {
    println!();
    println!("stage shares of the wall time over {steps} steps (Solver::stage_times):");
    println!(
        "{:<22} {:>7} {:>9} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>10} {:>10}",
        "case",
        "threads",
        "particles",
        "ms/step",
        "sort",
        "neigh",
        "walls",
        "rates",
        "update",
        "open",
        "other",
        "builds",
        "p-steps/s",
        "per core"
    );
    for rebuild in [false, true] {
        let name = if rebuild {
            "poiseuille_2d_rebuild"
        } else {
            "poiseuille_2d"
        };
        for threads in THREADS {
            let mut s = solver_2d(rebuild).lock().expect("fixture solver");
            row(name, &mut s, threads, steps);
        }
    }
    for threads in THREADS {
        let mut s = solver_co_current().lock().expect("fixture solver");
        row("co_current_2d", &mut s, threads, steps);
        let mut s = solver_2d_no_shifting().lock().expect("fixture solver");
        row("poiseuille_2d_no_shift", &mut s, threads, steps);
        let mut s = solver_channel(false).lock().expect("fixture solver");
        row("channel_open_2d", &mut s, threads, steps);
        let mut s = solver_channel(true).lock().expect("fixture solver");
        row("channel_periodic_2d", &mut s, threads, steps);
    }
    for rebuild in [false, true] {
        let name = if rebuild {
            "poiseuille_3d_rebuild"
        } else {
            "poiseuille_3d"
        };
        for threads in THREADS {
            let mut s = solver_3d(rebuild).lock().expect("fixture solver");
            row(name, &mut s, threads, steps);
        }
    }
    for threads in THREADS {
        let mut s = solver_pipe().lock().expect("fixture solver");
        row("pipe_3d", &mut s, threads, steps);
    }
}

fn row<const D: usize>(name: &str, solver: &mut Solver<D>, threads: usize, steps: usize) {
    solver.stage_times = StageTimes::default();
    let builds = solver.builds;
    let n = solver.particles.len();
    let start = Instant::now();
    pool(threads).install(|| {
        for _ in 0..steps {
            solver.step(f64::INFINITY).expect("the state stays healthy");
        }
    });
    let wall = start.elapsed().as_secs_f64();
    let t = solver.stage_times;
    let other = wall - solver.busy_time().as_secs_f64();
    let pct = |x: f64| 100.0 * x / wall;
    let rate = (n * steps) as f64 / wall;
    println!(
        "{:<22} {:>7} {:>9} {:>8.2} {:>6.1}% {:>6.1}% {:>6.1}% {:>6.1}% {:>6.1}% {:>6.1}% {:>6.1}% {:>7} {:>10.3e} {:>10.3e}",
        name,
        threads,
        n,
        1e3 * wall / steps as f64,
        pct(t.sort_s),
        pct(t.neighbours_s),
        pct(t.walls_s),
        pct(t.rates_s),
        pct(t.update_s),
        pct(t.open_s),
        pct(other),
        solver.builds - builds,
        rate,
        rate / threads as f64
    );
}
