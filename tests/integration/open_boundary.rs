//! Open boundaries (method.md F): every kind transition, recycling that keeps the inflow lattice,
//! ids that stay unique through deletion and slot reuse, the pool that never reallocates,
//! the mirrored pressure extrapolation, the buffer relaxation and the outflow damping.

use crate::common;
use crate::common::resolve;
use pipesph::boundaries::open::ShiftingDamping;
use pipesph::case::ResolvedCase;
use pipesph::particles::Kind;
use pipesph::solver::Solver;
use std::collections::HashSet;

const CHANNEL: &str = include_str!("../../cases/channel_inflow_outflow.toml");

/// The channel at 10 particles across (Δx = 1 mm), short enough for a test.
const COARSE: &[&str] = &[
    "particles.spacing_m=1.0e-3",
    "domain.upper_m=[0.05, 0.01]",
    "open_boundary.buffer_length_m=0.01",
    "open_boundary.outflow_length_m=5.0e-3",
];

fn solver(case: &ResolvedCase) -> Solver<2> {
    common::solver::<2>(case)
}

fn coarse() -> Solver<2> {
    solver(&resolve(CHANNEL, COARSE))
}

/// Index of the first particle of `kind` whose x satisfies `pick`.
fn first(s: &Solver<2>, kind: Kind, pick: impl Fn(f64) -> bool) -> usize {
    (0..s.particles.len())
        .find(|&i| s.particles.kind[i] == kind as u8 && pick(s.particles.pos_m[0][i]))
        .unwrap_or_else(|| panic!("no {kind:?} particle"))
}

fn index_of(s: &Solver<2>, id: i64) -> Option<usize> {
    s.particles.id.iter().position(|&x| x == id)
}

#[test]
fn the_initial_fill_is_cut_into_zones_along_x() {
    let s = coarse();
    let open = s.open.as_ref().expect("open boundary");
    let l = open.boundary.layout;
    for i in 0..s.particles.len() {
        let kind = Kind::from_code(s.particles.kind[i]).unwrap();
        if kind != Kind::Wall {
            assert_eq!(kind, l.kind_at(s.particles.pos_m[0][i]));
        }
    }
    let counts = s.particles.count_by_kind();
    // 10 rows: 4 inflow layers, 10 buffer columns, 31 fluid, 5 outflow.
    assert_eq!(counts[Kind::Inflow as usize], 40);
    assert_eq!(counts[Kind::Buffer as usize], 100);
    assert_eq!(counts[Kind::Outflow as usize], 50);
}

#[test]
fn each_kind_transition_happens_at_its_threshold() {
    let mut s = coarse();
    let l = s.open.as_ref().unwrap().boundary.layout;
    let dx = s.model.dx_m;
    let inflow = first(&s, Kind::Inflow, |x| x > l.x_in1_m - dx);
    let buffer = first(&s, Kind::Buffer, |x| x > l.x_b1_m - dx);
    let fluid = first(&s, Kind::Fluid, |x| x > l.x_o0_m - dx);
    let outflow = first(&s, Kind::Outflow, |x| x > l.x_max_m - dx);
    let back = first(&s, Kind::Fluid, |x| x < l.x_b1_m + 3.0 * dx);
    let returning = first(&s, Kind::Outflow, |x| x < l.x_o0_m + dx);
    let ids: Vec<i64> = [inflow, buffer, fluid, outflow, back, returning]
        .iter()
        .map(|&i| s.particles.id[i])
        .collect();
    let n_before = s.particles.len();
    let max_id = *s.particles.id.iter().max().unwrap();
    let inflow_x = s.particles.pos_m[0][inflow];
    let p = &mut s.particles;
    p.pos_m[0][inflow] = l.x_in1_m + 0.01 * dx;
    p.pos_m[0][buffer] = l.x_b1_m;
    p.pos_m[0][fluid] = l.x_o0_m;
    p.pos_m[0][outflow] = l.x_max_m + 0.01 * dx;
    p.pos_m[0][back] = l.x_in1_m - 0.01 * dx;
    p.pos_m[0][returning] = l.x_o0_m - 0.01 * dx;
    let model = s.model.clone();
    let open = s.open.as_mut().unwrap();
    let mass_in_before = open.totals.mass_in_kg[0];
    // Between rebuilds only the in-place changes happen; the exchanges wait, and the largest
    // overshoot is reported (the inflow's, the outlet's and the backflow's: 0.01 dx each).
    let overshoot = open.transitions(&mut s.particles, &model, 0.0, false);
    assert!(
        (overshoot - 0.01 * dx).abs() < 1e-9 * dx,
        "overshoot {overshoot}"
    );
    assert_eq!(s.particles.len(), n_before);
    assert_eq!(s.particles.kind[inflow], Kind::Inflow as u8);
    assert_eq!(s.particles.kind[buffer], Kind::Fluid as u8);
    let open = s.open.as_mut().unwrap();
    assert_eq!(open.transitions(&mut s.particles, &model, 0.0, true), 0.0);
    let t = &open.totals;
    assert_eq!(
        (
            t.spawned,
            t.buffer_to_fluid,
            t.fluid_to_outflow,
            t.deleted_outlet,
            t.deleted_backflow,
            t.outflow_to_fluid
        ),
        (1, 1, 1, 1, 1, 1)
    );
    assert!(t.mass_in_kg[0] > mass_in_before);
    let p = &s.particles;
    // One spawned, two deleted: the spawn took a freed slot, one hole closed from the end.
    assert_eq!(p.len(), n_before - 1);
    assert!(p.lengths_agree());
    // The inflow particle jumped back by the zone length and kept its id.
    let i = index_of(&s, ids[0]).unwrap();
    assert_eq!(p.kind[i], Kind::Inflow as u8);
    let jumped = p.pos_m[0][i] - (l.x_in1_m + 0.01 * dx);
    assert!(
        (jumped + l.inflow_length_m()).abs() < 1e-12,
        "jump {jumped}"
    );
    assert!(inflow_x < l.x_in1_m);
    // Its copy is a buffer particle with a new id, at the threshold.
    let spawned = index_of(&s, max_id + 1).expect("spawned id");
    assert_eq!(p.kind[spawned], Kind::Buffer as u8);
    assert!((p.pos_m[0][spawned] - (l.x_in1_m + 0.01 * dx)).abs() < 1e-12);
    assert_eq!(p.kind[index_of(&s, ids[1]).unwrap()], Kind::Fluid as u8);
    assert_eq!(p.kind[index_of(&s, ids[2]).unwrap()], Kind::Outflow as u8);
    assert_eq!(
        index_of(&s, ids[3]),
        None,
        "outflow past the outlet is deleted"
    );
    assert_eq!(
        index_of(&s, ids[4]),
        None,
        "backflow upstream of x_in1 is deleted"
    );
    assert_eq!(p.kind[index_of(&s, ids[5]).unwrap()], Kind::Fluid as u8);
    // Nothing left to do.
    let open = s.open.as_mut().unwrap();
    let (n, totals) = (s.particles.len(), open.totals.clone());
    assert_eq!(open.transitions(&mut s.particles, &model, 0.0, true), 0.0);
    assert_eq!((s.particles.len(), &open.totals), (n, &totals));
}

