//! An upstream pipeline model as a coupling partner of `pipesph run` (lock-step, the partner
//! leads): a pulsating bulk velocity U(t) = U0 (1 + a sin 2πt/T) across the whole section, and
//! a slug of the second phase filling the upper part of the section (holdup `--slug-holdup`)
//! from `--slug-start-s` for `--slug-duration-s`. Each window it publishes the inflow profile
//! valid at the window's end, then reads the solver's outflow of that window and prints one
//! line of it.
//!
//! ```text
//! cargo run --release --example upstream -- --case coupled_channel \
//!     --phase water:1000 --phase oil:800 --window-s 0.05 --end-s 2 --diameter-m 0.01
//! ```
//!
//! Options (SI): `--case NAME` (the case's `coupling.service`, default its name), `--phase
//! NAME:DENSITY` (in case order, repeatable), `--window-s`, `--end-s`, `--diameter-m`,
//! `--points N` (21), `--u0-m-s` (0.01), `--amplitude` (0.3), `--period-s` (1), `--slug-start-s`
//! (0.5), `--slug-duration-s` (0.5), `--slug-holdup` (0.5), `--timeout-s` (60), `--stop-after
//! K` (publish K windows, then stop sending: for the partner-loss tests), `--malformed KIND`
//! (send one malformed window-0 message first: `nan`, `order`, `fractions`, `schema`,
//! `window`, `count`), `--sync MODE` (`lock_step`, default, `parallel` or `free_running`, as
//! the case's `coupling.sync`; the partner behaves the same in each: it sends window k, then
//! reads the outflow of window k), `--role ROLE` (`inlet_provider`, default, or
//! `outlet_consumer`: it only reads the outflow), `--coord KIND` (`y_over_d`, default: `--points`
//! points along the vertical diameter; `yz_over_d`: a square grid of `--points` per side clipped
//! to the section's disc, for a round pipe), `--lateral-shear A` (0: the velocity
//! U(t) (1 + A · 2z/D) across the section, with `yz_over_d`).
//!
//! Exit status 0 when the run ended (FINAL received), 1 on any failure.

use core::time::Duration;
use pipesph_interfaces::partner::Partner;
use pipesph_interfaces::{
    coord_kind, flag, inflow_kind, kind, role, sync_mode, HelloV1, MsgHeaderV1, ProfilePointV1,
    MAX_PHASES, SCHEMA_MAJOR,
};

type Error = Box<dyn core::error::Error>;

struct Options {
    case: String,
    phases: Vec<(String, f64)>,
    window_s: f64,
    end_s: f64,
    diameter_m: f64,
    points: usize,
    u0_m_s: f64,
    amplitude: f64,
    period_s: f64,
    slug_start_s: f64,
    slug_duration_s: f64,
    slug_holdup: f64,
    timeout_s: f64,
    stop_after: Option<u64>,
    malformed: Option<String>,
    sync: u16,
    role: u16,
    coord: u16,
    lateral_shear: f64,
}

