//! Neighbour search: a cell-linked list over a uniform grid, neighbour rows padded to the
//! SIMD lane width and stored in blocks of owners, Morton (Z-order) re-sorting of the store,
//! and a naive O(N²) oracle.
//!
//! * Cells have an edge of at least the kernel support, so every neighbour of a particle lies
//!   in its own cell or one of the 3^D around it. Particles are binned by a counting sort each
//!   build.
//! * The store itself is re-sorted by the Morton code of each particle's cell every few steps
//!   ([`NeighbourSearch::morton_order`]). Array order then follows the Z-curve through the
//!   cells, so a contiguous block of particles (the unit of work of a rayon task) covers a
//!   compact block of cells whose neighbours stay in cache.
//! * Rows hold neighbour indices `j ≠ i` with `|r_ij| < support`, in a deterministic order
//!   (neighbour cells in a fixed order, particles in array order inside a cell), so results do
//!   not depend on the thread count. Each row is padded with `i` itself to a multiple of
//!   [`LANES`]: with the kernel gradient written `F(r) r_ij`, a padded lane has `r_ij = 0` and
//!   adds nothing.
//! * Periodic axes use the minimum-image convention ([`Periodicity::delta`]); an axis whose
//!   period holds fewer than three cells collapses to one cell, which is still exact.

mod morton;

pub use morton::morton_key;

use crate::simd::LANES;
use rayon::prelude::*;
use wide::f64x4;

/// Particles processed by one rayon task when building rows (fixed, so the work split and
/// therefore the result never depend on the thread count).
const ROW_CHUNK: usize = 512;

/// Periodic axes of the domain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Periodicity<const D: usize> {
    /// Which axes are periodic.
    pub periodic: [bool; D],
    /// Lower bound of the periodic box [m].
    pub lower_m: [f64; D],
    /// Period along each axis [m] (ignored on non-periodic axes).
    pub length_m: [f64; D],
}

impl<const D: usize> Periodicity<D> {
    /// No periodic axis.
    pub fn none() -> Self {
        Self {
            periodic: [false; D],
            lower_m: [0.0; D],
            length_m: [0.0; D],
        }
    }

    /// `x_i − x_j` along `axis`, folded to the nearest periodic image.
    #[inline(always)]
    pub fn delta(&self, xi: f64, xj: f64, axis: usize) -> f64 {
        let mut d = xi - xj;
        if self.periodic[axis] {
            let l = self.length_m[axis];
            if d > 0.5 * l {
                d -= l;
            } else if d < -0.5 * l {
                d += l;
            }
        }
        d
    }

    /// [`Self::delta`] for four neighbours at once: the same operations lane by lane (so
    /// bit-identical to the scalar fold), with selects instead of a branch per lane.
    #[inline(always)]
    pub fn delta_x4(&self, xi: f64, xj: f64x4, axis: usize) -> f64x4 {
        let d = f64x4::splat(xi) - xj;
        if !self.periodic[axis] {
            return d;
        }
        let l = f64x4::splat(self.length_m[axis]);
        let half = f64x4::splat(0.5 * self.length_m[axis]);
        let above = d.simd_gt(half).bitselect(d - l, d);
        d.simd_lt(-half).bitselect(d + l, above)
    }

    /// [`Self::delta`] for eight neighbours at once, rounded to `f32` (two [`Self::delta_x4`]).
    #[inline(always)]
    pub fn delta_lanes(&self, xi: f64, xj: &[f64; LANES], axis: usize) -> [f32; LANES] {
        let lo = self.delta_x4(xi, f64x4::new([xj[0], xj[1], xj[2], xj[3]]), axis);
        let hi = self.delta_x4(xi, f64x4::new([xj[4], xj[5], xj[6], xj[7]]), axis);
        let (lo, hi) = (lo.to_array(), hi.to_array());
        [
            lo[0] as f32,
            lo[1] as f32,
            lo[2] as f32,
            lo[3] as f32,
            hi[0] as f32,
            hi[1] as f32,
            hi[2] as f32,
            hi[3] as f32,
        ]
    }

    /// Maps a coordinate back into the periodic box along `axis`.
    #[inline]
    pub fn wrap(&self, x: f64, axis: usize) -> f64 {
        if !self.periodic[axis] {
            return x;
        }
        let lo = self.lower_m[axis];
        let l = self.length_m[axis];
        let mut y = x;
        if y < lo {
            y += l;
        } else if y >= lo + l {
            y -= l;
        }
        if y < lo || y >= lo + l {
            y = lo + (y - lo).rem_euclid(l);
        }
        y
    }
}

