//! Coupling over iceoryx2 with a real partner process (`interfaces/examples/upstream.rs`):
//! lock-step inflow, the outflow every window, a killed partner, a silent one under `hold`,
//! malformed messages, and bad `[coupling]` input.

use crate::common;

use crate::common::{pipesph, repo, unique_dir};
use pipesph::coupling::record::read as read_record;
use pipesph::io::snapshot::read_snapshot;
use pipesph::particles::Kind;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const CASE: &str = "cases/coupled/channel_slug.toml";
/// The partner's upstream model (its defaults): U(t) = U0 (1 + a sin 2πt/T).
const U0_M_S: f64 = 0.01;
const AMPLITUDE: f64 = 0.3;
const PERIOD_S: f64 = 1.0;

fn partner_exe() -> PathBuf {
    // target/<profile>/deps/coupling-<hash> → target/<profile>/examples/upstream
    let exe = std::env::current_exe().unwrap();
    let path = exe
        .parent()
        .and_then(Path::parent)
        .unwrap()
        .join("examples")
        .join("upstream");
    assert!(
        path.exists(),
        "the partner example {} is missing: cargo test builds it",
        path.display()
    );
    path
}

/// A service name of its own per test (tests run in parallel).
fn service(tag: &str) -> String {
    format!("t{}_{tag}", std::process::id())
}

fn start_solver(out: &Path, service: &str, extra: &[&str]) -> Child {
    solver_command(out, service, extra)
        .spawn()
        .expect("start pipesph")
}

/// `pipesph run` of the coupled case into `out` on `service`, with the overrides `extra`.
fn solver_command(out: &Path, service: &str, extra: &[&str]) -> Command {
    case_command(CASE, out, service, extra)
}

/// `pipesph run` of the coupled case file `case` into `out` on `service`, with the overrides
/// `extra`.
fn case_command(case: &str, out: &Path, service: &str, extra: &[&str]) -> Command {
    let mut args: Vec<String> = vec![
        "run".into(),
        repo().join(case).display().to_string(),
        "--out".into(),
        out.display().to_string(),
        "--threads".into(),
        "1".into(),
        "--quiet".into(),
        "--set".into(),
        format!("coupling.service=\"{service}\""),
    ];
    for e in extra {
        args.push("--set".into());
        args.push((*e).into());
    }
    let mut command = Command::new(env!("CARGO_BIN_EXE_pipesph"));
    command
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command
}

/// The options both example partners take: the case's service, phases, window, end time and
/// channel height.
fn partner_args(service: &str, end_s: f64) -> Vec<String> {
    [
        "--case",
        service,
        "--phase",
        "water:1000",
        "--phase",
        "oil:800",
        "--window-s",
        "0.05",
        "--end-s",
        &end_s.to_string(),
        "--diameter-m",
        "0.01",
    ]
    .map(String::from)
    .to_vec()
}

