//! One test per rejection, each starting from a valid message and breaking one thing.

use super::*;
use crate::text::text_field;

const DT: f64 = 0.01;
const N: usize = 5;

/// Two phases, window 3 of a run from 1 s to 2 s in 0.01 s windows, 8 points of capacity.
fn expected() -> Expected {
    Expected {
        n_phases: 2,
        capacity: 8,
        window: WindowRule::Exactly {
            window: 3,
            initial: false,
        },
        grid: Some(WindowGrid {
            t_start_s: 1.0,
            window_dt_s: DT,
            t_end_s: 2.0,
        }),
        coord_kind: coord_kind::Y_OVER_D,
        pipe_diameter_m: 0.05,
    }
}

fn header(kind: u16, n_points: u32) -> MsgHeaderV1 {
    let mut h = MsgHeaderV1::new(kind, 3, 1.0 + 3.0 * DT, 1.0 + 4.0 * DT);
    h.n_points = n_points;
    h.sender_time_s = h.t_begin_s;
    h
}

/// A stratified profile over y/D ∈ [−0.4, 0.4]: water below, gas above.
fn points() -> Vec<ProfilePointV1> {
    (0..N)
        .map(|i| {
            let y = -0.4 + 0.2 * i as f32;
            let water = if y < 0.0 { 1.0 } else { 0.0 };
            ProfilePointV1 {
                coord: [y, 0.0],
                vel_m_s: [1.0 + y, 0.0, 0.0],
                p_gauge_pa: 100.0 - 10.0 * y,
                phase_fraction: [water, 1.0 - water, 0.0, 0.0],
                ..ProfilePointV1::ZEROED
            }
        })
        .collect()
}

fn bulk() -> BulkStateV1 {
    BulkStateV1 {
        p_mean_gauge_pa: 50.0,
        mass_flow_kg_s: [1.0, 0.001, 0.0, 0.0],
        vol_flow_m3_s: [1e-3, 8e-4, 0.0, 0.0],
        holdup: [0.6, 0.4, 0.0, 0.0],
        phase_vel_m_s: [0.9, 1.2, 0.0, 0.0],
        temperature_k: 293.15,
        regime: regime::STRATIFIED,
        flow_basis: flow_basis::MASS_FLOW,
        ..BulkStateV1::ZEROED
    }
}

fn profile_err(h: &MsgHeaderV1, p: &[ProfilePointV1]) -> Rejection {
    validate_profile(h, p, &expected()).expect_err("must be rejected")
}

fn point_err(change: impl FnOnce(&mut ProfilePointV1), at: usize) -> Rejection {
    let mut p = points();
    change(&mut p[at]);
    profile_err(&header(kind::PROFILE, N as u32), &p)
}

fn bulk_err(change: impl FnOnce(&mut BulkStateV1)) -> Rejection {
    let mut b = bulk();
    change(&mut b);
    validate_bulk(&header(kind::BULK, 0), &b, &expected()).expect_err("must be rejected")
}

/// Every rejection has a message and the code of its own.
fn check(r: Rejection, code: u16) {
    assert_eq!(r.code(), code, "{r}");
    assert!(!r.to_string().is_empty());
}

#[test]
fn valid_profile_and_bulk_pass() {
    validate_profile(&header(kind::PROFILE, N as u32), &points(), &expected()).unwrap();
    validate_bulk(&header(kind::BULK, 0), &bulk(), &expected()).unwrap();
    // Temperature given, and full capacity.
    let mut p: Vec<_> = (0..8)
        .map(|i| ProfilePointV1 {
            coord: [-0.5 + i as f32 / 7.0, 0.0],
            phase_fraction: [0.25, 0.75, 0.0, 0.0],
            temperature_k: 300.0,
            ..ProfilePointV1::ZEROED
        })
        .collect();
    validate_profile(&header(kind::PROFILE, 8), &p, &expected()).unwrap();
    // Fractions rounded to six digits still sum to 1 within the tolerance.
    p[0].phase_fraction = [0.333333, 0.666666, 0.0, 0.0];
    validate_profile(&header(kind::PROFILE, 8), &p, &expected()).unwrap();
}