/// Neighbour rows, each padded to a multiple of [`LANES`], stored in blocks of `ROW_CHUNK`
/// consecutive owners. A build fills every block in place (one rayon task per block), so the
/// rows exist once: no per-task image is copied into a global array, and each block keeps
/// its allocation from one build to the next.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    blocks: Vec<RowBlock>,
    rows: usize,
}

/// The rows of [`ROW_CHUNK`] consecutive owners (the last block may hold fewer).
#[derive(Clone, Debug, Default)]
struct RowBlock {
    /// Start of each padded row in `indices`; `starts[rows]` is the block's length.
    starts: Vec<u32>,
    /// Neighbour indices, row after row, each row padded with its owner.
    indices: Vec<u32>,
}

impl RowBlock {
    /// Capacity kept above the length after a build, as a fraction of it: enough that a
    /// slowly growing row count does not reallocate every build, small against the rows.
    const SLACK: usize = 16;

    /// Gives back capacity far beyond the rows (the first build's guess, or a build after
    /// the particles spread out).
    fn trim(&mut self) {
        let keep = self.indices.len() + self.indices.len() / Self::SLACK;
        if self.indices.capacity() > keep + self.indices.len() / Self::SLACK {
            self.indices.shrink_to(keep);
        }
    }
}

impl NeighbourList {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// The row of `i` padded with `i` to a multiple of [`LANES`].
    #[inline]
    pub fn padded_row(&self, i: usize) -> &[u32] {
        let block = &self.blocks[i / ROW_CHUNK];
        let r = i % ROW_CHUNK;
        &block.indices[block.starts[r] as usize..block.starts[r + 1] as usize]
    }

    /// The true neighbours of `i`: the padded row less its padding (a neighbour is never
    /// `i` itself, so the padding is the run of `i` at the end).
    #[inline]
    pub fn row(&self, i: usize) -> &[u32] {
        let padded = self.padded_row(i);
        let pad = padded
            .iter()
            .rev()
            .take_while(|&&j| j as usize == i)
            .count();
        &padded[..padded.len() - pad]
    }

    /// Number of true neighbours of `i`.
    #[inline]
    pub fn count(&self, i: usize) -> usize {
        self.row(i).len()
    }

    /// Total number of (directed) neighbour pairs.
    pub fn pairs(&self) -> usize {
        (0..self.rows).map(|i| self.count(i)).sum()
    }

    /// Total number of entries, padding included.
    pub fn padded_entries(&self) -> usize {
        self.blocks.iter().map(|b| b.indices.len()).sum()
    }
}

/// The uniform cell grid of one build.
#[derive(Clone, Debug)]
struct Grid<const D: usize> {
    origin: [f64; D],
    cell: [f64; D],
    dims: [usize; D],
    wraps: [bool; D],
}

impl<const D: usize> Grid<D> {
    #[inline]
    fn coords(&self, x: [f64; D]) -> [usize; D] {
        std::array::from_fn(|a| {
            let c = ((x[a] - self.origin[a]) / self.cell[a]).floor();
            if c <= 0.0 {
                0
            } else {
                (c as usize).min(self.dims[a] - 1)
            }
        })
    }

    #[inline]
    fn linear(&self, c: [usize; D]) -> usize {
        let mut idx = 0;
        for a in (0..D).rev() {
            idx = idx * self.dims[a] + c[a];
        }
        idx
    }

    fn n_cells(&self) -> usize {
        self.dims.iter().product()
    }
}

/// Neighbour search over a cell grid. Its scratch (cells, the cell-sorted order and
/// positions) lives for one build only: between builds, which are rare under a Verlet skin,
/// it would hold 4 + 4 + 8·D bytes per particle for nothing.
#[derive(Clone, Debug)]
pub struct NeighbourSearch<const D: usize> {
    /// Search radius (the kernel support) [m].
    pub radius_m: f64,
    /// Periodic axes.
    pub periodicity: Periodicity<D>,
}

impl<const D: usize> NeighbourSearch<D> {
    /// A search for pairs closer than `radius_m`.
    pub fn new(radius_m: f64, periodicity: Periodicity<D>) -> Self {
        Self {
            radius_m,
            periodicity,
        }
    }

