//! The time step as one readable pipeline (method.md H.2):
//!
//! ```text
//! [sort (every few steps) → neighbours] when the Verlet skin is used up or the open
//!   boundaries changed the store
//!   → [open: inflow state at tⁿ (profile; pressure prescribed or mirrored from the fluid)]
//!   → evaluate(state n) [+ shifting sums in the same pass, every
//!     `physics.shifting.interval_steps`-th step] → Δt
//!   → [that step: shift state n] (δr, [open: outflow axial damping, eq. 4], Taylor-corrected
//!     u and p → ρ; rows refreshed if the skin is used up)
//!   → predict → evaluate(state n+½) → correct → [damped start]
//!   → [open: buffer relaxation (velocity, density eq. 3) → kind transitions and the pool
//!     (method.md F.7) → outflow state] → health check
//! evaluate = records → walls (Adami, per phase) → [turbulence closure] → rates (continuity,
//!            diffusion, pressure, viscosity, body force) → [wall-function shear]
//! ```
//!
//! Shifting uses the sums of the step's first rate pass (the state it shifts), so it costs no
//! neighbour pass of its own; with `physics.shifting.kind = "none"`, and on the steps between
//! two shifts, that pass is the plain rate loop. Each stage runs under `Solver::timed`, which
//! adds its wall time to the stage's entry of [`StageTimes`]. The solver owns all scratch, so
//! the time loop allocates nothing once the buffers have grown.

use crate::boundaries::open::OpenState;
use crate::boundaries::walls::{self, WallInputs, WallState};
use crate::diagnostics::{health_check, HealthLimits, Unphysical};
use crate::integrate::{
    max_speed_and_acceleration, refresh_pressure, time_step, Symplectic, TimeStepFactors,
};
use crate::neighbours::{NeighbourList, NeighbourSearch, Periodicity};
use crate::particles::{Kind, Particles};
use crate::physics::pairs::{prepare_records, NeighbourRecord, Rate, RateInputs};
use crate::physics::rates::{compute_rates, compute_rates_and_shift_sums};
use crate::physics::shifting::{self, Shift, ShiftSums, StepState};
use crate::physics::turbulence::{self, LesFields};
use crate::physics::viscosity;
use crate::physics::Model;
use crate::physics::WallPhaseState;
use crate::setup::Setup;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// How far (in spacings) a pending open-boundary exchange may overshoot its threshold before
/// it forces a rebuild of its own (with the default skin, half the skin is smaller: the
/// exchanges ride on the skin's rebuilds).
const MAX_EXCHANGE_OVERSHOOT_DX: f64 = 0.1;

/// Wall time spent in each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StageTimes {
    /// Morton re-sorting of the store.
    pub sort_s: f64,
    /// Neighbour-list builds.
    pub neighbours_s: f64,
    /// Wall boundary passes.
    pub walls_s: f64,
    /// Rate passes.
    pub rates_s: f64,
    /// Integrator updates, EoS, health checks.
    pub update_s: f64,
    /// Open boundaries: inflow state, buffer relaxation, transitions, outflow state.
    pub open_s: f64,
    /// Turbulence closure (velocity gradient and eddy viscosity pass; zero when off).
    pub turbulence_s: f64,
}

/// The timed stages: each names one field of [`StageTimes`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    Sort,
    Neighbours,
    Walls,
    Rates,
    Update,
    Open,
    Turbulence,
}

impl StageTimes {
    /// The accumulator of `stage` [s].
    fn entry_s(&mut self, stage: Stage) -> &mut f64 {
        match stage {
            Stage::Sort => &mut self.sort_s,
            Stage::Neighbours => &mut self.neighbours_s,
            Stage::Walls => &mut self.walls_s,
            Stage::Rates => &mut self.rates_s,
            Stage::Update => &mut self.update_s,
            Stage::Open => &mut self.open_s,
            Stage::Turbulence => &mut self.turbulence_s,
        }
    }
}

