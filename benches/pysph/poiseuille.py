#!/usr/bin/env python3
"""PySPH's TVF Poiseuille example against `pipesph run cases/poiseuille_2d.toml`, back to back.

For each resolution (particles across the gap), this runs

* PySPH's own example `pysph.examples.poiseuille` (the transport-velocity formulation of
  Adami, Hu & Adams 2013: quintic spline, h = dx, summation density, predictor-corrector,
  5 layers of wall particles), serial (no OpenMP), to the same end time in viscous units
  t* = t nu / L^2 as the case, first once for a few steps untimed (PySPH compiles its kernels at
  the first run of a code; the timed run then loads them from its cache), then timed;
* `pipesph run CASE --threads 1` with the spacing set to L / across and the periodic width to
  10 spacings (as cases/studies/speed_accuracy_poiseuille.toml does);

and computes for both the metric pipesph reports as `poiseuille_steady_max`
(src/validation/poiseuille.rs, src/run/validate.rs): at every output time, the fluid particles'
u_x averaged in bins one spacing high across the gap (mean height and mean u_x of each
non-empty bin), the relative L2 error sqrt(sum (u_b - u(y_b, t))^2 / sum u(y_b, t)^2) against
the transient series solution at the output time, and the largest of these over the outputs at
or after the steady window's start. For pipesph the value is its summary.json's; the same
Python metric is also applied to its snapshots as a check (`error_recomputed`).

The JSON it writes is a reference file of `pipesph chart speed-accuracy --reference FILE`:
{"curves": [{"name": ..., "points": [{"label", "wall_time_s", "error", ...}]}], ...}; the other
keys are the measurement's facts (machine, date, versions, commands).

Run with the Python of a virtual environment that has PySPH (see benches/pysph/README.md):

    python benches/pysph/poiseuille.py --pipesph target/release/pipesph --out /tmp/pysph_vs \
        --json /tmp/pysph_vs/poiseuille.json
"""

import argparse
import datetime
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
DEFAULT_CASE = REPO / "cases" / "poiseuille_2d.toml"
# The periodic width of the pipesph runs in spacings (speed_accuracy_poiseuille.toml).
PIPESPH_WIDTH_SPACINGS = 10
# Series terms of the transient solution (src/validation/poiseuille.rs).
SERIES_TERMS = 200
# PySPH steps of the untimed warm-up run that compiles its kernels.
WARMUP_STEPS = 5
# Outputs whose t* is within this of the steady window's start count as in the window (PySPH
# lands on the output times by shortening a step, to rounding).
TIME_TOLERANCE = 1e-9


# ---------------------------------------------------------------------------------------------
# The metric (a copy of src/validation/{mod,poiseuille}.rs)


def series_velocity(y, t, force, nu, gap, y0=0.0):
    """u_x(y, t) of transient plane Poiseuille flow from rest (Morris, Fox & Zhu 1997)."""
    y = np.asarray(y, dtype=float) - y0
    u = force * y * (gap - y) / (2.0 * nu)
    for n in range(SERIES_TERMS):
        k = 2 * n + 1
        decay = math.exp(-k * k * math.pi**2 * nu * t / (gap * gap))
        if decay < 1e-300:
            break
        u = u - 4.0 * force * gap * gap / (nu * math.pi**3 * k**3) * np.sin(
            math.pi * y * k / gap
        ) * decay
    return u


def binned_profile(y, u, y0, gap, dx):
    """(mean height, mean u_x) of each non-empty bin of height dx between y0 and y0 + gap."""
    bins = max(1, int(round(gap / dx)))
    b = np.floor((np.asarray(y) - y0) / dx)
    keep = (b >= 0) & (b < bins)
    b = b[keep].astype(int)
    count = np.bincount(b, minlength=bins)
    ys = np.bincount(b, weights=np.asarray(y)[keep], minlength=bins)
    us = np.bincount(b, weights=np.asarray(u)[keep], minlength=bins)
    full = count > 0
    return ys[full] / count[full], us[full] / count[full]