#[test]
fn recycling_keeps_the_inflow_lattice_and_ids_stay_unique_through_reuse() {
    let mut s = coarse();
    let dx = s.model.dx_m;
    let l = s.open.as_ref().unwrap().boundary.layout;
    let n_inflow = s.particles.count_by_kind()[Kind::Inflow as usize];
    let capacity = s.particles.capacity();
    let mut seen: HashSet<i64> = s.particles.id.iter().copied().collect();
    let mut max_id = *s.particles.id.iter().max().unwrap();
    // One flow-through of the coarse channel at U = 10 mm/s is 5 s; 1.2 s moves the inflow by
    // 12 spacings, three zone lengths.
    while s.time_s < 1.2 {
        s.step(1.2).unwrap_or_else(|u| panic!("{u}"));
        let ids: HashSet<i64> = s.particles.id.iter().copied().collect();
        assert_eq!(
            ids.len(),
            s.particles.len(),
            "duplicate id at step {}",
            s.step
        );
        for &id in &ids {
            if id > max_id {
                assert!(seen.insert(id), "id {id} reused");
            }
        }
        max_id = max_id.max(*s.particles.id.iter().max().unwrap());
    }
    let t = &s.open.as_ref().unwrap().totals;
    assert!(
        t.spawned >= 3 * n_inflow as u64 - 10,
        "spawned {}",
        t.spawned
    );
    assert!(t.deleted_outlet > 0, "nothing left at the outlet");
    assert_eq!(s.particles.capacity(), capacity, "the pool reallocated");
    // The inflow zone is still a lattice: the same rows, each row evenly spaced by Δx.
    let p = &s.particles;
    let mut rows: std::collections::BTreeMap<i64, Vec<f64>> = Default::default();
    for i in 0..p.len() {
        if p.kind[i] == Kind::Inflow as u8 {
            let row = ((p.pos_m[1][i] - 0.5 * dx) / dx).round();
            assert!(
                (p.pos_m[1][i] - (row + 0.5) * dx).abs() < 1e-12,
                "left its row"
            );
            rows.entry(row as i64).or_default().push(p.pos_m[0][i]);
            let x = p.pos_m[0][i];
            // Up to 0.1 dx past the threshold while the exchange waits for a rebuild.
            assert!(
                x >= l.x_in0_m - 1e-12 && x < l.x_in1_m + 0.1 * dx,
                "x = {x}"
            );
        }
    }
    assert_eq!(rows.len(), 10);
    for (row, mut xs) in rows {
        xs.sort_by(f64::total_cmp);
        assert_eq!(xs.len(), 4, "row {row}");
        for w in xs.windows(2) {
            assert!(
                (w[1] - w[0] - dx).abs() < 1e-9 * dx,
                "row {row}: gap {}",
                w[1] - w[0]
            );
        }
    }
}

#[test]
fn inflow_pressure_extrapolation_is_exact_for_a_linear_field() {
    let mut s = coarse();
    let l = s.open.as_ref().unwrap().boundary.layout;
    let h = s.model.kernel.h_m;
    let (a, b) = (-3.0, 2.0); // Pa/m along x and y
    let pb = s.model.eos(0).background_pressure_pa as f64;
    let field = |x: f64, y: f64| pb + a * (x - l.x_in1_m) + b * y;
    let p = &mut s.particles;
    for i in 0..p.len() {
        if Kind::from_code(p.kind[i]).is_some_and(Kind::is_integrated) {
            let eos = s.model.eos(p.phase[i]);
            p.rho_kg_m3[i] = eos.density(field(p.pos_m[0][i], p.pos_m[1][i]));
            p.p_pa[i] = eos.pressure(p.rho_kg_m3[i]) as f32;
        }
    }
    let model = s.model.clone();
    let open = s.open.as_mut().unwrap();
    open.prescribe_inflow(&mut s.particles, &model, 0.0);
    let p = &s.particles;
    let mut interior = 0;
    for i in 0..p.len() {
        if p.kind[i] != Kind::Inflow as u8 {
            continue;
        }
        let (x, y) = (p.pos_m[0][i], p.pos_m[1][i]);
        assert!((p.vel_m_s[0][i] - 0.01).abs() < 1e-7 && p.vel_m_s[1][i] == 0.0);
        // Away from the walls the ghost's support is full: first order is exact up to f32.
        if y > 2.0 * h && y < 0.01 - 2.0 * h {
            interior += 1;
            let e = p.p_pa[i] as f64 - field(x, y);
            assert!(e.abs() < 2e-5, "at ({x}, {y}): error {e} Pa");
        }
    }
    assert!(interior >= 16);
    let t = &open.totals;
    assert!(t.extrapolated_first_order > 0 && t.extrapolated_unsupported == 0);
}

