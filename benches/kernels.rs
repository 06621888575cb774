//! Benchmarks of the kernel loops.
//!
//! * `kernel`: Wendland C2 `w` and `grad_factor` over 8192 radii, scalar `f32` against
//!   [`pipesph::simd::Lane`] (items = kernel evaluations).
//! * `rates`: the fused rate pass on a jittered lattice with walls, ~100k particles in 2D and
//!   ~50k in 3D, SIMD ([`compute_rates`]) against the scalar reference
//!   ([`compute_rates_scalar`]) on 1 and 2 threads (items = pair interactions the pass
//!   evaluates: the row entries of the integrated particles, Verlet-skin pairs included,
//!   padding lanes not; the fixture prints the share within the support).
//! * `walls`: the Adami wall pass, SIMD against scalar (items = wall–fluid pairs).
//! * `evaluate`: `Solver::evaluate` (records + walls + rates, what a step does twice;
//!   items = all neighbour pairs).
//! * `neighbours`: `Solver::build_neighbours` (items = particles).
//!
//! Every fixture is built once (a `OnceLock`), outside the timed closures. The lattice cases
//! use h = 1.5 Δx, as the Poiseuille case does (support 3Δx: ~28 neighbours in 2D, ~113 in
//! 3D). Run with `cargo bench --bench kernels`.

mod common;

use common::{pool, THREADS};
use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use pipesph::boundaries::walls::{self, WallInputs, WallState};
use pipesph::kernels::WendlandC2;
use pipesph::neighbours::{NeighbourList, Periodicity};
use pipesph::particles::{Kind, Particles};
use pipesph::physics::pairs::{prepare_records, NeighbourRecord, Rate, RateInputs};
use pipesph::physics::rates::{compute_rates, compute_rates_scalar};
use pipesph::physics::Model;
use pipesph::simd::{lane, Lane, LANES};
use pipesph::solver::Solver;
use std::any::Any;
use std::path::Path;
use std::sync::{Mutex, OnceLock};

fn main() {
    // Build the lattice fixtures up front when benching, so their summary lines do not land
    // inside divan's table (test and list modes build them lazily, if at all).
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test" || a == "--list") {
        fixture::<2>();
        fixture::<3>();
    }
    divan::main();
}

// ---------------------------------------------------------------------------------------------
// Kernel evaluations.

mod kernel {
    use super::*;

    /// Radii per call.
    const N: usize = 8192;
    /// Smoothing length [m].
    const H_M: f64 = 1.5e-3;

    fn radii() -> &'static (WendlandC2, Vec<f32>) {
        static R: OnceLock<(WendlandC2, Vec<f32>)> = OnceLock::new();
        R.get_or_init(|| {
            let k = WendlandC2::new(H_M, 2);
            // Uniform over [0, 1.2 · support), unsorted (LCG), so some lie outside the support.
            let span = 1.2 * k.support_m() as f32;
            let mut seed = 0x9e37_79b9_u32;
            let r = (0..N)
                .map(|_| {
                    seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    (seed >> 8) as f32 / (1u32 << 24) as f32 * span
                })
                .collect();
            (k, r)
        })
    }

    fn scalar(bencher: Bencher, f: fn(&WendlandC2, f32) -> f32) {
        let (k, r) = radii();
        let mut out = vec![0.0f32; N];
        bencher.counter(ItemsCount::new(N)).bench_local(|| {
            let r = black_box(r.as_slice());
            for (o, &x) in out.iter_mut().zip(r) {
                *o = f(k, x);
            }
            black_box(&mut out);
        });
    }

    fn lanes(bencher: Bencher, f: fn(&WendlandC2, Lane) -> Lane) {
        let (k, r) = radii();
        let mut out = vec![0.0f32; N];
        bencher.counter(ItemsCount::new(N)).bench_local(|| {
            let r = black_box(r.as_slice());
            for (o, x) in out.chunks_exact_mut(LANES).zip(r.chunks_exact(LANES)) {
                let x: [f32; LANES] = x.try_into().expect("a full lane");
                o.copy_from_slice(&f(k, lane(x)).to_array());
            }
            black_box(&mut out);
        });
    }

    /// W(r), scalar f32.
    #[divan::bench]
    fn w_scalar(bencher: Bencher) {
        scalar(bencher, |k, r| k.w(r));
    }

    /// W(r), eight lanes at a time.
    #[divan::bench]
    fn w_lanes(bencher: Bencher) {
        lanes(bencher, |k, r| k.w(r));
    }

    /// F(r) = (1/r) dW/dr, scalar f32.
    #[divan::bench]
    fn grad_factor_scalar(bencher: Bencher) {
        scalar(bencher, |k, r| k.grad_factor(r));
    }

    /// F(r), eight lanes at a time.
    #[divan::bench]
    fn grad_factor_lanes(bencher: Bencher) {
        lanes(bencher, |k, r| k.grad_factor(r));
    }
}