def relative_l2(y_bins, u_bins, exact):
    num = float(np.sum((u_bins - exact) ** 2))
    den = float(np.sum(exact**2))
    return math.sqrt(num / den) if den > 0 else math.inf


def profile_error(y, u, t, force, nu, gap, dx, y0=0.0):
    yb, ub = binned_profile(y, u, y0, gap, dx)
    return relative_l2(yb, ub, series_velocity(yb, t, force, nu, gap, y0))


def steady_max(samples, steady_from):
    """The largest error of the (t, error) samples at or after steady_from (None for none)."""
    window = [e for t, e in samples if t >= steady_from - TIME_TOLERANCE * max(1.0, steady_from)]
    return max(window) if window else None


# ---------------------------------------------------------------------------------------------
# The case


def read_case(path):
    """The Poiseuille problem of a pipesph case file: gap, nu, force, times."""
    with open(path, "rb") as f:
        case = tomllib.load(f)
    phase = case["phase"][0]
    lower, upper = case["domain"]["lower_m"], case["domain"]["upper_m"]
    gap = upper[1] - lower[1]
    nu = phase["dynamic_viscosity_pa_s"] / phase["rest_density_kg_m3"]
    time_ = case["time"]
    return {
        "gap_m": gap,
        "y0_m": lower[1],
        "nu_m2_s": nu,
        "force_m_s2": phase["body_acceleration_m_s2"][0],
        "end_s": time_["end_s"],
        "output_interval_s": time_["output_interval_s"],
        "steady_from_s": case["validation"]["steady_from_s"],
        "viscous_time_s": gap * gap / nu,
        "reynolds": float(f"{phase['body_acceleration_m_s2'][0] * gap**3 / (8.0 * nu * nu):.12g}"),
    }


# ---------------------------------------------------------------------------------------------
# PySPH: the example, run in a child process of this script (`_pysph-run`)


def pysph_child(args):
    """Runs PySPH's Poiseuille example at `args.across` and writes what it did to args.record."""
    import warnings

    import h5py

    # PySPH 1.0b2's HDF5 writer creates empty datasets without a dtype (h5py 3.16 warns).
    warnings.simplefilter("ignore", getattr(h5py.h5py_warnings, "H5pyDeprecationWarning", Warning))
    import pysph
    import pysph.examples.poiseuille as example

    across = args.across
    # The example's resolution is a module constant (dx = 1/60 of its gap Ly = 1): its
    # functions read dx, h0 and ghost_extent at call time, so they are set here as the example
    # sets them.
    example.dx = 1.0 / across
    example.h0 = example.hdx * example.dx
    example.ghost_extent = 5 * example.dx
    width = args.width_spacings

    class Flow(example.PoiseuilleFlow):
        def initialize(self):
            super().initialize()
            if width is not None:
                self.Lx = width * example.dx

        def configure_scheme(self):
            super().configure_scheme()  # tf = 100 (t* = 1), dt, pfreq = 1000
            viscous_time = self.Ly**2 / self.nu
            interval = args.output_interval * viscous_time
            count = int(round(args.end / args.output_interval))
            self.output_times = [k * interval for k in range(1, count)]
            self.scheme.configure_solver(
                tf=args.end * viscous_time,
                dt=self.dt,
                pfreq=2**31,
                output_at_times=self.output_times,
            )

    app = Flow(fname="poiseuille", output_dir=args.dir)
    argv = ["-d", args.dir, "--re", repr(args.re), "-q", "--logfile", ""]
    if args.max_steps is not None:
        argv += ["--max-steps", str(args.max_steps)]
    t0 = time.perf_counter()
    app.setup(argv)
    t1 = time.perf_counter()
    app.solve()
    t2 = time.perf_counter()
    fluid = next(p for p in app.particles if p.name == "fluid")
    channel = next(p for p in app.particles if p.name == "channel")
    record = {
        "pysph_version": pysph.__version__,
        "openmp": bool(app.options.with_openmp),
        "setup_s": t1 - t0,
        "solve_s": t2 - t1,
        "steps": int(app.solver.count),
        "end_time": float(app.solver.t),
        "dt": float(app.dt),
        "gap": float(app.Ly),
        "width": float(app.Lx),
        "nu": float(app.nu),
        "force": float(app.fx),
        "u_max": float(app.Vmax),
        "c0": float(app.c0),
        "re": float(app.re),
        "dx": float(example.dx),
        "h": float(example.h0),
        # Real particles: the arrays also hold the periodic ghosts (copies) after a run.
        "fluid_particles": int(fluid.get_number_of_particles(real=True)),
        "wall_particles": int(channel.get_number_of_particles(real=True)),
        "output_dir": app.output_dir,
    }
    with open(args.record, "w") as f:
        json.dump(record, f, indent=1)