#[test]
fn initial_data_and_free_running_windows() {
    let mut h = header(kind::PROFILE, N as u32);
    h.flags = flag::INITIAL;
    h.t_begin_s = 1.0 + 3.0 * DT;
    h.t_end_s = h.t_begin_s;
    let mut e = expected();
    e.window = WindowRule::Exactly {
        window: 3,
        initial: true,
    };
    validate_profile(&h, &points(), &e).unwrap();
    // Not flagged while initial data is expected, and flagged when it is not.
    let plain = header(kind::PROFILE, N as u32);
    check(
        validate_profile(&plain, &points(), &e).unwrap_err(),
        rejection_code::INITIAL,
    );
    check(profile_err(&h, &points()), rejection_code::INITIAL);

    // Free-running: later windows with gaps pass, earlier or equal ones do not.
    e.window = WindowRule::After {
        last: Some(1),
        last_initial: false,
    };
    validate_profile(&plain, &points(), &e).unwrap();
    e.window = WindowRule::After {
        last: Some(3),
        last_initial: false,
    };
    let r = validate_profile(&plain, &points(), &e).unwrap_err();
    assert!(
        matches!(
            r,
            Rejection::WindowDuplicate {
                got: 3,
                expected: 4
            }
        ),
        "{r}"
    );
    e.window = WindowRule::After {
        last: None,
        last_initial: false,
    };
    validate_profile(&h, &points(), &e).unwrap();
    // After the INITIAL message of window 3, the window-3 data still passes, a second INITIAL
    // does not.
    e.window = WindowRule::After {
        last: Some(3),
        last_initial: true,
    };
    validate_profile(&plain, &points(), &e).unwrap();
    check(
        validate_profile(&h, &points(), &e).unwrap_err(),
        rejection_code::WINDOW_DUPLICATE,
    );
}

#[test]
fn wrong_schema_major() {
    let mut h = header(kind::PROFILE, N as u32);
    h.schema_major = 2;
    let r = profile_err(&h, &points());
    assert!(matches!(r, Rejection::SchemaMajor { got: 2 }));
    check(r, rejection_code::SCHEMA_MAJOR);
    // Another minor of the same major is fine.
    h.schema_major = 1;
    h.schema_minor = 7;
    validate_profile(&h, &points(), &expected()).unwrap();
}

#[test]
fn wrong_kind() {
    let r = profile_err(&header(kind::BULK, N as u32), &points());
    assert!(matches!(
        r,
        Rejection::Kind {
            got: 2,
            expected: 1
        }
    ));
    check(r, rejection_code::KIND);
    let r = validate_bulk(&header(kind::PROFILE, 0), &bulk(), &expected()).unwrap_err();
    check(r, rejection_code::KIND);
}

#[test]
fn unknown_and_conflicting_flags() {
    let mut h = header(kind::PROFILE, N as u32);
    h.flags = 1 << 9;
    check(profile_err(&h, &points()), rejection_code::UNKNOWN_FLAGS);
    h.flags = flag::INITIAL | flag::FINAL;
    check(
        profile_err(&h, &points()),
        rejection_code::CONFLICTING_FLAGS,
    );
}

#[test]
fn abort_needs_no_payload_but_a_valid_envelope() {
    let mut h = header(kind::PROFILE, 0);
    h.flags = flag::ABORT;
    h.window = 99;
    h.t_end_s = f64::NAN;
    validate_profile(&h, &[], &expected()).unwrap();
    validate_bulk(
        &MsgHeaderV1 {
            kind: kind::BULK,
            ..h
        },
        &BulkStateV1::ZEROED,
        &expected(),
    )
    .unwrap();
    h.schema_major = 0;
    check(profile_err(&h, &[]), rejection_code::SCHEMA_MAJOR);
}