    fn grid(&self, pos: &[Vec<f64>; D]) -> Grid<D> {
        let mut origin = [0.0; D];
        let mut cell = [self.radius_m; D];
        let mut dims = [1; D];
        let mut wraps = [false; D];
        for a in 0..D {
            if self.periodicity.periodic[a] {
                let l = self.periodicity.length_m[a];
                let n = (l / self.radius_m).floor() as usize;
                origin[a] = self.periodicity.lower_m[a];
                if n >= 3 {
                    dims[a] = n;
                    cell[a] = l / n as f64;
                    wraps[a] = true;
                } else {
                    dims[a] = 1;
                    cell[a] = l;
                }
            } else {
                let (lo, hi) = pos[a]
                    .par_chunks(4096)
                    .map(|c| {
                        c.iter()
                            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                                (lo.min(x), hi.max(x))
                            })
                    })
                    .reduce(
                        || (f64::INFINITY, f64::NEG_INFINITY),
                        |a, b| (a.0.min(b.0), a.1.max(b.1)),
                    );
                if lo.is_finite() && hi.is_finite() {
                    origin[a] = lo;
                    dims[a] = ((hi - lo) / self.radius_m).floor() as usize + 1;
                }
            }
        }
        Grid {
            origin,
            cell,
            dims,
            wraps,
        }
    }

    /// Permutation that sorts the particles by the Morton code of their cell (ties by index).
    pub fn morton_order(&self, pos: &[Vec<f64>; D]) -> Vec<usize> {
        let grid = self.grid(pos);
        let n = pos[0].len();
        let mut keys: Vec<(u64, usize)> = (0..n)
            .into_par_iter()
            .map(|i| {
                let c = grid.coords(std::array::from_fn(|a| pos[a][i]));
                (morton_key(&c), i)
            })
            .collect();
        keys.par_sort_unstable();
        keys.into_iter().map(|(_, i)| i).collect()
    }

    /// Builds the rows of every particle into `out`. `accept(i, j)` filters candidate pairs
    /// (for example, wall rows keep fluid neighbours only).
    pub fn build<F>(&self, pos: &[Vec<f64>; D], accept: F, out: &mut NeighbourList)
    where
        F: Fn(usize, usize) -> bool + Sync,
    {
        let n = pos[0].len();
        let grid = self.grid(pos);
        let n_cells = grid.n_cells();

        // Counting sort of particle indices by cell.
        let cell_of: Vec<u32> = (0..n)
            .into_par_iter()
            .map(|i| grid.linear(grid.coords(std::array::from_fn(|a| pos[a][i]))) as u32)
            .collect();
        let mut cell_start = vec![0u32; n_cells + 1];
        for &c in &cell_of {
            cell_start[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            cell_start[c + 1] += cell_start[c];
        }
        let mut sorted = vec![0u32; n];
        let mut fill: Vec<u32> = cell_start[..n_cells].to_vec();
        for (i, &c) in cell_of.iter().enumerate() {
            let slot = &mut fill[c as usize];
            sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
        drop(fill);
        // Positions in cell order (`sorted_pos[a][k]` is particle `sorted[k]`), so candidate
        // loads walk memory contiguously.
        let sorted_pos: [Vec<f64>; D] =
            std::array::from_fn(|a| sorted.iter().map(|&j| pos[a][j as usize]).collect());

        // Cells are numbered with x fastest, so the three cells of an x-run are consecutive
        // and their particles one contiguous range of `sorted`: visit 3^(D−1) runs, not 3^D cells.
        let stencil = stencil::<D>(&grid);
        let runs: Vec<[i64; D]> = stencil.into_iter().filter(|o| o[0] == 0).collect();
        let r2 = self.radius_m * self.radius_m;
        let per = &self.periodicity;
        let (cell_of, cell_start, sorted, sorted_pos) =
            (&cell_of, &cell_start, &sorted, &sorted_pos);
        let nx = grid.dims[0];

        out.rows = n;
        out.blocks
            .resize_with(n.div_ceil(ROW_CHUNK), RowBlock::default);
        out.blocks
            .par_iter_mut()
            .enumerate()
            .for_each(|(chunk, block)| {
                let start = chunk * ROW_CHUNK;
                let end = (start + ROW_CHUNK).min(n);
                let RowBlock {
                    starts,
                    indices: idx,
                } = block;
                starts.clear();
                starts.reserve_exact(end - start + 1);
                starts.push(0);
                idx.clear();
                if idx.capacity() == 0 {
                    // First build: a guess of four lane widths per row (the trim below
                    // gives back what the rows do not use).
                    idx.reserve_exact((end - start) * 4 * LANES);
                }
                for i in start..end {
                    let xi: [f64; D] = std::array::from_fn(|a| pos[a][i]);
                    let ci = unravel::<D>(&grid, cell_of[i] as usize);
                    let row_start = idx.len();
                    for off in &runs {
                        let Some(cj) = offset_cell(&grid, ci, off) else {
                            continue;
                        };
                        let x = cj[0];
                        let base = grid.linear(cj) - x;
                        // The run's x cells as at most two contiguous index ranges.
                        let (first, second) = if nx == 1 {
                            ((x, x), None)
                        } else if x == 0 {
                            (
                                (0, 1.min(nx - 1)),
                                grid.wraps[0].then_some((nx - 1, nx - 1)),
                            )
                        } else if x == nx - 1 {
                            ((x - 1, x), grid.wraps[0].then_some((0, 0)))
                        } else {
                            ((x - 1, x + 1), None)
                        };
                        for (lo, hi) in std::iter::once(first).chain(second) {
                            let k0 = cell_start[base + lo] as usize;
                            let k1 = cell_start[base + hi + 1] as usize;
                            let mut take = |k: usize| {
                                let j = sorted[k] as usize;
                                if j != i && accept(i, j) {
                                    idx.push(j as u32);
                                }
                            };
                            // Four candidates at a time (contiguous in cell order), then the
                            // rest one by one; the same sums in the same order either way.
                            let mut k = k0;
                            while k + 4 <= k1 {
                                let mut d2 = f64x4::ZERO;
                                for a in 0..D {
                                    let xj = &sorted_pos[a][k..k + 4];
                                    let xj = f64x4::new([xj[0], xj[1], xj[2], xj[3]]);
                                    let d = per.delta_x4(xi[a], xj, a);
                                    d2 += d * d;
                                }
                                // The candidates inside, in ascending order.
                                let mut inside = d2.simd_lt(f64x4::splat(r2)).to_bitmask();
                                while inside != 0 {
                                    take(k + inside.trailing_zeros() as usize);
                                    inside &= inside - 1;
                                }
                                k += 4;
                            }
                            for k in k..k1 {
                                let mut d2 = 0.0;
                                for a in 0..D {
                                    let d = per.delta(xi[a], sorted_pos[a][k], a);
                                    d2 += d * d;
                                }
                                if d2 < r2 {
                                    take(k);
                                }
                            }
                        }
                    }
                    let count = idx.len() - row_start;
                    let padded = count.div_ceil(LANES) * LANES;
                    idx.resize(row_start + padded, i as u32);
                    starts.push(idx.len() as u32);
                }
                block.trim();
            });
    }
}

/// Cell offsets to visit: {−1, 0, 1} per axis, or {0} on an axis with a single cell.
fn stencil<const D: usize>(grid: &Grid<D>) -> Vec<[i64; D]> {
    let mut out = vec![[0i64; D]];
    for a in 0..D {
        if grid.dims[a] == 1 {
            continue;
        }
        let mut next = Vec::with_capacity(out.len() * 3);
        for o in &out {
            for d in [-1i64, 0, 1] {
                let mut v = *o;
                v[a] = d;
                next.push(v);
            }
        }
        out = next;
    }
    out
}

#[inline]
fn unravel<const D: usize>(grid: &Grid<D>, mut linear: usize) -> [usize; D] {
    let mut c = [0; D];
    for a in 0..D {
        c[a] = linear % grid.dims[a];
        linear /= grid.dims[a];
    }
    c
}

#[inline]
fn offset_cell<const D: usize>(
    grid: &Grid<D>,
    c: [usize; D],
    off: &[i64; D],
) -> Option<[usize; D]> {
    let mut out = [0; D];
    for a in 0..D {
        let n = grid.dims[a] as i64;
        let mut v = c[a] as i64 + off[a];
        if v < 0 || v >= n {
            if !grid.wraps[a] {
                return None;
            }
            v = v.rem_euclid(n);
        }
        out[a] = v as usize;
    }
    Some(out)
}

/// O(N²) reference search (the test oracle): sorted rows of `j ≠ i` with `|r_ij| < radius`.
pub fn naive_neighbours<const D: usize, F>(
    pos: &[Vec<f64>; D],
    radius_m: f64,
    periodicity: &Periodicity<D>,
    accept: F,
) -> Vec<Vec<u32>>
where
    F: Fn(usize, usize) -> bool,
{
    let n = pos[0].len();
    let r2 = radius_m * radius_m;
    (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| {
                    j != i && accept(i, j) && {
                        let d2: f64 = (0..D)
                            .map(|a| periodicity.delta(pos[a][i], pos[a][j], a).powi(2))
                            .sum();
                        d2 < r2
                    }
                })
                .map(|j| j as u32)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn jittered<const D: usize>(
        n_per_axis: [usize; D],
        dx: f64,
        jitter: f64,
        seed: u64,
    ) -> [Vec<f64>; D] {
        let mut rng = Lcg(seed);
        let mut pos: [Vec<f64>; D] = std::array::from_fn(|_| Vec::new());
        let total: usize = n_per_axis.iter().product();
        for k in 0..total {
            let mut rem = k;
            for a in 0..D {
                let c = rem % n_per_axis[a];
                rem /= n_per_axis[a];
                pos[a].push((c as f64 + 0.5 + jitter * (rng.next() - 0.5)) * dx);
            }
        }
        pos
    }

    fn check_against_oracle<const D: usize>(pos: &[Vec<f64>; D], radius: f64, per: Periodicity<D>) {
        check_rebuild_against_oracle(pos, radius, per, &mut NeighbourList::default());
    }

    /// Builds into `list` (which may hold the rows of an earlier build) and checks every row.
    fn check_rebuild_against_oracle<const D: usize>(
        pos: &[Vec<f64>; D],
        radius: f64,
        per: Periodicity<D>,
        list: &mut NeighbourList,
    ) {
        let search = NeighbourSearch::new(radius, per);
        search.build(pos, |_, _| true, list);
        let oracle = naive_neighbours(pos, radius, &per, |_, _| true);
        assert_eq!(list.len(), oracle.len());
        for i in 0..oracle.len() {
            let mut row = list.row(i).to_vec();
            row.sort_unstable();
            assert_eq!(row, oracle[i], "row {i}");
            let padded = list.padded_row(i);
            assert_eq!(padded.len() % LANES, 0);
            assert!(padded[row.len()..].iter().all(|&j| j as usize == i));
        }
    }

    #[test]
    fn matches_oracle_on_jittered_clouds_2d_and_3d() {
        let pos2 = jittered([23, 17], 0.1, 0.8, 7);
        check_against_oracle(&pos2, 0.26, Periodicity::none());
        let pos3 = jittered([9, 8, 7], 0.1, 0.8, 11);
        check_against_oracle(&pos3, 0.26, Periodicity::none());
    }

    #[test]
    fn rows_span_several_blocks_and_survive_rebuilds_of_other_sizes() {
        // 1,520 particles: three blocks of owners, the last one partial; then fewer particles
        // (one block, the others dropped), then more again, into the same list.
        let mut list = NeighbourList::default();
        for (shape, seed) in [([40, 38], 1), ([20, 13], 2), ([41, 39], 3)] {
            let pos = jittered(shape, 0.1, 0.8, seed);
            check_rebuild_against_oracle(&pos, 0.26, Periodicity::none(), &mut list);
            assert_eq!(list.len(), shape[0] * shape[1]);
            assert_eq!(list.blocks.len(), list.len().div_ceil(ROW_CHUNK));
            let entries: usize = (0..list.len()).map(|i| list.padded_row(i).len()).sum();
            assert_eq!(list.padded_entries(), entries);
        }
        // A row whose count is a multiple of the lanes has no padding and keeps every entry.
        let full = (0..list.len()).find(|&i| list.count(i) % LANES == 0 && list.count(i) > 0);
        if let Some(i) = full {
            assert_eq!(list.row(i).len(), list.padded_row(i).len());
        }
    }

    #[test]
    fn matches_oracle_with_periodic_wrap() {
        let pos2 = jittered([20, 12], 0.1, 0.6, 3);
        let per2 = Periodicity {
            periodic: [true, false],
            lower_m: [0.0, 0.0],
            length_m: [2.0, 0.0],
        };
        check_against_oracle(&pos2, 0.26, per2);
        let pos3 = jittered([10, 6, 9], 0.1, 0.6, 5);
        let per3 = Periodicity {
            periodic: [true, false, true],
            lower_m: [0.0; 3],
            length_m: [1.0, 0.0, 0.9],
        };
        check_against_oracle(&pos3, 0.26, per3);
        // A period of fewer than three cells collapses to a single cell and stays exact.
        let per_small = Periodicity {
            periodic: [true, false],
            lower_m: [0.0, 0.0],
            length_m: [0.5, 0.0],
        };
        let pos_small = jittered([5, 10], 0.1, 0.6, 9);
        check_against_oracle(&pos_small, 0.26, per_small);
    }

    #[test]
    fn radius_edge_cases() {
        let r = 1.0;
        let pos: [Vec<f64>; 2] = [
            vec![0.0, r * (1.0 - 1e-4), -r * (1.0 + 1e-4), 0.0, 0.0],
            vec![0.0, 0.0, 0.0, r, -r * 0.5],
        ];
        let search = NeighbourSearch::new(r, Periodicity::none());
        let mut list = NeighbourList::default();
        search.build(&pos, |_, _| true, &mut list);
        let mut row0 = list.row(0).to_vec();
        row0.sort_unstable();
        // 1 is inside, 2 is outside, 3 sits exactly at the radius (excluded: W = 0 there), 4 is inside.
        assert_eq!(row0, vec![1, 4]);
        // Across a periodic seam: x = 0.05 and x = 9.96 in a box of length 10 are 0.09 apart.
        let pos: [Vec<f64>; 2] = [vec![0.05, 9.96, 5.0], vec![0.0, 0.0, 0.0]];
        let per = Periodicity {
            periodic: [true, false],
            lower_m: [0.0, 0.0],
            length_m: [10.0, 0.0],
        };
        let search = NeighbourSearch::new(0.1, per);
        search.build(&pos, |_, _| true, &mut list);
        assert_eq!(list.row(0), &[1]);
        assert_eq!(list.row(1), &[0]);
        assert!(list.row(2).is_empty());
    }

    #[test]
    fn accept_filter_and_morton_order() {
        let pos = jittered([12, 12], 0.1, 0.5, 1);
        let search = NeighbourSearch::new(0.26, Periodicity::none());
        let mut list = NeighbourList::default();
        search.build(&pos, |i, j| (i + j) % 2 == 0, &mut list);
        let oracle = naive_neighbours(&pos, 0.26, &Periodicity::none(), |i, j| (i + j) % 2 == 0);
        for i in 0..oracle.len() {
            let mut row = list.row(i).to_vec();
            row.sort_unstable();
            assert_eq!(row, oracle[i]);
        }
        let order = search.morton_order(&pos);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..pos[0].len()).collect::<Vec<_>>());
        // Consecutive particles in Morton order are close: the mean step is a few cells at most.
        let mean_step: f64 = order
            .windows(2)
            .map(|w| {
                ((pos[0][w[0]] - pos[0][w[1]]).powi(2) + (pos[1][w[0]] - pos[1][w[1]]).powi(2))
                    .sqrt()
            })
            .sum::<f64>()
            / (order.len() - 1) as f64;
        assert!(mean_step < 0.2, "mean step {mean_step}");
    }

    #[test]
    fn wrap_maps_into_the_box() {
        let per = Periodicity {
            periodic: [true, false],
            lower_m: [1.0, 0.0],
            length_m: [2.0, 0.0],
        };
        assert_eq!(per.wrap(3.5, 0), 1.5);
        assert_eq!(per.wrap(0.5, 0), 2.5);
        assert_eq!(per.wrap(-7.0, 0), 1.0);
        assert_eq!(per.wrap(-7.0, 1), -7.0);
        assert!((per.delta(1.1, 2.9, 0) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn lane_fold_is_the_scalar_fold_bit_for_bit() {
        let per = Periodicity {
            periodic: [true, false],
            lower_m: [1.0, 0.0],
            length_m: [2.0, 0.0],
        };
        // Both sides of ±L/2, exactly on it, far inside, and a NaN.
        let xj = [2.95, 1.05, 2.0, 1.999_999_9, 0.0, 3.0, f64::NAN, 1.1];
        for xi in [1.05, 1.0, 2.0, 2.95] {
            for axis in 0..2 {
                let lanes = per.delta_lanes(xi, &xj, axis);
                for l in 0..LANES {
                    let scalar = per.delta(xi, xj[l], axis) as f32;
                    if scalar.is_nan() {
                        // A NaN stays a NaN; its payload bits carry no meaning.
                        assert!(lanes[l].is_nan(), "xi {xi} lane {l}");
                    } else {
                        assert_eq!(lanes[l].to_bits(), scalar.to_bits(), "xi {xi} lane {l}");
                    }
                }
            }
        }
    }
}
