//! What this CPU can do, for the roofline of `docs/performance.md`: the peak arithmetic rate
//! of one core in the instructions the solver's lanes use, and the memory bandwidth.
//!
//! * `peak::mul_add_lanes`: independent chains of `x ← x·m + a` on [`Lane`]s, a separate
//!   multiply and add as the rate passes execute them (no FMA; items = lane operations, one
//!   per lane per multiply or add).
//! * `peak::fma_lanes`: the same chains as fused multiply-adds (`mul_add`; items = lane
//!   operations, two per lane per FMA), the ceiling an FMA-contracted pass could reach.
//! * `bandwidth::triad` (one and two threads): `a[i] = b[i] + s·c[i]` over three 64 MiB `f64`
//!   arrays, far beyond the caches (items = bytes moved: 24 per element, the write-allocate
//!   read not counted).
//!
//! Run with `cargo bench --bench machine`.

mod common;

use common::{pool, THREADS};
use divan::counter::{BytesCount, ItemsCount};
use divan::{black_box, Bencher};
use pipesph::simd::{Lane, LANES};
use rayon::prelude::*;

fn main() {
    divan::main();
}

mod peak {
    use super::*;

    /// Independent chains: enough to cover the add and multiply latencies on two pipes each.
    const CHAINS: usize = 16;
    /// Iterations per sample.
    const ITERATIONS: usize = 4096;

    /// Times [`ITERATIONS`] rounds of `x ← step(x, m, a)` over [`CHAINS`] lanes; two
    /// operations per lane per round.
    /// Generic, so `step` inlines (a function pointer would time the call instead).
    fn chains(bencher: Bencher, step: impl Fn(Lane, Lane, Lane) -> Lane) {
        let ops = ITERATIONS * CHAINS * LANES * 2;
        bencher.counter(ItemsCount::new(ops)).bench_local(|| {
            let m = black_box(Lane::splat(0.999_999));
            let a = black_box(Lane::splat(1.0e-7));
            let mut x = [Lane::splat(1.0); CHAINS];
            for _ in 0..ITERATIONS {
                for v in &mut x {
                    *v = step(*v, m, a);
                }
            }
            black_box(x);
        });
    }

    /// Separate multiply and add (as the rate passes execute them).
    #[divan::bench]
    fn mul_add_lanes(bencher: Bencher) {
        chains(bencher, |x, m, a| x * m + a);
    }

    /// Fused multiply-add (two operations per lane).
    #[divan::bench]
    fn fma_lanes(bencher: Bencher) {
        chains(bencher, |x, m, a| x.mul_add(m, a));
    }
}

mod bandwidth {
    use super::*;

    /// Elements per array (64 MiB of `f64` each).
    const N: usize = 8 << 20;
    /// Rayon chunk (fixed).
    const CHUNK: usize = 1 << 16;

    /// `a = b + s c`, streamed.
    #[divan::bench(args = THREADS, sample_count = 20)]
    fn triad(bencher: Bencher, threads: usize) {
        let b: Vec<f64> = (0..N).map(|i| i as f64).collect();
        let c: Vec<f64> = (0..N).map(|i| (N - i) as f64).collect();
        let mut a = vec![0.0f64; N];
        let s = black_box(0.5);
        let pool = pool(threads);
        bencher
            .counter(BytesCount::new(N * 3 * std::mem::size_of::<f64>()))
            .bench_local(|| {
                pool.install(|| {
                    a.par_chunks_mut(CHUNK)
                        .zip(b.par_chunks(CHUNK))
                        .zip(c.par_chunks(CHUNK))
                        .for_each(|((a, b), c)| {
                            for ((a, &b), &c) in a.iter_mut().zip(b).zip(c) {
                                *a = b + s * c;
                            }
                        });
                });
                black_box(&mut a);
            });
    }
}