#[test]
fn non_zero_iteration() {
    let mut h = header(kind::PROFILE, N as u32);
    h.iteration = 1;
    check(profile_err(&h, &points()), rejection_code::ITERATION);
}

#[test]
fn non_finite_header_times() {
    for (i, bad) in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY]
        .into_iter()
        .enumerate()
    {
        let mut h = header(kind::PROFILE, N as u32);
        match i {
            0 => h.t_begin_s = bad,
            1 => h.t_end_s = bad,
            _ => h.sender_time_s = bad,
        }
        check(profile_err(&h, &points()), rejection_code::NON_FINITE_TIME);
    }
}

#[test]
fn t_end_before_t_begin() {
    let mut h = header(kind::PROFILE, N as u32);
    std::mem::swap(&mut h.t_begin_s, &mut h.t_end_s);
    let r = profile_err(&h, &points());
    assert!(matches!(r, Rejection::TimeReversed { .. }), "{r}");
    check(r, rejection_code::TIME_REVERSED);
}

#[test]
fn window_duplicate_and_out_of_order() {
    let mut h = header(kind::PROFILE, N as u32);
    h.window = 2;
    let r = profile_err(&h, &points());
    assert!(
        matches!(
            r,
            Rejection::WindowDuplicate {
                got: 2,
                expected: 3
            }
        ),
        "{r}"
    );
    check(r, rejection_code::WINDOW_DUPLICATE);
    h.window = 5;
    let r = profile_err(&h, &points());
    assert!(
        matches!(
            r,
            Rejection::WindowOutOfOrder {
                got: 5,
                expected: 3
            }
        ),
        "{r}"
    );
    check(r, rejection_code::WINDOW_OUT_OF_ORDER);
    assert!(r.to_string().contains("out of order"), "{r}");
}

#[test]
fn window_times_off_the_grid_or_after_the_end() {
    let mut h = header(kind::PROFILE, N as u32);
    h.t_end_s += 0.5 * DT;
    let r = profile_err(&h, &points());
    assert!(
        matches!(
            r,
            Rejection::WindowTime {
                field: "t_end_s",
                ..
            }
        ),
        "{r}"
    );
    check(r, rejection_code::WINDOW_TIME);
    // A tiny rounding difference passes.
    let mut h = header(kind::PROFILE, N as u32);
    h.t_begin_s += 1e-9 * DT;
    validate_profile(&h, &points(), &expected()).unwrap();

    let mut e = expected();
    e.grid = Some(WindowGrid {
        t_end_s: 1.0 + 3.5 * DT,
        ..e.grid.unwrap()
    });
    let r = validate_profile(&header(kind::PROFILE, N as u32), &points(), &e).unwrap_err();
    check(r, rejection_code::WINDOW_AFTER_END);
    // Without a grid, free-running senders may use their own times.
    e.grid = None;
    validate_profile(&h, &points(), &e).unwrap();
}

#[test]
fn more_points_than_announced_or_than_fit() {
    let mut p = points();
    p.extend_from_slice(&points()[..4]); // 9 > capacity 8
    let r = profile_err(&header(kind::PROFILE, 9), &p);
    assert!(
        matches!(
            r,
            Rejection::TooManyPoints {
                n_points: 9,
                capacity: 8
            }
        ),
        "{r}"
    );
    check(r, rejection_code::TOO_MANY_POINTS);
    // A header announcing more than fits, whatever the slice.
    let r = profile_err(&header(kind::PROFILE, u32::MAX), &points());
    assert!(matches!(r, Rejection::TooManyPoints { .. }), "{r}");
    // The capacity never exceeds MAX_PROFILE_POINTS, whatever was agreed.
    let mut e = expected();
    e.capacity = u32::MAX;
    let r = validate_profile(
        &header(kind::PROFILE, MAX_PROFILE_POINTS + 1),
        &points(),
        &e,
    )
    .unwrap_err();
    assert!(
        matches!(r, Rejection::TooManyPoints { capacity, .. } if capacity == MAX_PROFILE_POINTS)
    );
}

