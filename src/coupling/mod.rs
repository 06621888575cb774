//! Coupling with a partner process: the partner prescribes the inflow and reads the outflow,
//! window by window, over iceoryx2 shared memory (`interfaces/README.md` is the protocol; the
//! payload types live in the `pipesph-interfaces` crate).
//!
//! # Windows and time
//!
//! Window k covers [t_k, t_{k+1}], t_k = t_start + k Δt_w (Δt_w = `coupling.window_s`). The
//! run loop clamps its steps to land on every t_k. At each t_k the solver publishes the
//! outflow of the window just ended (profile and bulk state) and takes the inflow for the next
//! one:
//!
//! * `lock_step` (the partner leads): before window k the solver waits for the partner's
//!   window-k inflow, valid at t_{k+1}; inside the window the inflow is linear in time between
//!   the frame valid at t_k (the previous window's, or the `INITIAL` one) and that one
//!   (preCICE's waveform of degree 1).
//! * `parallel`: both sides compute window k at once; the solver waits for the partner's
//!   window k − 1, valid at t_k, and holds it over window k (one window of lag).
//! * `free_running`: the solver never waits; it takes the newest message that has arrived and
//!   holds it.
//!
//! In space, the frame's points (y across the section) are interpolated piecewise linearly
//! onto the inflow particles and the buffer's velocity target ([`CoupledInflow`]); the phase
//! fractions set the phase of recycled inflow particles (the phase with the largest
//! interpolated fraction). The profile's pressure and transverse velocity are validated, not
//! imposed: inflow particles move along x only, and the inflow pressure follows
//! `open_boundary.inflow.pressure`.
//!
//! # Messages that fail
//!
//! Every incoming message goes through `pipesph_interfaces::validate` before it is used; a
//! rejected one is dropped whole, its reason logged and counted, and the solver goes on
//! waiting for a valid message of that window (until the window timeout). A partner whose
//! node died (found by iceoryx2's dead-node scan, run every second while waiting) or that
//! stays silent for a whole window timeout is lost, and `coupling.on_partner_loss` applies.
//!
//! # Record and replay
//!
//! Every message taken or sent is kept ([`Coupler::take_record`]) for the run loop to write
//! into `series.h5`; [`record`] describes the layout and replays a run from it.

pub mod iox2;
pub mod record;

use crate::boundaries::open::OutflowProfile;
use crate::boundaries::profile::{CoupledInflow, FrameAxis, InflowFrame};
use crate::boundaries::scattered::ScatteredSection;
use crate::physics::MAX_PHASES;
use pipesph_interfaces::validate::{self, Expected, Rejection, WindowGrid, WindowRule};
use pipesph_interfaces::{
    coord_kind, flag, flow_basis, kind, peer_loss, profile_model, role, state, sync_mode,
    BulkStateV1, HelloV1, MsgHeaderV1, ProfilePointV1, StatusV1, WelcomeV1, SCHEMA_MAJOR,
    SCHEMA_MINOR,
};
use std::time::{Duration, Instant};

/// Coordinate kinds the solver maps onto its inflow and outflow across a 2-D channel: a line
/// across it.
pub const CHANNEL_COORD_KINDS: [u16; 2] = [coord_kind::Y_OVER_D, coord_kind::Y_M];

/// Coordinate kinds across a pipe's section: the radius (axisymmetric), the height (a
/// profile constant along z, as a stratified one), and points (y, z) across the section.
pub const PIPE_COORD_KINDS: [u16; 5] = [
    coord_kind::R_OVER_R,
    coord_kind::Y_OVER_D,
    coord_kind::Y_M,
    coord_kind::YZ_OVER_D,
    coord_kind::YZ_M,
];

/// How often the solver checks, while waiting, whether the partner's node died [s].
pub const LIVENESS_CHECK_S: f64 = 1.0;

/// Shortest window, in the case's initial time steps: the run loop lands on every window
/// end, so a window must hold at least one step.
pub const MIN_WINDOW_STEPS: f64 = 1.0;

/// What the solver does when the partner is lost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartnerLoss {
    /// Stop with a diagnosis, final snapshot and summary; exit non-zero.
    Abort,
    /// Carry on with the last inflow, flagged.
    Hold,
    /// Keep waiting, with a warning every window timeout.
    Wait,
}

impl PartnerLoss {
    fn code(self) -> u16 {
        match self {
            PartnerLoss::Abort => peer_loss::ABORT,
            PartnerLoss::Hold => peer_loss::HOLD,
            PartnerLoss::Wait => peer_loss::WAIT,
        }
    }
}

/// The resolved `[coupling]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct CouplingConfig {
    /// `<case>` of the service names.
    pub service: String,
    /// What the partner does, [`pipesph_interfaces::role`] bits.
    pub role: u16,
    /// [`pipesph_interfaces::sync_mode`].
    pub sync: u16,
    /// Window length [s].
    pub window_s: f64,
    /// Handshake timeout [s].
    pub handshake_timeout_s: f64,
    /// Window timeout [s].
    pub window_timeout_s: f64,
    /// Partner-loss policy.
    pub on_partner_loss: PartnerLoss,
    /// Most points an inflow profile may have.
    pub max_points: u32,
    /// Start of the coupled run [s] (the case starts at 0).
    pub t_start_s: f64,
    /// End of the coupled run [s] (the case's end time).
    pub t_end_s: f64,
    /// Channel height or pipe diameter [m] (the pipe diameter of the handshake).
    pub height_m: f64,
    /// Lower wall, the pipe's bottom [m].
    pub y0_m: f64,
    /// A pipe's axis (y, z) [m] (its radius `height_m / 2`), None across a 2-D channel.
    pub pipe_centre_m: Option<[f64; 2]>,
    /// Absolute pressure every gauge pressure refers to: the background pressure [Pa].
    pub p_ref_pa: f64,
    /// Phase names and rest densities, in case order.
    pub phases: Vec<(String, f64)>,
    /// Most outflow profile points (one per lattice row across y; a pipe has fewer rings).
    pub outlet_points: u32,
    /// [`coord_kind`] of the published outflow profile: `Y_OVER_D` (rows) or, in a pipe,
    /// `R_OVER_R` (rings) or `YZ_OVER_D` (cells across the section).
    pub outflow_coord: u16,
}