fn start_partner(service: &str, end_s: f64, extra: &[&str]) -> Child {
    Command::new(partner_exe())
        .args(partner_args(service, end_s))
        .args(["--timeout-s", "60"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the partner")
}

struct Finished {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// The solver's end: exit 4, the coupling stopped it.
fn finish_stopped_by_coupling(solver: Child) -> Finished {
    let solver = finish(solver, "solver");
    assert_eq!(
        solver.code,
        Some(4),
        "exit 4 (coupling):\n{}",
        solver.stderr
    );
    solver
}

fn finish(child: Child, what: &str) -> Finished {
    let out = child.wait_with_output().expect(what);
    Finished {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Replays the coupled case from `record` into `out` (no partner, one thread) with the case
/// overrides `sets`; it must complete.
fn replay(record: &Path, out: &Path, sets: &[&str]) {
    let mut command = Command::new(env!("CARGO_BIN_EXE_pipesph"));
    command
        .args(["run", repo().join(CASE).to_str().unwrap(), "--quiet"])
        .args(["--threads", "1", "--out", out.to_str().unwrap()])
        .args(["--replay", record.to_str().unwrap()]);
    for set in sets {
        command.args(["--set", set]);
    }
    let done = command.output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(0), "replay: {stderr}");
}

fn summary(out: &Path) -> Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).unwrap()
}

fn bulk_velocity(t_s: f64) -> f64 {
    U0_M_S * (1.0 + AMPLITUDE * (std::f64::consts::TAU * t_s / PERIOD_S).sin())
}

#[test]
fn a_partner_prescribes_the_inflow_in_lock_step_and_reads_every_window() {
    let out = unique_dir("coupling", "lockstep");
    let name = service("lock");
    let end_s = 1.0;
    // Partner first: it waits for the solver's services (either order works).
    let partner = start_partner(&name, end_s, &[]);
    let solver = start_solver(
        &out,
        &name,
        &["time.end_s=1.0", "time.output_interval_s=0.1"],
    );
    let solver = finish(solver, "solver");
    let partner = finish(partner, "partner");
    assert_eq!(solver.code, Some(0), "solver: {}", solver.stderr);
    assert_eq!(partner.code, Some(0), "partner: {}", partner.stderr);

    // The outflow arrived every window (20 windows of 0.05 s), in order.
    let windows: Vec<u64> = partner
        .stdout
        .lines()
        .filter_map(|l| l.strip_prefix("window ")?.split(' ').next()?.parse().ok())
        .collect();
    assert_eq!(windows, (0..20).collect::<Vec<u64>>(), "{}", partner.stdout);

    let s = summary(&out);
    assert_eq!(s["status"], "completed");
    let c = &s["coupling"];
    assert_eq!(c["windows"], 20);
    assert_eq!(c["inflow_accepted"], 21, "INITIAL and 20 windows: {c}");
    assert_eq!(c["inflow_rejected"], 0);
    assert_eq!(c["outflow_published"], 21, "INITIAL and 20 windows");
    assert_eq!(c["partner"], "upstream");
    assert_eq!(c["partner_final"], true);

    // At every snapshot (each one at a window end) the inflow particles move at the partner's
    // velocity of that moment (f32 storage), and while the slug passes the inflow zone (0.5 s
    // to 1 s, upper half) its upper rows are oil.
    let mut checked = 0;
    for entry in std::fs::read_dir(out.join("particles")).unwrap() {
        let snap = read_snapshot(&entry.unwrap().path()).unwrap();
        if snap.time_s == 0.0 {
            continue;
        }
        // Linear in time inside the window between the partner's values at its ends; the
        // inflow velocity is set at the start of a step (t − Δt), a recycled particle's at
        // its end (t).
        let window_s = 0.05;
        let lerp = |t: f64| {
            let k = ((t / window_s) - 1e-9).floor().max(0.0);
            let (t0, t1) = (k * window_s, (k + 1.0) * window_s);
            let w = (t - t0) / (t1 - t0);
            (1.0 - w) * bulk_velocity(t0) + w * bulk_velocity(t1)
        };
        let (at_end, at_start) = (lerp(snap.time_s), lerp(snap.time_s - snap.dt_s));
        let mut inflow = 0;
        for i in 0..snap.kind.len() {
            if snap.kind[i] != Kind::Inflow as u8 {
                continue;
            }
            inflow += 1;
            let u = snap.vel_m_s[0][i] as f64;
            assert!(
                (u - at_end).abs() <= 1e-6 * at_end || (u - at_start).abs() <= 1e-6 * at_start,
                "t = {} s: inflow u {u} against the partner's {at_start} (t − Δt) or {at_end} (t)",
                snap.time_s
            );
            let y = snap.pos_m[1][i];
            // Rows recycled in [0.55, 0.95] s (the zone takes 0.2 s to recycle), away from
            // the slug's lower edge at mid-height by more than the partner's point spacing
            // (there the fractions are a half each).
            if snap.time_s > 0.75 && snap.time_s < 0.95 && (y - 0.005).abs() > 5.0e-4 {
                let oil = y > 0.005;
                assert_eq!(
                    snap.phase[i],
                    u8::from(oil),
                    "t = {} s, y = {y}: the slug fills the upper half",
                    snap.time_s
                );
            }
        }
        assert!(inflow > 0);
        checked += 1;
    }
    assert_eq!(checked, 10, "snapshots at 0.1 ... 1.0 s");

    // Every message is in series.h5: the INITIAL inflow and one per window, each as the
    // partner sent it (its velocity at the window's end), and the outflow of every window.
    let record = read_record(&out).unwrap();
    assert_eq!(record.inflow.len(), 21);
    for (k, (solver_window, code, m)) in record.inflow.iter().enumerate() {
        assert_eq!(*code, 0, "message {k} accepted");
        // INITIAL and window 0 are both taken before window 0.
        assert_eq!(*solver_window, k.saturating_sub(1) as u64);
        let expected = bulk_velocity(m.header.t_end_s) as f32;
        assert!(m.points.iter().all(|p| p.vel_m_s[0] == expected), "{k}");
    }
    assert_eq!(record.outflow.len(), 21);
    assert_eq!(record.outflow[20].0.window, 19);
    assert_eq!(
        pipesph_interfaces::text::read_text(&record.hello.participant).ok(),
        Some("upstream")
    );

    // Replayed from that record without the partner, the run publishes the same outflow, bit
    // for bit, in every window.
    let again = unique_dir("coupling", "lockstep_replay");
    replay(
        &out,
        &again,
        &["time.end_s=1.0", "time.output_interval_s=0.1"],
    );
    let r = &summary(&again)["coupling"]["replay"];
    assert_eq!(r["inflow_replayed"], 21, "{r}");
    assert_eq!(r["outflow_compared"], 21, "{r}");
    assert_eq!(r["outflow_identical"], 21, "{r}");
    assert_eq!(r["max_velocity_difference_m_s"], 0.0, "{r}");
}

/// The coupled pipe of `cases/coupled/pipe_slug.toml` at 10 across to 0.6 s with the example
/// partner (a slug of oil above the axis from 0.1 s; `partner_extra` on top) and the outflow
/// over `outflow_coordinate`: checks that both ended well over 12 windows, every inflow taken,
/// and returns the run directory and the last snapshot.
fn coupled_pipe(
    tag: &str,
    partner_extra: &[&str],
    outflow_coordinate: &str,
) -> (PathBuf, pipesph::io::snapshot::Snapshot) {
    let out = unique_dir("coupling", tag);
    let name = service(tag);
    let slug = ["--slug-start-s", "0.1", "--slug-duration-s", "1.0"];
    let args: Vec<&str> = slug.iter().chain(partner_extra).copied().collect();
    let partner = start_partner(&name, PIPE_END_S, &args);
    let coordinate = format!("coupling.outflow_coordinate=\"{outflow_coordinate}\"");
    let solver = case_command(
        "cases/coupled/pipe_slug.toml",
        &out,
        &name,
        &[
            "particles.spacing_m=1e-3",
            "domain.upper_m=[0.029,5e-3,5e-3]",
            "open_boundary.outflow_length_m=5e-3",
            "time.end_s=0.6",
            "time.output_interval_s=0.3",
            &coordinate,
        ],
    )
    .spawn()
    .expect("start pipesph");
    let solver = finish(solver, "solver");
    let partner = finish(partner, "partner");
    assert_eq!(solver.code, Some(0), "solver: {}", solver.stderr);
    assert_eq!(partner.code, Some(0), "partner: {}", partner.stderr);
    let c = &summary(&out)["coupling"];
    assert_eq!(c["windows"], 12, "{c}");
    assert_eq!(c["inflow_accepted"], 13, "INITIAL and 12 windows: {c}");
    assert_eq!(c["inflow_rejected"], 0);
    let snap = std::fs::read_dir(out.join("particles"))
        .unwrap()
        .map(|e| read_snapshot(&e.unwrap().path()).unwrap())
        .max_by(|a, b| a.time_s.total_cmp(&b.time_s))
        .unwrap();
    assert!((snap.time_s - PIPE_END_S).abs() < 1e-9);
    (out, snap)
}

/// End of the coupled pipe runs [s].
const PIPE_END_S: f64 = 0.6;

/// The inflow particles of `snap` (the coupled pipe at its end): oil above the axis (beyond
/// half a spacing), water below it, whatever z, many of each.
fn slug_above_the_axis(snap: &pipesph::io::snapshot::Snapshot) {
    let (mut above, mut below) = (0, 0);
    for i in (0..snap.kind.len()).filter(|&i| snap.kind[i] == Kind::Inflow as u8) {
        let y = snap.pos_m[1][i];
        if y > 5e-4 {
            above += 1;
            assert_eq!(snap.phase[i], 1, "oil above the axis, y = {y}");
        } else if y < -5e-4 {
            below += 1;
            assert_eq!(snap.phase[i], 0, "water below the axis, y = {y}");
        }
    }
    assert!(above > 20 && below > 20, "{above} above, {below} below");
}

/// Coupling across a round pipe (`cases/coupled/pipe_slug.toml` at D/dx = 10): the partner's
/// height profile (y/D) is applied over the whole section, its slug fills the circle above the
/// axis, and the solver publishes the outflow over rings about the axis (r/R).
#[test]
fn a_partner_prescribes_a_pipes_inflow_by_height_and_reads_its_outflow_over_rings() {
    let (out, snap) = coupled_pipe("pipe", &[], "r_over_r");
    let end_s = PIPE_END_S;

    // At 0.6 s the inflow zone (4 dx = 4 mm at 1 cm/s) has been recycled under the slug for
    // half a second: above the axis (beyond half a spacing) oil, below it water, whatever z;
    // every inflow particle at the partner's velocity of that moment (f32 storage).
    slug_above_the_axis(&snap);
    for i in (0..snap.kind.len()).filter(|&i| snap.kind[i] == Kind::Inflow as u8) {
        let u = snap.vel_m_s[0][i] as f64;
        let expected = bulk_velocity(end_s);
        let before = bulk_velocity(end_s - snap.dt_s);
        assert!(
            (u - expected).abs() <= 1e-5 * expected || (u - before).abs() <= 2e-3 * before,
            "inflow u {u} against the partner's {expected}"
        );
    }

    // The outflow over rings: r/R in (0, 1), increasing, one point per sampled ring of the
    // five (R = 5 dx), the flow along +x near the bulk velocity.
    let record = read_record(&out).unwrap();
    assert_eq!(record.outflow.len(), 13);
    let (_, points, bulk) = record.outflow.last().unwrap();
    assert!(
        !points.is_empty() && points.len() <= 5,
        "{} points",
        points.len()
    );
    for w in points.windows(2) {
        assert!(w[0].coord[0] < w[1].coord[0]);
    }
    for p in points {
        assert!(
            p.coord[0] > 0.0 && p.coord[0] < 1.0 && p.coord[1] == 0.0,
            "{:?}",
            p.coord
        );
        let u = f64::from(p.vel_m_s[0]);
        assert!(u > 0.0 && u < 3.0 * U0_M_S, "{:?}", p.vel_m_s);
    }
    // The bulk state over the height rows, weighted by the particles: the slug, 6 mm past
    // the inflow by 0.6 s, is far from the threshold, so the water's holdup there is one.
    assert!(
        (bulk.holdup[0] - 1.0).abs() < 1e-9 && bulk.holdup[1] == 0.0,
        "{:?}",
        bulk.holdup
    );
}

#[test]
fn a_partner_prescribes_a_pipes_inflow_over_points_across_its_section_and_reads_cells() {
    // A grid of 11 × 11 points over (y/D, z/D) clipped to the disc: u = U(t) (1 + 0.4 · 2z/D),
    // oil above the axis from 0.1 s (by 0.6 s the 4 mm inflow zone has been recycled under
    // it).
    let shear = 0.4;
    let grid = [
        "--coord",
        "yz_over_d",
        "--points",
        "11",
        "--lateral-shear",
        "0.4",
    ];
    let (out, snap) = coupled_pipe("pipe_yz", &grid, "yz_over_d");
    let end_s = PIPE_END_S;

    // Inside the points' hull (r < 0.3 D) each inflow particle has the partner's linear field
    // at its (y, z), exactly up to f32 storage and the step's timing; across the hull the
    // velocity rises with z.
    let diameter = 0.01;
    slug_above_the_axis(&snap);
    let mut inside = 0;
    let (mut low_z, mut high_z) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in (0..snap.kind.len()).filter(|&i| snap.kind[i] == Kind::Inflow as u8) {
        let (y, z) = (snap.pos_m[1][i], snap.pos_m[2][i]);
        let u = snap.vel_m_s[0][i] as f64;
        let field = |t: f64| bulk_velocity(t) * (1.0 + shear * 2.0 * z / diameter);
        if y.hypot(z) < 0.3 * diameter {
            inside += 1;
            let (now, before) = (field(end_s), field(end_s - snap.dt_s));
            assert!(
                (u - now).abs() <= 1e-5 * now || (u - before).abs() <= 2e-3 * before,
                "inflow u {u} at ({y}, {z}) against the partner's {now}"
            );
        }
        if z < -0.35 * diameter {
            low_z = low_z.min(u);
        }
        if z > 0.35 * diameter {
            high_z = high_z.max(u);
        }
    }
    assert!(inside > 20, "{inside} inflow particles inside the hull");
    assert!(
        high_z > 1.4 * low_z,
        "u {low_z} at z < -0.35 D, {high_z} at z > 0.35 D"
    );

    // The outflow over cells of Δx (R = 5 Δx): the cells whose centre lies inside the section,
    // (y/D, z/D) in lexicographic order, the flow along +x.
    let record = read_record(&out).unwrap();
    let (_, points, _) = record.outflow.last().unwrap();
    let inside_cells = (0..100)
        .filter(|k| {
            let centre = |j: i32| (j as f64 + 0.5 - 5.0) / 10.0;
            centre(k / 10).hypot(centre(k % 10)) <= 0.5
        })
        .count();
    assert_eq!(
        points.len(),
        inside_cells,
        "one point per sampled cell inside the section"
    );
    for w in points.windows(2) {
        let (a, b) = (w[0].coord, w[1].coord);
        assert!(
            a[0] < b[0] || (a[0] == b[0] && a[1] < b[1]),
            "{a:?} then {b:?}"
        );
    }
    for p in points {
        assert!(
            f64::from(p.coord[0]).hypot(f64::from(p.coord[1])) <= 0.5,
            "{:?}",
            p.coord
        );
        let u = f64::from(p.vel_m_s[0]);
        assert!(u > 0.0 && u < 3.0 * U0_M_S, "{:?}", p.vel_m_s);
    }
}

/// Inflow particle velocities of every snapshot after t = 0: (time, dt, u of each).
fn inflow_velocities(out: &Path) -> Vec<(f64, f64, Vec<f64>)> {
    let mut snaps: Vec<_> = std::fs::read_dir(out.join("particles"))
        .unwrap()
        .map(|e| read_snapshot(&e.unwrap().path()).unwrap())
        .filter(|s| s.time_s > 0.0)
        .map(|s| {
            let u = (0..s.kind.len())
                .filter(|&i| s.kind[i] == Kind::Inflow as u8)
                .map(|i| s.vel_m_s[0][i] as f64)
                .collect();
            (s.time_s, s.dt_s, u)
        })
        .collect();
    snaps.sort_by(|a, b| a.0.total_cmp(&b.0));
    snaps
}

#[test]
fn in_parallel_mode_each_window_holds_the_partners_previous_window() {
    let out = unique_dir("coupling", "parallel");
    let name = service("par");
    let sync = "coupling.sync=\"parallel\"";
    let solver = start_solver(
        &out,
        &name,
        &["time.end_s=0.5", "time.output_interval_s=0.1", sync],
    );
    let partner = start_partner(&name, 0.5, &["--sync", "parallel"]);
    let solver = finish(solver, "solver");
    let partner = finish(partner, "partner");
    assert_eq!(solver.code, Some(0), "solver: {}", solver.stderr);
    assert_eq!(partner.code, Some(0), "partner: {}", partner.stderr);
    let c = &summary(&out)["coupling"];
    assert_eq!(
        (&c["windows"], &c["inflow_rejected"]),
        (&10.into(), &0.into())
    );
    // Window k runs on the partner's window k − 1, valid at t_k: at a snapshot at the end of
    // window k (t = t_{k+1}) every inflow particle moves at U(t − window), held (f32).
    let snaps = inflow_velocities(&out);
    assert_eq!(snaps.len(), 5, "snapshots at 0.1 ... 0.5 s");
    for (t, _, u) in snaps {
        let held = bulk_velocity(t - 0.05) as f32 as f64;
        assert!(
            !u.is_empty() && u.iter().all(|&u| u == held),
            "t = {t}: {u:?} against {held}"
        );
    }
}

#[test]
fn an_outlet_consumer_reads_every_window_while_the_inflow_stays_the_case_s_own() {
    let out = unique_dir("coupling", "consumer");
    let name = service("cons");
    let role = "coupling.role=\"outlet_consumer\"";
    let partner = start_partner(&name, 0.5, &["--role", "outlet_consumer"]);
    let solver = start_solver(&out, &name, &["time.end_s=0.5", role]);
    let solver = finish(solver, "solver");
    let partner = finish(partner, "partner");
    assert_eq!(solver.code, Some(0), "solver: {}", solver.stderr);
    assert_eq!(partner.code, Some(0), "partner: {}", partner.stderr);
    let windows = partner
        .stdout
        .lines()
        .filter(|l| l.starts_with("window "))
        .count();
    assert_eq!(windows, 10, "{}", partner.stdout);
    let c = &summary(&out)["coupling"];
    assert_eq!(
        (&c["inflow_accepted"], &c["outflow_published"]),
        (&0.into(), &11.into())
    );
    let record = read_record(&out).unwrap();
    assert!(record.inflow.is_empty());
    assert_eq!(record.outflow.len(), 11);
}

#[test]
fn free_running_holds_the_newest_message_and_replays_exactly_from_the_record() {
    let out = unique_dir("coupling", "free");
    let name = service("free");
    let sync = "coupling.sync=\"free_running\"";
    let partner = start_partner(&name, 0.5, &["--sync", "free_running"]);
    let solver = start_solver(
        &out,
        &name,
        &["time.end_s=0.5", "time.output_interval_s=0.1", sync],
    );
    let solver = finish(solver, "solver");
    let partner = finish(partner, "partner");
    assert_eq!(solver.code, Some(0), "solver: {}", solver.stderr);
    assert_eq!(partner.code, Some(0), "partner: {}", partner.stderr);
    // Which message the solver held in each window depends on timing; the record says: the
    // newest accepted one taken in or before that window. The inflow at each snapshot (end of
    // window k, t = t_{k+1}) moves at that message's velocity.
    let record = read_record(&out).unwrap();
    assert!(record.inflow.iter().all(|m| m.1 == 0));
    let held_in = |k: u64| {
        record
            .inflow
            .iter()
            .rfind(|m| m.0 <= k)
            .map(|m| m.2.points[0].vel_m_s[0] as f64)
            .unwrap()
    };
    let snaps = inflow_velocities(&out);
    assert_eq!(snaps.len(), 5);
    for (t, _, u) in &snaps {
        let k = (t / 0.05).round() as u64 - 1;
        let held = held_in(k);
        assert!(
            u.iter().all(|&u| u == held),
            "t = {t}, window {k}: {u:?} against {held}"
        );
    }
    // The replay takes the same message in the same window: the same outflow, bit for bit.
    let again = unique_dir("coupling", "free_replay");
    replay(
        &out,
        &again,
        &["time.end_s=0.5", "time.output_interval_s=0.1", sync],
    );
    let r = &summary(&again)["coupling"]["replay"];
    assert_eq!(r["outflow_identical"], r["outflow_recorded"], "{r}");
    assert_eq!(r["outflow_compared"], 11, "{r}");
    assert_eq!(inflow_velocities(&again), snaps);
}

/// The windows a partner printed ("window K ..."), in order.
fn partner_windows(stdout: &str) -> Vec<u64> {
    stdout
        .lines()
        .filter_map(|l| l.strip_prefix("window ")?.split(' ').next()?.parse().ok())
        .collect()
}

#[test]
fn a_coupled_run_stopped_by_sigterm_restarts_at_a_window_with_a_new_partner_bit_identical() {
    restarts_bit_identical("rs", &|name, end_s| start_partner(name, end_s, &[]));
}

#[test]
fn a_coupled_run_restarts_with_a_new_python_client_bit_identical() {
    restarts_bit_identical("py", &|name, end_s| start_python_client(name, end_s));
}

/// A lock-step run with `partner` to the end, against one SIGTERMed mid-window and restarted
/// with a new partner: the same final state, and a record that replays it.
fn restarts_bit_identical(tag: &str, start_partner: &dyn Fn(&str, f64) -> Child) {
    let end_s = 0.5;
    let sets = ["time.end_s=0.5", "time.output_interval_s=0.1"];
    // Uninterrupted, in lock-step with the partner.
    let whole = unique_dir("coupling", "restart_whole");
    let name = service(&format!("{tag}_whole"));
    let partner = start_partner(&name, end_s);
    let solver = finish(start_solver(&whole, &name, &sets), "solver");
    let partner = finish(partner, "partner");
    assert_eq!(solver.code, Some(0), "solver: {}", solver.stderr);
    assert_eq!(partner.code, Some(0), "partner: {}", partner.stderr);

    // SIGTERM once the checkpoints at 0.1 and 0.2 s (ends of windows 1 and 3) are written: a
    // final checkpoint inside a window, ABORT to the partner, exit 143.
    let cut = unique_dir("coupling", "restart_cut");
    let name = service(&format!("{tag}_cut"));
    let partner = start_partner(&name, end_s);
    let solver = start_solver(&cut, &name, &sets);
    let checkpoints = |dir: &Path| -> usize {
        std::fs::read_dir(dir.join("checkpoints"))
            .map(|d| d.filter(|e| e.is_ok()).count())
            .unwrap_or(0)
    };
    let deadline = Instant::now() + Duration::from_secs(120);
    while checkpoints(&cut) < 2 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    let sent = Command::new("kill")
        .args(["-TERM", &solver.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let solver = finish(solver, "solver");
    let partner = finish(partner, "partner");
    assert_eq!(solver.code, Some(143), "solver: {}", solver.stderr);
    assert_eq!(summary(&cut)["status"], "interrupted");
    assert!(
        partner.stderr.contains("the solver aborted"),
        "the partner is told: {}",
        partner.stderr
    );
    let stopped_s = summary(&cut)["simulated_time_s"].as_f64().unwrap();
    assert!(stopped_s < end_s, "stopped at {stopped_s} s");

    // The final checkpoint, inside a window, is refused by name; so is a restart of a replay.
    let mut files: Vec<PathBuf> = std::fs::read_dir(cut.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let inside = files.last().unwrap().to_str().unwrap().to_owned();
    let case = repo().join(CASE);
    let mut args = vec!["run", case.to_str().unwrap(), "--restart", &inside];
    let service_set = format!("coupling.service=\"{name}\"");
    for set in sets.iter().chain([&service_set.as_str()]) {
        args.extend(["--set", set]);
    }
    // (Unless the signal came just at a window's end, which it practically never does.)
    let windows_done = stopped_s / 0.05;
    if (windows_done - windows_done.round()).abs() > 1e-6 {
        pipesph(&args).expect_code(2).expect_error(&[
            "--restart",
            "inside a coupling window",
            "multiple of the window",
        ]);
    }
    args.extend(["--replay", cut.to_str().unwrap()]);
    pipesph(&args)
        .expect_code(2)
        .expect_error(&["--restart and --replay"]);

    // A new partner; the solver goes on from the newest checkpoint on a window boundary and
    // says so in the Welcome (first_window).
    let partner = start_partner(&name, end_s);
    let mut command = solver_command(&cut, &name, &sets);
    command.args(["--restart", cut.to_str().unwrap()]);
    let solver = finish(command.spawn().expect("restart"), "restarted solver");
    let partner = finish(partner, "new partner");
    assert_eq!(solver.code, Some(0), "restart: {}", solver.stderr);
    assert_eq!(partner.code, Some(0), "new partner: {}", partner.stderr);
    let windows = partner_windows(&partner.stdout);
    let first = *windows.first().expect("the new partner's windows");
    assert!(
        (2..10).contains(&first),
        "resumed at window {first}: {}",
        partner.stdout
    );
    assert_eq!(windows, (first..10).collect::<Vec<u64>>());
    let restart_s = first as f64 * 0.05;
    assert!(restart_s <= stopped_s + 1e-12, "{restart_s} vs {stopped_s}");
    let c = &summary(&cut)["coupling"];
    assert_eq!(
        c["inflow_accepted"],
        1 + 10 - first,
        "INITIAL and the rest: {c}"
    );
    assert_eq!(c["inflow_rejected"], 0);

    // Every particle bit-identical at the end.
    let a = pipesph::io::checkpoint::read(&whole).unwrap();
    let b = pipesph::io::checkpoint::read(&cut).unwrap();
    assert_eq!(a.clock, b.clock, "clock");
    assert_eq!(a.open, b.open, "open-boundary counters");
    assert_eq!(a.columns.len(), b.columns.len());
    for (x, y) in a.columns.iter().zip(&b.columns) {
        assert!(x == y, "column {} differs after the restart", x.name);
    }

    // The record covers the whole run: a replay of it from t = 0 takes the restart's INITIAL
    // message as window `first`'s start value and reproduces every outflow message bit for bit.
    let replayed = unique_dir("coupling", "restart_replay");
    replay(&cut.join("series.h5"), &replayed, &sets);
    let r = &summary(&replayed)["coupling"]["replay"];
    assert_eq!(r["outflow_compared"], 11, "INITIAL and 10 windows: {r}");
    assert_eq!(r["outflow_identical"], 11, "{r}");
    let c = pipesph::io::checkpoint::read(&replayed).unwrap();
    for (x, y) in a.columns.iter().zip(&c.columns) {
        assert!(x == y, "column {} differs in the replay", x.name);
    }
}

/// A coupled run with no partner stops at t = 0, right after its first snapshot: the final
/// snapshot is not written again, so particles.xmf lists each time once and the snapshot
/// check passes on the run folder.
#[test]
fn a_run_that_finds_no_partner_lists_each_snapshot_time_once() {
    let out = unique_dir("coupling", "nopartner");
    let solver = start_solver(
        &out,
        &service("nopartner"),
        &["coupling.handshake_timeout_s=0.5"],
    );
    finish_stopped_by_coupling(solver);
    let xmf = std::fs::read_to_string(out.join("particles.xmf")).unwrap();
    let mut times: Vec<&str> = xmf
        .lines()
        .filter_map(|l| l.trim().strip_prefix("<Time Value=\""))
        .collect();
    assert!(!times.is_empty(), "{xmf}");
    let listed = times.len();
    times.dedup();
    assert_eq!(times.len(), listed, "a time listed twice:\n{xmf}");
    let snapshots = std::fs::read_dir(out.join("particles")).unwrap().count();
    assert_eq!(snapshots, listed, "one snapshot file per listed time");
}

#[test]
fn a_killed_partner_is_detected_within_the_window_timeout_and_the_run_aborts() {
    let out = unique_dir("coupling", "kill");
    let name = service("kill");
    let timeout_s = 20.0;
    let solver = start_solver(
        &out,
        &name,
        &[&format!("coupling.window_timeout_s={timeout_s}")],
    );
    let mut partner = start_partner(&name, 4.0, &["--stop-after", "6"]);
    // Once it has published six windows (it says so, then goes quiet), SIGKILL it while the
    // solver waits for the seventh.
    let mut said = String::new();
    let stderr = partner.stderr.take().expect("partner stderr");
    for line in std::io::BufRead::lines(std::io::BufReader::new(stderr)) {
        let line = line.expect("read the partner's stderr");
        said.push_str(&line);
        said.push('\n');
        if line.contains("stopping after 6 windows") {
            break;
        }
    }
    assert!(said.contains("stopping after 6 windows"), "partner: {said}");
    partner.kill().expect("SIGKILL the partner");
    let _ = partner.wait();
    let solver = finish_stopped_by_coupling(solver);
    assert!(solver.stderr.contains("partner lost"), "{}", solver.stderr);
    let s = summary(&out);
    assert_eq!(s["status"], "coupling_failed");
    assert!(
        s["error"].as_str().unwrap().contains("died"),
        "the dead-node scan names the death: {}",
        s["error"]
    );
    // The final snapshot holds the state where the run stopped.
    let t = s["simulated_time_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 4.0);
    let snaps: Vec<f64> = std::fs::read_dir(out.join("particles"))
        .unwrap()
        .map(|e| read_snapshot(&e.unwrap().path()).unwrap().time_s)
        .collect();
    assert!(snaps.contains(&t), "final snapshot at {t}: {snaps:?}");
    // And a checkpoint there, on the boundary of the window it waited for: where a restart
    // with a new partner goes on.
    let last = pipesph::io::checkpoint::read(&out).unwrap();
    assert_eq!(last.clock.time_s, t);
    let windows = t / 0.05;
    assert!((windows - windows.round()).abs() < 1e-9, "t = {t} s");
}

#[test]
fn a_silent_partner_under_hold_leaves_the_last_inflow_and_the_run_completes() {
    let out = unique_dir("coupling", "hold");
    let name = service("hold");
    let solver = start_solver(
        &out,
        &name,
        &[
            "time.end_s=0.5",
            "coupling.window_timeout_s=1.0",
            "coupling.on_partner_loss=\"hold\"",
        ],
    );
    let partner = start_partner(&name, 0.5, &["--stop-after", "4", "--timeout-s", "8"]);
    let solver = finish(solver, "solver");
    let _ = finish(partner, "partner");
    assert_eq!(solver.code, Some(0), "{}", solver.stderr);
    let s = summary(&out);
    assert_eq!(s["status"], "completed");
    let c = &s["coupling"];
    assert_eq!(c["windows"], 10);
    assert_eq!(c["inflow_accepted"], 5, "INITIAL and windows 0-3: {c}");
    assert!(
        c["held_since"].as_str().unwrap().contains("window 4"),
        "{c}"
    );
    assert!(c["held_windows"].as_u64().unwrap() >= 5, "{c}");
}

#[test]
fn each_malformed_message_is_rejected_with_its_reason_and_the_run_goes_on() {
    for (kind, reason) in [
        ("nan", "is nan"),
        ("order", "increase strictly"),
        ("fractions", "sums to"),
        ("schema", "schema major version"),
        ("window", "window 7"),
        ("count", "header announces"),
    ] {
        let out = unique_dir("coupling", kind);
        let name = service(kind);
        let solver = start_solver(&out, &name, &["time.end_s=0.2"]);
        let partner = start_partner(&name, 0.2, &["--malformed", kind]);
        let solver = finish(solver, "solver");
        let partner = finish(partner, "partner");
        assert_eq!(solver.code, Some(0), "{kind}: {}", solver.stderr);
        assert_eq!(partner.code, Some(0), "{kind}: {}", partner.stderr);
        let s = summary(&out);
        let c = &s["coupling"];
        assert_eq!(c["inflow_rejected"], 1, "{kind}: {c}");
        assert_eq!(c["inflow_accepted"], 5, "{kind}: {c}");
        let why = c["rejections"][0].as_str().unwrap().to_lowercase();
        assert!(why.contains(reason), "{kind}: {why}");
        assert!(solver.stderr.contains("rejected inflow message"), "{kind}");
        // The record keeps the hostile message as it came, with its rejection code.
        let record = read_record(&out).unwrap();
        let rejected: Vec<_> = record.inflow.iter().filter(|m| m.1 != 0).collect();
        assert_eq!(rejected.len(), 1, "{kind}");
        if kind == "nan" {
            assert!(rejected[0].2.points[3].vel_m_s[0].is_nan());
            // A replay rejects it again, for the same reason, and completes.
            let again = unique_dir("coupling", "nan_replay");
            replay(&out.join("series.h5"), &again, &["time.end_s=0.2"]);
            let c = &summary(&again)["coupling"];
            assert_eq!(
                (&c["inflow_rejected"], &c["inflow_accepted"]),
                (&1.into(), &5.into())
            );
            assert_eq!(c["rejections"][0], s["coupling"]["rejections"][0]);
        }
    }
}

#[test]
fn bad_coupling_input_is_rejected_with_the_key() {
    let case = repo().join(CASE);
    let case = case.to_str().unwrap();
    for (set, needles) in [
        ("coupling.window_s=-0.1", ["coupling.window_s", "positive"]),
        ("coupling.window_s=1e-9", ["coupling.window_s", "time step"]),
        (
            "coupling.max_points=0",
            ["coupling.max_points", "[1, 16384]"],
        ),
        (
            "coupling.window_timeout_s=0",
            ["coupling.window_timeout_s", "positive"],
        ),
        (
            "coupling.service=\"a/b\"",
            ["coupling.service", "cannot name"],
        ),
        ("coupling.role=\"sideways\"", ["coupling.role", "sideways"]),
        // Rings about an axis, cells across a section the channel does not have.
        (
            "coupling.outflow_coordinate=\"r_over_r\"",
            ["coupling.outflow_coordinate", "need a [pipe]"],
        ),
        (
            "coupling.outflow_coordinate=\"yz_over_d\"",
            ["coupling.outflow_coordinate", "need a [pipe]"],
        ),
    ] {
        pipesph(&["check", case, "--set", set])
            .expect_code(2)
            .expect_error(&needles);
    }
    // Coupling needs the open boundary it feeds.
    let dir = unique_dir("coupling", "noopen");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(repo().join(CASE)).unwrap();
    let start = text.find("[open_boundary]").unwrap();
    let stop = text.find("[physics]").unwrap();
    let closed = format!("{}{}", &text[..start], &text[stop..])
        .replace("periodic = [false, false]", "periodic = [true, false]");
    let path = dir.join("closed.toml");
    std::fs::write(&path, closed).unwrap();
    pipesph(&["check", path.to_str().unwrap()])
        .expect_code(2)
        .expect_error(&["coupling", "open_boundary"]);

    // A 3-D case couples across a pipe only: the 3-D plates refuse it.
    let plates = repo().join("cases/poiseuille_3d.toml");
    let text = std::fs::read_to_string(&plates).unwrap();
    let coupled = format!("{text}\n[coupling]\nrole = \"outlet_consumer\"\nwindow_s = 0.05\n");
    let path = dir.join("plates.toml");
    std::fs::write(&path, coupled).unwrap();
    pipesph(&["check", path.to_str().unwrap()])
        .expect_code(2)
        .expect_error(&["coupling", "3-D channel"]);

    // --replay needs a coupled case, a record, and another output directory.
    let record_dir = dir.join("norecord");
    std::fs::create_dir_all(&record_dir).unwrap();
    let poiseuille = repo().join("cases/poiseuille_2d.toml");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let norecord = record_dir.to_str().unwrap();
    pipesph(&[
        "run",
        poiseuille.to_str().unwrap(),
        "--replay",
        norecord,
        "--out",
        out,
    ])
    .expect_code(2)
    .expect_error(&["--replay", "no [coupling] section"]);
    pipesph(&["run", case, "--replay", norecord, "--out", out])
        .expect_code(2)
        .expect_error(&["--replay", "series.h5"]);
    pipesph(&["run", case, "--replay", norecord, "--out", norecord])
        .expect_code(2)
        .expect_error(&["--replay", "overwrite its own record"]);
}

#[test]
fn the_python_client_prescribes_the_inflow_and_reads_the_outflow() {
    let out = unique_dir("coupling", "python");
    let name = service("py");
    let solver = start_solver(
        &out,
        &name,
        &["time.end_s=0.5", "time.output_interval_s=0.25"],
    );
    let client = start_python_client(&name, 0.5);
    let solver = finish(solver, "solver");
    let client = finish(client, "client");
    assert_eq!(solver.code, Some(0), "solver: {}", solver.stderr);
    assert_eq!(client.code, Some(0), "client: {}", client.stderr);
    let windows = client
        .stdout
        .lines()
        .filter(|l| l.starts_with("window "))
        .count();
    assert_eq!(windows, 10, "{}", client.stdout);
    let s = summary(&out);
    assert_eq!(s["coupling"]["partner"], "python_client");
    assert_eq!(s["coupling"]["inflow_rejected"], 0);
    // After the step (windows ending past 0.1 s carry 0.015 m/s), the inflow runs at it.
    let snap = std::fs::read_dir(out.join("particles"))
        .unwrap()
        .map(|e| read_snapshot(&e.unwrap().path()).unwrap())
        .find(|s| (s.time_s - 0.5).abs() < 1e-9)
        .expect("snapshot at 0.5 s");
    let inflow: Vec<f64> = (0..snap.kind.len())
        .filter(|&i| snap.kind[i] == Kind::Inflow as u8)
        .map(|i| snap.vel_m_s[0][i] as f64)
        .collect();
    assert!(!inflow.is_empty());
    for u in inflow {
        assert!((u - 0.015).abs() < 1e-7, "inflow u {u}");
    }
}

/// The Python example client on `service`: 0.01 m/s, then 0.015 m/s from t = 0.1 s.
fn start_python_client(service: &str, end_s: f64) -> Child {
    Command::new(common::python::python())
        .arg(repo().join("interfaces/examples/python_client.py"))
        .args(partner_args(service, end_s))
        .args(["--u0-m-s", "0.01", "--u1-m-s", "0.015", "--step-s", "0.1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the Python client")
}

#[test]
fn a_coupled_inflow_is_linear_in_time_and_in_y_and_takes_the_phase_of_the_larger_fraction() {
    use pipesph::boundaries::profile::{CoupledInflow, FrameAxis, InflowFrame};
    let frame = |t_s: f64, u: [f64; 2], oil_top: bool| InflowFrame {
        t_s,
        axis: FrameAxis::Height,
        coord_m: vec![0.0, 1.0],
        u_m_s: u.to_vec(),
        p_gauge_pa: vec![0.0; 2],
        alpha: vec![
            [1.0, 0.0, 0.0, 0.0],
            [f64::from(!oil_top), f64::from(oil_top), 0.0, 0.0],
        ],
    };
    // Section points (y, z): a height frame ignores z.
    let at = |y: f64| [y, 0.37];
    let c = CoupledInflow::linear(frame(1.0, [1.0, 3.0], false), frame(2.0, [2.0, 6.0], true));
    // Bilinear: at y = 0.5 the frames give 2 and 4; a quarter into the window, 2.5.
    assert!((c.velocity(at(0.5), 1.25) - 2.5).abs() < 1e-12);
    // Held constant outside [0, 1] in y and outside the window in time.
    assert!((c.velocity(at(-1.0), 0.0) - 1.0).abs() < 1e-12);
    assert!((c.velocity(at(2.0), 9.0) - 6.0).abs() < 1e-12);
    // At y = 1 the oil fraction goes 0 → 1 over the window: water before half-way, oil after.
    assert_eq!(c.phase(at(1.0), 1.4, 2), 0);
    assert_eq!(c.phase(at(1.0), 1.6, 2), 1);
    assert_eq!(
        c.phase(at(0.2), 1.9, 2),
        0,
        "water below, where the oil fraction is 0.2"
    );
    let held = CoupledInflow::held(frame(1.0, [1.0, 3.0], true));
    assert!((held.velocity(at(1.0), 5.0) - 3.0).abs() < 1e-12);
    // A radial frame about the axis (0.3, −0.2): the value at r = |point − axis|, whatever
    // the direction.
    let radial = InflowFrame {
        axis: FrameAxis::Radius {
            centre_m: [0.3, -0.2],
        },
        ..frame(1.0, [2.0, 0.0], false)
    };
    for angle in [0.0f64, 1.0, 2.5, 4.0] {
        let point = [0.3 + 0.25 * angle.cos(), -0.2 + 0.25 * angle.sin()];
        assert!(
            (radial.velocity(point) - 1.5).abs() < 1e-12,
            "at angle {angle}"
        );
    }
    assert!((radial.velocity([0.3, -0.2]) - 2.0).abs() < 1e-12);
}

fn bulk_config(pipe: bool) -> pipesph::coupling::CouplingConfig {
    use pipesph::coupling::{CouplingConfig, PartnerLoss};
    CouplingConfig {
        service: "x".into(),
        role: 1,
        sync: 0,
        window_s: 0.1,
        handshake_timeout_s: 1.0,
        window_timeout_s: 1.0,
        on_partner_loss: PartnerLoss::Abort,
        max_points: 16,
        t_start_s: 0.0,
        t_end_s: 1.0,
        height_m: 0.2,
        y0_m: 0.0,
        pipe_centre_m: pipe.then_some([0.1, 0.0]),
        p_ref_pa: 1e4,
        // The light phase first in the case: the spread puts the heavy one at the bottom.
        phases: vec![("gas".into(), 1.0), ("water".into(), 1000.0)],
        outlet_points: 20,
        outflow_coord: pipesph_interfaces::coord_kind::Y_OVER_D,
    }
}

#[test]
fn a_bulk_inflow_is_spread_into_layers_by_holdup_heaviest_at_the_bottom() {
    use pipesph::coupling::spread_bulk;
    use pipesph_interfaces::{flow_basis, BulkStateV1};
    let config = bulk_config(false);
    let mut bulk = BulkStateV1 {
        flow_basis: flow_basis::MASS_FLOW,
        ..BulkStateV1::ZEROED
    };
    bulk.holdup[..2].copy_from_slice(&[0.25, 0.75]);
    // Water: 0.15 m of 0.2 m at 2 m/s → 300 kg/s per metre; gas: 0.05 m at 4 m/s → 0.2 kg/s.
    bulk.mass_flow_kg_s[..2].copy_from_slice(&[0.2, 300.0]);
    let f = spread_bulk(&bulk, &config, 0.5);
    let at = |y: f64| [y, 0.0];
    assert_eq!(f.t_s, 0.5);
    assert!((f.velocity(at(0.05)) - 2.0).abs() < 1e-12, "water layer");
    assert!((f.velocity(at(0.18)) - 4.0).abs() < 1e-12, "gas layer");
    assert_eq!(f.fraction(1, at(0.1)), 1.0);
    assert_eq!(f.fraction(0, at(0.17)), 1.0);
    assert_eq!(f.coord_m.first(), Some(&0.0));
    assert!((f.coord_m.last().unwrap() - 0.2).abs() < 1e-12);
}

/// In a pipe a layer's holdup is its share of the circle, and its velocity the flow over that
/// share: half the section's area below the axis, a quarter below 0.596 R from the bottom.
#[test]
fn a_bulk_inflow_in_a_pipe_is_spread_into_circular_segments() {
    use pipesph::coupling::{segment_height_m, spread_bulk};
    use pipesph_interfaces::{flow_basis, BulkStateV1};
    let r = 0.1;
    assert!((segment_height_m(0.5, r) - r).abs() < 1e-12);
    assert_eq!(segment_height_m(0.0, r), 0.0);
    assert!((segment_height_m(1.0, r) - 2.0 * r).abs() < 1e-12);
    // The segment below h = 0.596 R: θ = 2 acos(0.404), (θ − sin θ)/2π = 0.2500.
    let quarter = segment_height_m(0.25, r);
    let theta = 2.0 * (1.0 - quarter / r).acos();
    assert!(((theta - theta.sin()) / std::f64::consts::TAU - 0.25).abs() < 1e-12);
    assert!((quarter / r - 0.596).abs() < 1e-3, "{}", quarter / r);
    let config = bulk_config(true);
    let mut bulk = BulkStateV1 {
        flow_basis: flow_basis::MASS_FLOW,
        ..BulkStateV1::ZEROED
    };
    bulk.holdup[..2].copy_from_slice(&[0.75, 0.25]);
    // Water: a quarter of π R² at 2 m/s; gas: three quarters at 4 m/s.
    let area = std::f64::consts::PI * r * r;
    bulk.mass_flow_kg_s[..2]
        .copy_from_slice(&[1.0 * 0.75 * area * 4.0, 1000.0 * 0.25 * area * 2.0]);
    let f = spread_bulk(&bulk, &config, 0.5);
    let at = |y: f64| [y, 0.03];
    assert!(
        (f.velocity(at(0.5 * quarter)) - 2.0).abs() < 1e-12,
        "water layer"
    );
    assert!(
        (f.velocity(at(quarter + 0.01)) - 4.0).abs() < 1e-12,
        "gas layer"
    );
    assert_eq!(f.fraction(1, at(quarter - 1e-4)), 1.0);
    assert_eq!(f.fraction(0, at(quarter + 1e-3)), 1.0);
    assert!((f.coord_m.last().unwrap() - 2.0 * r).abs() < 1e-12);
}
