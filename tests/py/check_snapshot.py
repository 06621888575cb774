#!/usr/bin/env python3
"""Check a pipesph run directory's particle output with libhdf5 (h5py).

Usage: python3 tests/py/check_snapshot.py RUN_DIR

RUN_DIR must contain particles.xmf and particles/particles_*.h5part (layout:
src/io/snapshot.rs and src/io/xdmf.rs). Every snapshot is opened with h5py and
checked (root attributes, /Step#0 and its attributes, dtype/length/units of
every dataset, unique ids, finite values); particles.xmf is parsed with
xml.etree and checked against the files (one grid per file, strictly
increasing times equal to TimeValue, element counts, HDF5 paths that exist,
declared number types).

Prints one "OK: ..." line and exits 0, or prints every problem found to stderr
and exits 1 (2 for usage errors).  Needs: h5py, numpy.
"""

import math
import os
import re
import sys
import xml.etree.ElementTree as ET

try:
    import h5py
    import numpy as np
except ImportError as exc:  # pragma: no cover
    print(f"check_snapshot: needs h5py and numpy ({exc}); pip install h5py numpy", file=sys.stderr)
    sys.exit(2)

SCHEMA = "pipesph.particles"
SCHEMA_VERSION = "1.0.0"
STEP = "Step#0"
FILE_RE = re.compile(r"^particles_(\d{6,})\.h5part$")

# dataset -> (numpy kind, itemsize, units); positions/velocities added per dimension.
COMMON = {
    "rho": ("f", 8, "kg/m^3"),
    "p": ("f", 4, "Pa"),
    "mass": ("f", 4, "kg"),
    "phase": ("u", 1, "1"),
    "kind": ("u", 1, "1"),
    "id": ("i", 8, "1"),
}
# XDMF NumberType/Precision expected for each numpy (kind, itemsize).
XDMF_TYPES = {("f", 8): ("Float", "8"), ("f", 4): ("Float", "4"), ("u", 1): ("UChar", "1"), ("i", 8): ("Int", "8")}


class Problems:
    def __init__(self):
        self.items = []

    def add(self, where, msg):
        self.items.append(f"{where}: {msg}")


def as_str(value):
    """h5py returns fixed-length strings as bytes, variable-length as str."""
    if isinstance(value, np.ndarray) and value.shape in ((), (1,)):
        value = value.reshape(-1)[0] if value.shape else value[()]
    if isinstance(value, (bytes, np.bytes_)):
        return bytes(value).decode("utf-8")
    if isinstance(value, str):
        return value
    return None


def as_scalar(value):
    arr = np.asarray(value)
    if arr.size != 1:
        return None
    return arr.reshape(-1)[0]


def expected_datasets(dim):
    exp = {}
    for axis in "xyz"[:dim]:
        exp[axis] = ("f", 8, "m")
    for k in range(dim):
        exp[f"vel_{k}"] = ("f", 4, "m/s")
    exp.update(COMMON)
    return exp