/// The size of one step.
#[derive(Clone, Copy, Debug)]
struct StepSize {
    /// Δt [s] (cut so the step ends at the time limit).
    dt_s: f64,
    /// Time at the end of the step [s] (the limit itself when Δt was cut to it).
    end_s: f64,
    /// Largest particle speed of state n [m/s].
    u_max_m_s: f64,
}

/// Solver options that are not physics.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverOptions<const D: usize> {
    /// Time-step factors.
    pub time_step: TimeStepFactors,
    /// Damped start, if any.
    pub damping: Option<Damping>,
    /// Re-sort at the first rebuild after this many steps.
    pub sort_interval_steps: u64,
    /// Verlet skin [m] added to the search radius (0: rebuild every step).
    pub skin_m: f64,
    /// Health limits.
    pub health: HealthLimits<D>,
}

/// Damped start: fluid velocities decay as exp(−Δt/τ) per step until `until_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Damping {
    /// End of the damped start [s].
    pub until_s: f64,
    /// τ [s].
    pub time_constant_s: f64,
}

/// A running simulation.
pub struct Solver<const D: usize> {
    /// Particle state.
    pub particles: Particles<D>,
    /// Model constants.
    pub model: Model<D>,
    /// Periodic axes.
    pub periodicity: Periodicity<D>,
    /// Options.
    pub options: SolverOptions<D>,
    /// Simulated time [s].
    pub time_s: f64,
    /// Steps taken.
    pub step: u64,
    /// Last time step [s].
    pub dt_s: f64,
    /// Accumulated stage times.
    pub stage_times: StageTimes,
    search: NeighbourSearch<D>,
    neighbours: NeighbourList,
    records: Vec<NeighbourRecord<D>>,
    rates: Vec<Rate<D>>,
    wall_states: Vec<WallState<D>>,
    wall_by_phase: Vec<WallPhaseState>,
    interface_by_phase: Vec<WallPhaseState>,
    /// Interface distances d_i [m] (empty unless the distance-weighted interface viscosity).
    interface_distance_m: Vec<f32>,
    walls: Vec<u32>,
    shift_sums: Vec<ShiftSums<f32, D>>,
    les: LesFields,
    shifts: Vec<Shift<D>>,
    integrator: Symplectic<D>,
    /// Positions at the last neighbour build (Verlet skin check).
    built_at: [Vec<f64>; D],
    /// Kinds at the last neighbour build (with `built_at`, what the rows were built from).
    built_kind: Vec<u8>,
    /// Step of the last Morton sort.
    sorted_at_step: Option<u64>,
    /// Number of neighbour builds so far.
    pub builds: u64,
    /// Share of the half skin the current step may use [m] (see `refresh_neighbours`).
    skin_used_m: f64,
    /// Open boundaries, if any.
    pub open: Option<OpenState<D>>,
    /// The rows no longer match the store (particles spawned, deleted or recycled).
    rows_stale: bool,
}

impl<const D: usize> Solver<D> {
    /// A solver at t = 0 from an initial setup.
    pub fn new(setup: Setup<D>, options: SolverOptions<D>) -> Self {
        let support = setup.model.kernel.support_m();
        let next_id = setup.particles.id.iter().max().map_or(0, |m| m + 1);
        let open = setup
            .open
            .map(|b| OpenState::new(b, next_id, support, setup.model.phases.len()));
        let search = NeighbourSearch::new(support + options.skin_m, setup.periodicity);
        let mut solver = Self {
            particles: setup.particles,
            model: setup.model,
            periodicity: setup.periodicity,
            options,
            time_s: 0.0,
            step: 0,
            dt_s: 0.0,
            stage_times: StageTimes::default(),
            search,
            neighbours: NeighbourList::default(),
            records: Vec::new(),
            rates: Vec::new(),
            wall_states: Vec::new(),
            wall_by_phase: Vec::new(),
            interface_by_phase: Vec::new(),
            interface_distance_m: Vec::new(),
            walls: Vec::new(),
            shift_sums: Vec::new(),
            les: LesFields::default(),
            shifts: Vec::new(),
            integrator: Symplectic::default(),
            built_at: std::array::from_fn(|_| Vec::new()),
            built_kind: Vec::new(),
            sorted_at_step: None,
            builds: 0,
            skin_used_m: 0.0,
            open,
            rows_stale: true,
        };
        refresh_pressure(&mut solver.particles, &solver.model);
        solver
    }