#[test]
fn header_count_differs_from_slice() {
    let r = profile_err(&header(kind::PROFILE, N as u32 - 1), &points());
    assert!(
        matches!(
            r,
            Rejection::PointCount {
                header: 4,
                payload: 5
            }
        ),
        "{r}"
    );
    check(r, rejection_code::POINT_COUNT);
    let r = validate_bulk(&header(kind::BULK, 1), &bulk(), &expected()).unwrap_err();
    check(r, rejection_code::POINT_COUNT);
}

#[test]
fn empty_profile() {
    check(
        profile_err(&header(kind::PROFILE, 0), &[]),
        rejection_code::NO_POINTS,
    );
}

#[test]
fn nan_or_infinite_in_any_used_field() {
    type Change = fn(&mut ProfilePointV1);
    let cases: [(&str, Change); 6] = [
        ("coord", |p| p.coord[0] = f32::NAN),
        ("vel_m_s", |p| p.vel_m_s[2] = f32::INFINITY),
        ("p_gauge_pa", |p| p.p_gauge_pa = f32::NAN),
        ("phase_fraction", |p| p.phase_fraction[1] = f32::NAN),
        ("temperature_k", |p| p.temperature_k = f32::NAN),
        ("temperature_k", |p| p.temperature_k = f32::INFINITY),
    ];
    for (name, change) in cases {
        let r = point_err(change, 2);
        assert!(
            matches!(r, Rejection::NonFinite { field, point: Some(2), .. } if field == name),
            "{name}: {r}"
        );
        check(r, rejection_code::NON_FINITE);
    }
    let r = bulk_err(|b| b.vol_flow_m3_s[1] = f64::NAN);
    assert!(matches!(
        r,
        Rejection::NonFinite {
            field: "vol_flow_m3_s",
            index: 1,
            ..
        }
    ));
    check(
        bulk_err(|b| b.p_mean_gauge_pa = f64::NEG_INFINITY),
        rejection_code::NON_FINITE,
    );
    check(
        bulk_err(|b| b.holdup[0] = f64::NAN),
        rejection_code::NON_FINITE,
    );
}

#[test]
fn non_monotone_coordinates() {
    let r = point_err(|p| p.coord[0] = -0.3, 2); // -0.4, -0.2, -0.3
    assert!(matches!(r, Rejection::NonMonotone { point: 2 }), "{r}");
    check(r, rejection_code::NON_MONOTONE);
    check(
        point_err(|p| p.coord[0] = -0.2, 2),
        rejection_code::NON_MONOTONE,
    ); // repeated

    // (y, z) points order lexicographically.
    let mut e = expected();
    e.coord_kind = coord_kind::YZ_OVER_D;
    let mut p = points();
    for (i, q) in p.iter_mut().enumerate() {
        q.coord = [0.1 * (i / 2) as f32, 0.1 * (i % 2) as f32];
    }
    let h = header(kind::PROFILE, N as u32);
    validate_profile(&h, &p, &e).unwrap();
    p[3].coord[1] = 0.0; // equals p[2]
    check(
        validate_profile(&h, &p, &e).unwrap_err(),
        rejection_code::NON_MONOTONE,
    );
}

#[test]
fn coordinates_outside_the_section() {
    let r = point_err(|p| p.coord[0] = 0.75, 4);
    assert!(matches!(r, Rejection::CoordRange { point: 4, .. }), "{r}");
    check(r, rejection_code::COORD_RANGE);

    let h = header(kind::PROFILE, 2);
    let pair = |a: f32, b: f32| {
        let mut p = points()[..2].to_vec();
        p[0].coord = [a, 0.0];
        p[1].coord = [b, 0.0];
        p
    };
    let mut e = expected();
    e.coord_kind = coord_kind::R_OVER_R;
    validate_profile(&h, &pair(0.0, 1.0), &e).unwrap();
    check(
        validate_profile(&h, &pair(-0.1, 1.0), &e).unwrap_err(),
        rejection_code::COORD_RANGE,
    );
    e.coord_kind = coord_kind::Y_M; // D = 0.05 m
    validate_profile(&h, &pair(-0.025, 0.025), &e).unwrap();
    check(
        validate_profile(&h, &pair(-0.025, 0.03), &e).unwrap_err(),
        rejection_code::COORD_RANGE,
    );
    e.coord_kind = 77;
    let r = validate_profile(&h, &pair(0.0, 0.1), &e).unwrap_err();
    assert!(matches!(
        r,
        Rejection::UnknownValue {
            field: "coord_kind",
            value: 77
        }
    ));
}