/// The outflow threshold's state a window's end publishes.
#[derive(Clone, Copy, Debug)]
pub struct Outflow<'a> {
    /// Over the lattice rows across y.
    pub rows: &'a OutflowProfile,
    /// Over rings about a pipe's axis (empty in a channel).
    pub rings: &'a OutflowProfile,
    /// Over cells across a pipe's section (empty unless the outflow is over (y, z)).
    pub cells: &'a OutflowProfile,
    /// Mass each phase has lost through the outlet so far [kg].
    pub outlet_mass_kg: &'a [f64],
}

impl CouplingConfig {
    /// The coordinate kinds this case accepts.
    pub fn coord_kinds(&self) -> &'static [u16] {
        match self.pipe_centre_m {
            Some(_) => &PIPE_COORD_KINDS,
            None => &CHANNEL_COORD_KINDS,
        }
    }

    /// The solver's section coordinate [m] of a profile coordinate `coord` of kind `kind`
    /// (a height, or for `R_OVER_R` a distance from the pipe's axis; the height of a (y, z)
    /// kind's first coordinate), and the axis it is measured along.
    fn section_coordinate(&self, kind: u16, coord: f64) -> (FrameAxis, f64) {
        match (kind, self.pipe_centre_m) {
            (coord_kind::R_OVER_R, Some(centre_m)) => {
                (FrameAxis::Radius { centre_m }, coord * 0.5 * self.height_m)
            }
            (coord_kind::Y_OVER_D | coord_kind::YZ_OVER_D, _) => {
                (FrameAxis::Height, self.axis_y_m() + coord * self.height_m)
            }
            _ => (FrameAxis::Height, self.axis_y_m() + coord),
        }
    }

    /// The section points (y, z) [m] of the profile `points` of a (y, z) kind (None for a
    /// kind with one coordinate).
    fn section_points(&self, kind: u16, points: &[ProfilePointV1]) -> Option<Vec<[f64; 2]>> {
        let scale = match kind {
            coord_kind::YZ_OVER_D => self.height_m,
            coord_kind::YZ_M => 1.0,
            _ => return None,
        };
        let centre = self.pipe_centre_m?;
        Some(
            points
                .iter()
                .map(|p| {
                    [
                        centre[0] + scale * p.coord[0] as f64,
                        centre[1] + scale * p.coord[1] as f64,
                    ]
                })
                .collect(),
        )
    }

    /// The profile coordinate of kind `kind` of a section coordinate `section_m` (the inverse
    /// of [`section_coordinate`](Self::section_coordinate)).
    fn profile_coordinate(&self, kind: u16, section_m: f64) -> f64 {
        match kind {
            coord_kind::R_OVER_R => section_m / (0.5 * self.height_m),
            coord_kind::Y_OVER_D => (section_m - self.axis_y_m()) / self.height_m,
            _ => section_m - self.axis_y_m(),
        }
    }

    /// The published coordinate of bin `b` of the outflow `profile` (None for a cell whose
    /// centre lies outside the pipe's section, whose few particles the partner then misses).
    fn outflow_coordinates(&self, profile: &OutflowProfile, b: usize) -> Option<[f32; 2]> {
        let first = self.profile_coordinate(self.outflow_coord, profile.y_m[b]);
        match (self.outflow_coord, self.pipe_centre_m) {
            (coord_kind::YZ_OVER_D, Some(centre)) => {
                let second = (profile.z_m[b] - centre[1]) / self.height_m;
                (first.hypot(second) <= 0.5).then_some([first as f32, second as f32])
            }
            _ => Some([first as f32, 0.0]),
        }
    }

    /// Height of the channel's centre line or the pipe's axis [m].
    fn axis_y_m(&self) -> f64 {
        self.y0_m + 0.5 * self.height_m
    }

    /// Whether the partner provides the inflow.
    pub fn partner_provides_inflow(&self) -> bool {
        self.role & role::INLET_PROVIDER != 0
    }

    /// End time of window `k` [s] (the run's end for the last one).
    fn window_end_s(&self, k: u64) -> f64 {
        self.window_start_s(k + 1).min(self.t_end_s)
    }

    /// Start time of window `k` [s]: t_k = t_start + k Δt_window.
    pub fn window_start_s(&self, k: u64) -> f64 {
        self.t_start_s + k as f64 * self.window_s
    }

    /// The window that starts at `time_s`, if `time_s` is a window boundary before the end
    /// (within [`WINDOW_TIME_TOLERANCE`](pipesph_interfaces::WINDOW_TIME_TOLERANCE) of a window):
    /// where a coupled run can restart.
    pub fn window_starting_at(&self, time_s: f64) -> Option<u64> {
        let windows = (time_s - self.t_start_s) / self.window_s;
        let k = windows.round();
        let on_boundary = (windows - k).abs() <= pipesph_interfaces::WINDOW_TIME_TOLERANCE;
        (on_boundary && k >= 0.0 && (k as u64) < self.windows()).then_some(k as u64)
    }

    /// Number of windows of the run.
    pub fn windows(&self) -> u64 {
        let n = (self.t_end_s - self.t_start_s) / self.window_s;
        (n - pipesph_interfaces::WINDOW_TIME_TOLERANCE)
            .ceil()
            .max(1.0) as u64
    }
}

