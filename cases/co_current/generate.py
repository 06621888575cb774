#!/usr/bin/env python3
"""Writes the co-current case files of this folder (Huang & Lu 2009; method.md I.1).

One file per combination: geometry (stacked layers, core-annular), driven phase (1 or 2) and
density ratio rho1/rho2 (1, 10, 100, 1000). Phase 1 is water (rho = 1000 kg/m^3, mu = 1e-3
Pa s); phase 2 has rho2 = 1000/ratio and, by default, the same kinematic viscosity
(mu2 = 1e-6 * rho2, so the viscosity ratio mu1/mu2 equals the density ratio). Change the
viscosity ratio of any case with --set phase.1.dynamic_viscosity_pa_s=...

    python3 cases/co_current/generate.py     # rewrites the *.toml files here

Each geometry's force-1, ratio-1 case is written in full; the other seven of that geometry
name it as their `base` and state only the keys that differ (the solver merges a case over its
base: tables key by key, arrays such as [[phase]] whole).
"""
import json
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
H = 1.0e-3          # channel height [m]
DX = 2.5e-5         # 40 particles across
WIDTH = 10 * DX     # periodic x extent
G_MAX = 2.0e-4      # largest driving acceleration of the driven phase [m/s^2]
U_TARGET = 2.5e-5   # the force is scaled down so that the analytic peak velocity stays at this
NU2 = 1.0e-6        # kinematic viscosity of phase 2 [m^2/s]
# Geometries that use the distance-weighted (series) interface viscosity: the core-annular
# layout, where the harmonic mean leaves the films' last row too stiff (1000:1, force on the
# core, 20 across: 1.15 / 1.11 % with the harmonic mean, 0.37 / 0.49 % distance-weighted; docs/notebook/multiphase.md).
# The stacked layout keeps the default harmonic mean (one phase gains, the other loses).
DISTANCE_WEIGHTED = {"core_annular"}


def fills(geometry):
    if geometry == "stacked":
        return [("water", 0.0, 0.5 * H), ("fluid2", 0.5 * H, H)]
    a = 0.25 * H  # core half width
    return [("fluid2", 0.0, 0.5 * H - a), ("water", 0.5 * H - a, 0.5 * H + a), ("fluid2", 0.5 * H + a, H)]


def layout(geometry):
    if geometry == "stacked":
        return f'{{ geometry = "stacked", interface_height_m = {0.5 * H:.6e} }}'
    return f'{{ geometry = "core_annular", core_half_width_m = {0.25 * H:.6e} }}'


def peak_velocity(geometry, g, rho2, mu2):
    """Largest steady |u| of the analytic solution (method.md I.1) for accelerations g = (g1, g2)."""
    g1, g2 = 1000.0 * g[0], rho2 * g[1]
    m1 = 1.0e-3
    ys = [H * k / 400 for k in range(401)]
    if geometry == "stacked":
        h = 0.5 * H
        d = H - h
        den = mu2 * h + m1 * d
        a1 = (g1 * h * h * mu2 / (2 * m1) + g1 * h * d + g2 * d * d / 2) / den
        a2 = (g2 * d * d * m1 / (2 * mu2) + g2 * h * d + g1 * h * h / 2) / den
        u = [(-g1 * y * y / (2 * m1) + a1 * y) if y <= h else (-g2 * (H - y) ** 2 / (2 * mu2) + a2 * (H - y)) for y in ys]
    else:
        a, b = 0.25 * H, 0.5 * H
        def vel(y):
            yy = abs(y - b)
            if yy <= a:
                return g1 * (a * a - yy * yy) / (2 * m1) + g2 * (b * b - a * a) / (2 * mu2) + (g1 - g2) * a * (b - a) / mu2
            return g2 * (b * b - yy * yy) / (2 * mu2) + (g1 - g2) * a * (b - yy) / mu2
        u = [vel(y) for y in ys]
    return max(abs(x) for x in u)