// ---------------------------------------------------------------------------------------------
// Jittered-lattice fixtures.

/// 2D: 316 × 316 fluid particles (Δx = 1 mm), periodic in x, walls on y- and y+ (3 layers
/// each), gravity along −y: 99 856 fluid + 1 896 wall particles.
const LATTICE_2D: &str = r#"
name = "bench_lattice_2d"
dimension = 2

[domain]
lower_m = [0.0, 0.0]
upper_m = [0.316, 0.316]
periodic = [true, false]

[particles]
spacing_m = 1.0e-3
smoothing_length_ratio = 1.5

[[phase]]
name = "water"
rest_density_kg_m3 = 1000.0
dynamic_viscosity_pa_s = 1.0e-3

[[fill]]
phase = "water"
velocity_m_s = [0.05, 0.0]

[[wall]]
face = "y-"

[[wall]]
face = "y+"

[physics]
reference_velocity_m_s = 0.1
gravity_m_s2 = [0.0, -9.81]

[time]
end_s = 1.0
output_interval_s = 0.1
"#;

/// 3D: 35³ fluid particles (Δx = 1 mm), periodic in x and z, walls on y- and y+, gravity
/// along −y: 42 875 fluid + 7 350 wall particles.
const LATTICE_3D: &str = r#"
name = "bench_lattice_3d"
dimension = 3

[domain]
lower_m = [0.0, 0.0, 0.0]
upper_m = [0.035, 0.035, 0.035]
periodic = [true, false, true]

[particles]
spacing_m = 1.0e-3
smoothing_length_ratio = 1.5

[[phase]]
name = "water"
rest_density_kg_m3 = 1000.0
dynamic_viscosity_pa_s = 1.0e-3

[[fill]]
phase = "water"
velocity_m_s = [0.05, 0.0, 0.0]

[[wall]]
face = "y-"

[[wall]]
face = "y+"

[physics]
reference_velocity_m_s = 0.1
gravity_m_s2 = [0.0, -9.81, 0.0]

[time]
end_s = 1.0
output_interval_s = 0.1
"#;

/// Largest jitter of a fluid particle along each axis, in spacings.
const JITTER: f64 = 0.15;
/// Steps taken before measuring, so densities, pressures and velocities are not uniform.
const WARM_STEPS: usize = 3;

/// One dimension's state, frozen after [`WARM_STEPS`] steps.
struct Fixture<const D: usize> {
    /// The solver (for `evaluate` and `build_neighbours`, which take `&mut`).
    solver: Mutex<Solver<D>>,
    /// The store with the wall pass applied (wall p and ρ).
    particles: Particles<D>,
    model: Model<D>,
    periodicity: Periodicity<D>,
    neighbours: NeighbourList,
    /// Records with the wall pass applied (what the rate pass reads).
    records: Vec<NeighbourRecord<D>>,
    /// Indices of the wall particles.
    walls: Vec<u32>,
    /// True neighbours summed over the rows of integrated particles (rate-pass pairs).
    rate_pairs: usize,
    /// True neighbours summed over wall rows.
    wall_pairs: usize,
}