#[test]
fn buffer_relaxation_ramps_to_zero_at_the_buffer_threshold() {
    // The reference target (the paper's ρ_ref = ρ0 here): the local one is tested below.
    let mut o = COARSE.to_vec();
    o.push("open_boundary.buffer.density_relaxation={kind=\"time_constant\",target=\"reference\"}");
    let mut s = solver(&resolve(CHANNEL, &o));
    let open = s.open.as_ref().unwrap();
    let l = open.boundary.layout;
    assert_eq!(open.boundary.buffer_alpha(l.x_in1_m), 1.0);
    assert_eq!(open.boundary.buffer_alpha(l.x_b1_m), 0.0);
    let mid = 0.5 * (l.x_in1_m + l.x_b1_m);
    assert!((open.boundary.buffer_alpha(mid) - 0.25).abs() < 1e-12);
    let p = &mut s.particles;
    let rho0 = s.model.eos(0).rest_density_kg_m3 as f64;
    for i in 0..p.len() {
        if p.kind[i] == Kind::Buffer as u8 {
            p.vel_m_s[0][i] = 0.03;
            p.vel_m_s[1][i] = 0.002;
            p.rho_kg_m3[i] = 1.01 * rho0;
        }
    }
    let dt = 1e-3;
    let model = s.model.clone();
    let (neighbours, periodicity) = (s.neighbours().clone(), s.periodicity);
    let open = s.open.as_mut().unwrap();
    open.relax_buffer(&mut s.particles, &model, &neighbours, &periodicity, 0.0, dt);
    let kappa = open.boundary.kappa(dt);
    assert!(kappa > 0.0 && kappa < 1.0);
    let p = &s.particles;
    for i in 0..p.len() {
        if p.kind[i] != Kind::Buffer as u8 {
            continue;
        }
        let alpha = open.boundary.buffer_alpha(p.pos_m[0][i]);
        let u = 0.03 + alpha * (0.01 - 0.03);
        assert!((p.vel_m_s[0][i] - u).abs() < 1e-7);
        assert!((p.vel_m_s[1][i] - 0.002 * (1.0 - alpha)).abs() < 1e-8);
        let k = open.boundary.kappa_at(kappa, p.pos_m[0][i]);
        assert!(k >= kappa && k <= 1.0);
        let rho = k * 1.01 * rho0 + (1.0 - k) * rho0;
        assert!((p.rho_kg_m3[i] - rho).abs() < 1e-9 * rho0);
    }
}

#[test]
fn outflow_shift_damping_forms() {
    let case = resolve(CHANNEL, COARSE);
    let mut b = case.open.clone().unwrap();
    let l = b.layout;
    let chi = l.outflow_length_m() / l.fluid_length_m();
    b.shifting_damping = ShiftingDamping::Paper;
    assert!((b.outflow_shift_factor(l.x_o0_m) - chi).abs() < 1e-12);
    assert_eq!(b.outflow_shift_factor(l.x_max_m), 0.0);
    b.shifting_damping = ShiftingDamping::Continuous;
    assert!((b.outflow_shift_factor(l.x_o0_m) - 1.0).abs() < 1e-12);
    let mid = 0.5 * (l.x_o0_m + l.x_max_m);
    assert!((b.outflow_shift_factor(mid) - 0.25).abs() < 1e-12);
    b.shifting_damping = ShiftingDamping::Off;
    assert_eq!(b.outflow_shift_factor(mid), 1.0);
}

#[test]
fn a_pressure_outlet_gives_each_new_outflow_particle_the_outlet_density() {
    let gauge_pa = 0.25;
    let mut over = COARSE.to_vec();
    let set = format!("open_boundary.outflow.pressure={{kind=\"uniform\",gauge_pa={gauge_pa}}}");
    over.push(&set);
    let mut s = solver(&resolve(CHANNEL, &over));
    let l = s.open.as_ref().unwrap().boundary.layout;
    let fluid = first(&s, Kind::Fluid, |x| x > l.x_o0_m - s.model.dx_m);
    let (id, mass) = (s.particles.id[fluid], s.particles.mass_kg[fluid]);
    s.particles.rho_kg_m3[fluid] *= 1.003;
    s.particles.pos_m[0][fluid] = l.x_o0_m;
    let model = s.model.clone();
    let open = s.open.as_mut().unwrap();
    open.transitions(&mut s.particles, &model, 0.0, false);
    let i = index_of(&s, id).unwrap();
    let p = &s.particles;
    assert_eq!(p.kind[i], Kind::Outflow as u8);
    let eos = model.eos(p.phase[i]);
    let p_out = eos.background_pressure_pa as f64 + gauge_pa;
    assert!((p.rho_kg_m3[i] - eos.density(p_out)).abs() < 1e-12 * p.rho_kg_m3[i]);
    assert!((p.p_pa[i] as f64 - p_out).abs() < 1e-5, "p {}", p.p_pa[i]);
    assert_eq!(p.mass_kg[i], mass, "the mass is kept");
    // The paper's frozen outflow keeps the density instead.
    let mut frozen = COARSE.to_vec();
    frozen.push("open_boundary.outflow.pressure={kind=\"frozen\"}");
    let mut s = solver(&resolve(CHANNEL, &frozen));
    let fluid = first(&s, Kind::Fluid, |x| x > l.x_o0_m - s.model.dx_m);
    s.particles.rho_kg_m3[fluid] *= 1.003;
    let rho = s.particles.rho_kg_m3[fluid];
    s.particles.pos_m[0][fluid] = l.x_o0_m;
    let open = s.open.as_mut().unwrap();
    open.transitions(&mut s.particles, &model, 0.0, false);
    assert_eq!(s.particles.kind[fluid], Kind::Outflow as u8);
    assert_eq!(s.particles.rho_kg_m3[fluid], rho);
}