def case(geometry, driven, ratio):
    rho2 = 1000.0 / ratio
    mu2 = NU2 * rho2
    unit = (1.0, 0.0) if driven == 1 else (0.0, 1.0)
    # peak_velocity is linear in g: scale the unit-acceleration peak to U_TARGET.
    G = min(G_MAX, U_TARGET / peak_velocity(geometry, unit, rho2, mu2))
    g1 = f"[{G:.6e}, 0.0]" if driven == 1 else "[0.0, 0.0]"
    g2 = f"[{G:.6e}, 0.0]" if driven == 2 else "[0.0, 0.0]"
    fill = "\n".join(
        f'[[fill]]\nphase = "{p}"\nregion = {{ shape = "box", lower_m = [0.0, {lo:.6e}], upper_m = [{WIDTH:.6e}, {hi:.6e}] }}\n'
        for p, lo, hi in fills(geometry)
    )
    interface_viscosity = (
        '\ninterface_viscosity = "distance_weighted"   # series viscosity across the interface (src/physics/viscosity.rs)'
        if geometry in DISTANCE_WEIGHTED
        else ""
    )
    where = "phase 1 below y = H/2, phase 2 above" if geometry == "stacked" else "phase 1 in the core |y - H/2| < H/4, phase 2 in the wall films"
    return f"""{header(geometry, driven, ratio, G, mu2, where)}
name = "co_current_{geometry}_force{driven}_ratio{ratio}"
dimension = 2

[domain]
lower_m = [0.0, 0.0]
upper_m = [{WIDTH:.6e}, {H:.6e}]
periodic = [true, false]

[particles]
spacing_m = {DX:.6e}
smoothing_length_ratio = 1.5

[[phase]]
name = "water"
rest_density_kg_m3 = 1000.0
dynamic_viscosity_pa_s = 1.0e-3
body_acceleration_m_s2 = {g1}

[[phase]]
name = "fluid2"
rest_density_kg_m3 = {rho2!r}
dynamic_viscosity_pa_s = {mu2:.6e}
body_acceleration_m_s2 = {g2}

{fill}
[[wall]]
face = "y-"

[[wall]]
face = "y+"

[physics]
reference_velocity_m_s = 5.0e-5
shared_sound_speed = true   # the steady pressure is uniform: one sound speed, 10 x the velocity scale
background_pressure_pa = 0.0{interface_viscosity}

"""


def header(geometry, driven, ratio, G, mu2, where):
    return f"""# Generated by cases/co_current/generate.py: edit that script, not this file.
# Two-phase co-current flow (Huang & Lu 2009; paper Fig. 3; docs/method.md I.1), {geometry.replace('_', '-')}:
# {where}. Walls at y = 0 and y = H = 1 mm, periodic in x, 40 particles across.
# Body force on phase {driven} only (G = rho g, g = {G:g} m/s^2). Density ratio rho1/rho2 = {ratio},
# viscosity ratio mu1/mu2 = {1e-3 / mu2:g}. One shared sound speed: the steady pressure is uniform."""


def difference(full, base, where=""):
    """The keys of `full` that differ from `base` (tables key by key, other values whole)."""
    missing = set(base) - set(full)
    if missing:
        raise ValueError(f"{where}: a derived case cannot drop the base's keys {sorted(missing)}")
    out = {}
    for key, value in full.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            inner = difference(value, base[key], f"{where}.{key}")
            if inner:
                out[key] = inner
        elif base.get(key, None) != value or key not in base:
            out[key] = value
    return out


def toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"


def toml_text(table):
    """TOML for a case table: plain keys, then [tables], then [[arrays of tables]]."""
    lines = [f"{k} = {toml_value(v)}" for k, v in table.items() if not isinstance(v, (dict, list)) or (isinstance(v, list) and not (v and isinstance(v[0], dict)))]
    for key, value in table.items():
        if isinstance(value, dict):
            lines += ["", f"[{key}]"] + [f"{k} = {toml_value(v)}" for k, v in value.items()]
    for key, value in table.items():
        if isinstance(value, list) and value and isinstance(value[0], dict):
            for item in value:
                lines += ["", f"[[{key}]]"] + [f"{k} = {toml_value(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


def end_time(geometry, ratio):
    """End time [s]: two diffusion times H^2/nu, and in the core-annular layout nine times the
    relaxation time of the core, rho1 a (b - a) / mu2 (the core is held back only by the thin
    films' shear; with mu2 = mu1/ratio this mode is the slowest by far). The steady window is
    the last quarter, 6.75 to 9 relaxation times: a start from rest has relaxed to e^-6.75 =
    0.1 % of the core velocity there, so the steady-state check (docs/precision.md) sees a
    settled core."""
    t = 2.0 * H * H / NU2
    if geometry == "core_annular":
        a, b = 0.25 * H, 0.5 * H
        tau = 1000.0 * a * (b - a) / (NU2 * 1000.0 / ratio)
        t = max(t, 9.0 * tau)
    return float(round(t))


def full_text(geometry, driven, ratio):
    text = case(geometry, driven, ratio)
    end = end_time(geometry, ratio)
    return text + f"""[time]
end_s = {end!r}
output_interval_s = {end / 20!r}

[validation]
kind = "co_current"
steady_from_s = {0.75 * end!r}
layout = {layout(geometry)}
"""


def file_name(geometry, driven, ratio):
    return f"{geometry}_force{driven}_ratio{ratio}.toml"


def write_all():
    for geometry in ("stacked", "core_annular"):
        base_name = file_name(geometry, 1, 1)
        base_text = full_text(geometry, 1, 1)
        (HERE / base_name).write_text(base_text)
        base = tomllib.loads(base_text)
        for driven in (1, 2):
            for ratio in (1, 10, 100, 1000):
                if (driven, ratio) == (1, 1):
                    continue
                text = full_text(geometry, driven, ratio)
                full = tomllib.loads(text)
                comment = "\n".join(line for line in text.splitlines() if line.startswith("#"))
                derived = {"base": base_name, **difference(full, base)}
                (HERE / file_name(geometry, driven, ratio)).write_text(
                    comment + "\n" + toml_text(derived)
                )


if __name__ == "__main__":
    write_all()