fn parse() -> Result<Options, Error> {
    let mut o = Options {
        case: String::new(),
        phases: Vec::new(),
        window_s: 0.05,
        end_s: 1.0,
        diameter_m: 0.01,
        points: 21,
        u0_m_s: 0.01,
        amplitude: 0.3,
        period_s: 1.0,
        slug_start_s: 0.5,
        slug_duration_s: 0.5,
        slug_holdup: 0.5,
        timeout_s: 60.0,
        stop_after: None,
        malformed: None,
        sync: sync_mode::LOCK_STEP,
        role: role::INLET_PROVIDER,
        coord: coord_kind::Y_OVER_D,
        lateral_shear: 0.0,
    };
    let mut args = std::env::args().skip(1);
    while let Some(key) = args.next() {
        let value = args.next().ok_or(format!("{key} needs a value"))?;
        let num = || -> Result<f64, Error> {
            value
                .parse::<f64>()
                .map_err(|e| format!("{key} {value}: {e}").into())
        };
        match key.as_str() {
            "--case" => o.case = value.clone(),
            "--phase" => {
                let (name, rho) = value
                    .split_once(':')
                    .ok_or(format!("--phase {value}: expected NAME:DENSITY"))?;
                o.phases.push((name.to_owned(), rho.parse()?));
            }
            "--window-s" => o.window_s = num()?,
            "--end-s" => o.end_s = num()?,
            "--diameter-m" => o.diameter_m = num()?,
            "--points" => o.points = value.parse()?,
            "--u0-m-s" => o.u0_m_s = num()?,
            "--amplitude" => o.amplitude = num()?,
            "--period-s" => o.period_s = num()?,
            "--slug-start-s" => o.slug_start_s = num()?,
            "--slug-duration-s" => o.slug_duration_s = num()?,
            "--slug-holdup" => o.slug_holdup = num()?,
            "--timeout-s" => o.timeout_s = num()?,
            "--stop-after" => o.stop_after = Some(value.parse()?),
            "--malformed" => o.malformed = Some(value.clone()),
            "--role" => {
                o.role = match value.as_str() {
                    "inlet_provider" => role::INLET_PROVIDER,
                    "outlet_consumer" => role::OUTLET_CONSUMER,
                    other => return Err(format!("--role {other}: unknown").into()),
                }
            }
            "--lateral-shear" => o.lateral_shear = num()?,
            "--coord" => {
                o.coord = match value.as_str() {
                    "y_over_d" => coord_kind::Y_OVER_D,
                    "yz_over_d" => coord_kind::YZ_OVER_D,
                    other => return Err(format!("--coord {other}: unknown").into()),
                }
            }
            "--sync" => {
                o.sync = match value.as_str() {
                    "lock_step" => sync_mode::LOCK_STEP,
                    "parallel" => sync_mode::PARALLEL,
                    "free_running" => sync_mode::FREE_RUNNING,
                    other => return Err(format!("--sync {other}: unknown").into()),
                }
            }
            _ => return Err(format!("unknown option {key}").into()),
        }
    }
    if o.case.is_empty() || o.phases.is_empty() || o.phases.len() > MAX_PHASES {
        return Err("--case and one to four --phase are required".into());
    }
    Ok(o)
}

/// The upstream model: bulk velocity and whether the slug is passing at time `t_s`.
fn profile(o: &Options, t_s: f64) -> Vec<ProfilePointV1> {
    let u = o.u0_m_s * (1.0 + o.amplitude * (std::f64::consts::TAU * t_s / o.period_s).sin());
    let slug =
        o.phases.len() > 1 && t_s >= o.slug_start_s && t_s < o.slug_start_s + o.slug_duration_s;
    // The slug fills the section from the top down to 1/2 − holdup (y/D from the axis).
    let slug_bottom = 0.5 - o.slug_holdup;
    let across = |i: usize| -0.5 + i as f64 / (o.points - 1) as f64;
    // (y/D, z/D) in lexicographic order: along the vertical diameter, or a grid over the disc.
    let coords: Vec<[f64; 2]> = if o.coord == coord_kind::YZ_OVER_D {
        (0..o.points)
            .flat_map(|i| (0..o.points).map(move |k| (i, k)))
            .map(|(i, k)| [across(i), across(k)])
            .filter(|c| c[0].hypot(c[1]) <= 0.5)
            .collect()
    } else {
        (0..o.points).map(|i| [across(i), 0.0]).collect()
    };
    coords
        .into_iter()
        .map(|c| {
            let mut fraction = [0.0f32; MAX_PHASES];
            fraction[usize::from(slug && c[0] >= slug_bottom)] = 1.0;
            let u_here = u * (1.0 + o.lateral_shear * 2.0 * c[1]);
            ProfilePointV1 {
                coord: [c[0] as f32, c[1] as f32],
                vel_m_s: [u_here as f32, 0.0, 0.0],
                phase_fraction: fraction,
                ..ProfilePointV1::ZEROED
            }
        })
        .collect()
}