#[test]
fn unused_coordinate_or_phase_entries_non_zero() {
    let r = point_err(|p| p.coord[1] = 0.1, 0);
    assert!(
        matches!(
            r,
            Rejection::UnusedNonZero {
                field: "coord",
                index: 1,
                ..
            }
        ),
        "{r}"
    );
    check(r, rejection_code::UNUSED_NON_ZERO);
    let r = point_err(|p| p.phase_fraction[2] = f32::NAN, 0);
    assert!(matches!(
        r,
        Rejection::UnusedNonZero {
            field: "phase_fraction",
            index: 2,
            ..
        }
    ));
    let r = bulk_err(|b| b.mass_flow_kg_s[3] = 1.0);
    assert!(matches!(
        r,
        Rejection::UnusedNonZero {
            field: "mass_flow_kg_s",
            index: 3,
            ..
        }
    ));
}

#[test]
fn phase_fractions_out_of_range_or_not_summing_to_one() {
    let r = point_err(|p| p.phase_fraction = [1.5, -0.5, 0.0, 0.0], 1);
    assert!(
        matches!(
            r,
            Rejection::FractionRange {
                point: Some(1),
                phase: 0,
                ..
            }
        ),
        "{r}"
    );
    check(r, rejection_code::FRACTION_RANGE);
    let r = point_err(|p| p.phase_fraction = [0.5, 0.4, 0.0, 0.0], 1);
    assert!(
        matches!(r, Rejection::FractionSum { point: Some(1), .. }),
        "{r}"
    );
    check(r, rejection_code::FRACTION_SUM);
    assert!(r.to_string().contains("sums to"), "{r}");

    check(
        bulk_err(|b| b.holdup = [-0.1, 1.1, 0.0, 0.0]),
        rejection_code::FRACTION_RANGE,
    );
    check(
        bulk_err(|b| b.holdup = [0.6, 0.3, 0.0, 0.0]),
        rejection_code::FRACTION_SUM,
    );
}

#[test]
fn negative_temperature() {
    check(
        point_err(|p| p.temperature_k = -1.0, 3),
        rejection_code::TEMPERATURE,
    );
    check(
        bulk_err(|b| b.temperature_k = -273.0),
        rejection_code::TEMPERATURE,
    );
}

#[test]
fn bulk_enums_and_flow_without_holdup() {
    let r = bulk_err(|b| b.flow_basis = 0);
    assert!(matches!(
        r,
        Rejection::UnknownValue {
            field: "flow_basis",
            value: 0
        }
    ));
    check(r, rejection_code::UNKNOWN_VALUE);
    check(bulk_err(|b| b.regime = 99), rejection_code::UNKNOWN_VALUE);
    let r = bulk_err(|b| b.holdup = [1.0, 0.0, 0.0, 0.0]); // gas mass flow 0.001 left
    assert!(
        matches!(r, Rejection::FlowWithoutHoldup { phase: 1, .. }),
        "{r}"
    );
    check(r, rejection_code::FLOW_WITHOUT_HOLDUP);
}