/// Why coupling stopped the run.
#[derive(Debug, thiserror::Error)]
pub enum CouplingError {
    /// iceoryx2 could not create or use a service.
    #[error("coupling transport: {0}")]
    Transport(String),
    /// No partner said Hello within the handshake timeout.
    #[error("no partner completed the handshake on {service} within {timeout_s} s")]
    NoPartner {
        /// The `<case>` part of the service names.
        service: String,
        /// The timeout [s].
        timeout_s: f64,
    },
    /// The partner's Hello was rejected.
    #[error("{0}")]
    Rejected(String),
    /// The partner was lost and the policy is `abort`.
    #[error("partner lost in window {window} (t = {time_s} s): {why}")]
    PartnerLost {
        /// The window waited for.
        window: u64,
        /// Simulation time [s].
        time_s: f64,
        /// Dead node or silence.
        why: String,
    },
    /// A validated profile's points across the section could not be triangulated (the
    /// validation's strictly increasing coordinates exclude it).
    #[error("the inflow profile of window {window}: its points across the section: {why}")]
    SectionPoints {
        /// The message's window.
        window: u64,
        /// What the triangulation found.
        why: String,
    },
    /// The partner aborted the run.
    #[error("the partner aborted the run in window {window}")]
    PartnerAborted {
        /// The window of the ABORT message.
        window: u64,
    },
    /// A coupled run restarts only where a window starts.
    #[error(
        "a coupled run restarts only at the start of a coupling window: t = {time_s} s is not \
         a multiple of coupling.window_s = {window_s} s before the end"
    )]
    RestartInsideWindow {
        /// The checkpoint's time [s].
        time_s: f64,
        /// The window length [s].
        window_s: f64,
    },
}

/// An inflow message as received (copied out of shared memory).
#[derive(Clone, Debug, PartialEq)]
pub struct InflowMessage {
    /// The header.
    pub header: MsgHeaderV1,
    /// The profile points (empty for a bulk message).
    pub points: Vec<ProfilePointV1>,
    /// The bulk state, for a bulk message.
    pub bulk: Option<BulkStateV1>,
}

/// The transport under the protocol: iceoryx2 ([`iox2::Iox2Link`]).
pub trait Link {
    /// Waits up to `timeout` for a partner's Hello and answers it with `answer(&hello)`.
    /// `Ok(None)`: nothing arrived in time.
    fn handshake(
        &mut self,
        timeout: Duration,
        answer: &mut dyn FnMut(&HelloV1) -> WelcomeV1,
    ) -> Result<Option<(HelloV1, WelcomeV1)>, CouplingError>;
    /// Waits up to `timeout` for the next inflow message; `Ok(None)`: none arrived.
    fn next_inflow(&mut self, timeout: Duration) -> Result<Option<InflowMessage>, CouplingError>;
    /// Publishes one window's outflow.
    fn publish_outflow(
        &mut self,
        header: &MsgHeaderV1,
        points: &[ProfilePointV1],
        bulk: &BulkStateV1,
    ) -> Result<(), CouplingError>;
    /// Tells the partner an inflow message of `kind` was accepted (`event_id::ACK`).
    fn acknowledge(&mut self, kind: u16) -> Result<(), CouplingError>;
    /// The partner publishes bulk states (not profiles).
    fn set_bulk_inflow(&mut self, bulk: bool);
    /// Publishes the solver's heartbeat.
    fn publish_status(
        &mut self,
        header: &MsgHeaderV1,
        status: &StatusV1,
    ) -> Result<(), CouplingError>;
    /// Whether the partner is still there: runs the dead-node scan (cleaning up what a dead
    /// partner left) and looks for the partner's ports.
    fn partner_alive(&mut self) -> bool;
    /// The solver starts to compute `window` (a replay hands out what was taken in it).
    fn enter_window(&mut self, _window: u64) {}
    /// Whether the run this link replays restarted at `window`: its record holds an accepted
    /// `INITIAL` message of that window, the start value of its interpolation. A live transport
    /// always says `false`.
    fn restarted_at(&self, _window: u64) -> bool {
        false
    }
    /// Whether waiting is pointless: nothing more will arrive for the current window (a
    /// replay whose record is used up for it). A live transport always says `false`.
    fn nothing_due(&self) -> bool {
        false
    }
    /// How a replay's outflow compares with its record (`None`: not a replay).
    fn replay_report(&self) -> Option<record::ReplayReport> {
        None
    }
}

/// Counters and timings of a coupled run (`summary.json` `coupling`).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct CouplingStats {
    /// Windows completed.
    pub windows: u64,
    /// Inflow messages accepted.
    pub inflow_accepted: u64,
    /// Inflow messages rejected, with the first few reasons.
    pub inflow_rejected: u64,
    /// The reasons of the first rejections (at most [`MAX_LOGGED_REJECTIONS`]).
    pub rejections: Vec<String>,
    /// Outflow messages published.
    pub outflow_published: u64,
    /// Wall time spent waiting for the partner [s].
    pub wait_s: f64,
    /// Wall time spent on the exchange itself (validation, conversion, publishing) [s].
    pub exchange_s: f64,
    /// Windows run on held inflow after the partner was lost (`hold`).
    pub held_windows: u64,
    /// Why the inflow is held, if it is.
    pub held_since: Option<String>,
    /// The partner's name from its Hello.
    pub partner: String,
    /// Whether the partner sent FINAL.
    pub partner_final: bool,
    /// For a replay (`--replay`): how its outflow compares with the record.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay: Option<record::ReplayReport>,
}