fn main() {
    if let Err(e) = run() {
        eprintln!("upstream: error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Error> {
    let o = parse()?;
    let phases: Vec<(&str, f64)> = o.phases.iter().map(|(n, rho)| (n.as_str(), *rho)).collect();
    let hello = HelloV1 {
        role: o.role,
        sync_mode: o.sync,
        inflow_kind: if o.role == role::INLET_PROVIDER {
            inflow_kind::PROFILE
        } else {
            inflow_kind::NONE
        },
        max_points: profile(&o, 0.0).len() as u32,
        coord_kind: o.coord,
        window_dt_s: o.window_s,
        t_start_s: 0.0,
        t_end_s: o.end_s,
        pipe_diameter_m: o.diameter_m,
        ..HelloV1::inlet_provider("upstream", &phases)
    };
    // Either process may start first: `connect` retries until the solver's services exist.
    let timeout = Duration::from_secs_f64(o.timeout_s);
    let capacity = (hello.max_points as usize).max(64);
    let partner = Partner::connect(&o.case, "upstream", &hello, capacity, timeout)?;
    let welcome = *partner.welcome();
    eprintln!(
        "upstream: accepted, window {} s, {} to {} s, from window {}",
        welcome.window_dt_s, welcome.t_start_s, welcome.t_end_s, welcome.first_window
    );
    // A restarted solver resumes at `first_window` (0 for a new run): start there.
    let first = welcome.first_window;
    let windows =
        ((welcome.t_end_s - welcome.t_start_s) / welcome.window_dt_s - 1e-6).ceil() as u64;
    let t = |k: u64| (welcome.t_start_s + k as f64 * welcome.window_dt_s).min(welcome.t_end_s);
    // An outlet consumer only reads: it sends nothing.
    let provides = o.role == role::INLET_PROVIDER;
    let send = |header: MsgHeaderV1, points: &[ProfilePointV1]| {
        if provides {
            partner.send_profile(&header, points)
        } else {
            Ok(())
        }
    };
    if let Some(kind_of_bad) = &o.malformed {
        let mut points = profile(&o, t(first + 1));
        let mut header = MsgHeaderV1::new(kind::PROFILE, first, t(first), t(first));
        header.flags = flag::INITIAL;
        match kind_of_bad.as_str() {
            "nan" => points[3].vel_m_s[0] = f32::NAN,
            "order" => points.swap(2, 5),
            "fractions" => points[4].phase_fraction = [0.7, 0.7, 0.0, 0.0],
            "schema" => header.schema_major = SCHEMA_MAJOR + 1,
            "window" => header.window = 7,
            "count" => header.n_points = points.len() as u32 + 3,
            other => return Err(format!("--malformed {other}: unknown").into()),
        }
        if header.n_points == 0 {
            header.n_points = points.len() as u32;
        }
        send(header, &points)?;
    }
    // INITIAL data at t_first, then window k valid at t_{k+1}; wait for outlet window k.
    let initial = profile(&o, t(first));
    let mut header = MsgHeaderV1::new(kind::PROFILE, first, t(first), t(first));
    header.flags = flag::INITIAL;
    header.n_points = initial.len() as u32;
    send(header, &initial)?;
    for k in first..windows {
        if o.stop_after.is_some_and(|n| k >= n) {
            eprintln!("upstream: stopping after {k} windows (--stop-after)");
            std::thread::sleep(Duration::from_secs_f64(o.timeout_s));
            return Ok(());
        }
        let points = profile(&o, t(k + 1));
        let mut header = MsgHeaderV1::new(kind::PROFILE, k, t(k), t(k + 1));
        header.n_points = points.len() as u32;
        if k + 1 == windows {
            header.flags = flag::FINAL;
        }
        send(header, &points)?;
        // The solver's outflow of window k.
        let (h, p) = loop {
            let Some((h, p)) = partner.receive_outflow(2 * timeout)? else {
                return Err(format!("no outflow for window {k}").into());
            };
            if h.has(flag::ABORT) {
                return Err("the solver aborted".into());
            }
            // Window k, or a later one when the solver runs ahead (free-running).
            if h.window >= k && !h.has(flag::INITIAL) {
                break (h, p);
            }
        };
        let mean_u = p.iter().map(|q| q.vel_m_s[0] as f64).sum::<f64>() / p.len().max(1) as f64;
        let slug =
            p.iter().map(|q| q.phase_fraction[1] as f64).sum::<f64>() / p.len().max(1) as f64;
        println!(
            "window {k} t_end {:.4} s: inflow U {:.5} m/s | outflow {} points, mean u {mean_u:.5} m/s, second-phase holdup {slug:.3}",
            h.t_end_s,
            points[0].vel_m_s[0],
            p.len()
        );
        if h.has(flag::FINAL) {
            eprintln!("upstream: the solver finished");
            return Ok(());
        }
    }
    Ok(())
}
