#!/usr/bin/env bash
# Ablations of the open boundaries on the laminar channel (paper Figs. 5 and 6, issue #4):
# the buffer's density relaxation (default local target, the literal reference target, off)
# and the outflow shifting damping (paper, continuous, off). Each run goes to 16 s with the
# steady window from 10 s; the table lists the RMS pressure fluctuation over the inflow, the
# buffer and the first channel height (per Eulerian cell of 2 dx, over the steady window),
# the largest outflow |u|/U_in over the run, and the run's own checks.
#
# Usage (from the repository root): cases/studies/open_ablation.sh [OUT_DIR] [THREADS]
set -euo pipefail
out=${1:-runs/open_ablation}
threads=${2:-1}
bin=target/release/pipesph
cargo build --release --quiet
variants=(
  "default|"
  "relaxation_off|open_boundary.buffer.density_relaxation={kind=\"off\"}"
  "relaxation_reference|open_boundary.buffer.density_relaxation={kind=\"time_constant\",target=\"reference\"}"
  "damping_continuous|open_boundary.outflow.shifting_damping=\"continuous\""
  "damping_off|open_boundary.outflow.shifting_damping=\"off\""
)
for v in "${variants[@]}"; do
  name=${v%%|*}
  set_arg=${v#*|}
  args=(run cases/channel_inflow_outflow.toml --out "$out/$name" --threads "$threads" --quiet
        --set time.end_s=16.0 --set time.output_interval_s=2.0)
  [ -n "$set_arg" ] && args+=(--set "$set_arg")
  "$bin" "${args[@]}" || echo "$name: exit status $?"
done
python3 - "$out" <<'PY'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
print(f"{'variant':<22} {'status':<10} {'p_rms [Pa]':>11} {'p_rms/(rho U^2/2)':>18} {'max |u|/U_in':>13} {'profile':>8} {'mass bal.':>9}")
for d in sorted(p for p in out.iterdir() if (p / "summary.json").is_file()):
    s = json.loads((d / "summary.json").read_text())
    o = s.get("open_boundary") or {}
    v = {e["name"]: e["value"] for e in s["validation"]}
    f = lambda x: "n/a" if x is None else f"{x:.3e}"
    print(f"{d.name:<22} {s['status']:<10} {f(o.get('pressure_fluctuation_rms_pa')):>11} "
          f"{f(o.get('pressure_fluctuation_rms_over_dynamic')):>18} {f(o.get('outflow_speed_ratio_max')):>13} "
          f"{f(v.get('open_profile')):>8} {f(v.get('open_mass_balance')):>9}")
PY