/// Rejections whose reason `summary.json` keeps (all are counted and logged).
pub const MAX_LOGGED_REJECTIONS: usize = 20;

/// The protocol state of a coupled run on the solver's side.
pub struct Coupler {
    /// The configuration.
    pub config: CouplingConfig,
    link: Box<dyn Link>,
    welcome: WelcomeV1,
    /// The window being computed.
    window: u64,
    /// The last accepted inflow frame (valid at its `t_s`).
    last_frame: Option<InflowFrame>,
    /// Whether the `INITIAL` frame is still expected.
    expect_initial: bool,
    /// Last window accepted and whether it was the `INITIAL` message (free-running).
    last_accepted: Option<(u64, bool)>,
    /// Mass that had left through the outlet by the start of the window, per phase [kg].
    outlet_mass_start_kg: Vec<f64>,
    /// The partner's Hello.
    pub hello: HelloV1,
    /// Counters.
    pub stats: CouplingStats,
    /// The partner sent FINAL or the policy is holding: no more waiting.
    done: bool,
    last_status: Option<Instant>,
    steps: u64,
    /// Messages taken or sent since the last [`take_record`](Self::take_record).
    record: Vec<record::Recorded>,
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

impl Coupler {
    /// Waits for the partner's handshake on `link`, answers it, and takes the first inflow.
    ///
    /// `first_window` is 0 for a new run; a run restarted from a checkpoint at the start of
    /// window k passes k, which the Welcome tells the partner (interfaces README 6.7).
    pub fn start(
        config: CouplingConfig,
        mut link: Box<dyn Link>,
        first_window: u64,
    ) -> Result<Self, CouplingError> {
        let names: Vec<String> = config.phases.iter().map(|p| p.0.clone()).collect();
        let phase_specs: Vec<validate::PhaseSpec> = config
            .phases
            .iter()
            .zip(&names)
            .map(|((_, rho), name)| validate::PhaseSpec {
                name,
                density_kg_m3: *rho,
            })
            .collect();
        let expectations = validate::SolverExpectations {
            phases: &phase_specs,
            coord_kinds: config.coord_kinds(),
            sync_mode: config.sync,
            t_start_s: config.t_start_s,
            t_end_s: config.t_end_s,
            pipe_diameter_m: config.height_m,
            min_window_dt_s: 0.0,
            window_quantum_s: 0.0,
            roles_taken: 0,
        };
        let rejection: std::cell::RefCell<Option<String>> = std::cell::RefCell::new(None);
        let mut answer = |hello: &HelloV1| -> WelcomeV1 {
            match validate::validate_hello(hello, &expectations) {
                Err(r) => {
                    *rejection.borrow_mut() = Some(r.to_string());
                    WelcomeV1::rejected(&r)
                }
                Ok(()) if hello.role != config.role => {
                    let r = validate::HelloRejection {
                        reason: pipesph_interfaces::welcome_reason::ROLE,
                        message: format!(
                            "role {} asked, the case is coupled with role {}",
                            hello.role, config.role
                        ),
                    };
                    *rejection.borrow_mut() = Some(r.to_string());
                    WelcomeV1::rejected(&r)
                }
                Ok(()) => {
                    *rejection.borrow_mut() = None;
                    welcome(&config, hello, first_window)
                }
            }
        };
        let deadline = Instant::now() + Duration::from_secs_f64(config.handshake_timeout_s);
        let (hello, welcome) = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(match rejection.take() {
                    Some(r) => CouplingError::Rejected(r),
                    None => CouplingError::NoPartner {
                        service: config.service.clone(),
                        timeout_s: config.handshake_timeout_s,
                    },
                });
            }
            match link.handshake(left, &mut answer)? {
                Some((hello, welcome)) if welcome.accepted == 1 => break (hello, welcome),
                Some(_) => {
                    log::warn!(
                        "coupling: {}",
                        rejection.borrow().as_deref().unwrap_or("hello rejected")
                    );
                }
                None => {}
            }
            if link.replay_report().is_some() {
                // A replay has one Hello, answered: nobody else will come.
                return Err(match rejection.take() {
                    Some(r) => CouplingError::Rejected(r),
                    None => CouplingError::NoPartner {
                        service: config.service.clone(),
                        timeout_s: 0.0,
                    },
                });
            }
        };
        link.set_bulk_inflow(hello.inflow_kind == pipesph_interfaces::inflow_kind::BULK);
        let stats = CouplingStats {
            partner: pipesph_interfaces::text::read_text(&hello.participant)
                .unwrap_or("?")
                .to_owned(),
            ..CouplingStats::default()
        };
        let n = config.phases.len();
        let provides = config.partner_provides_inflow();
        Ok(Self {
            config,
            link,
            welcome,
            window: first_window,
            last_frame: None,
            expect_initial: provides,
            last_accepted: None,
            outlet_mass_start_kg: vec![0.0; n],
            hello,
            stats,
            done: !provides,
            last_status: None,
            steps: 0,
            record: Vec::new(),
        })
    }

    /// The messages taken or sent since the last call, in that order (for `series.h5`).
    pub fn take_record(&mut self) -> Vec<record::Recorded> {
        std::mem::take(&mut self.record)
    }

    /// The agreed Welcome.
    pub fn welcome(&self) -> &WelcomeV1 {
        &self.welcome
    }

    /// End time of the window being computed [s].
    pub fn window_end_s(&self) -> f64 {
        self.config.window_end_s(self.window)
    }

    /// The window being computed.
    pub fn window(&self) -> u64 {
        self.window
    }

    /// The inflow for the window being computed, waiting for it as the sync mode says. Call
    /// once before the first window and after each [`end_window`](Self::end_window).
    /// `Ok(None)`: the partner does not provide the inflow, or it is held as it was.
    pub fn inflow_for_window(
        &mut self,
        time_s: f64,
    ) -> Result<Option<CoupledInflow>, CouplingError> {
        if !self.config.partner_provides_inflow() {
            return Ok(None);
        }
        self.link.enter_window(self.window);
        if self.expect_initial || self.link.restarted_at(self.window) {
            // Free-running, the first message may already have replaced the INITIAL one in the
            // inlet's buffer of one: any valid message starts the run.
            let rule = if self.config.sync == sync_mode::FREE_RUNNING {
                WindowRule::After {
                    last: None,
                    last_initial: false,
                }
            } else {
                WindowRule::Exactly {
                    window: self.window,
                    initial: true,
                }
            };
            let frame = self.wait_for(self.window, rule, time_s)?;
            self.expect_initial = false;
            if let Some(f) = frame {
                self.last_frame = Some(f);
            }
        }
        let k = self.window;
        let wanted = match self.config.sync {
            sync_mode::LOCK_STEP => Some(k),
            // Parallel: window k − 1, valid at t_k (window 0 runs on the INITIAL frame).
            sync_mode::PARALLEL => k.checked_sub(1),
            _ => None,
        };
        let before = self.last_frame.clone();
        let after = match (self.config.sync, wanted) {
            (sync_mode::FREE_RUNNING, _) => self.newest_available()?,
            (_, Some(w)) if !self.done => {
                let rule = WindowRule::Exactly {
                    window: w,
                    initial: false,
                };
                self.wait_for(w, rule, time_s)?
            }
            _ => None,
        };
        if let Some(f) = &after {
            self.last_frame = Some(f.clone());
        }
        let inflow = match (self.config.sync, before, after) {
            (sync_mode::LOCK_STEP, Some(b), Some(a)) => CoupledInflow::linear(b, a),
            (_, _, Some(a)) => CoupledInflow::held(a),
            (_, Some(b), None) => CoupledInflow::held(b),
            (_, None, None) => return Ok(None),
        };
        Ok(Some(inflow))
    }

    /// Takes every message that has arrived and keeps the newest valid one (free-running).
    fn newest_available(&mut self) -> Result<Option<InflowFrame>, CouplingError> {
        let mut newest = None;
        while let Some(msg) = self.link.next_inflow(Duration::ZERO)? {
            let rule = WindowRule::After {
                last: self.last_accepted.map(|(w, _)| w),
                last_initial: self.last_accepted.is_some_and(|(_, initial)| initial),
            };
            if let Some(frame) = self.accept(msg, rule)? {
                newest = Some(frame);
            }
        }
        Ok(newest)
    }

    /// Waits for the valid inflow of window `k` (a message that passes `rule`), dropping
    /// rejected messages, until the window timeout; then the partner-loss policy.
    fn wait_for(
        &mut self,
        k: u64,
        rule: WindowRule,
        time_s: f64,
    ) -> Result<Option<InflowFrame>, CouplingError> {
        let started = Instant::now();
        let timeout = Duration::from_secs_f64(self.config.window_timeout_s);
        let mut last_liveness = Instant::now();
        let mut warned_at = Instant::now();
        loop {
            let waited = started.elapsed();
            if waited >= timeout && self.config.on_partner_loss != PartnerLoss::Wait {
                self.stats.wait_s += started.elapsed().as_secs_f64();
                return self.lost(
                    k,
                    time_s,
                    format!(
                        "no valid data for window {k} within the window timeout of {} s",
                        self.config.window_timeout_s
                    ),
                );
            }
            if self.config.on_partner_loss == PartnerLoss::Wait && warned_at.elapsed() >= timeout {
                log::warn!(
                    "coupling: still waiting for window {k} after {:.0} s",
                    waited.as_secs_f64()
                );
                warned_at = Instant::now();
            }
            self.heartbeat(time_s, false)?;
            let slice = Duration::from_secs_f64(LIVENESS_CHECK_S)
                .min(timeout.saturating_sub(waited).max(Duration::from_millis(1)));
            if let Some(msg) = self.link.next_inflow(slice)? {
                if let Some(frame) = self.accept(msg, rule)? {
                    self.stats.wait_s += started.elapsed().as_secs_f64();
                    return Ok(Some(frame));
                }
                if self.done {
                    self.stats.wait_s += started.elapsed().as_secs_f64();
                    return Ok(None);
                }
            } else if self.link.nothing_due() {
                self.stats.wait_s += started.elapsed().as_secs_f64();
                return self.lost(
                    k,
                    time_s,
                    format!("the replayed record holds no more inflow for window {k}"),
                );
            }
            if last_liveness.elapsed().as_secs_f64() >= LIVENESS_CHECK_S {
                last_liveness = Instant::now();
                if !self.link.partner_alive() {
                    self.stats.wait_s += started.elapsed().as_secs_f64();
                    return self.lost(k, time_s, "the partner's process died".into());
                }
            }
        }
    }

    /// The partner is lost: abort, or hold the last inflow from now on.
    fn lost(
        &mut self,
        window: u64,
        time_s: f64,
        why: String,
    ) -> Result<Option<InflowFrame>, CouplingError> {
        log::warn!("coupling: partner lost in window {window}: {why}");
        match self.config.on_partner_loss {
            PartnerLoss::Abort => Err(CouplingError::PartnerLost {
                window,
                time_s,
                why,
            }),
            PartnerLoss::Hold | PartnerLoss::Wait => {
                self.done = true;
                self.stats.held_since = Some(format!("window {window}, t = {time_s} s: {why}"));
                Ok(None)
            }
        }
    }

    /// Validates a message; a valid one becomes a frame, a rejected one is logged and dropped.
    fn accept(
        &mut self,
        msg: InflowMessage,
        rule: WindowRule,
    ) -> Result<Option<InflowFrame>, CouplingError> {
        let exchange = Instant::now();
        let expected = Expected {
            n_phases: self.config.phases.len(),
            capacity: self.welcome.max_points,
            window: rule,
            grid: Some(WindowGrid {
                t_start_s: self.welcome.t_start_s,
                window_dt_s: self.welcome.window_dt_s,
                t_end_s: self.welcome.t_end_s,
            }),
            coord_kind: self.hello.coord_kind,
            pipe_diameter_m: self.config.height_m,
        };
        let checked = match &msg.bulk {
            Some(b) => validate::validate_bulk(&msg.header, b, &expected),
            None => validate::validate_profile(&msg.header, &msg.points, &expected),
        };
        self.record.push(record::Recorded::Inflow {
            solver_window: self.window,
            rejection_code: checked.as_ref().err().map_or(0, Rejection::code),
            message: msg.clone(),
        });
        let result = match checked {
            Err(r) => {
                self.reject(&msg, r);
                Ok(None)
            }
            Ok(()) if msg.header.has(flag::ABORT) => Err(CouplingError::PartnerAborted {
                window: msg.header.window,
            }),
            Ok(()) => {
                self.link.acknowledge(msg.header.kind)?;
                self.stats.inflow_accepted += 1;
                self.last_accepted = Some((msg.header.window, msg.header.has(flag::INITIAL)));
                if msg.header.has(flag::FINAL) {
                    self.stats.partner_final = true;
                    self.done = true;
                }
                self.frame(&msg).map(Some)
            }
        };
        self.stats.exchange_s += exchange.elapsed().as_secs_f64();
        result
    }

    fn reject(&mut self, msg: &InflowMessage, r: Rejection) {
        let reason = format!("window {}: {r}", msg.header.window);
        log::warn!("coupling: rejected inflow message, {reason}");
        self.stats.inflow_rejected += 1;
        if self.stats.rejections.len() < MAX_LOGGED_REJECTIONS {
            self.stats.rejections.push(reason);
        }
    }

    /// A validated message in the solver's frame: heights from the domain's lower corner,
    /// radii from the pipe's axis, or points (y, z) across its section [m].
    fn frame(&self, msg: &InflowMessage) -> Result<InflowFrame, CouplingError> {
        let c = &self.config;
        let coord = self.hello.coord_kind;
        let t_s = msg.header.t_end_s;
        match &msg.bulk {
            Some(b) => Ok(spread_bulk(b, c, t_s)),
            None => {
                let axis = match c.section_points(coord, &msg.points) {
                    Some(points) => {
                        FrameAxis::Section(ScatteredSection::new(points).map_err(|e| {
                            CouplingError::SectionPoints {
                                window: msg.header.window,
                                why: e.to_string(),
                            }
                        })?)
                    }
                    None => c.section_coordinate(coord, 0.0).0,
                };
                let mut f = InflowFrame {
                    t_s,
                    axis,
                    coord_m: Vec::with_capacity(msg.points.len()),
                    u_m_s: Vec::with_capacity(msg.points.len()),
                    p_gauge_pa: Vec::with_capacity(msg.points.len()),
                    alpha: Vec::with_capacity(msg.points.len()),
                };
                for p in &msg.points {
                    f.coord_m
                        .push(c.section_coordinate(coord, p.coord[0] as f64).1);
                    f.u_m_s.push(p.vel_m_s[0] as f64);
                    f.p_gauge_pa.push(p.p_gauge_pa as f64);
                    let mut a = [0.0; MAX_PHASES];
                    for (k, x) in a.iter_mut().enumerate().take(c.phases.len()) {
                        *x = p.phase_fraction[k] as f64;
                    }
                    f.alpha.push(a);
                }
                Ok(f)
            }
        }
    }

    /// Publishes the outflow at the start of the run, flagged `INITIAL` (call once, after
    /// [`start`](Self::start), with the outflow threshold's state at the first window's start).
    pub fn initial_outflow(&mut self, outflow: Outflow<'_>) -> Result<(), CouplingError> {
        let t0 = self.config.window_start_s(self.window);
        self.outlet_mass_start_kg = outflow.outlet_mass_kg.to_vec();
        self.publish(flag::INITIAL, t0, t0, outflow)
    }

    /// Publishes the outflow of the window just ended and moves to the next window.
    pub fn end_window(
        &mut self,
        time_s: f64,
        steps: u64,
        outflow: Outflow<'_>,
    ) -> Result<(), CouplingError> {
        let k = self.window;
        let t0 = self.config.window_start_s(k);
        let held = self.done && self.config.partner_provides_inflow() && !self.stats.partner_final;
        let mut flags = 0;
        if k + 1 >= self.config.windows() {
            flags |= flag::FINAL;
        }
        if held {
            // The inflow behind this outflow is the last one held (partner lost, `hold`).
            flags |= flag::REPEAT;
            self.stats.held_windows += 1;
        }
        self.publish(flags, t0, time_s, outflow)?;
        self.outlet_mass_start_kg = outflow.outlet_mass_kg.to_vec();
        self.stats.windows += 1;
        self.window += 1;
        self.steps = steps;
        self.heartbeat(time_s, false)
    }

    /// Tells the partner the solver aborts: an ABORT message on the outflow services.
    pub fn abort(&mut self, time_s: f64) {
        let mut header = MsgHeaderV1::new(kind::PROFILE, self.window, 0.0, 0.0);
        header.flags = flag::ABORT;
        header.sender_time_s = time_s;
        header.wall_clock_ns = now_ns();
        let _ = self
            .link
            .publish_outflow(&header, &[], &BulkStateV1::ZEROED);
        self.record.push(record::Recorded::Outflow {
            header,
            points: Vec::new(),
            bulk: BulkStateV1::ZEROED,
        });
    }

    /// One outflow message over [t0, t1]: the threshold's profile and the bulk state.
    fn publish(
        &mut self,
        flags: u16,
        t0: f64,
        t1: f64,
        outflow: Outflow<'_>,
    ) -> Result<(), CouplingError> {
        let exchange = Instant::now();
        let c = &self.config;
        let mut header = MsgHeaderV1::new(kind::PROFILE, self.window, t0, t1);
        header.flags = flags;
        header.sender_time_s = t1;
        header.wall_clock_ns = now_ns();
        let profile = match c.outflow_coord {
            coord_kind::R_OVER_R => outflow.rings,
            coord_kind::YZ_OVER_D => outflow.cells,
            _ => outflow.rows,
        };
        let points: Vec<ProfilePointV1> = (0..profile.y_m.len())
            .filter(|&b| profile.samples.get(b).is_some_and(|&n| n > 0))
            .filter_map(|b| Some((b, c.outflow_coordinates(profile, b)?)))
            .map(|(b, coord)| {
                let mut fraction = [0.0f32; MAX_PHASES];
                for (f, a) in fraction.iter_mut().zip(&profile.alpha[b]) {
                    *f = *a as f32;
                }
                ProfilePointV1 {
                    coord,
                    vel_m_s: [profile.u_m_s[b] as f32, 0.0, 0.0],
                    p_gauge_pa: (profile.p_pa[b] - c.p_ref_pa) as f32,
                    phase_fraction: fraction,
                    ..ProfilePointV1::ZEROED
                }
            })
            .collect();
        header.n_points = points.len() as u32;
        let window_s = if t1 > t0 { t1 - t0 } else { c.window_s };
        let bulk = outflow_bulk(
            c,
            outflow.rows,
            outflow.outlet_mass_kg,
            &self.outlet_mass_start_kg,
            window_s,
        );
        self.link.publish_outflow(&header, &points, &bulk)?;
        self.stats.replay = self.link.replay_report();
        self.record.push(record::Recorded::Outflow {
            header,
            points,
            bulk,
        });
        self.stats.outflow_published += 1;
        self.stats.exchange_s += exchange.elapsed().as_secs_f64();
        Ok(())
    }

    /// Publishes the heartbeat at most every second, or now when `force`.
    pub fn heartbeat(&mut self, time_s: f64, force: bool) -> Result<(), CouplingError> {
        let due = self.last_status.is_none_or(|t| {
            t.elapsed().as_secs_f64() >= pipesph_interfaces::timeouts::HEARTBEAT_PERIOD_S
        });
        if !(due || force) {
            return Ok(());
        }
        self.last_status = Some(Instant::now());
        let mut header = MsgHeaderV1::new(kind::STATUS, self.window, time_s, time_s);
        header.sender_time_s = time_s;
        header.wall_clock_ns = now_ns();
        let mut status = StatusV1 {
            role: role::SOLVER,
            state: if self.window >= self.config.windows() {
                state::FINISHED
            } else if self.stats.held_since.is_some() {
                state::HOLDING
            } else {
                state::RUNNING
            },
            rejected_count: self.stats.inflow_rejected as u32,
            steps: self.steps,
            ..StatusV1::ZEROED
        };
        if let Some(r) = self.stats.rejections.last() {
            pipesph_interfaces::text::write_text(&mut status.last_error, r);
        }
        pipesph_interfaces::text::write_text(&mut status.participant, "pipesph");
        self.record
            .push(record::Recorded::Status { header, status });
        self.link.publish_status(&header, &status)
    }
}