def check_file(path, probs):
    """Returns (time, n, dim, {dataset: (kind, itemsize)}) or None if unusable."""
    where = path
    try:
        f = h5py.File(path, "r")
    except Exception as exc:  # noqa: BLE001 - report whatever libhdf5 says
        probs.add(where, f"h5py cannot open file: {exc}")
        return None
    with f:
        a = f.attrs
        for key, want in (("schema", SCHEMA), ("schema_version", SCHEMA_VERSION), ("units", "SI")):
            got = as_str(a.get(key)) if key in a else None
            if got != want:
                probs.add(where, f"root attribute {key!r} is {got!r}, expected {want!r}")
        for key in ("solver_version", "case"):
            if key not in a or as_str(a[key]) is None:
                probs.add(where, f"root attribute {key!r} missing or not a string")
        dim = as_scalar(a["dimension"]) if "dimension" in a else None
        if dim is None or not np.issubdtype(np.asarray(dim).dtype, np.integer) or int(dim) not in (2, 3):
            probs.add(where, f"root attribute 'dimension' is {dim!r}, expected integer 2 or 3")
            return None
        dim = int(dim)
        for key in ("dx_m", "h_m"):
            v = as_scalar(a[key]) if key in a else None
            if v is None or np.asarray(v).dtype != np.float64 or not math.isfinite(float(v)):
                probs.add(where, f"root attribute {key!r} is {v!r}, expected a finite f64")

        if STEP not in f or not isinstance(f[STEP], h5py.Group):
            probs.add(where, f"group /{STEP} missing")
            return None
        g = f[STEP]
        ga = g.attrs
        t = ga.get("TimeValue")
        if t is None or np.asarray(t).dtype != np.float64 or np.asarray(t).shape != ():
            probs.add(where, f"{STEP} attribute 'TimeValue' is {t!r}, expected scalar f64")
            t = None
        elif not math.isfinite(float(t)):
            probs.add(where, f"{STEP} TimeValue {float(t)} is not finite")
        dt = ga.get("dt")
        if dt is None or np.asarray(dt).dtype != np.float64 or not math.isfinite(float(as_scalar(dt))):
            probs.add(where, f"{STEP} attribute 'dt' is {dt!r}, expected a finite f64")
        step = ga.get("step")
        if step is None or not np.issubdtype(np.asarray(step).dtype, np.integer) or int(as_scalar(step)) < 0:
            probs.add(where, f"{STEP} attribute 'step' is {step!r}, expected a non-negative integer")
        n = ga.get("n_particles")
        if n is None or not np.issubdtype(np.asarray(n).dtype, np.integer) or int(as_scalar(n)) < 0:
            probs.add(where, f"{STEP} attribute 'n_particles' is {n!r}, expected a non-negative integer")
            return None
        n = int(as_scalar(n))

        present = {}
        for name, (kind, size, units) in expected_datasets(dim).items():
            dw = f"{where}:/{STEP}/{name}"
            if name not in g or not isinstance(g[name], h5py.Dataset):
                probs.add(dw, "dataset missing")
                continue
            ds = g[name]
            present[name] = (ds.dtype.kind, ds.dtype.itemsize)
            if (ds.dtype.kind, ds.dtype.itemsize) != (kind, size):
                probs.add(dw, f"dtype is {ds.dtype}, expected {kind}{size}")
            if ds.shape != (n,):
                probs.add(dw, f"shape is {ds.shape}, expected ({n},) from n_particles")
            got_units = as_str(ds.attrs["units"]) if "units" in ds.attrs else None
            if got_units != units:
                probs.add(dw, f"units attribute is {got_units!r}, expected {units!r}")
            try:
                data = ds[()]
            except Exception as exc:  # noqa: BLE001
                probs.add(dw, f"h5py cannot read data: {exc}")
                continue
            if kind == "f":
                bad = int(np.count_nonzero(~np.isfinite(data)))
                if bad:
                    probs.add(dw, f"{bad} non-finite values")
            if name == "id" and data.size:
                uniq = np.unique(data)
                if uniq.size != data.size:
                    probs.add(dw, f"{data.size - uniq.size} duplicate ids")
        allowed_suffixed = {f"vel_{k}" for k in range(dim)}
        for name in g:
            if re.search(r"_\d+$", name) and name not in allowed_suffixed:
                probs.add(f"{where}:/{STEP}/{name}", "name ends in _<digit> (H5Part readers would merge it into a vector)")
        if dim == 2:
            for name in ("z", "vel_2"):
                if name in g:
                    probs.add(f"{where}:/{STEP}/{name}", "present in a 2D snapshot")
    return (float(t) if t is not None else None, n, dim, present)


