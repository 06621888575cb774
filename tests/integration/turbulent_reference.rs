//! The turbulent channel reference (`validation.reference = { profile = "turbulent_channel" }`,
//! method.md J.2, J.3) end to end: the ratio-3 turbulent pipe at D/dx = 10 for 0.05 s writes a
//! `turbulence_reference` block of finite numbers to `summary.json`, and the laminar checks
//! that make no sense for it (the Poiseuille profile, ten flow-throughs) are not applied; the
//! round pipe's (`profile = "turbulent_pipe"`, method.md J.5) likewise.

use crate::common::{pipesph, repo, unique_dir};
use serde_json::Value;

/// The case at D/dx = 10 (zones: buffer 1 D, outflow 2h + 2dx = 0.1 m), steady window from
/// 0.02 s, one thread, no snapshots or charts.
const COARSE: [&str; 8] = [
    "particles.spacing_m=0.02",
    "open_boundary.outflow_length_m=0.1",
    "domain.upper_m=[1.1,0.2]",
    "time.end_s=0.05",
    "time.output_interval_s=0.05",
    "validation.steady_from_s=0.02",
    "output.snapshots=false",
    "output.charts=false",
];

/// Keys of the block that are measured or derived from measurements (never null here).
const NUMBERS: [&str; 17] = [
    "bulk_velocity_m_s",
    "density_kg_m3",
    "kinematic_viscosity_m2_s",
    "reynolds_number",
    "skin_friction_dean",
    "friction_velocity_dean_m_s",
    "friction_reynolds_number_dean",
    "power_law_exponent",
    "power_law_relative_l2",
    "log_law_relative_l2",
    "friction_velocity_ratio",
    "pressure_gradient_pa_m",
    "pressure_gradient_dean_pa_m",
    "pressure_gradient_ratio",
    "centre_velocity_m_s",
    "centre_over_bulk",
    "centre_over_bulk_ratio",
];

/// Runs `case` (repository path) on one thread with the overrides `sets` into a fresh folder;
/// returns its `summary.json` and the folder.
fn run_coarse(case: &str, tag: &str, sets: &[&str]) -> (Value, std::path::PathBuf) {
    let case = repo().join(case);
    let out = unique_dir("turbref", tag);
    let (case_s, out_s) = (case.display().to_string(), out.display().to_string());
    let mut args = vec!["run", &case_s, "--out", &out_s, "--quiet", "--threads", "1"];
    for s in sets {
        args.extend(["--set", s]);
    }
    pipesph(&args).expect_code(0);
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap_or_else(|e| panic!("{e}"));
    (
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}")),
        out,
    )
}

/// Asserts that every key of `keys` is a finite number in `block`.
fn assert_finite(block: &Value, keys: &[&str]) {
    for key in keys {
        let v = block.get(key).and_then(Value::as_f64);
        assert!(
            v.is_some_and(f64::is_finite),
            "`{key}` is not a finite number in {block:#}"
        );
    }
}

/// The names of the checks in `summary`.
fn check_names(summary: &Value) -> Vec<&str> {
    summary["validation"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v["name"].as_str())
        .collect()
}

#[test]
fn coarse_turbulent_pipe_reports_its_reference_ratios() {
    let (summary, out) = run_coarse("cases/turbulent_pipe/ratio_3.toml", "ratio3", &COARSE);
    let block = summary
        .get("turbulence_reference")
        .unwrap_or_else(|| panic!("no turbulence_reference block in {summary:#}"));
    assert_finite(block, &NUMBERS);
    let number = |key: &str| block[key].as_f64().unwrap();
    // The inputs: ν of the water, Re near U_in H/ν = 4e5, Dean's dp/dx negative.
    assert_eq!(number("kinematic_viscosity_m2_s"), 1.0e-6);
    assert!((number("reynolds_number") / 4.0e5 - 1.0).abs() < 0.1);
    assert!(number("pressure_gradient_dean_pa_m") < 0.0);
    // One row of the log layer at each wall (y = Δx/2 = 0.01 m = 0.1 δ).
    assert_eq!(block["log_law_rows"].as_u64(), Some(2));
    assert!(block["pressure_gradient_steps"].as_u64().unwrap() > 0);
    assert_eq!(
        block["power_law_relative_l2_halves"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
    let names = check_names(&summary);
    for absent in ["open_profile", "open_flow_throughs"] {
        assert!(!names.contains(&absent), "{absent} checked: {names:?}");
    }
    for present in ["open_mass_balance_water", "open_wall_crossings"] {
        assert!(names.contains(&present), "{present} missing: {names:?}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Keys of the pipe's block that are measured or derived from measurements (never null here).
const PIPE_NUMBERS: [&str; 16] = [
    "bulk_velocity_m_s",
    "density_kg_m3",
    "reynolds_number",
    "friction_factor_prandtl",
    "friction_velocity_prandtl_m_s",
    "friction_reynolds_number_prandtl",
    "power_law_exponent",
    "power_law_relative_l2",
    "pressure_gradient_pa_m",
    "pressure_gradient_prandtl_pa_m",
    "pressure_gradient_ratio",
    "centre_bin_radius_m",
    "centre_velocity_m_s",
    "centre_over_bulk",
    "centre_over_bulk_power_law",
    "centre_over_bulk_ratio",
];

/// The turbulent pipe reference (`profile = "turbulent_pipe"`, method.md J.5) end to end:
/// `cases/pipe/turbulent_ratio_3.toml` at D/dx = 10 for 0.04 s writes its block of finite
/// numbers under `open_boundary`, and neither the channel's block nor the laminar checks.
#[test]
fn coarse_round_turbulent_pipe_reports_its_reference_ratios() {
    let (summary, out) = run_coarse(
        "cases/pipe/turbulent_ratio_3.toml",
        "pipe3",
        &[
            "particles.spacing_m=0.02",
            "open_boundary.outflow_length_m=0.1",
            "domain.upper_m=[1.1,0.1,0.1]",
            "time.end_s=0.04",
            "time.output_interval_s=0.04",
            "validation.steady_from_s=0.02",
            "output.snapshots=false",
            "output.charts=false",
        ],
    );
    assert!(summary.get("turbulence_reference").is_none());
    let block = &summary["open_boundary"]["turbulent_pipe_reference"];
    assert_finite(block, &PIPE_NUMBERS);
    let number = |key: &str| block[key].as_f64().unwrap();
    assert!((number("reynolds_number") / 4.0e5 - 1.0).abs() < 0.1);
    assert!(number("pressure_gradient_prandtl_pa_m") < 0.0);
    // The innermost radial bin of Δx = 0.02 m: its particles' mean radius lies inside it.
    assert!(number("centre_bin_radius_m") > 0.0 && number("centre_bin_radius_m") < 0.02);
    // Five radial bins, the outermost at y ≈ 0.01 m = 0.1 R: one log-layer row.
    assert_eq!(block["log_law_rows"].as_u64(), Some(1));
    assert!(block["pressure_gradient_steps"].as_u64().unwrap() > 0);
    let names = check_names(&summary);
    for absent in ["open_profile", "open_flow_throughs", "open_pipe_profile"] {
        assert!(!names.contains(&absent), "{absent} checked: {names:?}");
    }
    for present in [
        "open_mass_balance_water",
        "open_mass_balance_light",
        "open_particle_count",
        "open_wall_crossings",
    ] {
        assert!(names.contains(&present), "{present} missing: {names:?}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
