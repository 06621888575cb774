//! # pipesph
//!
//! A weakly-compressible SPH solver for multiphase pipe flow (Zhan & Chen). The method, with
//! every formula and every choice the paper leaves open, is `docs/method.md`; comments cite
//! its sections as `method.md X.n`.
//!
//! ## Model
//!
//! ```text
//! dρ_i/dt = ρ_i Σ_j u_ij·∇_iW_ij V_j + δ h c_i Σ_j 2(EoS_k(i)⁻¹(p_j) − ρ_i) (r_ji·∇_iW_ij)/r_ij² V_j
//! du_i/dt = −(1/ρ_i) Σ_j (p_i + p_j) ∇_iW_ij V_j + (2/ρ_i) Σ_j μ̄_ij V_j (r_ij·∇_iW_ij)/r_ij² u_ij + g_k(i)
//! p = c_k²(ρ − ρ0_k) + p_b   (or Tait), per phase k, one background pressure
//! ```
//!
//! The density diffusion acts on the EoS density increment (Zheng & Chen 2019): δ-SPH within a
//! phase, pressure diffusion across an interface. μ̄_ij is the harmonic mean.
//!
//! Wendland C2 kernel, Adami no-slip walls, open boundaries along x (inflow with prescribed
//! profiles and recycling, a buffer with velocity and density relaxation, an outflow that
//! freezes and deletes; [`boundaries::open`]), symplectic time integration. SI units throughout;
//! every dimensional key and field carries its unit in its name.
//!
//! ## Layout
//!
//! [`case`] (TOML schema and resolution) → [`setup`] (initial particles) → [`solver`] (the step
//! pipeline over [`neighbours`], [`boundaries`], [`physics`], [`integrate`]) → [`run`] (time
//! loop, output through [`io`], [`validation`]). Particle data live in one structure of arrays,
//! [`particles::Particles`]; pair sums are SIMD ([`simd`]) with scalar references, threads by
//! rayon with owner-computes loops (results are bit-identical for any thread count).
//!
//! The library prints nothing and installs no signal handler: warnings go through the `log`
//! facade, progress through [`run::ProgressSink`], and a run stops early only when asked
//! through [`run::RunOptions::stop`]. The terminal concerns live in the `pipesph` binary
//! (`src/bin/pipesph/`): the command line, progress bar and log lines, SIGINT / SIGTERM,
//! parameter studies (`sweep`), particle images of snapshots (`plot`) and the
//! speed-against-accuracy chart of finished sweeps (`chart speed-accuracy`).

// Units are written in brackets, `[m/s]`, throughout the docs: not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod boundaries;
pub mod case;
pub mod coupling;
pub mod diagnostics;
pub mod geometry;
pub mod integrate;
pub mod io;
pub mod kernels;
pub mod memory;
pub mod neighbours;
pub mod particles;
pub mod physics;
pub mod report;
pub mod run;
pub mod setup;
pub mod simd;
pub mod solver;
pub mod validation;

/// Solver version written into every output file and checkpoint.
pub const SOLVER_VERSION: &str = env!("CARGO_PKG_VERSION");
