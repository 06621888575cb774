//! The turbulent channel reference (`validation.reference = { profile = "turbulent_channel" }`,
//! method.md J.2, J.3) end to end: the ratio-3 turbulent pipe at D/dx = 10 for 0.05 s writes a
//! `turbulence_reference` block of finite numbers to `summary.json`, and the laminar checks
//! that make no sense for it (the Poiseuille profile, ten flow-throughs) are not applied.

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

#[test]
fn coarse_turbulent_pipe_reports_its_reference_ratios() {
    let case = repo().join("cases/turbulent_pipe/ratio_3.toml");
    let out = unique_dir("turbref", "ratio3");
    let (case_s, out_s) = (case.display().to_string(), out.display().to_string());
    let mut args = vec!["run", &case_s, "--out", &out_s, "--quiet", "--threads", "1"];
    for s in &COARSE {
        args.extend(["--set", s]);
    }
    let r = pipesph(&args);
    r.expect_code(0);
    let path = out.join("summary.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{e}"));
    let summary: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let block = summary
        .get("turbulence_reference")
        .unwrap_or_else(|| panic!("no turbulence_reference block in {text}"));
    for key in NUMBERS {
        let v = block.get(key).and_then(Value::as_f64);
        assert!(
            v.is_some_and(f64::is_finite),
            "`{key}` is not a finite number in {block:#}"
        );
    }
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
    let names: Vec<&str> = summary["validation"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v["name"].as_str())
        .collect();
    for absent in ["open_profile", "open_flow_throughs"] {
        assert!(!names.contains(&absent), "{absent} checked: {names:?}");
    }
    for present in ["open_mass_balance_water", "open_wall_crossings"] {
        assert!(names.contains(&present), "{present} missing: {names:?}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