def pysph_errors(record, steady_from_star):
    """(t*, error) at every PySPH output file, and the steady maximum."""
    from pysph.solver.utils import get_files, load

    viscous_time = record["gap"] ** 2 / record["nu"]
    samples = []
    for name in get_files(record["output_dir"], "poiseuille"):
        data = load(name)
        t = float(data["solver_data"]["t"])
        fluid = data["arrays"]["fluid"]
        real = fluid.get("tag") == 0  # serial output holds no ghosts; kept for safety
        e = profile_error(
            fluid.get("y")[real],
            fluid.get("u")[real],
            t,
            record["force"],
            record["nu"],
            record["gap"],
            record["dx"],
        )
        samples.append((t / viscous_time, e))
    samples.sort()
    return samples, steady_max(samples, steady_from_star)


def run_pysph(across, case, opts, out_dir):
    """The warm-up and the timed PySPH run at `across`; returns the point."""
    run_dir = out_dir / f"pysph_{across}"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    base = [
        sys.executable,
        str(Path(__file__).resolve()),
        "_pysph-run",
        "--across",
        str(across),
        "--re",
        repr(opts.re),
        "--end",
        repr(case["end_s"] / case["viscous_time_s"]),
        "--output-interval",
        repr(case["output_interval_s"] / case["viscous_time_s"]),
    ]
    if opts.pysph_width_spacings is not None:
        base += ["--width-spacings", str(opts.pysph_width_spacings)]
    if not opts.no_warmup:
        warm = run_dir.with_name(run_dir.name + "_warmup")
        cmd = base + ["--dir", str(warm), "--record", str(warm) + ".json"]
        cmd += ["--max-steps", str(WARMUP_STEPS)]
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
        log(f"pysph {across}: warm-up ({WARMUP_STEPS} steps, compiles) {time.perf_counter() - t0:.1f} s")
    cmd = base + ["--dir", str(run_dir), "--record", str(run_dir) + ".json"]
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
    process_s = time.perf_counter() - t0
    with open(str(run_dir) + ".json") as f:
        record = json.load(f)
    steady_from_star = case["steady_from_s"] / case["viscous_time_s"]
    samples, error = pysph_errors(record, steady_from_star)
    particles = record["fluid_particles"] + record["wall_particles"]
    wall = record["setup_s"] + record["solve_s"]
    log(
        f"pysph {across}: error {error:.4e}, {wall:.2f} s (process {process_s:.2f} s), "
        f"{record['steps']} steps, {particles} particles"
    )
    return {
        "label": str(across),
        "code": f"PySPH {record['pysph_version']}",
        "across": across,
        "error": error,
        "wall_time_s": wall,
        "solve_time_s": record["solve_s"],
        "setup_time_s": record["setup_s"],
        "process_wall_time_s": process_s,
        "steps": record["steps"],
        "particles": particles,
        "fluid_particles": record["fluid_particles"],
        "wall_particles": record["wall_particles"],
        "particle_steps_per_second": particles * record["steps"] / record["solve_s"],
        "threads": 1,
        "openmp": record["openmp"],
        "load_average_before": load,
        "width_spacings": round(record["width"] / record["dx"]),
        "dt": record["dt"],
        "dt_star": record["dt"] * record["nu"] / record["gap"] ** 2,
        "end_time_star": record["end_time"] * record["nu"] / record["gap"] ** 2,
        "reynolds": record["re"],
        "samples": [{"t_star": t, "error": e} for t, e in samples],
        "run_dir": str(run_dir),
        "command": " ".join(cmd),
        "machine": machine(),
        "date": now(),
    }