#[test]
fn hostile_bytes_never_panic() {
    // A cheap fixed-seed generator: every field of header and points random bits.
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let e = expected();
    for _ in 0..2000 {
        let mut h = header(kind::PROFILE, N as u32);
        match next() % 6 {
            0 => h.flags = next() as u16,
            1 => h.window = next(),
            2 => h.t_end_s = f64::from_bits(next()),
            3 => h.n_points = next() as u32,
            4 => h.t_begin_s = f64::from_bits(next()),
            _ => {}
        }
        let mut p = points();
        let i = (next() % N as u64) as usize;
        let bits = next();
        p[i].coord[(bits & 1) as usize] = f32::from_bits((bits >> 32) as u32);
        p[i].phase_fraction[(bits >> 1 & 3) as usize] = f32::from_bits(bits as u32);
        let _ = validate_profile(&h, &p, &e).map_err(|r| r.to_string());
        let mut b = bulk();
        b.holdup[(bits & 3) as usize] = f64::from_bits(next());
        b.regime = next() as u16;
        let _ = validate_bulk(
            &MsgHeaderV1 {
                kind: kind::BULK,
                n_points: 0,
                ..h
            },
            &b,
            &e,
        );
    }
}

#[test]
fn status_heartbeat() {
    let mut h = header(kind::STATUS, 0);
    h.window = 0; // windows are not checked on status
    let mut s = StatusV1 {
        role: role::SOLVER,
        state: state::RUNNING,
        participant: text_field("pipesph"),
        ..StatusV1::ZEROED
    };
    validate_status(&h, &s).unwrap();
    s.state = 0;
    check(
        validate_status(&h, &s).unwrap_err(),
        rejection_code::UNKNOWN_VALUE,
    );
    s.state = state::ABORTED;
    s.last_error[127] = b'x'; // garbage after the NUL
    let r = validate_status(&h, &s).unwrap_err();
    assert!(
        matches!(
            r,
            Rejection::Text {
                field: "last_error"
            }
        ),
        "{r}"
    );
    check(r, rejection_code::TEXT);
    s.last_error[127] = 0;
    h.kind = kind::PROFILE;
    check(validate_status(&h, &s).unwrap_err(), rejection_code::KIND);
}

#[test]
fn every_rejection_code_is_defined() {
    let codes: Vec<u16> = rejection_code::ALL.iter().map(|&(_, v)| v).collect();
    let samples = [
        point_err(|p| p.coord[0] = f32::NAN, 0),
        profile_err(&header(kind::PROFILE, 0), &[]),
        bulk_err(|b| b.regime = 99),
    ];
    for r in samples {
        assert!(codes.contains(&r.code()), "{r}");
    }
}

// --- Hello ---

const PHASES: [PhaseSpec; 2] = [
    PhaseSpec {
        name: "water",
        density_kg_m3: 998.2,
    },
    PhaseSpec {
        name: "air",
        density_kg_m3: 1.204,
    },
];

fn solver() -> SolverExpectations<'static> {
    SolverExpectations {
        phases: &PHASES,
        coord_kinds: &[coord_kind::Y_OVER_D, coord_kind::Y_M],
        sync_mode: sync_mode::LOCK_STEP,
        t_start_s: 0.0,
        t_end_s: 2.0,
        pipe_diameter_m: 0.05,
        min_window_dt_s: 1e-3,
        window_quantum_s: 5e-3,
        roles_taken: 0,
    }
}

fn hello() -> HelloV1 {
    HelloV1 {
        max_points: 64,
        window_dt_s: 0.01,
        t_start_s: 0.0,
        t_end_s: 1.0,
        pipe_diameter_m: 0.05,
        p_ref_pa: 101_325.0,
        heartbeat_period_s: 1.0,
        heartbeat_timeout_s: 10.0,
        ..HelloV1::inlet_provider("upstream-1d", &[("water", 1000.0), ("air", 1.2)])
    }
}

fn hello_reason(change: impl FnOnce(&mut HelloV1, &mut SolverExpectations)) -> u16 {
    let mut h = hello();
    let mut s = solver();
    change(&mut h, &mut s);
    let r = validate_hello(&h, &s).expect_err("must be rejected");
    assert!(!r.message.is_empty());
    assert!(r.to_string().starts_with("hello rejected ("), "{r}");
    r.reason
}

