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
  # The study's own folders: a run refuses one that holds an earlier run.
  rm -rf "${out:?}/$name"
  args=(run cases/channel_inflow_outflow.toml --out "$out/$name" --threads "$threads" --quiet
        --set time.end_s=16.0 --set time.output_interval_s=2.0)
  [ -n "$set_arg" ] && args+=(--set "$set_arg")
  "$bin" "${args[@]}" || echo "$name: exit status $?"
done
python3 - "$out" <<'PY'
# From each run: summary.json's checks and ablation metrics, and the same pressure-noise
# metric recomputed from the snapshots of the steady window (t >= 10 s): each particle's
# deviation from the mean of its 2 dx cell over inflow, buffer and the first channel height.
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
try:
    import h5py, numpy as np
except ImportError:
    h5py = None

def snapshot_noise(run, zones, dx, height):
    if h5py is None:
        return None
    x_in0, x_b1 = zones[0], zones[2]
    end, cell = x_b1 + height, 2 * dx
    dev2, n = 0.0, 0
    for f in sorted((run / "particles").glob("*.h5part")):
        g = h5py.File(f, "r")["Step#0"]
        if g.attrs["TimeValue"] < 10.0 - 1e-9:
            continue
        x, y, k, p = g["x"][:], g["y"][:], g["kind"][:], g["p"][:].astype(float)
        m = (k != 1) & (x >= x_in0) & (x < end)
        key = ((x[m] - x_in0) // cell).astype(int) * 100000 + (y[m] // cell).astype(int)
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        mean = np.bincount(inv, weights=p[m]) / cnt
        dev2 += float(((p[m] - mean[inv]) ** 2).sum())
        n += int(m.sum())
    return (dev2 / n) ** 0.5 if n else None

print(f"{'variant':<22} {'status':<10} {'p noise [Pa]':>12} {'/ (rho U^2/2)':>13} {'max |u|/U_in':>13} {'profile':>8} {'mass bal.':>9} {'count':>8}")
for d in sorted(p for p in out.iterdir() if (p / "summary.json").is_file()):
    s = json.loads((d / "summary.json").read_text())
    o = s.get("open_boundary") or {}
    v = {e["name"]: e["value"] for e in s["validation"]}
    noise = snapshot_noise(d, o.get("zones_m", [0, 0, 0]), 2.5e-4, 0.01)
    f = lambda x: "n/a" if x is None else f"{x:.3e}"
    print(f"{d.name:<22} {s['status']:<10} {f(noise):>12} {f(noise and noise / (0.5 * 1000 * 0.01**2)):>13} "
          f"{f(o.get('outflow_speed_ratio_max')):>13} {f(v.get('open_profile')):>8} "
          f"{f(v.get('open_mass_balance')):>9} {f(v.get('open_particle_count')):>8}")
PY
