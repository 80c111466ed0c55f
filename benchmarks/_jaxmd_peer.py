"""The jax-md side of the peer comparison in ``bench_isotropic.py`` (issue 24, part 3).

Run by ``bench_isotropic.py`` in a subprocess with the Python of a separate environment that has
``jax`` and ``jax-md`` (a benchmark-only dependency: isostat never imports jax):

    python _jaxmd_peer.py IN.npz OUT.npz
    python _jaxmd_peer.py --profile N      (where a jax-md FIRE step goes)

``IN.npz`` holds the protocol (arrays written by :func:`bench_isotropic.run_jaxmd`), ``OUT.npz``
receives the result.  This file imports neither isostat nor numba.

What it runs (float64: ``jax_enable_x64``):

* ``mode = "pressure"``: :func:`jax_md.minimize.fire_descent_box` with ``scalar_pressure = p`` and
  ``hydrostatic_strain=True`` (FIRE on the enthalpy ``U + p A`` with an isotropic box degree of
  freedom: jax-md's own barostat FIRE, its default box mass 1 and box preconditioner ``N``),
  stopped when ``max_i |F_i| <= force_tol`` and ``|P - p| <= pressure_tol`` (absolute, the same
  numbers isostat uses).
* ``mode = "fixed"``: :func:`jax_md.minimize.fire_descent` at a fixed box, stopped when
  ``max_i |F_i| <= force_tol``.

Energy: :func:`jax_md.energy.soft_sphere_neighbor_list` (``U = ε/α (1 - r/σ)^α``) with two
species, ``σ_ab = (d_a + d_b)/2`` and ``ε_ab = σ_ab^2``, ``α = 2``: then
``U = (1/2) (σ - r)^2``, isostat's one-sided harmonic contact with ``k = 1`` on every pair.
Positions are fractional (``space.periodic_general``), the neighbour list a cell list with
``dr_threshold`` = isostat's skin, rebuilt by jax-md when a grain has moved half of it; an
overflow of its fixed capacity is caught after each chunk of steps and the chunk redone with a
larger list.  Masses and the FIRE time steps (``dt_start``, ``dt_max``) are isostat's; the other
FIRE constants (``n_min = 5``, ``f_inc = 1.1``, ``f_dec = 0.5``, ``α_start = 0.1``,
``f_α = 0.99``) are the same in both codes by default.

Matched with isostat: N, diameters, random initial state (reduced positions and box at
φ = 0.86), masses, contact law, pressure, both tolerances (checked every step in both codes),
``dt_start``, ``dt_max`` and the FIRE constants above.  Not matched (each code as it ships):
the integrator (jax-md velocity Verlet in momenta, isostat semi-implicit Euler); the box degree
of freedom (jax-md: deformation gradient scaled by ``N``, box mass 1; isostat: ``y = L ln L``
with the mean grain mass); isostat's rejection of uphill steps and its ``dt_min``, which jax-md
lacks; jax-md's ``1e-6`` added to ``|F|^2`` in the FIRE mixing (see :func:`_fire`); the
neighbour-list rebuild rule (jax-md: a grain moved half the skin, box changes not counted;
isostat: twice the largest drift plus the box shrinkage exceeds the skin).  The final states
are therefore different minima of the same landscape; φ, z and E/N compare as samples.

Timing: ``compile_s`` is the time spent in ``jit(...).lower(...).compile()`` (once, plus once
more after each neighbour-list reallocation); ``run_s`` the time of the compiled chunks (with
``block_until_ready``; ``run_cpu_s`` their process CPU time, all threads); ``setup_s`` building the energy and the first neighbour list.
"""

from __future__ import annotations

import sys
import time

import numpy as np


