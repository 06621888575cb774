#!/usr/bin/env python3
"""The tables of the turbulent stability map (docs/validation.md) (cases/studies/stability_turbulent.toml).

Reads DIR/sweep.json and each run's summary.json and prints, in markdown:
  1. the stability map: one row per method variant, one column per density ratio, each cell
     the outcome (stable, or the failure's time and kind) and the failed checks;
  2. the paper's Fig. 5 and Fig. 6 metrics per cell: the RMS pressure fluctuation over the
     inflow, the buffer and the first diameter (steady window, Pa) and the largest outflow
     |u|/U_in over the run, with the wall crossings.

  3. the same pressure fluctuation split by zone (inflow, buffer, first diameter): the
     solver's per-step split (summary.json open_boundary.pressure_fluctuation_rms_by_zone_pa)
     where the run has it, else, with h5py and numpy installed, recomputed from the snapshots
     of the steady window (each non-wall particle's deviation from the mean of its 2 dx
     Eulerian cell at that instant); snapshot values are marked with *.

  4. with h5py, the oscillation in time of each zone's mean pressure: the standard deviation
     over the steady window of the per-step zone means in DIR/runs/*/series.h5 (acoustic
     waves and level drift, where table 3 is the particle-scale noise).

Usage: python3 cases/studies/turbulent_metrics.py DIR...   (sweep output folders, rows joined)
Tables 1 and 2 need only the standard library.
"""
import json
import re
import pathlib
import sys
import tomllib

try:
    import h5py
    import numpy as np
except ImportError:
    h5py = None

WALL_KIND = 1  # particle kind code of a wall (docs/user-guide.md, "Output")
ZONES = ("inflow", "buffer", "first diameter")


def zone_noise(run_dir, summary):
    """RMS pressure fluctuation per zone [Pa] and whether it comes from the snapshots."""
    ob = summary.get("open_boundary")
    if not ob:
        return None
    split = ob.get("pressure_fluctuation_rms_by_zone_pa")
    if split:
        # null: no steady window reached
        return [split.get(z) if split.get(z) is not None else float("nan")
                for z in ("inflow", "buffer", "first_height")], False
    if h5py is None:
        return None
    return snapshot_zone_noise(run_dir, ob), True