#[test]
fn a_relaxed_outlet_takes_its_weight_of_the_step_to_the_outlet_pressure() {
    let (gauge_pa, weight) = (0.25, 0.2);
    let mut over = COARSE.to_vec();
    let set = format!(
        "open_boundary.outflow.pressure={{kind=\"relaxed\",gauge_pa={gauge_pa},weight={weight}}}"
    );
    over.push(&set);
    let mut s = solver(&resolve(CHANNEL, &over));
    let l = s.open.as_ref().unwrap().boundary.layout;
    let fluid = first(&s, Kind::Fluid, |x| x > l.x_o0_m - s.model.dx_m);
    let (id, mass) = (s.particles.id[fluid], s.particles.mass_kg[fluid]);
    s.particles.rho_kg_m3[fluid] *= 1.003;
    s.particles.pos_m[0][fluid] = l.x_o0_m;
    let model = s.model.clone();
    let eos = model.eos(s.particles.phase[fluid]);
    let p_own = eos.pressure(s.particles.rho_kg_m3[fluid]);
    let p_outlet = eos.background_pressure_pa as f64 + gauge_pa;
    let open = s.open.as_mut().unwrap();
    open.transitions(&mut s.particles, &model, 0.0, false);
    let i = index_of(&s, id).unwrap();
    let p = &s.particles;
    assert_eq!(p.kind[i], Kind::Outflow as u8);
    let expected = p_own + weight * (p_outlet - p_own);
    assert!(
        (eos.pressure(p.rho_kg_m3[i]) - expected).abs() < 1e-6 * (p_own - p_outlet).abs(),
        "p {} against {expected} (own {p_own}, outlet {p_outlet})",
        eos.pressure(p.rho_kg_m3[i])
    );
    assert!((p.p_pa[i] as f64 - expected).abs() < 1e-3 * (p_own - p_outlet).abs());
    assert_eq!(p.mass_kg[i], mass, "the mass is kept");
}

/// The two-layer pipe at 1:100 at D/dx = 20 (water below, the light phase above), with one
/// more override.
fn coarse_pipe_ratio_100(set: &str) -> ResolvedCase {
    resolve(
        include_str!("../../cases/turbulent_pipe/ratio_100.toml"),
        &[
            "particles.spacing_m=1.0e-2",
            "open_boundary.outflow_length_m=5.0e-2",
            "domain.upper_m=[1.05, 0.2]",
            set,
        ],
    )
}

#[test]
fn a_density_weighted_outlet_gives_each_phase_its_density_share_of_the_step() {
    let case = coarse_pipe_ratio_100("open_boundary.outflow.pressure={kind=\"relaxed\",gauge_pa=0.0,weight=0.5,density_weighted=true}");
    let mut s = solver(&case);
    let l = s.open.as_ref().unwrap().boundary.layout;
    let dx = s.model.dx_m;
    let at_threshold = |s: &Solver<2>, phase: u8| {
        (0..s.particles.len())
            .find(|&i| {
                s.particles.kind[i] == Kind::Fluid as u8
                    && s.particles.phase[i] == phase
                    && s.particles.pos_m[0][i] > l.x_o0_m - dx
            })
            .expect("a particle of the phase next to the threshold")
    };
    let model = s.model.clone();
    let mut expected = Vec::new();
    for phase in [0u8, 1] {
        let i = at_threshold(&s, phase);
        s.particles.rho_kg_m3[i] *= 1.003;
        s.particles.pos_m[0][i] = l.x_o0_m;
        let eos = model.eos(phase);
        let p_own = eos.pressure(s.particles.rho_kg_m3[i]);
        let p_outlet = eos.background_pressure_pa as f64;
        // w ρ0_k / ρ0_max: 0.5 for water, 0.005 for the light phase.
        let w = 0.5 * eos.rest_density_kg_m3 as f64 / 1000.0;
        expected.push((
            s.particles.id[i],
            p_own + w * (p_outlet - p_own),
            p_own - p_outlet,
        ));
    }
    s.open
        .as_mut()
        .unwrap()
        .transitions(&mut s.particles, &model, 0.0, false);
    for (phase, (id, p_expected, step)) in expected.into_iter().enumerate() {
        let i = index_of(&s, id).unwrap();
        assert_eq!(s.particles.kind[i], Kind::Outflow as u8);
        let p = model.eos(phase as u8).pressure(s.particles.rho_kg_m3[i]);
        assert!(
            (p - p_expected).abs() < 1e-6 * step.abs(),
            "phase {phase}: p {p} against {p_expected}"
        );
    }
}

