"""Compiled kernels of :mod:`isostat.packing.isotropic`: a doubly periodic box of variable size.

Plain numba (``cache=True``, ``fastmath=False``) over float64 arrays; the validated API lives in
:mod:`isostat.packing.isotropic`.

Conventions
-----------
* ``s`` (n, 2): *reduced* grain centres in ``[0, 1)^2``; the real centre is ``L s`` in a square
  periodic box of side ``L`` (area ``A = L^2``).  Pair vectors are the minimum image
  ``L (Δs - round(Δs))``.
* Contact law, overlap ``δ = r_i + r_j - |x_j - x_i| > 0``: energy ``k δ^α / α``, compressive
  force ``f = k δ^{α-1}`` (``α = 2`` one-sided harmonic, ``α = 5/2`` Hertzian), zero when apart.
* Virial ``W = Σ_b f_b r_b``; the internal pressure is ``P = W / (2 A)`` (2D).
* FIRE with a barostat minimises the enthalpy ``H = U + p A`` over the grain positions and the
  box strain ``ε = ln L`` (the box dof is given the length scale ``L``: coordinate ``y = L ε``,
  generalised force ``F_y = (W - 2 p A) / L``, mass = the mean grain mass).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from isostat.packing._kernels import (ENERGY_ROUNDING_ULPS, FIRE_ALPHA0, FIRE_F_ALPHA, FIRE_F_DEC,
                                      FIRE_F_INC, FIRE_N_MIN, append_pair)


@njit(cache=True, fastmath=False, inline="always")
def _within_reach(s, i, j, box, radii, skin):
    """Are grains ``i`` and ``j`` (scaled positions ``s``, minimum image in the square
    periodic box of side ``box``) closer than ``r_i + r_j + skin``?"""
    dx = s[j, 0] - s[i, 0]
    dy = s[j, 1] - s[i, 1]
    dx = box * (dx - np.round(dx))
    dy = box * (dy - np.round(dy))
    cut = radii[i] + radii[j] + skin
    return dx * dx + dy * dy < cut * cut


@njit(cache=True, fastmath=False)
def build_pairs_box(s, box, radii, skin):
    """All pairs ``i < j`` with ``|x_j - x_i| < r_i + r_j + skin`` (minimum image), cell lists.

    Returns ``(pi, pj, count)``; only the first ``count`` entries are valid.  With fewer than
    three cells per side every pair is tested (a small box).
    """
    n = s.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radii[i])
    reach = 2.0 * rmax + skin
    nc = int(box // reach)
    pi = np.empty(8 * n + 16, dtype=np.int64)
    pj = np.empty(8 * n + 16, dtype=np.int64)
    count = 0
    if nc < 3:
        for i in range(n):
            for j in range(i + 1, n):
                if _within_reach(s, i, j, box, radii, skin):
                    pi, pj = append_pair(pi, pj, count, i, j)
                    count += 1
        return pi, pj, count
    head = -np.ones(nc * nc, dtype=np.int64)
    nxt = -np.ones(n, dtype=np.int64)
    cx = np.empty(n, dtype=np.int64)
    cy = np.empty(n, dtype=np.int64)
    for i in range(n):
        a = s[i, 0] - np.floor(s[i, 0])
        b = s[i, 1] - np.floor(s[i, 1])
        c = min(int(a * nc), nc - 1)
        r = min(int(b * nc), nc - 1)
        cx[i] = c
        cy[i] = r
        nxt[i] = head[r * nc + c]
        head[r * nc + c] = i
    for i in range(n):
        for oy in range(-1, 2):
            r = (cy[i] + oy) % nc
            for ox in range(-1, 2):
                c = (cx[i] + ox) % nc
                j = head[r * nc + c]
                while j >= 0:
                    if j > i:
                        if _within_reach(s, i, j, box, radii, skin):
                            pi, pj = append_pair(pi, pj, count, i, j)
                            count += 1
                    j = nxt[j]
    return pi, pj, count


@njit(cache=True, fastmath=False)
def box_forces(s, box, radii, k, alpha, pi, pj, npairs, out):
    """Forces ``-∂U/∂x`` at fixed box into ``out`` (n, 2).

    Returns ``(energy, energy_abs, virial, max_force)``: ``U``, the sum of its (positive)
    terms, ``W = Σ f_b r_b`` and ``max_i |F_i|``.
    """
    n = s.shape[0]
    for i in range(n):
        out[i, 0] = 0.0
        out[i, 1] = 0.0
    energy = 0.0
    virial = 0.0
    for p in range(npairs):
        i = pi[p]
        j = pj[p]
        dx = s[j, 0] - s[i, 0]
        dy = s[j, 1] - s[i, 1]
        dx = box * (dx - np.round(dx))
        dy = box * (dy - np.round(dy))
        sigma = radii[i] + radii[j]
        d2 = dx * dx + dy * dy
        if d2 < sigma * sigma:
            dist = np.sqrt(d2)
            overlap = sigma - dist
            if alpha == 2.0:
                f = k * overlap
            else:
                f = k * overlap ** (alpha - 1.0)
            out[i, 0] -= f * dx / dist
            out[i, 1] -= f * dy / dist
            out[j, 0] += f * dx / dist
            out[j, 1] += f * dy / dist
            energy += f * overlap / alpha
            virial += f * dist
    fmax2 = 0.0
    for i in range(n):
        f2 = out[i, 0] * out[i, 0] + out[i, 1] * out[i, 1]
        if f2 > fmax2:
            fmax2 = f2
    return energy, energy, virial, np.sqrt(fmax2)


@njit(cache=True, fastmath=False)
def fire_barostat(s, box, radii, mass, k, alpha, pressure, force_tol, pressure_tol, max_steps,
                  dt_start, dt_max, dt_min, skin, fixed_box, n_min=FIRE_N_MIN,
                  f_inc=FIRE_F_INC, f_dec=FIRE_F_DEC, alpha0=FIRE_ALPHA0,
                  f_alpha=FIRE_F_ALPHA):
    """FIRE on the enthalpy ``H = U + p L^2`` over grain positions and box size.

    Semi-implicit Euler (masses ``mass``; the box coordinate ``y = L ln L`` has the mean mass),
    the FIRE velocity mixing over all ``2 n + 1`` dofs, and the energy safeguard of
    :func:`isostat.packing._kernels.fire_minimise` (a step that raises ``H`` beyond its
    rounding floor is undone).  With ``fixed_box`` the box is held (plain FIRE on ``U``).
    Converged: ``max_i |F_i| <= force_tol`` and ``|P - p| <= pressure_tol`` (absolute).

    ``s`` is updated in place.  Returns ``(box, steps, max_force, internal_pressure,
    enthalpy, n_rebuilds, n_uphill, converged)``.
    """
    n = s.shape[0]
    mbar = 0.0
    rmax = 0.0
    for i in range(n):
        mbar += mass[i]
        rmax = max(rmax, radii[i])
    mbar /= n
    v = np.zeros((n, 2))
    F = np.empty((n, 2))
    s_old = np.empty((n, 2))
    s_ref = s.copy()
    box_ref = box
    pi, pj, npairs = build_pairs_box(s, box, radii, skin)
    n_rebuilds = 1
    energy, eabs, virial, fmax = box_forces(s, box, radii, k, alpha, pi, pj, npairs, F)
    area = box * box
    if fixed_box:
        p_target = 0.0
    else:
        p_target = pressure
    H = energy + p_target * area
    Fy = 0.0 if fixed_box else (virial - 2.0 * p_target * area) / box
    w = 0.0
    dt = dt_start
    mix = alpha0
    n_pos = 0
    n_uphill = 0
    steps = 0
    eps_floor = ENERGY_ROUNDING_ULPS * 2.220446049250313e-16
    pint = virial / (2.0 * area)
    converged = fmax <= force_tol and (fixed_box or abs(pint - pressure) <= pressure_tol)
    while not converged and steps < max_steps:
        power = Fy * w
        for i in range(n):
            power += F[i, 0] * v[i, 0] + F[i, 1] * v[i, 1]
        if power > 0.0:
            n_pos += 1
            if n_pos > n_min:
                dt = min(dt * f_inc, dt_max)
                mix *= f_alpha
        elif power < 0.0:
            n_pos = 0
            dt = max(dt * f_dec, dt_min)
            mix = alpha0
            v[:, :] = 0.0
            w = 0.0
        vn2 = 0.0
        fn2 = Fy * Fy
        for i in range(n):
            v[i, 0] += dt * F[i, 0] / mass[i]
            v[i, 1] += dt * F[i, 1] / mass[i]
            vn2 += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
            fn2 += F[i, 0] * F[i, 0] + F[i, 1] * F[i, 1]
        if not fixed_box:
            w += dt * Fy / mbar
            vn2 += w * w
        scale = mix * np.sqrt(vn2 / fn2) if fn2 > 0.0 else 0.0
        keep = 1.0 - mix if fn2 > 0.0 else 1.0
        box_old = box
        drift2 = 0.0
        for i in range(n):
            v[i, 0] = keep * v[i, 0] + scale * F[i, 0]
            v[i, 1] = keep * v[i, 1] + scale * F[i, 1]
            s_old[i, 0] = s[i, 0]
            s_old[i, 1] = s[i, 1]
            s[i, 0] += dt * v[i, 0] / box
            s[i, 1] += dt * v[i, 1] / box
            ddx = s[i, 0] - s_ref[i, 0]
            ddy = s[i, 1] - s_ref[i, 1]
            drift2 = max(drift2, ddx * ddx + ddy * ddy)
        if not fixed_box:
            w = keep * w + scale * Fy
            box = box * np.exp(dt * w / box)
        # the pair list holds pairs within skin at (s_ref, box_ref); it still covers the
        # contacts while twice the drift plus the shrinkage of the box stays below the skin
        shrink = 2.0 * rmax * max(0.0, box_ref / box - 1.0)
        if 2.0 * np.sqrt(drift2) * box + shrink > skin * min(1.0, box / box_ref):
            pi, pj, npairs = build_pairs_box(s, box, radii, skin)
            n_rebuilds += 1
            s_ref[:, :] = s
            box_ref = box
        H_old = H
        energy, eabs, virial, fmax = box_forces(s, box, radii, k, alpha, pi, pj, npairs, F)
        area = box * box
        H = energy + p_target * area
        if H > H_old + eps_floor * (eabs + p_target * area):
            n_uphill += 1
            s[:, :] = s_old
            box = box_old
            v[:, :] = 0.0
            w = 0.0
            energy, eabs, virial, fmax = box_forces(s, box, radii, k, alpha, pi, pj, npairs, F)
            area = box * box
            H = energy + p_target * area
            dt = max(dt * f_dec, dt_min)
            mix = alpha0
            n_pos = 0
        Fy = 0.0 if fixed_box else (virial - 2.0 * p_target * area) / box
        pint = virial / (2.0 * area)
        steps += 1
        converged = fmax <= force_tol and (fixed_box or abs(pint - pressure) <= pressure_tol)
    for i in range(n):
        s[i, 0] -= np.floor(s[i, 0])
        s[i, 1] -= np.floor(s[i, 1])
    return box, steps, fmax, pint, H, n_rebuilds, n_uphill, converged