def _fire(minimize, fnorm_eps: float):
    """jax-md's ``fire_descent`` and ``fire_descent_box``; with ``fnorm_eps >= 0`` (an
    experiment, not jax-md as shipped) the ``1e-6`` that both add to ``|F|^2`` in the FIRE
    mixing ``v <- (1 - a) v + a |v| F / |F|`` is replaced by ``fnorm_eps``.  At ``p = 1e-5``
    ``sum_i |F_i|^2`` falls far below ``1e-6`` long before convergence, and the mixing then
    only damps the velocity instead of turning it along the force."""
    if fnorm_eps < 0:
        return minimize.fire_descent, minimize.fire_descent_box
    import inspect
    import textwrap

    out = []
    for fn in (minimize.fire_descent, minimize.fire_descent_box):
        src = textwrap.dedent(inspect.getsource(fn))
        code = [ln for ln in src.splitlines() if "1e-6" in ln and ("sqrt" in ln or "f**2" in ln)]
        if len(code) != 1 or code[0].count("1e-6") != 1:
            raise SystemExit(f"jax-md's {fn.__name__} changed: cannot patch its |F| epsilon")
        ns = dict(vars(minimize))
        exec(src.replace(code[0], code[0].replace("1e-6", repr(float(fnorm_eps)))), ns)
        out.append(ns[fn.__name__])
    return tuple(out)


