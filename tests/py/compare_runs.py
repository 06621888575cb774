#!/usr/bin/env python3
"""Runs every case of `cases/` for a few hundred steps with two `pipesph` binaries and
compares what they wrote, bit for bit: every dataset of every snapshot (h5py), `series.h5`,
and every number of `summary.json` except the wall-clock ones. For refactors that must not
change a result (issue 29): build the old and the new binary, then

    python3 tests/py/compare_runs.py OLD_BIN NEW_BIN [--old-root DIR] [--steps N] [--out DIR]
        [--new-key NAME]...

The old binary runs the case files of `--old-root` (a checkout of the old commit; default this
one), the new binary this checkout's, by the same relative path; the resolved `case.toml`
each run writes must then be the same too (so a case rewritten over a `base` is the same case).

Exits 1 and names the first difference of each case when any case differs. Coupled cases
(they need a partner) are skipped and listed.
"""
import argparse
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
# summary.json keys that measure the machine, not the physics (everything else is compared).
CLOCK_KEYS = re.compile(
    r"^(wall_time_s|particle_steps_per_second|threads|stage_times_s\..*"
    r"|coupling\.(wait_s|exchange_s))$"
)


def cases():
    for path in sorted((ROOT / "cases").rglob("*.toml")):
        if "studies" in path.parts:
            continue
        yield path


def steps_and_end(binary, case):
    out = subprocess.run([binary, "check", str(case)], capture_output=True, text=True)
    if out.returncode != 0:
        return None
    m = re.search(r"steps\s+about (\d+) to t = (\S+) s", out.stdout)
    return (int(m.group(1)), float(m.group(2))) if m else None


def run(binary, case, out, end_s, threads):
    cmd = [binary, "run", str(case), "--quiet", "--threads", str(threads), "--out", str(out),
           "--set", f"time.end_s={end_s!r}", "--set", f"time.output_interval_s={end_s / 2!r}"]
    return subprocess.run(cmd, capture_output=True, text=True)


def flatten(value, prefix=""):
    if isinstance(value, dict):
        for k, v in value.items():
            yield from flatten(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from flatten(v, f"{prefix}[{i}]")
    else:
        yield prefix, value


def compare_summaries(a, b):
    fa = dict(flatten(json.loads(a.read_text())))
    fb = dict(flatten(json.loads(b.read_text())))
    for key in sorted(set(fa) | set(fb)):
        if CLOCK_KEYS.search(key):
            continue
        if fa.get(key) != fb.get(key):
            x, y = fa.get(key), fb.get(key)
            if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
                continue
            return f"summary.json {key}: {x!r} vs {y!r}"
    return None


def compare_h5(a, b):
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        if names_a != names_b:
            return f"{a.name}: different objects {sorted(set(names_a) ^ set(names_b))}"
        for name in names_a:
            x, y = fa[name], fb[name]
            if isinstance(x, h5py.Dataset):
                if x.shape != y.shape or x.dtype != y.dtype:
                    return f"{a.name}:{name}: shape/type {x.shape} {x.dtype} vs {y.shape} {y.dtype}"
                vx, vy = np.asarray(x[()]), np.asarray(y[()])
                same = vx.tobytes() == vy.tobytes() if vx.dtype.kind in "fiub" else np.array_equal(vx, vy)
                if not same:
                    return f"{a.name}:{name}: values differ"
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--old-root", default=str(ROOT))
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--out", default="/tmp/pipesph-compare")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--new-key", action="append", default=[], metavar="NAME",
                    help="a key the new binary adds at its default value: its `NAME = ...` lines "
                         "of the new resolved case.toml are left out of the comparison (repeatable)")
    args = ap.parse_args()
    out = Path(args.out)
    differ, compared, skipped = [], 0, []
    for case in cases():
        name = case.relative_to(ROOT / "cases").with_suffix("").as_posix().replace("/", "_")
        if "coupled" in case.parts:
            skipped.append(name)
            continue
        old_case = Path(args.old_root) / case.relative_to(ROOT)
        se = steps_and_end(args.old, old_case)
        if se is None:
            skipped.append(name + " (check failed)")
            continue
        steps, end = se
        end_s = end * min(1.0, args.steps / max(steps, 1))
        dirs = []
        for tag, binary, path in (("old", args.old, old_case), ("new", args.new, case)):
            d = out / name / tag
            subprocess.run(["rm", "-rf", str(d)])
            r = run(binary, path, d, end_s, args.threads)
            dirs.append((d, r.returncode))
        (da, ca), (db, cb) = dirs
        problem = None
        if ca != cb:
            problem = f"exit {ca} vs {cb}"
        if problem is None:
            def body(d, skip=()):
                lines = (d / "case.toml").read_text().splitlines()
                return [l for l in lines if not l.startswith("#")
                        and l.split("=")[0].strip() not in skip]
            if body(da) != body(db, args.new_key):
                problem = "the resolved case.toml differs"
        if problem is None:
            problem = compare_summaries(da / "summary.json", db / "summary.json")
        if problem is None:
            files_a = sorted(p.relative_to(da) for p in da.rglob("*.h5*"))
            files_b = sorted(p.relative_to(db) for p in db.rglob("*.h5*"))
            if files_a != files_b:
                problem = f"files differ: {set(files_a) ^ set(files_b)}"
            for f in files_a:
                problem = problem or compare_h5(da / f, db / f)
        compared += 1
        status = "identical" if problem is None else f"DIFFERS: {problem}"
        print(f"{name}: {end_s:.4g} s (exit {ca}): {status}", flush=True)
        if problem:
            differ.append(name)
    print(f"{compared} cases compared, {len(differ)} differ; skipped: {', '.join(skipped) or 'none'}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