    /// The state a checkpoint holds (see [`crate::io::checkpoint`]): every particle column,
    /// the clock and the open boundary's counters.
    pub fn checkpoint(&self, case_toml: String, end_s: f64) -> crate::io::checkpoint::Checkpoint {
        use crate::io::checkpoint::{
            Checkpoint, Clock, OpenCounters, BUILT_AT_COLUMN, BUILT_KIND_COLUMN, INLET_MEAN_COLUMN,
            ROW_PRESSURE_COLUMN,
        };
        let mut columns = self.particles.column_images();
        // Rows the next step goes on with (a checkpoint between output times): what they were
        // built from, so that the restart builds the same rows and sums in the same order.
        let rows_carried = !self.rows_stale && self.built_kind.len() == self.particles.len();
        if rows_carried {
            for a in 0..D {
                columns.push(crate::particles::ColumnImage {
                    name: format!("{BUILT_AT_COLUMN}_{a}"),
                    type_name: "f64".into(),
                    bytes: self.built_at[a]
                        .iter()
                        .flat_map(|x| x.to_le_bytes())
                        .collect(),
                });
            }
            columns.push(crate::particles::ColumnImage {
                name: BUILT_KIND_COLUMN.into(),
                type_name: "u8".into(),
                bytes: self.built_kind.clone(),
            });
        }
        if let Some(open) = &self.open {
            columns.push(crate::particles::ColumnImage {
                name: ROW_PRESSURE_COLUMN.into(),
                type_name: "f64".into(),
                bytes: open
                    .row_pressures_pa()
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect(),
            });
            let mean = open.inlet_mean();
            columns.push(crate::particles::ColumnImage {
                name: INLET_MEAN_COLUMN.into(),
                type_name: "f64".into(),
                bytes: [mean.pressure_pa, mean.time_s]
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect(),
            });
        }
        Checkpoint {
            path: Default::default(),
            dimension: D,
            case_toml,
            end_s,
            clock: Clock {
                time_s: self.time_s,
                step: self.step,
                dt_s: self.dt_s,
                builds: self.builds,
                sorted_at_step: self.sorted_at_step,
                skin_used_m: rows_carried.then_some(self.skin_used_m),
            },
            open: self.open.as_ref().map(|o| OpenCounters {
                next_id: o.next_id,
                totals: o.totals.clone(),
            }),
            particles: self.particles.len(),
            columns,
            run_record: None,
        }
    }

    /// Continues from a checkpoint of the same case: the particles, clock and counters are
    /// replaced; the neighbour rows are rebuilt as the checkpoint's were (from the positions
    /// and kinds they were built from) when it carries them, else at the next step.
    pub fn restore(
        &mut self,
        c: &crate::io::checkpoint::Checkpoint,
    ) -> Result<(), crate::io::checkpoint::CheckpointError> {
        let mut particles = c.particles::<D>()?;
        // The open boundary's pool: room to spawn without reallocating, as at the start.
        particles.reserve(self.particles.capacity().saturating_sub(particles.len()));
        match (&mut self.open, &c.open) {
            (Some(open), Some(counters)) => {
                open.next_id = counters.next_id;
                open.totals = counters.totals.clone();
                open.set_row_pressures_pa(c.row_pressures_pa()?);
                if let Some(mean) = c.inlet_mean()? {
                    open.set_inlet_mean(mean);
                }
            }
            (None, None) => {}
            _ => {
                return Err(crate::io::checkpoint::CheckpointError::Format {
                    path: c.path.clone(),
                    message: "the checkpoint and the case disagree on the open boundary".into(),
                })
            }
        }
        self.particles = particles;
        self.time_s = c.clock.time_s;
        self.step = c.clock.step;
        self.dt_s = c.clock.dt_s;
        self.sorted_at_step = c.clock.sorted_at_step;
        self.rates.clear();
        self.invalidate_neighbours();
        if let (Some(skin_used_m), Some((built_at, built_kind))) =
            (c.clock.skin_used_m, c.rows_built_from::<D>()?)
        {
            let now_at = std::mem::replace(&mut self.particles.pos_m, built_at);
            let now_kind = std::mem::replace(&mut self.particles.kind, built_kind);
            self.build_neighbours();
            self.particles.pos_m = now_at;
            self.particles.kind = now_kind;
            self.skin_used_m = skin_used_m;
        }
        self.builds = c.clock.builds;
        Ok(())
    }