# ---------------------------------------------------------------------------------------------
# pipesph


def pipesph_snapshot_errors(run_dir, case, dx):
    """(t*, error) of every snapshot of a pipesph run (velocities stored as f32)."""
    import h5py

    samples = []
    for name in sorted((run_dir / "particles").glob("particles_*.h5part")):
        with h5py.File(name, "r") as f:
            step = f["Step#0"]
            t = float(step.attrs["TimeValue"])
            fluid = step["kind"][()] == 0
            e = profile_error(
                step["y"][()][fluid],
                step["vel_0"][()][fluid].astype(float),
                t,
                case["force_m_s2"],
                case["nu_m2_s"],
                case["gap_m"],
                dx,
                case["y0_m"],
            )
        samples.append((t / case["viscous_time_s"], e))
    return samples


def run_pipesph(across, case, opts, out_dir):
    run_dir = out_dir / f"pipesph_{across}"
    dx = case["gap_m"] / across
    width = PIPESPH_WIDTH_SPACINGS * dx
    cmd = [
        opts.pipesph,
        "run",
        str(opts.case),
        "--threads",
        "1",
        "--quiet",
        "--out",
        str(run_dir),
        "--set",
        f"particles.spacing_m={dx!r}",
        "--set",
        f"domain.upper_m=[{width!r}, {case['y0_m'] + case['gap_m']!r}]",
    ]
    # The folder is this script's own: a run refuses a folder that holds an earlier one.
    shutil.rmtree(run_dir, ignore_errors=True)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
    process_s = time.perf_counter() - t0
    with open(run_dir / "summary.json") as f:
        summary = json.load(f)
    if summary["status"] != "completed":
        raise SystemExit(f"{run_dir}: pipesph run {summary['status']}")
    error = next(v["value"] for v in summary["validation"] if v["name"] == "poiseuille_steady_max")
    samples = pipesph_snapshot_errors(run_dir, case, dx)
    recomputed = steady_max(samples, case["steady_from_s"] / case["viscous_time_s"])
    particles = sum(summary["particles"].values())
    log(
        f"pipesph {across}: error {error:.4e} (recomputed {recomputed:.4e}), "
        f"{summary['wall_time_s']:.2f} s (process {process_s:.2f} s), {summary['steps']} steps, "
        f"{particles} particles"
    )
    version = subprocess.run([opts.pipesph, "--version"], capture_output=True, text=True).stdout
    return {
        "label": str(across),
        "code": version.strip() or "pipesph",
        "across": across,
        "error": error,
        "error_recomputed": recomputed,
        "wall_time_s": summary["wall_time_s"],
        "process_wall_time_s": process_s,
        "steps": summary["steps"],
        "particles": particles,
        "fluid_particles": summary["particles"].get("fluid", 0),
        "wall_particles": summary["particles"].get("wall", 0),
        "particle_steps_per_second": summary["particle_steps_per_second"],
        "threads": summary["threads"],
        "load_average_before": load,
        "width_spacings": PIPESPH_WIDTH_SPACINGS,
        "dt_star": case["end_s"] / summary["steps"] / case["viscous_time_s"],
        "samples": [{"t_star": t, "error": e} for t, e in samples],
        "run_dir": str(run_dir),
        "command": " ".join(cmd),
        "machine": machine(),
        "date": now(),
    }


