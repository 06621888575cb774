#!/usr/bin/env python3
"""The developing laminar pipe flow from the full steady Navier-Stokes equations.

A check on the reference of cases/pipe/developing_laminar.toml (docs/validation.md,
"Developing laminar flow in a round pipe"): the solver's reference, the boundary-layer
march of src/validation/developing_pipe.rs, leaves out axial diffusion and the pressure's
variation across the section, which at Re = U D / nu of order 100 shift the entrance
length by a few tenths of a diameter (Durst et al. 2005). This solves the elliptic
problem instead, in units of R and U:

    (u . grad) u = -grad p + (1/Re_R) lap u,   div u = 0,   Re_R = U R / nu,

axisymmetric, u = (u, v) along x and r; u = U, v = 0 at the inlet x = 0; u = v = 0 on the
wall r = R; symmetry on the axis; du/dx = dv/dx = 0 at the outlet x = L (L = 12 D, far
beyond the entrance length). Finite volumes on a staggered grid (u on the x faces, v on
the r faces, p in the cells), central differences, Picard iterations on the convecting
velocity with a sparse direct solve of each linearised system (scipy), to a change below
1e-9 U.

Prints, for the Re given: the length to 95 % of the developed centreline value (the disc
r < 0.1 R, as the solver's metric at D/dx = 20), the length to 99 % of 2U on the axis
against Durst et al.'s relation, and the centreline (disc) velocity at stations x/D.

    python3 docs/scripts/developing_pipe_navier_stokes.py 81.38 40   # Re, cells across R
Needs numpy and scipy.
"""
import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl


def solve(re_d, nr, length_r, iterations=40, tolerance=1e-9):
    re = re_d / 2.0
    dr = 1.0 / nr
    dx = dr
    nx = int(round(length_r / dx))
    n_u = (nx + 1) * nr
    n_v = nx * (nr - 1)
    n = n_u + n_v + nx * nr

    def iu(i, j):
        return i * nr + j

    def iv(i, j):
        return n_u + i * (nr - 1) + (j - 1)

    def ip(i, j):
        return n_u + n_v + i * nr + j

    u = np.ones((nx + 1, nr))
    v = np.zeros((nx, nr + 1))
    rc = (np.arange(nr) + 0.5) * dr
    for _ in range(iterations):
        rows, cols, vals = [], [], []
        b = np.zeros(n)

        def a(r, c, x):
            rows.append(r)
            cols.append(c)
            vals.append(x)

        # x momentum on the u faces (i = 0 the inlet, i = nx the outlet).
        for i in range(nx + 1):
            for j in range(nr):
                k = iu(i, j)
                if i == 0:
                    a(k, k, 1.0)
                    b[k] = 1.0
                    continue
                if i == nx:
                    a(k, k, 1.0)
                    a(k, iu(i - 1, j), -1.0)
                    continue
                r, r_lo, r_hi = rc[j], j * dr, (j + 1) * dr
                cu = u[i, j]
                cv = 0.25 * (v[i - 1, j] + v[i - 1, j + 1] + v[i, j] + v[i, j + 1])
                diag = 2 / (re * dx * dx) + (r_hi + r_lo) / (r * re * dr * dr)
                a(k, iu(i + 1, j), -1 / (re * dx * dx) + cu / (2 * dx))
                a(k, iu(i - 1, j), -1 / (re * dx * dx) - cu / (2 * dx))
                north = -r_hi / (r * re * dr * dr) + cv / (2 * dr)
                south = -r_lo / (r * re * dr * dr) - cv / (2 * dr)
                if j < nr - 1:
                    a(k, iu(i, j + 1), north)
                else:
                    diag -= north  # the wall: ghost u = -u
                if j > 0:
                    a(k, iu(i, j - 1), south)
                else:
                    diag += south  # the axis: no diffusive flux (r_lo = 0), ghost u = u
                a(k, k, diag)
                a(k, ip(i, j), 1 / dx)
                a(k, ip(i - 1, j), -1 / dx)
        # r momentum on the interior r faces.
        for i in range(nx):
            for j in range(1, nr):
                k = iv(i, j)
                r = j * dr
                cu = 0.25 * (u[i, j - 1] + u[i, j] + u[i + 1, j - 1] + u[i + 1, j])
                cv = v[i, j]
                diag = 2 / (re * dx * dx) + 2 / (re * dr * dr) + 1 / (re * r * r)
                east = -1 / (re * dx * dx) + cu / (2 * dx)
                west = -1 / (re * dx * dx) - cu / (2 * dx)
                if i < nx - 1:
                    a(k, iv(i + 1, j), east)
                else:
                    diag += east  # the outlet: zero gradient
                if i > 0:
                    a(k, iv(i - 1, j), west)
                else:
                    diag -= west  # the inlet: ghost v = -v
                north = -1 / (re * dr * dr) - 1 / (re * 2 * r * dr) + cv / (2 * dr)
                south = -1 / (re * dr * dr) + 1 / (re * 2 * r * dr) - cv / (2 * dr)
                if j < nr - 1:
                    a(k, iv(i, j + 1), north)
                if j > 1:
                    a(k, iv(i, j - 1), south)
                a(k, k, diag)
                a(k, ip(i, j), 1 / dr)
                a(k, ip(i, j - 1), -1 / dr)
        # Continuity per cell; one cell fixes the pressure level instead.
        for i in range(nx):
            for j in range(nr):
                k = ip(i, j)
                if i == nx - 1 and j == nr - 1:
                    a(k, k, 1.0)
                    continue
                a(k, iu(i + 1, j), 1 / dx)
                a(k, iu(i, j), -1 / dx)
                if j < nr - 1:
                    a(k, iv(i, j + 1), (j + 1) * dr / (rc[j] * dr))
                if j > 0:
                    a(k, iv(i, j), -j * dr / (rc[j] * dr))
        matrix = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
        x = spl.spsolve(matrix, b)
        u_new = x[:n_u].reshape(nx + 1, nr)
        v_new = np.zeros((nx, nr + 1))
        v_new[:, 1:nr] = x[n_u:n_u + n_v].reshape(nx, nr - 1)
        change = np.abs(u_new - u).max()
        u, v = u_new, v_new
        if change < tolerance:
            break
    return np.arange(nx + 1) * dx, rc, u


