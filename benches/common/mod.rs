//! Shared bench helpers: rayon pools of fixed sizes, built once.

use std::sync::OnceLock;

/// Thread counts of the parallel benches.
pub const THREADS: [usize; 2] = [1, 2];

/// A rayon pool of `threads` workers (one of [`THREADS`]), built once.
pub fn pool(threads: usize) -> &'static rayon::ThreadPool {
    static POOLS: OnceLock<Vec<rayon::ThreadPool>> = OnceLock::new();
    let pools = POOLS.get_or_init(|| {
        THREADS
            .iter()
            .map(|&n| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .expect("rayon thread pool")
            })
            .collect()
    });
    let k = THREADS
        .iter()
        .position(|&n| n == threads)
        .expect("a benched thread count");
    &pools[k]
}
