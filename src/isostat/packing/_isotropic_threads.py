"""The compiled L-BFGS of the isotropic packings' L-BFGS stages in fixed chunks, on one thread
or two, with the same bits (issue 24, part 2: N = 16384 in <= 120 s).

:func:`lbfgs_chunked_barostat` is :func:`isostat.packing._isotropic_kernels.lbfgs_compact_barostat`
(the same enthalpy, variables, compact-form direction, line search, pair-list rule, memory and
verdict) with every pass over the pairs or the ``2 N + 1`` variables cut into ``CHUNKS`` fixed
pieces, run by ``prange``:

* the pair pass: pair ``p`` of the list goes to chunk ``c = p CHUNKS // npairs``, which adds
  its forces into a force array of its own (``CHUNKS`` of them, summed grain by grain in
  chunk order in the grain pass), its energy and virial into partial sums;
* the grain pass (gradient, slope, ``max|F|``), the trial point (and its drift from the pair
  list's reference), and the history's two passes (:func:`_history_dots`, the compact
  direction) over ``CHUNKS`` fixed ranges of blocks, their partial sums combined in chunk
  order.

So the result does not depend on the number of threads (the chunks, not the threads, fix the
order of every sum; a test runs one and two threads to the same bits), and a thread that is
held up delays only its chunk.  The sums are in another order than the serial kernel's, so a
seed's trajectory differs from it in rounding and, the final stage being chaotic, in its
length (another minimum of the same protocol or a neighbour).

The kernel is **resumable exactly** (everything the iteration carries goes in and out: the
gradient, the enthalpy, the pair list and its reference point, the memory), so the caller runs
one L-BFGS stage as a string of short calls and may change the number of threads between any
two of them without changing a bit.  Used by :func:`isostat.packing.isotropic._lbfgs_stage` for
packings of at least :data:`isostat.packing.isotropic.CHUNKED_MIN_GRAINS` grains (below, the
serial kernel as before, bit for bit); the threads of each call are chosen by
:class:`isostat.packing.isotropic._ThreadChoice`.

Why threads, and why chosen call by call (issue 24, part 2; iso11, 2026-12-21)
------------------------------------------------------------------------------
Eight attempts at fewer evaluations (the CHANGELOG's "Isotropic packings" entries, the
docstring of :mod:`isostat.packing._isotropic_kernels`) left N = 16384 at 72,293 / 141,293 /
172,670 evaluations on seeds 1-3, 73.3 / 139.6 / 166.9 s quiet: the count is the chaotic creep of
the marginal network through its rearrangements, and no schedule, minimiser or polish tried
cut it on every seed.  At N = 16384 an evaluation with its iteration costs ~75 ns per grain on
one core (the pair pass ~35-42, the two passes over the 2 x 8 rows of history, 4.7 MB, most
of the rest), and the L-BFGS stages are ~85 % of the command: two cores on them are the one
lever left that does not depend on the count.

* **Per evaluation** (2,000 evaluations from the N = 16384 packing at 1e-3 toward 1e-4, the
  three kernels interleaved three times, nice 0, 2 cores, wall nanoseconds per grain and
  evaluation; the probe that became ``benchmarks/bench_isotropic_threads.py --per-eval``, with
  four force arrays in the pair pass where the kernel now has ``PAIR_CHUNKS = 2``): with the
  other core free (the other sessions' jobs at nice 19, load 2.2) the serial kernel
  65.1-78.7 ns, the chunked one on one thread 75.9-78.8, on two 43.0-49.2 (0.55-0.65 of the
  serial wall; CPU 2.6-2.9 s against 2.1-2.4, the threads' spin-waits included).  In a whole
  run (N = 16384 seed 2, this kernel): its second L-BFGS stage ran 25 of its 30 calls on two
  threads at a free moment, 1,620 evaluations in 0.91 s wall (34 ns per grain and
  evaluation), 1.76 CPU s.  On one thread the chunks cost 2-7 % of CPU more than the serial
  kernel (``--per-eval``, load 5.7: 57.7-62.2 against 56.5-58.0 ns CPU).  This kernel,
  ``--per-eval --repeats 2 --evaluations 1000`` with every other job at nice 19 (load 5.7):
  serial 74.8 / 71.6, chunked on one thread 98.4 / 69.0, on two 47.4 / 37.7 ns (medians: 0.58
  of the serial wall); two minutes later beside a nice-0 job (load 3.7-4.3) two threads took
  1074.8-1111.7 ns against 116.7-137.7 serial.  No fully quiet minute came for a paired figure.
* **With another process holding a core** (a nice-0 job of another session): on two threads
  546-1952 ns per grain and evaluation, 7-25 times the one-thread figure (numba's OpenMP
  threads spin-wait at the several barriers of an evaluation while their partner waits for
  the core); ``OMP_WAIT_POLICY=PASSIVE`` 84.5-155.4 and the workqueue layer 129-347 against
  57.5-88.0 serial: still slower.  The same lesson as :mod:`isostat.lattice._kernels`'s
  "Parallel strategy", at ~6 barriers per millisecond.
* **Hence the choice per call** (``_ThreadChoice``): calls of 64 evaluations on the count that
  was faster when last measured; the other count is probed in 16 evaluations, first at once
  and then at doubling intervals (up to 256 calls, ~20 s at N = 16384) while it loses.  Under
  load this costs the probes (N = 16384 seed 1 at nice 19 beside two nice-0 jobs: 21 of 949
  calls on two threads); with the second core free it keeps both.  Because the kernel is
  resumable exactly, the packing is the same bit for bit whatever was chosen (tested with one,
  two, and alternating threads, calls of 3-5,000 evaluations).
* **What it changes in the counts**: the chunks' sums are in another order than the serial
  kernel's, so from N = 16384 on a seed's L-BFGS stages follow another trajectory of the same
  protocol (and no call boundary restarts the memory any more): the counts are new draws of
  the same chaotic creep.  N = 16384, p = 1e-5, seeds 1-4, whole commands: 78,951 / 242,385 /
  183,485 / 49,345 evaluations (FIRE 19,439 / 16,572 / 17,598 of them, the same as before)
  against the serial kernel's 72,293 / 141,293 / 172,670 on seeds 1-3 (more in the
  CHANGELOG).  At ~32-38 ns per grain and L-BFGS evaluation on two free cores seed 2's count
  is ~135-160 s: **N = 16384 <= 120 s is still missed** on that seed; the creep is untouched.

"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from isostat.packing._isotropic_kernels import (
    _BLOCK,
    _add_pair_force,
    _rebuild_from,
    _wrap,
)
from isostat.packing._kernels import ENERGY_ROUNDING_ULPS

#: Fixed pieces of every pass over the variables (their order fixes every sum; at most this
#: many threads help).
CHUNKS = 4
#: Fixed pieces of the pair pass, each with a force array of its own.
PAIR_CHUNKS = 2


@njit(cache=True, fastmath=False, parallel=True)
def _enthalpy_gradient(z, L0, radii, k, alpha, pressure, pi, pj, npairs, Fc, g, d):
    """:func:`isostat.packing._isotropic_kernels.enthalpy_gradient` in chunks (``Fc``:
    (PAIR_CHUNKS, n, 2) force arrays).  Returns ``(H, g · d, max_i |F_i|, virial)``."""
    n = radii.shape[0]
    inv = 1.0 / L0
    L = L0 * np.exp(z[2 * n] * inv)
    harmonic = alpha == 2.0
    ew = np.zeros((PAIR_CHUNKS, 2))
    for c in prange(PAIR_CHUNKS):
        Fb = Fc[c]
        for i in range(n):
            Fb[i, 0] = 0.0
            Fb[i, 1] = 0.0
        p0 = c * npairs // PAIR_CHUNKS
        p1 = (c + 1) * npairs // PAIR_CHUNKS
        e = 0.0
        w = 0.0
        for p in range(p0, p1):
            i = pi[p]
            j = pj[p]
            dx = L * _wrap((z[2 * j] - z[2 * i]) * inv)
            dy = L * _wrap((z[2 * j + 1] - z[2 * i + 1]) * inv)
            de, dw = _add_pair_force(Fb, i, j, dx, dy, radii[i] + radii[j], k, alpha,
                                     harmonic)
            e += de
            w += dw
        ew[c, 0] = e
        ew[c, 1] = w
    energy = 0.0
    virial = 0.0
    for c in range(PAIR_CHUNKS):
        energy += ew[c, 0]
        virial += ew[c, 1]
    cg = -L * inv
    part = np.zeros((CHUNKS, 2))
    for c in prange(CHUNKS):
        i0 = c * n // CHUNKS
        i1 = (c + 1) * n // CHUNKS
        sl = 0.0
        fm = 0.0
        for i in range(i0, i1):
            fx = Fc[0, i, 0]
            fy = Fc[0, i, 1]
            for b in range(1, PAIR_CHUNKS):
                fx += Fc[b, i, 0]
                fy += Fc[b, i, 1]
            gx = cg * fx
            gy = cg * fy
            g[2 * i] = gx
            g[2 * i + 1] = gy
            sl += gx * d[2 * i] + gy * d[2 * i + 1]
            f2 = fx * fx + fy * fy
            if f2 > fm:
                fm = f2
        part[c, 0] = sl
        part[c, 1] = fm
    slope = 0.0
    fmax2 = 0.0
    for c in range(CHUNKS):
        slope += part[c, 0]
        fmax2 = max(fmax2, part[c, 1])
    gb = (2.0 * pressure * L * L - virial) * inv
    g[2 * n] = gb
    slope += gb * d[2 * n]
    return energy / alpha + pressure * L * L, slope, np.sqrt(fmax2), virial


@njit(cache=True, fastmath=False, parallel=True)
def _trial_point(z, d, a, zt, z_ref, inv):
    """``zt = z + a d`` in chunks; returns the largest squared reduced drift of a grain from
    ``z_ref`` (a maximum: exact in any order)."""
    nv = z.shape[0]
    n = (nv - 1) // 2
    part = np.zeros(CHUNKS)
    for c in prange(CHUNKS):
        i0 = c * n // CHUNKS
        i1 = (c + 1) * n // CHUNKS
        m2 = 0.0
        for i in range(i0, i1):
            x0 = z[2 * i] + a * d[2 * i]
            x1 = z[2 * i + 1] + a * d[2 * i + 1]
            zt[2 * i] = x0
            zt[2 * i + 1] = x1
            e0 = (x0 - z_ref[2 * i]) * inv
            e1 = (x1 - z_ref[2 * i + 1]) * inv
            m2 = max(m2, e0 * e0 + e1 * e1)
        part[c] = m2
    zt[2 * n] = z[2 * n] + a * d[2 * n]
    drift2 = 0.0
    for c in range(CHUNKS):
        drift2 = max(drift2, part[c])
    return drift2


@njit(cache=True, fastmath={"reassoc"}, parallel=True)
def _history_dots(S, Y, head, cnt, gt, g, zt, z, write, at, bt):
    """:func:`isostat.packing._isotropic_kernels.history_dots` in chunks of blocks (the same
    ``reassoc`` inner sums, the chunks' partial sums combined in chunk order)."""
    M = S.shape[0]
    nv = gt.shape[0]
    nblk = (nv + _BLOCK - 1) // _BLOCK
    pa = np.zeros((CHUNKS, M))
    pb = np.zeros((CHUNKS, M))
    ps = np.zeros((CHUNKS, 5))
    for c in prange(CHUNKS):
        sy = 0.0
        ss = 0.0
        yy = 0.0
        sg = 0.0
        yg = 0.0
        for blk in range(c * nblk // CHUNKS, (c + 1) * nblk // CHUNKS):
            k0 = blk * _BLOCK
            nb = min(_BLOCK, nv - k0)
            gb = gt[k0:k0 + nb]
            if write:
                Sh = S[head, k0:k0 + nb]
                Yh = Y[head, k0:k0 + nb]
                zb = zt[k0:k0 + nb]
                z0 = z[k0:k0 + nb]
                g0 = g[k0:k0 + nb]
                for q in range(nb):
                    Sh[q] = zb[q] - z0[q]
                    Yh[q] = gb[q] - g0[q]
                    z0[q] = zb[q]
                for q in range(nb):
                    sv = np.float64(Sh[q])
                    yv = np.float64(Yh[q])
                    sy += sv * yv
                    ss += sv * sv
                    yy += yv * yv
                    sg += sv * gb[q]
                    yg += yv * gb[q]
            for t in range(cnt):
                r = (head - cnt + t) % M
                Sr = S[r, k0:k0 + nb]
                Yr = Y[r, k0:k0 + nb]
                a = 0.0
                b = 0.0
                for q in range(nb):
                    a += Sr[q] * gb[q]
                    b += Yr[q] * gb[q]
                pa[c, r] += a
                pb[c, r] += b
        ps[c, 0] = sy
        ps[c, 1] = ss
        ps[c, 2] = yy
        ps[c, 3] = sg
        ps[c, 4] = yg
    for t in range(cnt):
        r = (head - cnt + t) % M
        a = 0.0
        b = 0.0
        for c in range(CHUNKS):
            a += pa[c, r]
            b += pb[c, r]
        at[r] = a
        bt[r] = b
    out = np.zeros(5)
    for c in range(CHUNKS):
        for q in range(5):
            out[q] += ps[c, q]
    return out[0], out[1], out[2], out[3], out[4]


@njit(cache=True, fastmath=False, parallel=True)
def _compact_direction(g, S, Y, head, cnt, gamma, SY, YY, av, bv, d):
    """:func:`isostat.packing._isotropic_kernels.compact_direction` with its pass over the
    history in chunks of blocks.  Returns ``(g · d, max |d|)``."""
    M = S.shape[0]
    nv = g.shape[0]
    rows = np.empty(cnt, dtype=np.int64)
    for t in range(cnt):
        rows[t] = (head - cnt + t) % M
    u = np.empty(cnt)
    for t in range(cnt - 1, -1, -1):
        acc = av[rows[t]]
        for j in range(t + 1, cnt):
            acc -= SY[rows[t], rows[j]] * u[j]
        u[t] = acc / SY[rows[t], rows[t]]
    p = np.empty(cnt)
    for t in range(cnt):
        acc = SY[rows[t], rows[t]] * u[t] - gamma * bv[rows[t]]
        for j in range(cnt):
            acc += gamma * YY[rows[t], rows[j]] * u[j]
        for j in range(t):
            acc -= SY[rows[j], rows[t]] * p[j]
        p[t] = acc / SY[rows[t], rows[t]]
    nblk = (nv + _BLOCK - 1) // _BLOCK
    part = np.zeros((CHUNKS, 2))
    for c in prange(CHUNKS):
        sl = 0.0
        bg = 0.0
        for blk in range(c * nblk // CHUNKS, (c + 1) * nblk // CHUNKS):
            k0 = blk * _BLOCK
            nb = min(_BLOCK, nv - k0)
            db = d[k0:k0 + nb]
            gb = g[k0:k0 + nb]
            for q in range(nb):
                db[q] = -gamma * gb[q]
            for t in range(cnt):
                cs = -p[t]
                cy = gamma * u[t]
                Sr = S[rows[t], k0:k0 + nb]
                Yr = Y[rows[t], k0:k0 + nb]
                for q in range(nb):
                    db[q] += cs * Sr[q] + cy * Yr[q]
            for q in range(nb):
                sl += gb[q] * db[q]
                bg = max(bg, abs(db[q]))
        part[c, 0] = sl
        part[c, 1] = bg
    slope = 0.0
    big = 0.0
    for c in range(CHUNKS):
        slope += part[c, 0]
        big = max(big, part[c, 1])
    return slope, big


@njit(cache=True, fastmath=False)
def _line_search(z, d, zt, z_ref, gt, s, Fc, dphi0, big, H, L0, inv, rmax, radii, k, alpha,
                 pressure, force_tol, pressure_tol, skin, max_step, c1, c2, floor, pi, pj,
                 npairs, L_ref):
    """:func:`isostat.packing._isotropic_kernels._line_search` on the chunked passes (the
    same rule, trials and returns)."""
    n = radii.shape[0]
    n_evals = 0
    n_rebuilt = 0
    Ht = H
    fmax = 0.0
    pint = 0.0
    a = min(1.0, max_step / big)
    lo = 0.0
    dlo = dphi0
    hi = -1.0
    dhi = 0.0
    accepted = False
    ct = False
    a_trial = a
    for _ in range(20):
        drift2 = _trial_point(z, d, a, zt, z_ref, inv)
        Lt = L0 * np.exp(zt[2 * n] * inv)
        shrink = 2.0 * rmax * max(0.0, L_ref / Lt - 1.0)
        if 2.0 * np.sqrt(drift2) * Lt + shrink > skin * min(1.0, Lt / L_ref):
            pi, pj, npairs, L_ref = _rebuild_from(zt, L0, radii, skin, s)
            z_ref[:] = zt
            n_rebuilt += 1
        Ht, dphi, fmax, virial = _enthalpy_gradient(zt, L0, radii, k, alpha, pressure, pi,
                                                    pj, npairs, Fc, gt, d)
        n_evals += 1
        a_trial = a
        pint = virial / (2.0 * Lt * Lt)
        ct = fmax <= force_tol and abs(pint - pressure) <= pressure_tol
        armijo = Ht <= H + c1 * a * dphi0
        rounding = (abs(Ht - H) <= floor * abs(H)
                    and c2 * dphi0 <= dphi <= (2 * 0.1 - 1.0) * dphi0)
        if ct or (armijo and c2 * dphi0 <= dphi <= -c2 * dphi0) or rounding:
            accepted = True
            break
        if armijo and dphi < c2 * dphi0:
            lo = a
            dlo = dphi
            if hi < 0.0:
                a_new = min(4.0 * a, max_step / big)
                if a_new <= a:
                    accepted = True
                    break
                a = a_new
                continue
        else:
            hi = a
            dhi = dphi
        if dhi > dlo:
            t = lo - dlo * (hi - lo) / (dhi - dlo)
        else:
            t = 0.5 * (lo + hi)
        a = min(max(t, lo + 0.1 * (hi - lo)), hi - 0.1 * (hi - lo))
    return (accepted, ct, a_trial, Ht, fmax, pint, n_evals, n_rebuilt, pi, pj, npairs,
            L_ref)


@njit(cache=True, fastmath=False)
def lbfgs_chunked_barostat(z, g, hstate, z_ref, pi, pj, npairs, L0, radii, k, alpha, pressure,
                           force_tol, pressure_tol, max_evals, skin, max_step, c1, c2, memory,
                           S, Y, SY, YY, av, bv, state):
    """:func:`isostat.packing._isotropic_kernels.lbfgs_compact_barostat` on the chunked passes
    (the same enthalpy, direction, line search and verdict, float64 history), **resumable
    exactly**: everything the iteration carries is passed in and out, so a run cut into calls
    of any length is the same run, bit for bit, and the caller may change the number of
    numba threads between calls (the result does not depend on it; the module docstring).

    ``z`` (2 n + 1,) the variables and ``g`` their gradient, updated in place; ``hstate =
    [started, H, max|F|, P, L_ref]`` (``started = 0``: the first call builds the pair list and
    evaluates; ``z_ref`` (2 n + 1,) the pair list's reference point, ``pi, pj, npairs`` the
    list, both from the previous call's return (anything of the right type on the first);
    ``S, Y, SY, YY, av, bv, state = [head, cnt, gamma]`` the memory as for
    :func:`lbfgs_compact_barostat`.  Returns ``(evaluations, iterations, max_force,
    internal_pressure, enthalpy, n_rebuilds, n_resets, converged, pi, pj, npairs)``.
    """
    n = radii.shape[0]
    nv = 2 * n + 1
    m = S.shape[0]
    if m < memory + 1:
        raise ValueError("the ring needs memory + 1 rows")
    head = int(state[0])
    cnt = int(state[1])
    gamma = state[2]
    inv = 1.0 / L0
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radii[i])
    floor = ENERGY_ROUNDING_ULPS * 2.220446049250313e-16
    s = np.empty((n, 2))
    Fc = np.empty((PAIR_CHUNKS, n, 2))
    g_out = g
    gt = np.empty(nv)
    d = np.zeros(nv)
    zt = np.empty(nv)
    at = np.zeros(m)
    bt = np.zeros(m)
    evals = 0
    n_rebuilds = 0
    if hstate[0] == 0.0:
        z_ref[:] = z
        pi, pj, npairs, L_ref = _rebuild_from(z, L0, radii, skin, s)
        n_rebuilds = 1
        H, _, fmax, virial = _enthalpy_gradient(z, L0, radii, k, alpha, pressure, pi, pj,
                                                npairs, Fc, g, d)
        evals = 1
        _history_dots(S, Y, head, cnt, g, g, z, z, False, av, bv)
        L = L0 * np.exp(z[2 * n] * inv)
        pint = virial / (2.0 * L * L)
    else:
        H = hstate[1]
        fmax = hstate[2]
        pint = hstate[3]
        L_ref = hstate[4]
    conv = fmax <= force_tol and abs(pint - pressure) <= pressure_tol
    iters = 0
    n_resets = 0
    Ht = H
    while not conv and evals < max_evals:
        iters += 1
        dphi0, big = _compact_direction(g, S, Y, head, cnt, gamma, SY, YY, av, bv, d)
        if not dphi0 < 0.0:
            cnt = 0
            n_resets += 1
            dphi0, big = _compact_direction(g, S, Y, head, 0, gamma, SY, YY, av, bv, d)
        (accepted, ct, a_trial, Ht, fmax_t, pint_t, n_ev, n_rb, pi, pj, npairs,
         L_ref) = _line_search(z, d, zt, z_ref, gt, s, Fc, dphi0, big, H, L0, inv, rmax,
                               radii, k, alpha, pressure, force_tol, pressure_tol, skin,
                               max_step, c1, c2, floor, pi, pj, npairs, L_ref)
        evals += n_ev
        n_rebuilds += n_rb
        if not accepted:
            cnt = 0
            n_resets += 1
            if Ht > H:
                continue
        fmax = fmax_t
        pint = pint_t
        sy, ss, yy, sg, yg = _history_dots(S, Y, head, cnt, gt, g, zt, z, True, at, bt)
        keep = sy > 1e-12 * np.sqrt(ss * yy)
        for c in range(cnt):
            r = (head - cnt + c) % m
            if keep:
                SY[r, head] = at[r] - av[r]
                YY[r, head] = bt[r] - bv[r]
                YY[head, r] = YY[r, head]
            av[r] = at[r]
            bv[r] = bt[r]
        if keep:
            SY[head, head] = sy
            YY[head, head] = yy
            av[head] = sg
            bv[head] = yg
            head = (head + 1) % m
            cnt = min(cnt + 1, memory)
            gamma = sy / yy
        g, gt = gt, g
        H = Ht
        conv = ct
    if evals > 0 or hstate[0] == 0.0:
        g_out[:] = g
    hstate[0] = 1.0
    hstate[1] = H
    hstate[2] = fmax
    hstate[3] = pint
    hstate[4] = L_ref
    state[0] = head
    state[1] = cnt
    state[2] = gamma
    return evals, iters, fmax, pint, H, n_rebuilds, n_resets, conv, pi, pj, npairs