    /// Rebuilds the neighbour rows at the next step whatever the Verlet skin says: called
    /// after every checkpoint, so that a run restarted from it (which must rebuild) takes the
    /// same steps as the uninterrupted one.
    pub fn invalidate_neighbours(&mut self) {
        self.rows_stale = true;
    }

    /// Re-sorts the store by Morton code of the particles' cells.
    pub fn sort(&mut self) {
        let order = self.search.morton_order(&self.particles.pos_m);
        self.particles.permute(&order);
    }

    /// Rebuilds neighbour rows: integrated and outflow particles (whose shift needs ∇C) see
    /// everything, walls see fluid-like particles only, inflow particles need no row.
    pub fn build_neighbours(&mut self) {
        let kind = &self.particles.kind;
        self.search.build(
            &self.particles.pos_m,
            |i, j| {
                let ki = Kind::from_code(kind[i]);
                let kj = Kind::from_code(kind[j]);
                match ki {
                    Some(k) if k.is_shifted() => true,
                    Some(Kind::Wall) => kj.is_some_and(Kind::is_fluid_like),
                    _ => false,
                }
            },
            &mut self.neighbours,
        );
        for a in 0..D {
            self.built_at[a].clone_from(&self.particles.pos_m[a]);
        }
        self.built_kind.clone_from(&self.particles.kind);
        self.builds += 1;
        self.rows_stale = false;
        self.walls.clear();
        self.walls.extend(
            (0..self.particles.len() as u32)
                .filter(|&i| self.particles.kind[i as usize] == Kind::Wall as u8),
        );
    }

    /// Wall states and rates of the current state (neighbour rows must be current).
    pub fn evaluate(&mut self) {
        let stale = self.les.strain_rate_1_s.len() != self.particles.len();
        self.evaluate_with(false, stale);
    }

    /// [`Self::evaluate`], with `shift_sums` also the shifting sums (same pass), and with
    /// `closure` the turbulence closure recomputed first (once per step; the second
    /// evaluation reuses it).
    fn evaluate_with(&mut self, shift_sums: bool, closure: bool) {
        self.timed(Stage::Walls, Self::records_and_walls);
        if self.model.turbulence.is_some() {
            self.timed(Stage::Turbulence, |s| s.turbulence_closure(closure));
        }
        self.timed(Stage::Rates, |s| s.rate_pass(shift_sums));
    }

    /// The neighbour records, the wall states (Adami, per phase) applied to them, and the
    /// interface states and distances the rate pass reads.
    fn records_and_walls(&mut self) {
        prepare_records(&self.particles, &self.model, &mut self.records);
        let inputs = WallInputs {
            particles: &self.particles,
            records: &self.records,
            neighbours: &self.neighbours,
            periodicity: &self.periodicity,
            model: &self.model,
        };
        walls::wall_states(&inputs, &self.walls, &mut self.wall_states);
        walls::apply(
            &mut self.particles,
            &mut self.records,
            &self.walls,
            &self.wall_states,
            self.model.phases.len(),
            &mut self.wall_by_phase,
        );
        // The interface passes read the records with the wall states applied.
        let inputs = WallInputs {
            particles: &self.particles,
            records: &self.records,
            neighbours: &self.neighbours,
            periodicity: &self.periodicity,
            model: &self.model,
        };
        if self.model.interface_extrapolated() {
            walls::interface_states(&inputs, &mut self.interface_by_phase);
        } else {
            self.interface_by_phase.clear();
        }
        if self.model.interface_distance_weighted() {
            viscosity::interface_distances(&inputs, &mut self.interface_distance_m);
        } else {
            self.interface_distance_m.clear();
        }
    }