impl<const D: usize> Fixture<D> {
    fn build(text: &str) -> Self {
        let path = Path::new("bench.toml");
        let file = pipesph::case::parse(text, path, &[]).expect("the bench case parses");
        let case = pipesph::case::resolve(file, path).expect("the bench case resolves");
        let mut setup = pipesph::setup::build::<D>(&case);
        jitter(&mut setup.particles, &setup.periodicity, case.dx_m);
        let options = pipesph::run::solver_options(&case, &setup);
        let mut solver = Solver::new(setup, options);
        for _ in 0..WARM_STEPS {
            solver
                .step(f64::INFINITY)
                .expect("the bench state stays healthy");
        }
        solver.sort();
        solver.build_neighbours();
        solver.evaluate();

        let mut particles = solver.particles.clone();
        let model = solver.model.clone();
        let periodicity = solver.periodicity;
        let neighbours = solver.neighbours().clone();
        let walls: Vec<u32> = (0..particles.len() as u32)
            .filter(|&i| particles.kind[i as usize] == Kind::Wall as u8)
            .collect();
        let mut records = Vec::new();
        prepare_records(&particles, &model, &mut records);
        let mut states: Vec<WallState<D>> = Vec::new();
        walls::wall_states(
            &WallInputs {
                particles: &particles,
                records: &records,
                neighbours: &neighbours,
                periodicity: &periodicity,
                model: &model,
            },
            &walls,
            &mut states,
        );
        // The bench cases have one phase: no per-phase wall states.
        walls::apply(
            &mut particles,
            &mut records,
            &walls,
            &states,
            1,
            &mut Vec::new(),
        );

        let integrated =
            |i: usize| Kind::from_code(particles.kind[i]).is_some_and(Kind::is_integrated);
        let rate_pairs = (0..particles.len())
            .filter(|&i| integrated(i))
            .map(|i| neighbours.count(i))
            .sum();
        let wall_pairs = walls.iter().map(|&w| neighbours.count(w as usize)).sum();
        let padded = neighbours.padded_entries();
        // Rows may reach past the support by a Verlet skin: count the pairs inside it.
        let support2 = model.kernel.support_m().powi(2);
        let inside: usize = (0..particles.len())
            .map(|i| {
                neighbours
                    .row(i)
                    .iter()
                    .filter(|&&j| {
                        let d2: f64 = (0..D)
                            .map(|a| {
                                periodicity
                                    .delta(particles.pos_m[a][i], particles.pos_m[a][j as usize], a)
                                    .powi(2)
                            })
                            .sum();
                        d2 < support2
                    })
                    .count()
            })
            .sum();
        eprintln!(
            "fixture {D}D: {} particles ({} walls), {} pairs in rows ({} in rate rows, {} in \
             wall rows; {:.1} % within the support 2h), {:.1} row entries per fluid particle, \
             lane occupancy {:.1} %",
            particles.len(),
            walls.len(),
            neighbours.pairs(),
            rate_pairs,
            wall_pairs,
            100.0 * inside as f64 / neighbours.pairs() as f64,
            rate_pairs as f64 / (particles.len() - walls.len()) as f64,
            100.0 * neighbours.pairs() as f64 / padded as f64,
        );
        Self {
            solver: Mutex::new(solver),
            particles,
            model,
            periodicity,
            neighbours,
            records,
            walls,
            rate_pairs,
            wall_pairs,
        }
    }

    fn rate_inputs(&self) -> RateInputs<'_, D> {
        RateInputs {
            particles: &self.particles,
            records: &self.records,
            neighbours: &self.neighbours,
            periodicity: &self.periodicity,
            model: &self.model,
            wall_by_phase: &[],
            interface_by_phase: &[],
            turbulent_diffusivity: &[],
            interface_distance_m: &[],
        }
    }

    fn wall_inputs(&self) -> WallInputs<'_, D> {
        WallInputs {
            particles: &self.particles,
            records: &self.records,
            neighbours: &self.neighbours,
            periodicity: &self.periodicity,
            model: &self.model,
        }
    }
}

/// Moves every fluid particle by up to ±[`JITTER`] Δx per axis (deterministic LCG).
fn jitter<const D: usize>(p: &mut Particles<D>, per: &Periodicity<D>, dx: f64) {
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    for i in 0..p.len() {
        if p.kind[i] != Kind::Fluid as u8 {
            continue;
        }
        for a in 0..D {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
            p.pos_m[a][i] = per.wrap(p.pos_m[a][i] + JITTER * dx * (2.0 * u - 1.0), a);
        }
    }
}

/// The fixture of dimension `D` (2 or 3), built on first use.
fn fixture<const D: usize>() -> &'static Fixture<D> {
    static F2: OnceLock<Fixture<2>> = OnceLock::new();
    static F3: OnceLock<Fixture<3>> = OnceLock::new();
    let any: &'static dyn Any = match D {
        2 => F2.get_or_init(|| Fixture::build(LATTICE_2D)),
        3 => F3.get_or_init(|| Fixture::build(LATTICE_3D)),
        _ => panic!("no {D}D fixture"),
    };
    any.downcast_ref().expect("fixture of the right dimension")
}

