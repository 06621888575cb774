#!/usr/bin/env python3
"""Check a pipesph time-series file (series.h5) with libhdf5 (h5py).

Usage: python3 tests/py/check_series.py SERIES_H5 [EXPECTED_ROWS]

Layout: src/io/series.rs. Checks the root attributes (schema, schema_version,
solver_version, case), that every dataset is a 1D float64 column with a
non-empty string `units` attribute, resizable along its axis (maxshape None)
and chunked with fewer than 65,536 elements per chunk, that every column can
be read, and that all datasets of one group have the same length (a file left
by a writer killed during a flush can fail this; see src/io/series.rs). With
EXPECTED_ROWS, every dataset must hold exactly that many rows.

Prints one "OK: ..." line and exits 0, or prints every problem found to stderr
and exits 1 (2 for usage errors).  Needs: h5py, numpy.
"""

import sys

try:
    import h5py
    import numpy as np
except ImportError as exc:  # pragma: no cover
    print(f"check_series: needs h5py and numpy ({exc}); pip install h5py numpy", file=sys.stderr)
    sys.exit(2)

SCHEMA = "pipesph.series"
SCHEMA_VERSION = "1.0.0"
# HDF5 2.x refuses chunks of 65,536 elements or more.
MAX_CHUNK_ELEMENTS = 65_536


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
        try:
            return bytes(value).decode("utf-8")
        except UnicodeDecodeError:
            return None
    if isinstance(value, str):
        return value
    return None


def check_dataset(path, name, ds, probs):
    """Returns the dataset's length, or None if it is not a usable 1D column."""
    where = f"{path}:{name}"
    ok = True
    if ds.ndim != 1:
        probs.add(where, f"shape is {ds.shape}, expected 1D")
        ok = False
    if (ds.dtype.kind, ds.dtype.itemsize) != ("f", 8):
        probs.add(where, f"dtype is {ds.dtype}, expected float64")
        ok = False
    units = as_str(ds.attrs["units"]) if "units" in ds.attrs else None
    if not units:
        got = ds.attrs.get("units")
        probs.add(where, f"units attribute is {got!r}, expected a non-empty string")
    if ds.maxshape != (None,):
        probs.add(where, f"maxshape is {ds.maxshape}, expected (None,) (resizable)")
    if ds.chunks is None:
        probs.add(where, "not chunked")
    elif int(np.prod(ds.chunks)) >= MAX_CHUNK_ELEMENTS:
        probs.add(where, f"chunk {ds.chunks} holds >= {MAX_CHUNK_ELEMENTS} elements")
    try:
        data = ds[()]
    except Exception as exc:  # noqa: BLE001 - report whatever libhdf5 says
        probs.add(where, f"h5py cannot read data: {exc}")
        return None
    if ok and data.shape != ds.shape:
        probs.add(where, f"read {data.shape}, dataset shape is {ds.shape}")
    return int(ds.shape[0]) if ok else None


def check_file(path, expected_rows, probs):
    """Returns (number of datasets, number of groups, sorted set of lengths)."""
    try:
        f = h5py.File(path, "r")
    except Exception as exc:  # noqa: BLE001
        probs.add(path, f"h5py cannot open file: {exc}")
        return 0, 0, []
    with f:
        a = f.attrs
        for key, want in (("schema", SCHEMA), ("schema_version", SCHEMA_VERSION)):
            got = as_str(a[key]) if key in a else None
            if got != want:
                probs.add(path, f"root attribute {key!r} is {got!r}, expected {want!r}")
        for key in ("solver_version", "case"):
            if key not in a or as_str(a[key]) is None:
                probs.add(path, f"root attribute {key!r} missing or not a string")

        # group name -> {dataset name: length}
        groups = {"/": {}}
        others = []

        def visit(name, obj):
            if isinstance(obj, h5py.Group):
                groups.setdefault("/" + name, {})
            elif isinstance(obj, h5py.Dataset):
                parent = "/" + name.rsplit("/", 1)[0] if "/" in name else "/"
                n = check_dataset(path, "/" + name, obj, probs)
                groups.setdefault(parent, {})[name.rsplit("/", 1)[-1]] = n
            else:  # pragma: no cover - named datatypes etc.
                others.append(name)

        f.visititems(visit)
        for name in others:
            probs.add(path, f"/{name} is neither a group nor a dataset")

    n_datasets = sum(len(d) for d in groups.values())
    if n_datasets == 0:
        probs.add(path, "no datasets")
    lengths = set()
    for gname, members in sorted(groups.items()):
        lens = {k: v for k, v in members.items() if v is not None}
        lengths.update(lens.values())
        if len(set(lens.values())) > 1:
            detail = ", ".join(f"{k}={v}" for k, v in sorted(lens.items()))
            probs.add(f"{path}:{gname}", f"datasets have different lengths: {detail}")
        if expected_rows is not None:
            for k, v in sorted(lens.items()):
                if v != expected_rows:
                    dname = f"{gname.rstrip('/')}/{k}"
                    probs.add(f"{path}:{dname}", f"has {v} rows, expected {expected_rows}")
    n_groups = sum(1 for g, m in groups.items() if g != "/")
    return n_datasets, n_groups, sorted(lengths)


def main(argv):
    if len(argv) not in (2, 3) or argv[1] in ("-h", "--help"):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    path = argv[1]
    expected_rows = None
    if len(argv) == 3:
        try:
            expected_rows = int(argv[2])
            if expected_rows < 0:
                raise ValueError
        except ValueError:
            print(f"check_series: EXPECTED_ROWS must be a non-negative integer, got {argv[2]!r}", file=sys.stderr)
            return 2
    probs = Problems()
    n_datasets, n_groups, lengths = check_file(path, expected_rows, probs)
    if probs.items:
        print(f"FAIL: {path}: {len(probs.items)} problem(s)", file=sys.stderr)
        for item in probs.items:
            print(f"  {item}", file=sys.stderr)
        return 1
    rows = ", ".join(str(n) for n in lengths)
    print(f"OK: {path}: {n_datasets} dataset(s) in {n_groups} group(s), rows per group: {rows}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