def check_xdmf(run_dir, xmf, files, probs):
    """files: {relative path: (time, n, dim, present)}. Returns the list of times."""
    try:
        root = ET.parse(xmf).getroot()
    except (ET.ParseError, OSError) as exc:
        probs.add(xmf, f"cannot parse XML: {exc}")
        return []
    if root.tag != "Xdmf" or root.get("Version") != "3.0":
        probs.add(xmf, f"root element is <{root.tag} Version={root.get('Version')!r}>, expected <Xdmf Version='3.0'>")
    domain = root.find("Domain")
    coll = domain.find("Grid") if domain is not None else None
    if coll is None or coll.get("GridType") != "Collection" or coll.get("CollectionType") != "Temporal":
        probs.add(xmf, "expected Domain/Grid with GridType='Collection' CollectionType='Temporal'")
        return []
    grids = coll.findall("Grid")
    times = []
    seen = {}
    h5_cache = {}
    for gi, grid in enumerate(grids):
        gw = f"{xmf}: grid {gi} ({grid.get('Name')!r})"
        if grid.get("GridType") != "Uniform":
            probs.add(gw, f"GridType is {grid.get('GridType')!r}, expected 'Uniform'")
        time_el = grid.find("Time")
        try:
            t = float(time_el.get("Value"))
        except (AttributeError, TypeError, ValueError):
            probs.add(gw, "missing or unparsable <Time Value>")
            t = None
        items = [el for el in grid.iter("DataItem") if el.get("Format") == "HDF"]
        refs = set()
        for el in items:
            text = (el.text or "").strip()
            if ":" not in text:
                probs.add(gw, f"DataItem {text!r} has no 'file:/path'")
                continue
            fname, h5path = text.split(":", 1)
            refs.add(fname)
            el.set("_file", fname)
            el.set("_path", h5path)
        if len(refs) != 1:
            probs.add(gw, f"references {len(refs)} files {sorted(refs)}, expected exactly one")
            continue
        fname = refs.pop()
        if fname in seen:
            probs.add(gw, f"file {fname!r} is already listed by grid {seen[fname]}")
        seen[fname] = gi
        info = files.get(os.path.normpath(fname))
        if info is None:
            probs.add(gw, f"references {fname!r}, which is not one of the snapshot files")
            continue
        ftime, n, dim, present = info
        if t is not None:
            times.append(t)
            if ftime is not None and t != ftime:
                probs.add(gw, f"Time {t!r} differs from TimeValue {ftime!r} of {fname}")
        topo = grid.find("Topology")
        if topo is None or topo.get("TopologyType") != "Polyvertex" or topo.get("NodesPerElement") != "1":
            probs.add(gw, "expected <Topology TopologyType='Polyvertex' NodesPerElement='1'>")
        elif topo.get("NumberOfElements") != str(n):
            probs.add(gw, f"NumberOfElements is {topo.get('NumberOfElements')!r}, dataset length is {n}")
        geom = grid.find("Geometry")
        want_geom = "X_Y_Z" if dim == 3 else "X_Y"
        if geom is None or geom.get("GeometryType") != want_geom:
            probs.add(gw, f"expected <Geometry GeometryType='{want_geom}'>")
        elif len(geom.findall("DataItem")) != dim:
            probs.add(gw, f"Geometry has {len(geom.findall('DataItem'))} DataItems, expected {dim}")
        attrs = {a.get("Name"): a for a in grid.findall("Attribute")}
        for name in ("velocity", "rho", "p", "mass", "phase", "kind", "id"):
            if name not in attrs:
                probs.add(gw, f"attribute {name!r} missing")
        vel = attrs.get("velocity")
        if vel is not None:
            fn = vel.find("DataItem")
            want_fn = "JOIN(" + ", ".join(f"${k}" for k in range(dim)) + ")"
            if fn is None or fn.get("ItemType") != "Function" or fn.get("Function") != want_fn:
                probs.add(gw, f"velocity must be a Function DataItem {want_fn}")
            elif fn.get("Dimensions") != f"{n} {dim}" or len(fn.findall("DataItem")) != dim:
                probs.add(gw, f"velocity JOIN must have Dimensions='{n} {dim}' and {dim} inputs")
        path = os.path.join(run_dir, fname)
        if path not in h5_cache:
            try:
                h5_cache[path] = h5py.File(path, "r")
            except Exception as exc:  # noqa: BLE001
                probs.add(gw, f"h5py cannot open {fname}: {exc}")
                continue
        h5 = h5_cache[path]
        for el in items:
            h5path = el.get("_path")
            dims = (el.get("Dimensions") or "").split()
            if dims != [str(n)]:
                probs.add(gw, f"{h5path}: Dimensions {el.get('Dimensions')!r}, dataset length is {n}")
            if h5path not in h5 or not isinstance(h5[h5path], h5py.Dataset):
                probs.add(gw, f"{h5path}: no such dataset in {fname}")
                continue
            ds = h5[h5path]
            if ds.shape != (n,):
                probs.add(gw, f"{h5path}: shape {ds.shape} in {fname}, expected ({n},)")
            want = XDMF_TYPES.get((ds.dtype.kind, ds.dtype.itemsize))
            got = (el.get("NumberType"), el.get("Precision"))
            if want != got:
                probs.add(gw, f"{h5path}: declared {got}, dataset dtype {ds.dtype} needs {want}")
    for h5 in h5_cache.values():
        h5.close()
    missing = sorted(set(files) - {os.path.normpath(k) for k in seen})
    if len(grids) != len(files) or missing:
        probs.add(xmf, f"{len(grids)} grids for {len(files)} snapshot files; not listed: {missing}")
    for i in range(1, len(times)):
        if not times[i] > times[i - 1]:
            probs.add(xmf, f"times not strictly increasing: grid {i} has {times[i]!r} after {times[i - 1]!r}")
    return times


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    run_dir = argv[1]
    probs = Problems()
    pdir = os.path.join(run_dir, "particles")
    xmf = os.path.join(run_dir, "particles.xmf")
    names = sorted(n for n in os.listdir(pdir) if FILE_RE.match(n)) if os.path.isdir(pdir) else []
    if not names:
        probs.add(run_dir, "no particles/particles_*.h5part files")
    if not os.path.isfile(xmf):
        probs.add(run_dir, "particles.xmf missing")
    files = {}
    dims = set()
    total = 0
    for name in names:
        info = check_file(os.path.join(pdir, name), probs)
        if info is not None:
            files[os.path.normpath(os.path.join("particles", name))] = info
            dims.add(info[2])
            total += info[1]
    if len(dims) > 1:
        probs.add(run_dir, f"snapshots have mixed dimensions {sorted(dims)}")
    times = check_xdmf(run_dir, xmf, files, probs) if os.path.isfile(xmf) and files else []
    if probs.items:
        print(f"FAIL: {run_dir}: {len(probs.items)} problem(s)", file=sys.stderr)
        for item in probs.items:
            print(f"  {item}", file=sys.stderr)
        return 1
    span = f"t = {times[0]:.6g} .. {times[-1]:.6g} s" if times else "no times"
    print(
        f"OK: {run_dir}: {len(files)} snapshot(s), dimension {dims.pop()}, "
        f"{total} particles in total, {span}, particles.xmf consistent"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
