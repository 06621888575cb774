#!/usr/bin/env python3
"""The README's tables of the turbulent stability map (cases/studies/stability_turbulent.toml).

Reads DIR/sweep.json and each run's summary.json and prints, in markdown:
  1. the stability map: one row per method variant, one column per density ratio, each cell
     the outcome (stable, or the failure's time and kind) and the failed checks;
  2. the paper's Fig. 5 and Fig. 6 metrics per cell: the RMS pressure fluctuation over the
     inflow, the buffer and the first diameter (steady window, Pa) and the largest outflow
     |u|/U_in over the run, with the wall crossings.

Usage: python3 cases/studies/turbulent_metrics.py DIR   (DIR the sweep's output folder)
Only the standard library is needed.
"""
import json
import pathlib
import sys

# Kinds of failure, from the checks a completed run failed (README "Stability map").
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


def main():
    out = pathlib.Path(sys.argv[1])
    sweep = json.loads((out / "sweep.json").read_text())
    axes = [a["name"] for a in sweep["axes"]]
    methods = [v["label"] for v in sweep["axes"][0]["values"]]
    ratios = [v["label"] for v in sweep["axes"][1]["values"]]
    cells = {}
    for run in sweep["runs"]:
        key = tuple(run["labels"])
        path = out / run["run_dir"] / "summary.json"
        summary = json.loads(path.read_text()) if path.exists() else {}
        cells[key] = (run, summary)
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
            row.append(f"{ob['pressure_fluctuation_rms_pa']:.1f} / "
                       f"{ob['outflow_speed_ratio_max']:.3f} / {ob['wall_crossings_max']}")
        print(f"| {m} | " + " | ".join(row) + f" | {wall:.0f} |")


if __name__ == "__main__":
    main()