/// The Welcome that accepts `hello` for this case, the partner starting at `first_window`.
fn welcome(c: &CouplingConfig, hello: &HelloV1, first_window: u64) -> WelcomeV1 {
    let pick = |asked: f64, default: f64| if asked > 0.0 { asked } else { default };
    let mut w = WelcomeV1 {
        accepted: 1,
        reason: pipesph_interfaces::welcome_reason::OK,
        schema_major: SCHEMA_MAJOR,
        schema_minor: SCHEMA_MINOR,
        sync_mode: c.sync,
        peer_loss: c.on_partner_loss.code(),
        profile_model: profile_model::STRATIFIED,
        first_window,
        window_dt_s: c.window_s,
        t_start_s: c.t_start_s,
        t_end_s: c.t_end_s,
        p_ref_pa: c.p_ref_pa,
        window_timeout_s: c.window_timeout_s,
        send_timeout_s: pick(hello.send_timeout_s, pipesph_interfaces::timeouts::SEND_S),
        heartbeat_period_s: pick(
            hello.heartbeat_period_s,
            pipesph_interfaces::timeouts::HEARTBEAT_PERIOD_S,
        ),
        heartbeat_timeout_s: pick(
            hello.heartbeat_timeout_s,
            pipesph_interfaces::timeouts::HEARTBEAT_TIMEOUT_S,
        ),
        max_points: c.max_points,
        outlet_points: c.outlet_points,
        ..WelcomeV1::ZEROED
    };
    pipesph_interfaces::text::write_text(&mut w.message, "accepted");
    w
}