#[test]
fn valid_hello_passes() {
    validate_hello(&hello(), &solver()).unwrap();
    let mut h = hello();
    h.role = role::BOTH;
    h.inflow_kind = inflow_kind::BULK;
    h.profile_model = profile_model::STRATIFIED;
    h.max_points = 0;
    validate_hello(&h, &solver()).unwrap();
    h.role = role::OUTLET_CONSUMER;
    h.inflow_kind = inflow_kind::NONE;
    validate_hello(&h, &solver()).unwrap();
}

#[test]
fn hello_rejections_carry_their_reason() {
    use welcome_reason as r;
    type Change = fn(&mut HelloV1, &mut SolverExpectations);
    let cases: [(u16, Change); 30] = [
        (r::SCHEMA, |h, _| h.schema_major = 2),
        (r::UNITS, |h, _| h.units = 0),
        (r::MALFORMED, |h, _| h.window_dt_s = f64::NAN),
        (r::MALFORMED, |h, _| h.p_ref_pa = f64::INFINITY),
        (r::MALFORMED, |h, _| h.send_timeout_s = -1.0),
        (r::MALFORMED, |h, _| h.heartbeat_timeout_s = 0.5),
        (r::MALFORMED, |h, _| h.participant = [0; 32]),
        (r::MALFORMED, |h, _| h.participant[0] = 0xff),
        (r::MALFORMED, |h, _| h.profile_model = 9),
        (r::MALFORMED, |h, _| h.phase_names[2] = text_field("oil")),
        (r::MALFORMED, |h, _| h.phase_names[1][15] = 1),
        (r::ROLE, |h, _| h.role = 0),
        (r::ROLE, |h, _| h.role = role::SOLVER),
        (r::ROLE, |h, _| h.inflow_kind = inflow_kind::NONE),
        (r::ROLE, |h, _| {
            h.role = role::OUTLET_CONSUMER;
        }),
        (r::SYNC_MODE, |h, _| h.sync_mode = sync_mode::FREE_RUNNING),
        (r::SYNC_MODE, |h, _| h.sync_mode = 7),
        (r::COORD, |h, _| h.coord_kind = coord_kind::R_OVER_R),
        (r::PHASES, |h, _| h.n_phases = 3),
        (r::PHASES, |h, _| h.phase_names.swap(0, 1)),
        (r::PHASES, |h, _| h.phase_density_kg_m3[1] = 1.5),
        (r::PHASES, |h, _| h.phase_density_kg_m3[0] = -998.2),
        (r::GEOMETRY, |h, _| h.pipe_diameter_m = 0.1),
        (r::TIME_RANGE, |h, _| h.t_start_s = 0.5),
        (r::TIME_RANGE, |h, _| h.t_end_s = 3.0),
        (r::WINDOW, |h, _| h.window_dt_s = 5e-4),
        (r::WINDOW, |h, _| h.window_dt_s = 0.012),
        (r::WINDOW, |h, s| {
            s.window_quantum_s = 0.0;
            h.window_dt_s = 0.3; // 1 s is not a whole number of 0.3 s windows
        }),
        (r::CAPACITY, |h, _| h.max_points = MAX_PROFILE_POINTS + 1),
        (r::BUSY, |_, s| s.roles_taken = role::INLET_PROVIDER),
    ];
    for (i, (reason, change)) in cases.into_iter().enumerate() {
        assert_eq!(hello_reason(change), reason, "case {i}");
    }
    assert_eq!(hello_reason(|h, _| h.max_points = 0), r::CAPACITY);
}

#[test]
fn rejected_welcome_carries_reason_and_message() {
    let mut h = hello();
    h.schema_major = 3;
    let rejection = validate_hello(&h, &solver()).unwrap_err();
    let w = WelcomeV1::rejected(&rejection);
    assert_eq!((w.accepted, w.reason), (0, welcome_reason::SCHEMA));
    assert_eq!(w.schema_major, SCHEMA_MAJOR);
    let message = read_text(&w.message).unwrap();
    assert!(message.contains("schema 3.0"), "{message}");
}