    /// The eddy viscosity of the turbulence closure applied to the records, its fields
    /// recomputed first when `recompute` (nothing without a closure).
    fn turbulence_closure(&mut self, recompute: bool) {
        let Some(les) = &self.model.turbulence else {
            return;
        };
        if recompute {
            let inputs = turbulence::GradientInputs {
                particles: &self.particles,
                records: &self.records,
                neighbours: &self.neighbours,
                periodicity: &self.periodicity,
                model: &self.model,
            };
            turbulence::compute(les, &inputs, &mut self.les);
        }
        turbulence::apply_eddy_viscosity(&self.particles, &self.les, &mut self.records);
    }

    /// The rates (continuity, diffusion, pressure, viscosity, body force, wall-function
    /// shear), with `shift_sums` also the shifting sums in the same pass.
    fn rate_pass(&mut self, shift_sums: bool) {
        let inputs = RateInputs {
            particles: &self.particles,
            records: &self.records,
            neighbours: &self.neighbours,
            periodicity: &self.periodicity,
            model: &self.model,
            wall_by_phase: &self.wall_by_phase,
            interface_by_phase: &self.interface_by_phase,
            turbulent_diffusivity: &self.les.density_diffusivity_m2_s,
            interface_distance_m: &self.interface_distance_m,
        };
        if shift_sums {
            compute_rates_and_shift_sums(&inputs, &mut self.rates, &mut self.shift_sums);
        } else {
            compute_rates(&inputs, &mut self.rates);
        }
    }

    /// The extra viscosity the wall function's shear can act with at the largest speed
    /// `u_max` [m²/s] (0 without a wall function; see
    /// [`crate::physics::wall_function::WallFunction::extra_viscosity_bound_m2_s`]).
    fn wall_viscosity_bound(&self, u_max: f64) -> f64 {
        self.model.wall_function.as_ref().map_or(0.0, |wf| {
            wf.extra_viscosity_bound_m2_s(
                &self.model.walls,
                self.model.max_kinematic_viscosity(),
                self.model.kernel.support_m(),
                u_max,
            )
        })
    }

    /// Rates of the last evaluation.
    pub fn rates(&self) -> &[Rate<D>] {
        &self.rates
    }

    /// The turbulence closure's fields of the current step (empty when it is off).
    pub fn les_fields(&self) -> &LesFields {
        &self.les
    }

    /// Neighbour rows of the last build.
    pub fn neighbours(&self) -> &NeighbourList {
        &self.neighbours
    }