def _run(inp: dict) -> dict:
    t_import = time.perf_counter()
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    from jax_md import energy, minimize, space

    t0 = time.perf_counter()
    import_s = t0 - t_import
    mode = str(inp["mode"])
    s0 = np.asarray(inp["s0"], dtype=np.float64)
    box0 = float(inp["box0"])
    diam = np.asarray(inp["diameters"], dtype=np.float64)
    masses = np.asarray(inp["masses"], dtype=np.float64)
    p = float(inp["pressure"])
    ftol = float(inp["force_tol_abs"])
    ptol = float(inp["pressure_tol_abs"])
    max_steps = int(inp["max_steps"])
    chunk = int(inp["chunk"])
    skin = float(inp["skin"])
    sizes = np.unique(diam)
    if len(sizes) > 2:
        raise SystemExit("the jax-md peer supports the bidisperse mixture only "
                         f"({len(sizes)} distinct diameters given)")
    species = np.searchsorted(sizes, diam).astype(np.int32)
    sig = 0.5 * (sizes[:, None] + sizes[None, :])
    eps = sig**2   # ε/α (1 - r/σ)^α = (1/2)(σ - r)^2 for α = 2: k = 1 on every pair

    box_mat = jnp.eye(2, dtype=jnp.float64) * box0
    displacement, shift = space.periodic_general(box_mat, fractional_coordinates=True)
    neighbor_fn, energy_fn = energy.soft_sphere_neighbor_list(
        displacement, box_mat, species=jnp.asarray(species), sigma=jnp.asarray(sig),
        epsilon=jnp.asarray(eps), alpha=2.0, dr_threshold=skin, fractional_coordinates=True)
    R = jnp.asarray(s0 % 1.0)
    mass = jnp.asarray(masses)
    nbrs = neighbor_fn.allocate(R, box=box_mat)
    dt_start, dt_max = float(inp["dt_start"]), float(inp["dt_max"])

    fire_descent, fire_descent_box = _fire(minimize, float(inp.get("fnorm_eps", -1.0)))
    if mode == "pressure":
        init_fn, apply_fn = fire_descent_box(
            energy_fn, shift, dt_start=dt_start, dt_max=dt_max, scalar_pressure=p,
            hydrostatic_strain=True)
        state = init_fn(R, box_mat, mass=mass, neighbor=nbrs)

        def residuals(st):
            # box_force = v F^{-T} / box_factor with v = (W - 2 p A)/2 I (hydrostatic) and
            # F = (L / L0) I, so P - p = tr(v) / (2 A)
            L = st.box[0, 0]
            v = st.box_force * st.box_factor * (L / box0)
            dp = jnp.trace(v) / (2.0 * L * L)
            fmax = jnp.sqrt(jnp.max(jnp.sum(st.force**2, axis=1)))
            return fmax, dp

        def done(st):
            fmax, dp = residuals(st)
            return (fmax <= ftol) & (jnp.abs(dp) <= ptol)

        def step(st, nb):
            nb = nb.update(st.position, box=st.box)
            st = apply_fn(st, neighbor=nb)
            return st, nb
    elif mode == "fixed":
        init_fn, apply_fn = fire_descent(
            lambda r, **kw: energy_fn(r, box=box_mat, **kw), shift, dt_start=dt_start,
            dt_max=dt_max)
        state = init_fn(R, mass=mass, neighbor=nbrs)

        def residuals(st):
            fmax = jnp.sqrt(jnp.max(jnp.sum(st.force**2, axis=1)))
            return fmax, jnp.zeros(())

        def done(st):
            return residuals(st)[0] <= ftol

        def step(st, nb):
            nb = nb.update(st.position, box=box_mat)
            st = apply_fn(st, neighbor=nb)
            return st, nb
    else:
        raise SystemExit(f"unknown mode {mode!r}")
    # while_loop carries need fixed dtypes: dt and alpha start as Python floats
    state = state.set(dt=jnp.asarray(dt_start, jnp.float64),
                      alpha=jnp.asarray(0.1, jnp.float64))

    def run_chunk(st, nb, budget):
        def cond(c):
            st, nb, i = c
            return (i < budget) & ~done(st) & (nb.did_buffer_overflow == 0)

        def body(c):
            st, nb, i = c
            st, nb = step(st, nb)
            return st, nb, i + 1

        return jax.lax.while_loop(cond, body, (st, nb, jnp.zeros((), jnp.int64)))

    jit_chunk = jax.jit(run_chunk)
    setup_s = time.perf_counter() - t0
    compile_s = 0.0
    run_s = 0.0
    run_cpu_s = 0.0
    compiled = None
    steps = 0
    reallocations = 0
    while steps < max_steps:
        if compiled is None:
            tc = time.perf_counter()
            compiled = jit_chunk.lower(state, nbrs, jnp.int64(chunk)).compile()
            compile_s += time.perf_counter() - tc
        tr, cr = time.perf_counter(), time.process_time()
        budget = min(chunk, max_steps - steps)
        new_state, new_nbrs, k = compiled(state, nbrs, jnp.int64(budget))
        jax.block_until_ready(new_state.position)
        run_s += time.perf_counter() - tr
        run_cpu_s += time.process_time() - cr
        if int(new_nbrs.did_buffer_overflow) != 0:
            # redo the chunk from its start with a larger list (jax-md's documented recipe)
            tr = time.perf_counter()
            box_now = state.box if mode == "pressure" else box_mat
            nbrs = neighbor_fn.allocate(state.position, box=box_now)
            run_s += time.perf_counter() - tr
            reallocations += 1
            compiled = None
            continue
        state, nbrs = new_state, new_nbrs
        steps += int(k)
        if bool(done(state)):
            break
    fmax, dp = (float(x) for x in residuals(state))
    box = float(state.box[0, 0]) if mode == "pressure" else box0
    e = float(energy_fn(state.position, neighbor=neighbor_fn.allocate(
        state.position, box=state.box if mode == "pressure" else box_mat),
        box=state.box if mode == "pressure" else box_mat))
    return dict(s=np.asarray(state.position), box=box, steps=steps,
                converged=bool(fmax <= ftol and (mode == "fixed" or abs(dp) <= ptol)),
                max_force=fmax, pressure_error=dp, energy=e, import_s=import_s,
                setup_s=setup_s, compile_s=compile_s, run_s=run_s, run_cpu_s=run_cpu_s,
                reallocations=reallocations, jax_version=jax.__version__,
                x64=bool(jax.config.read("jax_enable_x64")),
                backend=jax.default_backend())