def snapshot_zone_noise(run_dir, ob):
    """RMS pressure fluctuation per zone [Pa] over the snapshots of the steady window."""
    case = tomllib.loads((run_dir / "case.toml").read_text())
    x_in0, x_in1, x_b1 = ob["zones_m"][:3]
    dx = case["particles"]["spacing_m"]
    lower, upper = case["domain"]["lower_m"], case["domain"]["upper_m"]
    height = upper[1] - lower[1]
    t0 = case["validation"]["steady_from_s"]
    edges = (x_in0, x_in1, x_b1, x_b1 + height)
    cell = 2.0 * dx
    dev2, n = np.zeros(3), np.zeros(3)
    for f in sorted((run_dir / "particles").glob("*.h5part")):
        g = h5py.File(f, "r")["Step#0"]
        if g.attrs["TimeValue"] < t0 - 1e-9:
            continue
        x, y, k, p = g["x"][:], g["y"][:], g["kind"][:], g["p"][:].astype(float)
        m = (k != WALL_KIND) & (x >= x_in0) & (x < edges[3])
        x, y, p = x[m], y[m], p[m]
        key = ((x - x_in0) // cell).astype(int) * 100000 + ((y - lower[1]) // cell).astype(int)
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
        mean = np.bincount(inv, weights=p) / cnt
        d2 = (p - mean[inv]) ** 2
        zone = np.searchsorted(edges[1:3], x, side="right")
        for z in range(3):
            dev2[z] += d2[zone == z].sum()
            n[z] += (zone == z).sum()
    return [float(np.sqrt(dev2[z] / n[z])) if n[z] else float("nan") for z in range(3)]

# Kinds of failure, from the checks a completed run failed (docs/validation.md, "Stability maps").
CHECK_KIND = {
    "open_wall_crossings": "wall penetration",
    "open_particle_count": "particle loss",
}


def outcome(run, summary):
    """Short text for one cell: stable, or when and how it failed."""
    status = run["status"]
    if status == "diverged":
        f = run.get("failure") or {}
        field = f.get("field", "?")
        kind = {"rho_kg_m3": "pressure blow-up", "p_pa": "pressure blow-up",
                "vel_m_s": "NaN / velocity", "pos_m": "particle left the domain"}.get(field, field)
        if field == "particle_count":
            # The health check's reason names the drift: "... drifted by -10.14 % from 2100 ..."
            drift = re.search(r"by ([+-][0-9.]+) %", f.get("reason", ""))
            kind = "particle count " + (f"{float(drift.group(1)):+.1f} %" if drift else "drift")
        return f"**{kind}** at {f.get('time_s', float('nan')):.3f} s"
    if status != "completed":
        return f"{status}"
    failed = [v["name"] for v in run.get("validation", []) if not v["passed"]]
    kinds = sorted({CHECK_KIND[n] for n in failed if n in CHECK_KIND})
    mass = [n for n in failed if n.startswith("open_mass_balance")]
    text = "stable" if not kinds else "**" + ", ".join(kinds) + "**"
    if mass:
        worst = max(v["value"] for v in run["validation"] if v["name"] in mass)
        text += f" (mass balance {100 * worst:.1f} %)"
    return text


def zone_oscillation(run_dir, summary):
    """Std over the steady window of each zone's mean pressure, from the series [Pa]."""
    path = run_dir / "series.h5"
    if h5py is None or not path.exists() or not summary.get("open_boundary"):
        return None
    case = tomllib.loads((run_dir / "case.toml").read_text())
    g = h5py.File(path, "r")["open_boundary"]
    t = g["time_s"][:]
    steady = t >= case["validation"]["steady_from_s"]
    cols = ("p_mean_pa_inflow", "p_mean_pa_buffer", "p_mean_pa_first_height")
    return [float(np.std(g[c][:][steady])) if steady.any() else float("nan") for c in cols]


def main():
    methods, ratios, cells, dirs = [], [], {}, {}
    for arg in sys.argv[1:]:
        out = pathlib.Path(arg)
        sweep = json.loads((out / "sweep.json").read_text())
        axes = [a["name"] for a in sweep["axes"]]
        methods += [v["label"] for v in sweep["axes"][0]["values"] if v["label"] not in methods]
        ratios = ratios or [v["label"] for v in sweep["axes"][1]["values"]]
        for run in sweep["runs"]:
            key = tuple(run["labels"])
            path = out / run["run_dir"] / "summary.json"
            summary = json.loads(path.read_text()) if path.exists() else {}
            cells[key] = (run, summary)
            dirs[key] = out / run["run_dir"]
    print(f"| {axes[0]} | " + " | ".join(f"1:{r}" for r in ratios) + " |")
    print("|---|" + "---|" * len(ratios))
    for m in methods:
        row = [outcome(*cells[(m, r)]) if (m, r) in cells else "—" for r in ratios]
        print(f"| {m} | " + " | ".join(row) + " |")
    print()
    print(f"| {axes[0]} | " + " | ".join(
        f"1:{r} p' RMS [Pa] / max u/U_in / crossings" for r in ratios) + " | wall time [s] |")
    print("|---|" + "---|" * (len(ratios) + 1))
    for m in methods:
        row, wall = [], 0.0
        for r in ratios:
            run, s = cells.get((m, r), ({}, {}))
            ob = s.get("open_boundary")
            wall += s.get("wall_time_s", 0.0) or 0.0
            if not ob:
                row.append("—")
                continue
            rms = ob["pressure_fluctuation_rms_pa"]  # null: no steady window reached
            rms = "—" if rms is None else f"{rms:.1f}"
            row.append(f"{rms} / {ob['outflow_speed_ratio_max']:.3f} / {ob['wall_crossings_max']}")
        print(f"| {m} | " + " | ".join(row) + f" | {wall:.0f} |")
    zone_table(axes[0], methods, ratios, cells, dirs, "p' RMS [Pa]", zone_noise, ".1f")
    if h5py is None:
        return
    zone_table(axes[0], methods, ratios, cells, dirs, "std of zone-mean p [Pa]",
               zone_oscillation, ".0f")


def zone_table(axis, methods, ratios, cells, dirs, what, measure, fmt):
    """One per-zone table: `measure(run_dir, summary)` in every cell, zones joined by /."""
    print()
    print(f"| {axis} | " + " | ".join(f"1:{r} {what}: " + " / ".join(ZONES) for r in ratios)
          + " |")
    print("|---|" + "---|" * len(ratios))
    for m in methods:
        row = []
        for r in ratios:
            _, s = cells.get((m, r), ({}, {}))
            z = measure(dirs[(m, r)], s) if s else None
            starred = isinstance(z, tuple) and z[1]
            z = z[0] if isinstance(z, tuple) else z
            text = " / ".join(format(v, fmt) for v in z) if z else "—"
            row.append(text + ("*" if z and starred else ""))
        print(f"| {m} | " + " | ".join(row) + " |")

if __name__ == "__main__":
    main()