#[test]
fn an_extrapolated_outlet_carries_the_fluids_pressure_at_the_threshold() {
    // The two-layer pipe at 1:100, coarse, with a linear pressure field along x in both
    // phases: the mirrored first-order extrapolation is exact for it, so every outflow
    // particle must carry p_f = p(x_o0), moved by w ρ0_k / ρ0_max towards p_b.
    let case = coarse_pipe_ratio_100("open_boundary.outflow.pressure={kind=\"extrapolated\",gauge_pa=0.0,weight=0.25,density_weighted=true}");
    let mut s = solver(&case);
    let l = s.open.as_ref().unwrap().boundary.layout;
    let model = s.model.clone();
    let gradient_pa_m = 1.0e3;
    let x_ref_m = l.x_o0_m - 0.3;
    let p_b = |phase: u8| model.eos(phase).background_pressure_pa as f64;
    for i in 0..s.particles.len() {
        if s.particles.kind[i] == Kind::Wall as u8 {
            continue;
        }
        let phase = s.particles.phase[i];
        let p = p_b(phase) + gradient_pa_m * (s.particles.pos_m[0][i] - x_ref_m);
        s.particles.rho_kg_m3[i] = model.eos(phase).density(p);
        s.particles.p_pa[i] = p as f32;
    }
    s.open
        .as_mut()
        .unwrap()
        .prescribe_outflow(&mut s.particles, &model);
    let offset_pa = gradient_pa_m * (l.x_o0_m - x_ref_m);
    let mut checked = [0usize; 2];
    for i in 0..s.particles.len() {
        if s.particles.kind[i] != Kind::Outflow as u8 {
            continue;
        }
        let phase = s.particles.phase[i];
        let eos = model.eos(phase);
        let w = 0.25 * eos.rest_density_kg_m3 as f64 / 1000.0;
        let expected = p_b(phase) + (1.0 - w) * offset_pa;
        let p = eos.pressure(s.particles.rho_kg_m3[i]);
        assert!(
            (p - expected).abs() < 1e-2 * offset_pa,
            "phase {phase} at x = {}: p {p} against {expected}",
            s.particles.pos_m[0][i]
        );
        checked[phase as usize] += 1;
    }
    assert!(
        checked.iter().all(|&n| n > 0),
        "outflow particles of both phases: {checked:?}"
    );
}

#[test]
fn an_extrapolated_outflow_velocity_is_the_fluids_at_the_threshold() {
    // A linear axial velocity field in the fluid: each outflow particle must move with
    // u(x_o0), whatever it froze in; the frozen default keeps its own.
    let case = coarse_pipe_ratio_100("open_boundary.outflow.velocity=\"extrapolated\"");
    let mut s = solver(&case);
    let l = s.open.as_ref().unwrap().boundary.layout;
    let model = s.model.clone();
    let u = |x_m: f64| 2.0 + 3.0 * (x_m - l.x_o0_m);
    for i in 0..s.particles.len() {
        if s.particles.kind[i] != Kind::Wall as u8 {
            s.particles.vel_m_s[0][i] = u(s.particles.pos_m[0][i]);
            s.particles.vel_m_s[1][i] = 0.0;
        }
    }
    s.open
        .as_mut()
        .unwrap()
        .prescribe_outflow(&mut s.particles, &model);
    let mut checked = 0;
    for i in 0..s.particles.len() {
        if s.particles.kind[i] == Kind::Outflow as u8 {
            let got = s.particles.vel_m_s[0][i];
            assert!(
                (got - u(l.x_o0_m)).abs() < 1e-4,
                "u {got} at x = {}, against {}",
                s.particles.pos_m[0][i],
                u(l.x_o0_m)
            );
            checked += 1;
        }
    }
    assert!(checked > 0);
}