def disc_mean(rc, u, radius):
    """Area mean of u over r < radius per station (u linear in r, extrapolated to the axis)."""
    rs = (np.arange(200) + 0.5) / 200 * radius
    nodes = np.concatenate([[0.0], rc])
    out = []
    for row in u:
        axis = row[0] + (row[0] - row[1]) * rc[0] ** 2 / (rc[1] ** 2 - rc[0] ** 2)
        out.append(np.sum(rs * np.interp(rs, nodes, np.concatenate([[axis], row]))) / np.sum(rs))
    return np.array(out)


def reaches(xs, values, target):
    k = int(np.argmax(values >= target))
    return xs[k - 1] + (xs[k] - xs[k - 1]) * (target - values[k - 1]) / (values[k] - values[k - 1])


def main():
    re_d = float(sys.argv[1]) if len(sys.argv) > 1 else 80.0
    nr = int(sys.argv[2]) if len(sys.argv) > 2 else 40
    xs, rc, u = solve(re_d, nr, 24.0)
    disc = disc_mean(rc, u, 0.1)
    developed = 2.0 * (1.0 - 0.5 * 0.1**2)
    durst = (0.619**1.6 + (0.0567 * re_d) ** 1.6) ** (1 / 1.6)
    print(f"Re = {re_d}, {nr} cells across R; lengths in D")
    print(f"95 % of the developed disc mean: {reaches(xs, disc, 0.95 * developed) / 2:.3f}")
    print(f"99 % of 2U on the axis: {reaches(xs, u[:, 0], 1.98) / 2:.3f} (Durst et al.: {durst:.3f})")
    print(f"axis velocity at the outlet: {u[-1, 0]:.4f} U")
    for x_d in [0.25, 0.95, 1.95, 2.95, 4.85]:
        print(f"x/D = {x_d}: disc mean {np.interp(2 * x_d, xs, disc):.4f} U")


if __name__ == "__main__":
    main()
