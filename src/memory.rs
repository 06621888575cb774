//! What the solver holds per particle, item by item: the source of the memory estimate of
//! `pipesph check` and of the case limit on memory (docs/performance.md, "Memory").
//!
//! Every item is the size of the type the solver stores, so a field added to the store, the
//! neighbour records or the shifting sums moves the estimate with it. The neighbour rows
//! are the lattice count of neighbours inside the search radius (support plus Verlet skin),
//! padded to the lanes; a flow that compresses or piles particles against a wall holds a few
//! more.

use crate::particles::{Particles, StateFloat};
use crate::physics::pairs::{NeighbourRecord, Rate};
use crate::physics::shifting::{Shift, ShiftSums};
use crate::simd::LANES;

/// One item of the per-particle memory [bytes].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryItem {
    /// What holds the memory.
    pub name: &'static str,
    /// Bytes per particle.
    pub bytes: usize,
    /// True for memory held only while a neighbour build or an output runs.
    pub transient: bool,
}

/// The items of the per-particle memory of a `dimension`-D case at smoothing-length ratio
/// `h_over_dx` and Verlet skin `skin_ratio` (of the support).
pub fn memory_items(dimension: usize, h_over_dx: f64, skin_ratio: f64) -> Vec<MemoryItem> {
    if dimension == 3 {
        items::<3>(h_over_dx, skin_ratio)
    } else {
        items::<2>(h_over_dx, skin_ratio)
    }
}

/// What a run holds whatever its size [bytes]: the binary, its libraries, the thread pool and
/// the output writers' buffers. Measured as the peak resident set of runs of a few hundred
/// particles (2D Poiseuille, 460 particles: 15.2 MB; 3D, 2,300: 17.2 MB; 2026-12-25).
pub const PROCESS_BASELINE_BYTES: f64 = 15.0 * 1024.0 * 1024.0;

/// The peak resident memory of a run of `particles` particles [bytes]: the process baseline
/// and [`bytes_per_particle`] for each (docs/performance.md compares it with measured peaks).
pub fn run_memory_bytes(particles: f64, dimension: usize, h_over_dx: f64, skin_ratio: f64) -> f64 {
    PROCESS_BASELINE_BYTES + particles * bytes_per_particle(dimension, h_over_dx, skin_ratio)
}

/// Peak memory per particle [bytes]: everything held, plus the largest transient.
pub fn bytes_per_particle(dimension: usize, h_over_dx: f64, skin_ratio: f64) -> f64 {
    let items = memory_items(dimension, h_over_dx, skin_ratio);
    let held: usize = items.iter().filter(|i| !i.transient).map(|i| i.bytes).sum();
    let transient = items
        .iter()
        .filter(|i| i.transient)
        .map(|i| i.bytes)
        .max()
        .unwrap_or(0);
    (held + transient) as f64
}

fn items<const D: usize>(h_over_dx: f64, skin_ratio: f64) -> Vec<MemoryItem> {
    let store = Particles::<D>::BYTES_PER_PARTICLE;
    let row = lattice_neighbours::<D>(2.0 * h_over_dx * (1.0 + skin_ratio)).div_ceil(LANES) * LANES;
    let index = size_of::<u32>();
    let item = |name, bytes, transient| MemoryItem {
        name,
        bytes,
        transient,
    };
    vec![
        item("particle store", store, false),
        item("neighbour rows", row * index + index, false),
        item("neighbour records", size_of::<NeighbourRecord<D>>(), false),
        item("rates", size_of::<Rate<D>>(), false),
        item(
            "integrator (density of state n)",
            size_of::<StateFloat>(),
            false,
        ),
        item(
            "shifting sums and shifts",
            size_of::<ShiftSums<f32, D>>() + size_of::<Shift<D>>(),
            false,
        ),
        item(
            "positions and kinds at the last build (skin check, restart)",
            D * size_of::<f64>() + size_of::<u8>(),
            false,
        ),
        item("interface distances", size_of::<f32>(), false),
        item(
            "neighbour build (cells, cell order, sorted positions)",
            2 * index + D * size_of::<f64>(),
            true,
        ),
        // The larger of the two outputs: the checkpoint's column images (the store's bytes)
        // and the snapshot's staged datasets (positions f64, velocities f32, …), never both.
        item("output (checkpoint column images)", store, true),
    ]
}

/// Lattice points of spacing 1 at distance below `radius` from one point, the point itself
/// not counted.
fn lattice_neighbours<const D: usize>(radius: f64) -> usize {
    let reach = radius.ceil() as i64;
    let r2 = radius * radius;
    let mut count = 0;
    let side = (2 * reach + 1) as usize;
    for k in 0..side.pow(D as u32) {
        let mut d2 = 0.0;
        let mut rest = k;
        for _ in 0..D {
            let c = (rest % side) as i64 - reach;
            rest /= side;
            d2 += (c * c) as f64;
        }
        if d2 > 0.0 && d2 < r2 {
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lattice_count_is_the_square_and_cube_count() {
        // Radius 1.5: the 8 surrounding points in 2D (diagonals at √2 included); in 3D the 6
        // faces and 12 edges (√2), not the 8 corners (√3); radius 1.8 takes the corners too.
        assert_eq!(lattice_neighbours::<2>(1.5), 8);
        assert_eq!(lattice_neighbours::<3>(1.5), 18);
        assert_eq!(lattice_neighbours::<3>(1.8), 26);
        // Radius 1: no point (only distance 1, which is not below).
        assert_eq!(lattice_neighbours::<2>(1.0), 0);
    }

    #[test]
    fn the_2d_estimate_holds_each_item() {
        // h/dx = 1.5, skin 5 %: 28 neighbours → 32 slots.
        let items = memory_items(2, 1.5, 0.05);
        let rows = items.iter().find(|i| i.name == "neighbour rows").unwrap();
        assert_eq!(rows.bytes, 32 * 4 + 4);
        let store = items.iter().find(|i| i.name == "particle store").unwrap();
        // pos and vel f64 ×2, ρ f64, p and m f32, phase and kind u8, id i64.
        assert_eq!(store.bytes, 16 + 16 + 8 + 4 + 4 + 1 + 1 + 8);
        let peak = bytes_per_particle(2, 1.5, 0.05);
        let held: usize = items.iter().filter(|i| !i.transient).map(|i| i.bytes).sum();
        assert_eq!(peak, (held + store.bytes) as f64);
    }
}