// ---------------------------------------------------------------------------------------------
// Pair loops.

mod rates {
    use super::*;

    fn run<const D: usize>(
        bencher: Bencher,
        threads: usize,
        pass: fn(&RateInputs<'_, D>, &mut Vec<Rate<D>>),
    ) {
        let f = fixture::<D>();
        let inputs = f.rate_inputs();
        let pool = pool(threads);
        let mut out = Vec::new();
        pool.install(|| pass(&inputs, &mut out));
        bencher
            .counter(ItemsCount::new(f.rate_pairs))
            .bench_local(|| pool.install(|| pass(&inputs, &mut out)));
    }

    /// `compute_rates` (f32x8 lanes over padded rows).
    #[divan::bench(consts = [2, 3], args = THREADS, sample_count = 40, sample_size = 1)]
    fn simd<const D: usize>(bencher: Bencher, threads: usize) {
        run::<D>(bencher, threads, compute_rates);
    }

    /// `compute_rates_scalar` (the reference, unpadded rows).
    #[divan::bench(consts = [2, 3], args = THREADS, sample_count = 40, sample_size = 1)]
    fn scalar<const D: usize>(bencher: Bencher, threads: usize) {
        run::<D>(bencher, threads, compute_rates_scalar);
    }
}

mod wall_pass {
    use super::*;

    type Pass<const D: usize> = fn(&WallInputs<'_, D>, &[u32], &mut Vec<WallState<D>>);

    fn run<const D: usize>(bencher: Bencher, threads: usize, pass: Pass<D>) {
        let f = fixture::<D>();
        let inputs = f.wall_inputs();
        let pool = pool(threads);
        let mut out = Vec::new();
        bencher
            .counter(ItemsCount::new(f.wall_pairs))
            .bench_local(|| pool.install(|| pass(&inputs, &f.walls, &mut out)));
    }

    /// `walls::wall_states` (lanes).
    #[divan::bench(consts = [2, 3], args = THREADS, sample_count = 30, sample_size = 1)]
    fn simd<const D: usize>(bencher: Bencher, threads: usize) {
        run::<D>(bencher, threads, walls::wall_states);
    }

    /// `walls::wall_states_scalar`.
    #[divan::bench(consts = [2, 3], args = THREADS, sample_count = 30, sample_size = 1)]
    fn scalar<const D: usize>(bencher: Bencher, threads: usize) {
        run::<D>(bencher, threads, walls::wall_states_scalar);
    }
}

/// `prepare_records` alone (items = particles).
#[divan::bench(consts = [2, 3], args = THREADS, sample_count = 30, sample_size = 1)]
fn records<const D: usize>(bencher: Bencher, threads: usize) {
    let f = fixture::<D>();
    let pool = pool(threads);
    let mut out = Vec::new();
    bencher
        .counter(ItemsCount::new(f.particles.len()))
        .bench_local(|| pool.install(|| prepare_records(&f.particles, &f.model, &mut out)));
}

/// `Solver::evaluate`: records + walls + rates (items = all neighbour pairs).
#[divan::bench(consts = [2, 3], args = THREADS, sample_count = 20, sample_size = 1)]
fn evaluate<const D: usize>(bencher: Bencher, threads: usize) {
    let f = fixture::<D>();
    let mut guard = f.solver.lock().expect("fixture solver");
    let solver = &mut *guard;
    let pool = pool(threads);
    let pairs = solver.neighbours().pairs();
    bencher
        .counter(ItemsCount::new(pairs))
        .bench_local(|| pool.install(|| solver.evaluate()));
}

/// `Solver::build_neighbours` (items = particles).
#[divan::bench(consts = [2, 3], args = THREADS, sample_count = 20, sample_size = 1)]
fn neighbours<const D: usize>(bencher: Bencher, threads: usize) {
    let f = fixture::<D>();
    let mut guard = f.solver.lock().expect("fixture solver");
    let solver = &mut *guard;
    let pool = pool(threads);
    let n = solver.particles.len();
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| pool.install(|| solver.build_neighbours()));
}