#[test]
fn a_frozen_transverse_velocity_never_carries_an_outflow_particle_into_a_wall() {
    let mut s = coarse();
    let l = s.open.as_ref().unwrap().boundary.layout;
    let dx = s.model.dx_m;
    let at_threshold: Vec<usize> = (0..s.particles.len())
        .filter(|&i| {
            s.particles.kind[i] == Kind::Fluid as u8 && s.particles.pos_m[0][i] > l.x_o0_m - dx
        })
        .collect();
    // The row next to the lower wall heads for it at v = −0.25 u (the start-up transient);
    // a particle mid-channel has the same v and room to keep it until the outlet.
    let near = *at_threshold
        .iter()
        .min_by(|&&a, &&b| s.particles.pos_m[1][a].total_cmp(&s.particles.pos_m[1][b]))
        .unwrap();
    let mid = *at_threshold
        .iter()
        .min_by(|&&a, &&b| {
            let d = |i: usize| (s.particles.pos_m[1][i] - 5.0e-3).abs();
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    for &i in &[near, mid] {
        s.particles.vel_m_s[0][i] = 0.01;
        s.particles.vel_m_s[1][i] = -0.0025;
        s.particles.pos_m[0][i] = l.x_o0_m;
    }
    let model = s.model.clone();
    let open = s.open.as_mut().unwrap();
    open.transitions(&mut s.particles, &model, 0.0, false);
    let p = &s.particles;
    assert_eq!(
        (p.kind[near], p.kind[mid]),
        (Kind::Outflow as u8, Kind::Outflow as u8)
    );
    assert_eq!(p.vel_m_s[1][near], 0.0, "the near-wall particle loses v");
    assert_eq!(p.vel_m_s[0][near], 0.01, "and keeps u");
    assert_eq!(p.vel_m_s[1][mid], -0.0025, "mid-channel v is kept");
    assert_eq!(s.open.as_ref().unwrap().totals.outflow_wall_stops, 1);
}

#[test]
fn outflow_particles_keep_their_frozen_state_and_are_shifted_only_axially_damped() {
    let mut s = coarse();
    // Let the flow run a little, then compare an outflow particle before and after one step.
    while s.time_s < 0.05 {
        s.step(0.05).unwrap();
    }
    let i = first(&s, Kind::Outflow, |_| true);
    let id = s.particles.id[i];
    let (u0, v0, rho0) = (
        s.particles.vel_m_s[0][i],
        s.particles.vel_m_s[1][i],
        s.particles.rho_kg_m3[i],
    );
    let x0 = s.particles.pos_m[0][i];
    s.step(1.0).unwrap();
    let j = index_of(&s, id).expect("still there");
    let p = &s.particles;
    assert_eq!(p.kind[j], Kind::Outflow as u8);
    assert_eq!(
        (p.vel_m_s[0][j], p.vel_m_s[1][j], p.rho_kg_m3[j]),
        (u0, v0, rho0)
    );
    let moved = p.pos_m[0][j] - x0;
    let drift = u0 * s.dt_s;
    // Axial shift damped to at most χ·(cap) on top of the frozen drift.
    let chi = {
        let l = s.open.as_ref().unwrap().boundary.layout;
        l.outflow_length_m() / l.fluid_length_m()
    };
    let cap = s.model.shifting.max_displacement_m as f64;
    assert!(
        (moved - drift).abs() <= chi * cap + 1e-12,
        "moved {moved}, drift {drift}"
    );
}

#[test]
fn local_density_relaxation_damps_a_fluctuation_and_keeps_the_level() {
    let mut s = coarse();
    s.step(1.0).unwrap();
    let dt = s.dt_s;
    let p = &mut s.particles;
    let rho0 = s.model.eos(0).rest_density_kg_m3 as f64;
    // A raised level everywhere, and a checkerboard on top of it in the buffer.
    for i in 0..p.len() {
        if p.kind[i] != Kind::Wall as u8 {
            let eos = s.model.eos(p.phase[i]);
            let parity =
                ((p.pos_m[0][i] / s.model.dx_m) as i64 + (p.pos_m[1][i] / s.model.dx_m) as i64) % 2;
            let bump = if p.kind[i] == Kind::Buffer as u8 && parity == 0 {
                0.002
            } else {
                0.0
            };
            p.rho_kg_m3[i] = rho0 * (1.003 + bump);
            p.p_pa[i] = eos.pressure(p.rho_kg_m3[i]) as f32;
        }
    }
    let before: Vec<f64> = p.rho_kg_m3.clone();
    let model = s.model.clone();
    let (neighbours, periodicity) = (s.neighbours().clone(), s.periodicity);
    let open = s.open.as_mut().unwrap();
    let l = open.boundary.layout;
    // About three relaxation times where the ramp leaves a quarter of the rate.
    for _ in 0..1000 {
        open.relax_buffer(&mut s.particles, &model, &neighbours, &periodicity, 0.0, dt);
    }
    let p = &s.particles;
    let (mut lo0, mut hi0, mut lo1, mut hi1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let (mut mean_after, mut n) = (0.0, 0.0);
    for i in 0..p.len() {
        // The first half of the buffer, where the ramp leaves at least a quarter of the rate.
        let x = p.pos_m[0][i];
        if p.kind[i] == Kind::Buffer as u8
            && x < l.x_in1_m + 0.5 * l.buffer_length_m()
            && x > l.x_in1_m + model.dx_m
        {
            let (r0, r1) = (before[i] / rho0, p.rho_kg_m3[i] / rho0);
            (lo0, hi0, lo1, hi1) = (lo0.min(r0), hi0.max(r0), lo1.min(r1), hi1.max(r1));
            mean_after += r1;
            n += 1.0;
        }
    }
    mean_after /= n;
    assert!(n >= 20.0, "{n} particles sampled");
    let (spread_before, spread_after) = (hi0 - lo0, hi1 - lo1);
    assert!(
        spread_after < 0.3 * spread_before,
        "fluctuation {spread_before} -> {spread_after}"
    );
    // The level (1.003 plus the checkerboard's mean 0.001) is kept, not pulled to ρ0.
    assert!(
        mean_after > 1.003 && mean_after < 1.0045,
        "mean {mean_after}"
    );
}

#[test]
fn open_boundary_runs_are_bit_identical_for_one_and_two_threads() {
    let state = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut s = coarse();
            // Long enough for spawns, recycling, deletions and the pool to act.
            while s.time_s < 0.4 {
                s.step(0.4).unwrap();
            }
            assert!(s.open.as_ref().unwrap().totals.deleted_outlet > 0);
            s.particles.state_bytes()
        })
    };
    assert!(
        state(1) == state(2),
        "the state depends on the thread count"
    );
}

#[test]
fn an_outflow_shift_never_carries_a_particle_through_a_wall() {
    let s = coarse();
    let b = &s.open.as_ref().unwrap().boundary;
    let (y0, height) = (b.y0_m(), b.height_m());
    let (lo, hi) = (y0 + 0.5 * b.dx_m, y0 + height - 0.5 * b.dx_m);
    let mid = y0 + 0.5 * height;
    // The channel's section: y only.
    let shift = |x: f64, y: f64, u: f64, v: f64, dy: f64| {
        b.transverse_shift_clear_of_walls(x, [y, 0.0], u, [v, 0.0], [dy, 0.0])[0]
    };
    let drifts = |x: f64, y: f64, u: f64, v: f64| b.drifts_into_a_wall(x, [y, 0.0], u, [v, 0.0]);
    let (x0, u) = (b.layout.x_o0_m, 2.0);
    // Without a transverse velocity: in the bulk a shift passes untouched, either way.
    let cut = |y: f64, dy: f64| shift(x0, y, u, 0.0, dy);
    for dy in [-0.1 * b.dx_m, 0.1 * b.dx_m] {
        assert_eq!(cut(mid, dy), dy);
    }
    // Next to a wall it stops at Δx/2 from it, and it never pushes further in from nearer.
    let near_lo = lo + 0.05 * b.dx_m;
    let c = cut(near_lo, -0.2 * b.dx_m);
    assert!((near_lo + c - lo).abs() < 1e-12, "{c}");
    assert_eq!(cut(lo - 0.1 * b.dx_m, -0.1 * b.dx_m), 0.0);
    assert_eq!(cut(hi + 0.1 * b.dx_m, 0.1 * b.dx_m), 0.0);
    // Away from the wall it may still move, back into the channel.
    let back = 0.1 * b.dx_m;
    assert_eq!(cut(lo - 0.1 * b.dx_m, back), back);

    // A particle frozen with a transverse velocity its drift alone keeps clear of the wall
    // (the threshold's check lets it keep it), shifted towards the wall at every step on the
    // way to the outlet: the shifts use only the clearance the drift leaves. The case that
    // went through the wall at 1:1000: u = 1.34 m/s, v = 1.61 m/s, the drift ending 0.8 mm
    // short of the band.
    let (u, v) = (1.34, 1.61);
    let t_out = (b.layout.x_max_m - x0) / u;
    let y_start = hi - 0.08 * b.dx_m - v * t_out;
    assert!(!drifts(x0, y_start, u, v));
    let steps = 200;
    let dt = t_out / steps as f64;
    let push = 0.02 * b.dx_m;
    let (mut x, mut y, mut y_uncut) = (x0, y_start, y_start);
    for _ in 0..steps {
        y += shift(x, y, u, v, push) + v * dt;
        y_uncut += push + v * dt;
        x += u * dt;
    }
    assert!(
        y_uncut > y0 + height,
        "the uncut shifts would cross the wall"
    );
    assert!(y <= hi + 1e-9, "ended at {y} m, the band ends at {hi} m");

    // Drifting away from the upper wall, it may not be shifted through it either: the path's
    // highest point is where it is now (the case of a light particle at 1:1000, v = −1.42 m/s,
    // that a shift took through the upper wall).
    let v_away = -1.42;
    let y_near = hi - 0.05 * b.dx_m;
    let c = shift(x0, y_near, u, v_away, 0.2 * b.dx_m);
    assert!((y_near + c - hi).abs() < 1e-12, "{c}");
    assert_eq!(shift(x0, hi + 0.1 * b.dx_m, u, v_away, 0.1 * b.dx_m), 0.0);
}