# ---------------------------------------------------------------------------------------------


def machine():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def now():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def log(message):
    print(f"poiseuille.py: {message}", file=sys.stderr, flush=True)


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "_pysph-run":
        p = argparse.ArgumentParser(prog="poiseuille.py _pysph-run")
        p.add_argument("--across", type=int, required=True)
        p.add_argument("--re", type=float, required=True)
        p.add_argument("--end", type=float, required=True)
        p.add_argument("--output-interval", type=float, required=True)
        p.add_argument("--width-spacings", type=int)
        p.add_argument("--max-steps", type=int)
        p.add_argument("--dir", required=True)
        p.add_argument("--record", required=True)
        pysph_child(p.parse_args(sys.argv[2:]))
        return

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--across", type=int, nargs="+", default=[40, 100],
                   help="particles across the gap (default: 40 100)")
    p.add_argument("--pipesph", default=str(REPO / "target" / "release" / "pipesph"),
                   help="the pipesph binary (default: target/release/pipesph)")
    p.add_argument("--case", default=str(DEFAULT_CASE), help="the pipesph case (default: %(default)s)")
    p.add_argument("--out", default="/tmp/pysph_poiseuille", help="run folders (default: %(default)s)")
    p.add_argument("--json", help="the reference file to write (default: OUT/poiseuille.json)")
    p.add_argument("--codes", nargs="+", choices=["pysph", "pipesph"], default=["pysph", "pipesph"],
                   help="which codes to run, in this order at each resolution (default: both)")
    p.add_argument("--re", type=float,
                   help="PySPH's --re, u_max L / nu (default: the case's, 0.025 for poiseuille_2d; "
                        "the example's own default is 0.0125)")
    p.add_argument("--pysph-width-spacings", type=int,
                   help="periodic width of the PySPH runs in spacings (default: the example's "
                        "own, 0.4 L)")
    p.add_argument("--no-warmup", action="store_true",
                   help="skip PySPH's untimed warm-up run (its kernels are then compiled in the timed run "
                        "unless cached)")
    opts = p.parse_args()
    case = read_case(opts.case)
    if opts.re is None:
        opts.re = case["reynolds"]
    out_dir = Path(opts.out).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = Path(opts.json) if opts.json else out_dir / "poiseuille.json"
    points = {"pysph": [], "pipesph": []}
    for across in opts.across:
        for code in opts.codes:
            run = run_pysph if code == "pysph" else run_pipesph
            points[code].append(run(across, case, opts, out_dir))
    curves = []
    if points["pysph"]:
        version = points["pysph"][0]["code"]
        curves.append({"name": f"{version} TVF example, 1 thread", "points": points["pysph"]})
    if points["pipesph"]:
        curves.append({"name": "pipesph poiseuille_2d, 1 thread (back to back)",
                       "points": points["pipesph"]})
    v_star = case["viscous_time_s"]
    result = {
        "description": "Transient plane Poiseuille flow: PySPH's TVF example against pipesph's "
                       "cases/poiseuille_2d.toml, back to back; error = poiseuille_steady_max",
        "curves": curves,
        "problem": {
            "viscous_time": "t* = t nu / L^2 (L the gap)",
            "end_time_star": case["end_s"] / v_star,
            "steady_from_star": case["steady_from_s"] / v_star,
            "output_interval_star": case["output_interval_s"] / v_star,
            "reynolds_u_max_L_over_nu": opts.re,
            "pipesph_case": str(opts.case),
            "pipesph_viscous_time_s": v_star,
            "pysph_viscous_time": "Ly^2 / nu = 1 / 0.01 = 100 (example units)",
        },
        "machine": machine(),
        "date": now(),
        "python": platform.python_version(),
        "command": " ".join([sys.executable] + sys.argv),
    }
    with open(json_path, "w") as f:
        json.dump(result, f, indent=1)
        f.write("\n")
    log(f"wrote {json_path}")


if __name__ == "__main__":
    main()