/// A bulk inflow spread into a profile: the phases as layers by holdup, heaviest at the
/// bottom, each at its area-averaged velocity (`STRATIFIED`, the model the Welcome names). In
/// a pipe a layer's holdup is its share of the circle: its top is where the segment below
/// holds the cumulative holdup ([`segment_height_m`]).
pub fn spread_bulk(b: &BulkStateV1, c: &CouplingConfig, t_s: f64) -> InflowFrame {
    let n = c.phases.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| c.phases[b].1.total_cmp(&c.phases[a].1));
    let radius_m = 0.5 * c.height_m;
    let section_m2 = match c.pipe_centre_m {
        Some(_) => std::f64::consts::PI * radius_m * radius_m,
        None => c.height_m,
    };
    let velocity = |k: usize| -> f64 {
        let area_m2 = section_m2 * b.holdup[k];
        match b.flow_basis {
            flow_basis::MASS_FLOW if area_m2 > 0.0 => {
                b.mass_flow_kg_s[k] / (c.phases[k].1 * area_m2)
            }
            flow_basis::VOL_FLOW if area_m2 > 0.0 => b.vol_flow_m3_s[k] / area_m2,
            _ => b.phase_vel_m_s[k],
        }
    };
    let height_below = |holdup: f64| match c.pipe_centre_m {
        Some(_) => segment_height_m(holdup, radius_m),
        None => holdup * c.height_m,
    };
    // Two points per layer, at its bottom and top (a step profile between layers).
    let mut f = InflowFrame {
        t_s,
        axis: FrameAxis::Height,
        coord_m: Vec::new(),
        u_m_s: Vec::new(),
        p_gauge_pa: Vec::new(),
        alpha: Vec::new(),
    };
    let mut below = 0.0;
    for &k in &order {
        if b.holdup[k] <= 0.0 {
            continue;
        }
        let (bottom, top) = (height_below(below), height_below(below + b.holdup[k]));
        below += b.holdup[k];
        let mut a = [0.0; MAX_PHASES];
        a[k] = 1.0;
        for y in [bottom, top] {
            f.coord_m.push(c.y0_m + y);
            f.u_m_s.push(velocity(k));
            f.p_gauge_pa.push(b.p_mean_gauge_pa);
            f.alpha.push(a);
        }
    }
    f
}