const DEVELOPING_PIPE: &str = include_str!("../../cases/pipe/developing_laminar.toml");

/// The developing pipe at 10 particles across (Δx = 0.1 mm), short enough for a test.
const COARSE_PIPE: &[&str] = &[
    "particles.spacing_m=1.0e-4",
    "domain.upper_m=[6.4e-3, 5.0e-4, 5.0e-4]",
    "open_boundary.outflow_length_m=5.0e-4",
];

#[test]
fn in_a_pipe_an_outflow_particle_keeps_clear_of_the_round_wall() {
    let s = common::solver::<3>(&resolve(DEVELOPING_PIPE, COARSE_PIPE));
    let b = &s.open.as_ref().unwrap().boundary;
    let dx = b.dx_m;
    let (r, x0, u) = (5.0e-4, b.layout.x_o0_m, 0.1);
    let clear = r - 0.5 * dx;
    // A point at 30° from +y, and the outward radial direction there.
    let (sin, cos) = (0.5, 0.75f64.sqrt());
    let at = |rho: f64| [rho * cos, rho * sin];
    let radius = |p: [f64; 2]| p[0].hypot(p[1]);
    // No transverse velocity: a shift along the wall passes, one into it stops Δx/2 short.
    let near = at(clear - 0.1 * dx);
    let tangent = [-0.05 * dx * sin, 0.05 * dx * cos];
    assert_eq!(
        b.transverse_shift_clear_of_walls(x0, near, u, [0.0; 2], tangent),
        tangent
    );
    let outward = [0.3 * dx * cos, 0.3 * dx * sin];
    let cut = b.transverse_shift_clear_of_walls(x0, near, u, [0.0; 2], outward);
    let end = [near[0] + cut[0], near[1] + cut[1]];
    assert!((radius(end) - clear).abs() < 1e-12 * r, "{end:?}");
    // From beyond the margin a shift may only bring it back in.
    let beyond = at(clear + 0.1 * dx);
    assert_eq!(
        b.transverse_shift_clear_of_walls(x0, beyond, u, [0.0; 2], outward),
        [0.0; 2]
    );
    let inward = outward.map(|d| -d);
    assert_eq!(
        b.transverse_shift_clear_of_walls(x0, beyond, u, [0.0; 2], inward),
        inward
    );
    // A frozen radial drift that ends beyond the margin is a drift into the wall; one that
    // ends inside is kept, and shifts towards the wall at every step to the outlet use only
    // the clearance the drift leaves.
    let t_out = (b.layout.x_max_m - x0) / u;
    let v_out = [0.4 * dx / t_out * cos, 0.4 * dx / t_out * sin];
    assert!(b.drifts_into_a_wall(x0, at(clear - 0.3 * dx), u, v_out));
    let start = at(clear - 0.5 * dx);
    assert!(!b.drifts_into_a_wall(x0, start, u, v_out));
    let steps = 100;
    let dt = t_out / steps as f64;
    let push = [0.02 * dx * cos, 0.02 * dx * sin];
    let (mut x, mut p) = (x0, start);
    for _ in 0..steps {
        let d = b.transverse_shift_clear_of_walls(x, p, u, v_out, push);
        p = [0, 1].map(|a| p[a] + d[a] + v_out[a] * dt);
        x += u * dt;
    }
    assert!(
        radius(p) <= clear * (1.0 + 1e-9),
        "ended at r = {}",
        radius(p)
    );
}

#[test]
fn a_pipe_inflow_gives_each_particle_the_profile_at_its_section_point() {
    // Hagen–Poiseuille inflow at bulk 0.1 m/s: u = 0.2 (1 − r²/R²) on every inflow particle.
    let mut s = common::solver::<3>(&resolve(
        DEVELOPING_PIPE,
        &[
            COARSE_PIPE,
            &["open_boundary.inflow.velocity={ profile = \"parabolic\", mean_velocity_m_s = 0.1 }"],
        ]
        .concat(),
    ));
    let model = s.model.clone();
    let open = s.open.as_mut().unwrap();
    open.prescribe_inflow(&mut s.particles, &model, 0.0);
    let p = &s.particles;
    let mut checked = 0;
    for i in 0..p.len() {
        if p.kind[i] != Kind::Inflow as u8 {
            continue;
        }
        let r2 = p.pos_m[1][i].powi(2) + p.pos_m[2][i].powi(2);
        let expected = 0.2 * (1.0 - r2 / 0.25e-6);
        assert!(
            (p.vel_m_s[0][i] - expected).abs() < 1e-12,
            "{} vs {expected}",
            p.vel_m_s[0][i]
        );
        assert_eq!((p.vel_m_s[1][i], p.vel_m_s[2][i]), (0.0, 0.0));
        checked += 1;
    }
    // 4 layers of the section's lattice points: about π 5² each.
    assert!(checked > 4 * 70, "{checked} inflow particles");
}

