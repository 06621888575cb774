//! Benchmark of the lock-step coupling round trip over iceoryx2 shared memory: what one window
//! costs the solver besides its steps.
//!
//! A partner thread in the same process (the `pipesph_interfaces::partner::Partner` a Rust
//! partner uses; the transport is the same shared memory as between two processes) leads in
//! lock step: for every window k it waits for the solver's outflow of window k and answers with
//! the inflow of window k + 1. One sample is the solver's side of one window end:
//! `Coupler::end_window` (outflow profile and bulk state published, heartbeat), then
//! `Coupler::inflow_for_window` (wait for the partner's next inflow, validate it, turn it into
//! the interpolated inflow) and `Coupler::take_record` (the messages for `series.h5`). That is
//! the lock-step round-trip latency the solver waits per window, plus the exchange cost.
//!
//! Arguments: the profile points both ways (21, as the example partners send, and 201).

use divan::Bencher;
use pipesph::boundaries::open::OutflowProfile;
use pipesph::coupling::iox2::Iox2Link;
use pipesph::coupling::{Coupler, CouplingConfig, Outflow, PartnerLoss};
use pipesph_interfaces::partner::Partner;
use pipesph_interfaces::{
    coord_kind, flag, kind, role, sync_mode, HelloV1, MsgHeaderV1, ProfilePointV1,
};
use std::time::Duration;

fn main() {
    divan::main();
}

/// Window length [s]; the bench never reaches the end of the (very long) coupled run.
const WINDOW_S: f64 = 1.0e-3;
const END_S: f64 = 1.0e6;
const HEIGHT_M: f64 = 0.01;
const PHASES: [(&str, f64); 2] = [("water", 1000.0), ("oil", 800.0)];
const TIMEOUT: Duration = Duration::from_secs(30);

fn config(service: &str, points: u32) -> CouplingConfig {
    CouplingConfig {
        service: service.into(),
        role: role::INLET_PROVIDER,
        sync: sync_mode::LOCK_STEP,
        window_s: WINDOW_S,
        handshake_timeout_s: TIMEOUT.as_secs_f64(),
        window_timeout_s: TIMEOUT.as_secs_f64(),
        on_partner_loss: PartnerLoss::Abort,
        max_points: points.max(64),
        t_start_s: 0.0,
        t_end_s: END_S,
        height_m: HEIGHT_M,
        y0_m: 0.0,
        pipe_centre_m: None,
        p_ref_pa: 1.0e5,
        phases: PHASES
            .iter()
            .map(|(n, rho)| (n.to_string(), *rho))
            .collect(),
        outlet_points: points,
        outflow_coord: coord_kind::Y_OVER_D,
    }
}

/// A uniform profile of `n` points across the section, all water, at `u` [m/s].
fn inflow(n: usize, u: f32) -> Vec<ProfilePointV1> {
    (0..n)
        .map(|i| ProfilePointV1 {
            coord: [-0.5 + i as f32 / (n - 1) as f32, 0.0],
            vel_m_s: [u, 0.0, 0.0],
            phase_fraction: [1.0, 0.0, 0.0, 0.0],
            ..ProfilePointV1::ZEROED
        })
        .collect()
}

/// The solver's outflow threshold profile: `n` rows, all sampled.
fn outflow(n: usize) -> OutflowProfile {
    let y: Vec<f64> = (0..n)
        .map(|i| (i as f64 + 0.5) / n as f64 * HEIGHT_M)
        .collect();
    OutflowProfile {
        y_mean_m: y.clone(),
        y_m: y,
        z_m: Vec::new(),
        u_m_s: vec![0.01; n],
        p_pa: vec![1.0e5; n],
        rho_kg_m3: vec![1000.0; n],
        alpha: vec![vec![1.0, 0.0]; n],
        samples: vec![4; n],
    }
}

/// The partner: Hello, INITIAL and window 0, then window k + 1 after each outflow of window k.
fn partner(service: String, points: usize) {
    let hello = HelloV1 {
        max_points: points as u32,
        window_dt_s: WINDOW_S,
        t_end_s: END_S,
        pipe_diameter_m: HEIGHT_M,
        ..HelloV1::inlet_provider("bench", &PHASES)
    };
    let Ok(p) = Partner::connect(&service, "bench_partner", &hello, points, TIMEOUT) else {
        return;
    };
    let t = |k: u64| k as f64 * WINDOW_S;
    let send = |k: u64, initial: bool| {
        let mut h = if initial {
            MsgHeaderV1::new(kind::PROFILE, 0, 0.0, 0.0)
        } else {
            MsgHeaderV1::new(kind::PROFILE, k, t(k), t(k + 1))
        };
        if initial {
            h.flags = flag::INITIAL;
        }
        h.n_points = points as u32;
        p.send_profile(&h, &inflow(points, 0.01 + 1e-6 * k as f32))
    };
    if send(0, true).and_then(|()| send(0, false)).is_err() {
        return;
    }
    // Until the solver's services go away (the bench ends) or a wait times out.
    while let Ok(Some((h, _))) = p.receive_outflow(TIMEOUT) {
        if h.has(flag::INITIAL) {
            continue;
        }
        if h.has(flag::ABORT) || send(h.window + 1, false).is_err() {
            return;
        }
    }
}

#[divan::bench(args = [21, 201], sample_count = 200, sample_size = 1)]
fn lock_step_window(bencher: Bencher, points: u32) {
    let service = format!("bench{}_{points}", std::process::id());
    let partner_service = service.clone();
    std::thread::spawn(move || partner(partner_service, points as usize));
    let config = config(&service, points);
    let link = Iox2Link::create(&service, config.sync, config.outflow_coord, points, true)
        .expect("solver services");
    let mut coupler = Coupler::start(config, Box::new(link), 0).expect("handshake");
    let profile = outflow(points as usize);
    let rings = OutflowProfile::default();
    let mass = [0.0, 0.0];
    let outflow = Outflow {
        rows: &profile,
        rings: &rings,
        cells: &rings,
        outlet_mass_kg: &mass,
    };
    coupler.initial_outflow(outflow).expect("initial outflow");
    coupler.inflow_for_window(0.0).expect("first inflow");
    let mut steps = 0;
    bencher.bench_local(|| {
        steps += 10;
        let t = coupler.window_end_s();
        coupler.end_window(t, steps, outflow).expect("outflow");
        let inflow = coupler.inflow_for_window(t).expect("inflow");
        divan::black_box((inflow, coupler.take_record()));
    });
}