/// Bisection steps of [`segment_height_m`] (2^-60 of the diameter).
const SEGMENT_BISECTION_STEPS: usize = 60;

/// Height above a circle's bottom below which the circular segment holds the fraction
/// `holdup` of the circle's area (0 and 2R at the ends, and beyond them) [m]: with
/// θ = 2 acos(1 − h/R) the segment's share is (θ − sin θ)/(2π), increasing in h.
pub fn segment_height_m(holdup: f64, radius_m: f64) -> f64 {
    let share = |h: f64| {
        let theta = 2.0 * (1.0 - h / radius_m).clamp(-1.0, 1.0).acos();
        (theta - theta.sin()) / std::f64::consts::TAU
    };
    // The ends exactly: near them the share is flat in h (to third order at the top).
    if holdup <= 0.0 {
        return 0.0;
    }
    if holdup >= 1.0 {
        return 2.0 * radius_m;
    }
    let target = holdup;
    let (mut lo, mut hi) = (0.0, 2.0 * radius_m);
    for _ in 0..SEGMENT_BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        if share(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The outflow bulk state of a window: mean pressure and holdup over the threshold's rows,
/// each phase's mean velocity there, and its mass flow through the outlet over the window.
/// Across a channel every row weighs the same; across a pipe a row weighs its particles, which
/// fill its chord of the section.
fn outflow_bulk(
    c: &CouplingConfig,
    profile: &OutflowProfile,
    outlet_mass_kg: &[f64],
    start_kg: &[f64],
    window_s: f64,
) -> BulkStateV1 {
    let n = c.phases.len();
    let rows: Vec<usize> = (0..profile.y_m.len())
        .filter(|&b| profile.samples[b] > 0)
        .collect();
    let mut bulk = BulkStateV1 {
        flow_basis: flow_basis::MASS_FLOW,
        ..BulkStateV1::ZEROED
    };
    if rows.is_empty() {
        return bulk;
    }
    let weight = |b: usize| match c.pipe_centre_m {
        Some(_) => profile.samples[b] as f64,
        None => 1.0,
    };
    let m: f64 = rows.iter().map(|&b| weight(b)).sum();
    bulk.p_mean_gauge_pa = rows
        .iter()
        .map(|&b| weight(b) * profile.p_pa[b])
        .sum::<f64>()
        / m
        - c.p_ref_pa;
    for k in 0..n.min(MAX_PHASES) {
        let phase_weight: f64 = rows.iter().map(|&b| weight(b) * profile.alpha[b][k]).sum();
        bulk.holdup[k] = phase_weight / m;
        if phase_weight > 0.0 {
            bulk.phase_vel_m_s[k] = rows
                .iter()
                .map(|&b| weight(b) * profile.alpha[b][k] * profile.u_m_s[b])
                .sum::<f64>()
                / phase_weight;
        }
        let mass =
            outlet_mass_kg.get(k).copied().unwrap_or(0.0) - start_kg.get(k).copied().unwrap_or(0.0);
        bulk.mass_flow_kg_s[k] = mass / window_s;
        bulk.vol_flow_m3_s[k] = bulk.mass_flow_kg_s[k] / c.phases[k].1;
    }
    bulk
}