    /// Largest displacement of any particle since the last neighbour build [m] (exact max,
    /// independent of the thread count).
    pub fn max_displacement_since_build(&self) -> f64 {
        let n = self.particles.len();
        if self.built_at[0].len() != n {
            return f64::INFINITY;
        }
        (0..n)
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| {
                let mut d2 = 0.0;
                for a in 0..D {
                    let d =
                        self.periodicity
                            .delta(self.particles.pos_m[a][i], self.built_at[a][i], a);
                    d2 += d * d;
                }
                d2
            })
            .reduce(|| 0.0, f64::max)
            .sqrt()
    }

    /// Rebuilds the neighbour rows (after a Morton sort when one is due) if a particle may
    /// move farther than half the skin by the end of this step: two particles approaching each
    /// other could then close a gap the rows do not cover. Records in `skin_used_m` how much
    /// of the half skin this step may use (displacement since the build plus the step's
    /// motion margin).
    fn refresh_neighbours(&mut self) {
        let (u_max, _) = max_speed_and_acceleration(&self.particles, &self.rates);
        let margin = 1.5 * u_max * self.dt_s;
        let used = self.max_displacement_since_build() + margin;
        let stale =
            self.rows_stale || self.options.skin_m <= 0.0 || used > 0.5 * self.options.skin_m;
        self.skin_used_m = used;
        if !stale {
            return;
        }
        // The rows are rebuilt anyway: the store may change now (spawn, recycle, delete).
        self.timed_open(|s| s.open_transitions(s.time_s, true));
        let sort_due = self
            .sorted_at_step
            .is_none_or(|s| self.step >= s + self.options.sort_interval_steps);
        if sort_due {
            self.timed(Stage::Sort, |s| {
                s.sort();
                s.sorted_at_step = Some(s.step);
            });
        }
        self.timed(Stage::Neighbours, |s| {
            s.build_neighbours();
            s.skin_used_m = margin;
        });
    }

    /// Runs `stage` (`f` on the solver) and adds its wall time to the stage's entry of
    /// [`Self::stage_times`].
    fn timed<R>(&mut self, stage: Stage, f: impl FnOnce(&mut Self) -> R) -> R {
        let start = Instant::now();
        let result = f(self);
        *self.stage_times.entry_s(stage) += start.elapsed().as_secs_f64();
        result
    }

    /// [`Self::timed`] as [`Stage::Open`] when there are open boundaries; without them the
    /// stage is skipped and its time stays zero.
    fn timed_open(&mut self, f: impl FnOnce(&mut Self)) {
        if self.open.is_some() {
            self.timed(Stage::Open, f);
        }
    }

    /// Advances one step, never past `t_limit_s`. Returns the diagnosis if the state went
    /// unphysical (the state is kept for a final snapshot).
    pub fn step(&mut self, t_limit_s: f64) -> Result<(), Unphysical> {
        self.refresh_neighbours();
        self.timed_open(Self::prescribe_open_boundaries);
        let shifting_now = self.model.shifting.shifts_at(self.step);
        self.evaluate_with(shifting_now, true);
        let size = self.timed(Stage::Update, |s| s.step_size(t_limit_s));
        if shifting_now {
            self.shift(&size);
        }
        self.timed(Stage::Update, |s| s.predict(size.dt_s));
        self.evaluate();
        self.timed(Stage::Update, |s| s.correct(size.dt_s));
        self.timed_open(|s| s.close_open_boundaries(&size));
        self.timed(Stage::Update, |s| s.advance_clock(&size))
    }

    /// The inflow state at tⁿ (profile; pressure prescribed or mirrored from the fluid) and
    /// the outflow state.
    fn prescribe_open_boundaries(&mut self) {
        if let Some(open) = &mut self.open {
            open.prescribe_inflow(&mut self.particles, &self.model, self.time_s);
            open.prescribe_outflow(&mut self.particles, &self.model);
        }
    }

    /// Δt from the rates of state n, cut so that the step ends at `t_limit_s` at the latest.
    fn step_size(&self, t_limit_s: f64) -> StepSize {
        let (u_max, a_max) = max_speed_and_acceleration(&self.particles, &self.rates);
        let mut dt = time_step(
            &self.model,
            &self.options.time_step,
            u_max,
            a_max,
            self.les
                .max_diffusivity_m2_s()
                .max(self.wall_viscosity_bound(u_max)),
        );
        let remaining = t_limit_s - self.time_s;
        if remaining > 0.0 && dt >= remaining {
            dt = remaining;
        }
        StepSize {
            dt_s: dt,
            end_s: if dt == remaining {
                t_limit_s
            } else {
                self.time_s + dt
            },
            u_max_m_s: u_max,
        }
    }

    /// Shifts state n with the sums of its own rate pass, then rebuilds the rows if they may
    /// no longer cover the shifted positions through the rest of the step.
    fn shift(&mut self, size: &StepSize) {
        let max_shift_m = self.timed(Stage::Update, |s| s.apply_shifts(size));
        // A bound: no particle moved more than the largest shift. Without a skin the rows are
        // rebuilt once per step anyway; mid-step the store is not re-sorted (the rates are
        // indexed like it).
        let skin = self.options.skin_m;
        if skin > 0.0 && self.skin_used_m + max_shift_m > 0.5 * skin {
            self.timed(Stage::Neighbours, |s| {
                s.build_neighbours();
                s.skin_used_m = 0.0;
            });
        }
    }

    /// Computes and applies the shifts of state n (damped in the outflow); returns the
    /// largest shift applied [m].
    fn apply_shifts(&mut self, size: &StepSize) -> f64 {
        // A shift every k steps stands for the k steps' shifting: k Δt.
        let step = StepState {
            dt_s: (size.dt_s * self.model.shifting.interval_steps as f64) as f32,
            u_max_m_s: size.u_max_m_s as f32,
            h_m: self.model.kernel.h_m as f32,
        };
        let mut max_shift_m = shifting::compute(
            &self.particles,
            &self.model,
            &self.shift_sums,
            &step,
            &mut self.shifts,
        );
        if let Some(open) = &self.open {
            // The outflow's undamped shifts (large at the outlet, where the support is cut)
            // would trigger a mid-step rebuild every other step: the skin check uses the
            // damped ones, as applied.
            max_shift_m = open.damp_outflow_shifts(&self.particles, &mut self.shifts);
        }
        shifting::apply(
            &mut self.particles,
            &self.model,
            &self.periodicity,
            &self.shifts,
        );
        max_shift_m
    }

    /// Predicts state n+½ from the rates of state n.
    fn predict(&mut self, dt: f64) {
        self.integrator.predict(
            &mut self.particles,
            &self.rates,
            dt,
            &self.periodicity,
            &self.model,
        );
    }

    /// Corrects to state n+1 with the rates of state n+½, then damps the fluid velocities
    /// during the damped start.
    fn correct(&mut self, dt: f64) {
        self.integrator.correct(
            &mut self.particles,
            &self.rates,
            dt,
            &self.periodicity,
            &self.model,
        );
        if let Some(d) = self.options.damping.filter(|d| self.time_s < d.until_s) {
            let factor = (-dt / d.time_constant_s).exp();
            let kind = &self.particles.kind;
            for v in self.particles.vel_m_s.iter_mut() {
                v.par_iter_mut().enumerate().for_each(|(i, v)| {
                    if kind[i] == Kind::Fluid as u8 {
                        *v *= factor;
                    }
                });
            }
        }
    }

    /// The open boundaries at the end of the step: buffer relaxation (velocity, density
    /// eq. 3), kind transitions and the pool (method.md F.7), outflow state.
    fn close_open_boundaries(&mut self, size: &StepSize) {
        if let Some(open) = &mut self.open {
            open.relax_buffer(
                &mut self.particles,
                &self.model,
                &self.neighbours,
                &self.periodicity,
                size.end_s,
                size.dt_s,
            );
        }
        self.open_transitions(size.end_s, false);
        if let Some(open) = &mut self.open {
            open.update_outflow_profile(&self.particles, self.model.phases.len());
        }
    }

    /// The kind transitions and the pool at `time_s`, with `exchange` the ones that change
    /// the store (when the rows are rebuilt next anyway; see [`OpenState::transitions`]).
    /// Marks the rows stale if a pending exchange has overshot its threshold too far.
    fn open_transitions(&mut self, time_s: f64, exchange: bool) {
        if let Some(open) = &mut self.open {
            let overshoot = open.transitions(&mut self.particles, &self.model, time_s, exchange);
            self.rows_stale |= overshoot > MAX_EXCHANGE_OVERSHOOT_DX * self.model.dx_m;
        }
    }

    /// Moves the clock to the end of the step and checks the state's health.
    fn advance_clock(&mut self, size: &StepSize) -> Result<(), Unphysical> {
        self.time_s = size.end_s;
        self.dt_s = size.dt_s;
        self.step += 1;
        match health_check(
            &self.particles,
            &self.model,
            &self.options.health,
            self.step,
            self.time_s,
        ) {
            Some(u) => Err(u),
            None => Ok(()),
        }
    }

    /// Total stage time.
    pub fn busy_time(&self) -> Duration {
        let s = &self.stage_times;
        Duration::from_secs_f64(
            s.sort_s
                + s.neighbours_s
                + s.walls_s
                + s.rates_s
                + s.update_s
                + s.open_s
                + s.turbulence_s,
        )
    }
}