def profile(n: int, reps: int = 1000) -> None:
    """Where a jax-md FIRE step goes (float64, one XLA thread if so configured): microseconds
    per call of the pieces, each in a compiled ``fori_loop`` of ``reps`` calls on a random
    bidisperse state at φ = 0.845 (``python _jaxmd_peer.py --profile N``)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    from jax_md import energy, minimize, space

    rng = np.random.default_rng(0)
    d = np.where(np.arange(n) < n // 2, 1.0, 1.4)
    d /= d.mean()
    box0 = float(np.sqrt(np.sum(np.pi * d**2) / 4.0 / 0.845))
    sizes = np.unique(d)
    species = jnp.asarray(np.searchsorted(sizes, d).astype(np.int32))
    sig = 0.5 * (sizes[:, None] + sizes[None, :])
    box = jnp.eye(2) * box0
    disp, shift = space.periodic_general(box, fractional_coordinates=True)
    nfn, efn = energy.soft_sphere_neighbor_list(disp, box, species=species,
                                                sigma=jnp.asarray(sig),
                                                epsilon=jnp.asarray(sig**2), alpha=2.0,
                                                dr_threshold=0.2, fractional_coordinates=True)
    R = jnp.asarray(rng.random((n, 2)))
    nb = nfn.allocate(R, box=box)
    force = jax.grad(lambda r: -efn(r, neighbor=nb, box=box))
    eye = jnp.eye(2)

    def virial(r):
        return jax.grad(lambda e: efn(r, neighbor=nb, box=box, perturbation=eye + e))(
            jnp.zeros((2, 2)))

    init_b, apply_b = minimize.fire_descent_box(efn, shift, scalar_pressure=1e-5,
                                                hydrostatic_strain=True)
    init_f, apply_f = minimize.fire_descent(lambda r, **kw: efn(r, box=box, **kw), shift)
    sb = init_b(R, box, neighbor=nb)
    sb = sb.set(dt=jnp.asarray(0.05), alpha=jnp.asarray(0.1))
    sf = init_f(R, neighbor=nb)
    sf = sf.set(dt=jnp.asarray(0.05), alpha=jnp.asarray(0.1))
    pieces = {
        "energy": (lambda c: (c[0] + 1e-12, c[1] + efn(c[0], neighbor=nb, box=box)),
                   (R, jnp.zeros(()))),
        "force (grad)": (lambda c: (c[0] + 1e-12 * force(c[0]), c[1]), (R, jnp.zeros(()))),
        "force + strain virial": (lambda c: (c[0] + 1e-12 * force(c[0]),
                                             c[1] + virial(c[0])[0, 0]), (R, jnp.zeros(()))),
        "neighbour-list update check": (lambda c: (c[0], nfn.update(c[0], c[1], box=box)),
                                        (R, nb)),
        "fire_descent step (fixed box)": (lambda c: (apply_f(c[0], neighbor=c[1]), c[1]),
                                          (sf, nb)),
        "fire_descent_box step": (lambda c: (apply_b(c[0], neighbor=c[1]), c[1]), (sb, nb)),
    }
    print(f"jax-md pieces at N = {n} (float64, {jax.default_backend()}), {reps} calls each:")
    for name, (fn, c0) in pieces.items():
        loop = jax.jit(lambda c: jax.lax.fori_loop(0, reps, lambda i, c: fn(c), c))
        t0 = time.perf_counter()
        comp = loop.lower(c0).compile()
        tc = time.perf_counter() - t0
        t0, c0_cpu = time.perf_counter(), time.process_time()
        jax.block_until_ready(comp(c0))
        dt, dc = time.perf_counter() - t0, time.process_time() - c0_cpu
        print(f"  {name:<32s} {1e6 * dt / reps:9.1f} us/call wall {1e6 * dc / reps:9.1f} us/call "
              f"cpu   (compile {tc:.1f} s)")


def main(argv: list[str]) -> None:
    if len(argv) == 3 and argv[1] == "--profile":
        profile(int(argv[2]))
        return
    if len(argv) != 3:
        raise SystemExit(__doc__)
    with np.load(argv[1], allow_pickle=False) as f:
        inp = {k: f[k] for k in f.files}
    out = _run(inp)
    np.savez(argv[2], **{k: np.asarray(v) for k, v in out.items()})


if __name__ == "__main__":
    main(sys.argv)