/// The absorbing inlet (`open_boundary.inflow.acoustics = absorbing`): the inflow particles'
/// velocity and the buffer's target become u_in − (p − p̄)/Z, p̄ the running mean of the
/// plane pressure, Z = max ρ0 c; the reflecting inlet (default) holds u_in.
#[test]
fn an_absorbing_inlet_passes_the_pressure_fluctuation_as_its_characteristic_velocity() {
    let mean_time_s = 0.5;
    let absorbing =
        format!("open_boundary.inflow.acoustics={{kind=\"absorbing\",mean_time_s={mean_time_s}}}");
    let mut o = COARSE.to_vec();
    o.push(&absorbing);
    for absorbing in [false, true] {
        let case = resolve(CHANNEL, if absorbing { &o } else { COARSE });
        let mut s = solver(&case);
        let eos = *s.model.eos(0);
        let impedance = eos.rest_density_kg_m3 as f64 * eos.sound_speed_m_s as f64;
        let pb = eos.background_pressure_pa as f64;
        let set_field = |s: &mut Solver<2>, p_pa: f64| {
            let p = &mut s.particles;
            for i in 0..p.len() {
                if Kind::from_code(p.kind[i]).is_some_and(Kind::is_integrated) {
                    p.rho_kg_m3[i] = eos.density(p_pa);
                    p.p_pa[i] = eos.pressure(p.rho_kg_m3[i]) as f32;
                }
            }
        };
        let model = s.model.clone();
        // The first step starts the mean at the level: no correction.
        set_field(&mut s, pb);
        s.open
            .as_mut()
            .unwrap()
            .prescribe_inflow(&mut s.particles, &model, 0.0);
        // A wave of +Δp arrives; the mean takes in 1 − e^(−Δt/T) of it.
        let (dp, dt) = (0.5, 2e-3);
        set_field(&mut s, pb + dp);
        let open = s.open.as_mut().unwrap();
        open.prescribe_inflow(&mut s.particles, &model, dt);
        let mean = open.inlet_mean();
        let expected_du = if absorbing {
            let w = 1.0 - (-dt / mean_time_s).exp();
            assert!((mean.pressure_pa - (pb + w * dp)).abs() < 1e-6 * dp);
            assert_eq!(mean.time_s, dt);
            -(1.0 - w) * dp / impedance
        } else {
            assert!(mean.pressure_pa.is_nan());
            0.0
        };
        // 0.5 Pa against ρc = 1e3 × c: a measurable fraction of the 0.01 m/s inflow.
        assert!(!absorbing || expected_du < -1e-4, "{expected_du}");
        let u_in = 0.01;
        let p = &s.particles;
        let mut inflow = 0;
        for i in 0..p.len() {
            if p.kind[i] == Kind::Inflow as u8 {
                inflow += 1;
                let u = p.vel_m_s[0][i];
                assert!((u - (u_in + expected_du)).abs() < 1e-7, "u = {u}");
            }
        }
        assert!(inflow > 0);
        // The buffer relaxes to the same target, with its local mean pressure.
        let (neighbours, periodicity) = (s.neighbours().clone(), s.periodicity);
        let u0 = 0.02;
        for i in 0..s.particles.len() {
            if s.particles.kind[i] == Kind::Buffer as u8 {
                s.particles.vel_m_s[0][i] = u0;
            }
        }
        let open = s.open.as_mut().unwrap();
        open.relax_buffer(&mut s.particles, &model, &neighbours, &periodicity, dt, dt);
        let p = &s.particles;
        let mut checked = 0;
        for i in 0..p.len() {
            if p.kind[i] != Kind::Buffer as u8 {
                continue;
            }
            let alpha = open.boundary.buffer_alpha(p.pos_m[0][i]);
            if alpha < 0.5 {
                continue;
            }
            checked += 1;
            let target = u_in + expected_du;
            let u = p.vel_m_s[0][i];
            assert!((u - (u0 + alpha * (target - u0))).abs() < 1e-6, "u = {u}");
        }
        assert!(checked > 0);
    }
}

#[test]
fn an_absorbing_inlet_needs_a_positive_mean_time_and_the_extrapolated_pressure() {
    for (set, key, needle) in [
        (
            "open_boundary.inflow.acoustics={kind=\"absorbing\",mean_time_s=0.0}",
            "open_boundary.inflow.acoustics.mean_time_s",
            "positive time",
        ),
        (
            "open_boundary.inflow.pressure={kind=\"uniform\",gauge_pa=0.0}",
            "open_boundary.inflow.acoustics",
            "extrapolated",
        ),
    ] {
        let overrides = [
            "open_boundary.inflow.acoustics={kind=\"absorbing\",mean_time_s=0.1}".to_string(),
            set.to_string(),
        ];
        let path = std::path::Path::new("test.toml");
        let file = pipesph::case::parse(CHANNEL, path, &overrides).expect("parses");
        let e = pipesph::case::resolve(file, path).expect_err("must be refused");
        let m = e.to_string();
        assert!(
            m.contains("test.toml") && m.contains(key) && m.contains(needle),
            "{m}"
        );
    }
}
