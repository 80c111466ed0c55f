"""Figure 7 — response function, ``<δy^(b)> ~ 1/H`` and the stress distribution (paper §4.1).

Panels: (a) the virtual-work identity ``f_b = Σ_i W_i δy_i^(b)`` (paper eq. "sum") on every
bond of one network with random weights; (b) ``<δy^(b)>`` versus ``H`` (eq. "deltav") with
the paper's ``1/H``; (c) the second moment ``<δy²>_h`` growing exponentially with the height
``h`` above the stretched bond; (d) the single-site overload that would make the stretched
bond tensile (the instability the identity implies); (e) ``P(f / <f>)`` of bond forces at a
few depths (semi-log) with exponential tail fits; (f) the shape of the tail versus depth.
"""

from __future__ import annotations

import hashlib
import math
from functools import partial
from pathlib import Path

import numpy as np

from isostat.ensemble.engine import concurrently
from isostat.figures import claims as C
from isostat.figures._estimate import ensemble, network_bytes, total
from isostat.figures._style import (
    Painting,
    note_samples,
    paint_early,
    plain_log_labels,
    pyplot,
    save_figure,
)
from isostat.figures.data import data_digest, jsonable, load_data, save_data
from isostat.lattice.geometry import N_BOUNDARY_ROWS
from isostat.lattice.instability import bond_critical_overload
from isostat.lattice.network import generate_network
from isostat.lattice.response import (
    ForceDistributionTask,
    ResponseScalingTask,
    fit_tail,
    force_distribution,
    mean_response_scaling,
    response_identity,
)
from isostat.stats import bootstrap, jackknife, pooled_count_error, power_law_fit

NUMBER = 7
NAME = "response"
TITLE = "Displacements are stress response functions: <δy> ~ 1/H, <δy²> ~ exp(H), P(f)"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "no figure of the paper (its §3.2 text and equations)"
#: Relative rounding of ``Σ_cone δy`` against ``f_b`` above which a height's cone mean is
#: not trusted (the sum cancels numbers that grow as 10^(0.02 h); beyond H ~ 800 the
#: float64 sum of the displacements no longer resolves f_b).
TRUST_ROUNDING = 1e-6
#: Tail fits start at q = f / <f> = 1.
Q_MIN = 1.0
#: Groups of consecutive realisations left out in turn for the jackknife errors of the
#: tail fits (a nonlinear fit per replicate: a bootstrap would cost ~100 times more).
JACKKNIFE_GROUPS = 10
#: The identity holds "to rounding" when max |f_b − Σ W δy| / Σ |W δy| is below this
#: (a few thousand ulps: the sums run over up to ~10^4 terms).
IDENTITY_REL_TOL = 1e-12
#: "Approximately symmetric": share of moving cone sites with δy > 0 within this of 1/2.
SYMMETRY_TOLERANCE = 0.05
N_BOOT = 400
BOOT_SEED = 7
#: The subplot parameters of the plot: what ``tight_layout`` gives the quick preset's figure
#: (0.047, 0.952, 0.120, 0.948, 0.337, 0.326), rounded outwards; fixed, because laying out
#: every label to find them was a third of the plot stage's CPU (1.0 of 3.1-3.3 s).
LAYOUT = {"left": 0.047, "right": 0.952, "bottom": 0.12, "top": 0.948, "wspace": 0.34,
          "hspace": 0.33}
#: The report runs in this process, not on a pool worker beside the plot (the runner's
#: ``REPORT_ON_POOL``): here it reuses the tail fits the compute stage memoised (0.1 s), where
#: a worker fits them afresh and, once the plot is cheaper, finishes after it.
REPORT_ON_POOL = False
#: Per-sample sign statistics of :class:`isostat.lattice.response.ResponseScalingTask` kept.
SIGN_FIELDS = ("force", "sum", "abs", "npos", "nneg", "nzero", "maxneg", "maxpos", "top_npos",
               "top_nneg")

PRESETS = {
    "test": {"identity_size": 8, "identity_weight_disorder": 0.5, "heights": [8, 12, 16],
             "samples": 8, "growth_h_min": 2, "force_size": 20, "depths": [2, 8, 17],
             "force_samples": 6, "q_max": 8.0, "bins": 32, "seed": 7},
    "quick": {"identity_size": 32, "identity_weight_disorder": 0.5,
              "heights": [12, 24, 50, 100, 200, 400], "samples": 300, "growth_h_min": 20,
              "force_size": 400, "depths": [10, 50, 100, 397], "force_samples": 20,
              "q_max": 15.0, "bins": 60, "seed": 7},
    "paper": {"identity_size": 64, "identity_weight_disorder": 0.5,
              "heights": [12, 24, 50, 100, 200, 400, 700], "samples": 2000, "growth_h_min": 50,
              "force_size": 1000, "depths": [10, 30, 100, 300, 997], "force_samples": 100,
              "q_max": 20.0, "bins": 80, "seed": 7},
    "large": {"identity_size": 100, "identity_weight_disorder": 0.5,
              "heights": [12, 24, 50, 100, 200, 400, 700, 1000], "samples": 4000,
              "growth_h_min": 100, "force_size": 2000, "depths": [10, 30, 100, 300, 1000, 1997],
              "force_samples": 100, "q_max": 25.0, "bins": 100, "seed": 7},
}


# --------------------------------------------------------------------------- compute


def compute(params: dict, workdir: Path, log=print) -> None:
    import time

    t0 = time.perf_counter()
    L = params["identity_size"]
    # A run of this compute: the panels painted early (below) belong to it alone.
    run = object()
    # (a) is one constructed network per weight law (not an ensemble), computed here while
    # (b)-(d), one ResponseScalingTask ensemble per height (its per-sample record holds the
    # sign statistics too, so every realisation is generated and solved once), and the
    # independent (e)-(f) share the command's pool at once.  Where the runner's plot thread
    # plots beside the computes, panels (a) and (e)-(f) are handed to it as soon as their
    # data are final (:func:`_paint_early`), and painted while the pool computes (b)-(d).
    (ri, ri_unit), sc, fd = concurrently(
        partial(_identities_then_paint, params, workdir, run),
        partial(mean_response_scaling, params["heights"], params["samples"], params["seed"],
                growth_h_min=params["growth_h_min"], resume_dir=workdir / "runs" / "scaling"),
        partial(_forces_and_tails, params, workdir / "runs" / "forces", workdir, run))
    log(f"    identity on {L} x {L}: {ri.n_bonds} bonds, max rel. deviation "
        f"{ri.max_rel_deviation:.2g}")
    arrays = _identity_arrays(ri, ri_unit)
    log(f"    <δy> vs H: exponent {sc.fit.exponent:.3f} ± {sc.fit.exponent_se:.3f}")
    arrays.update({"heights": sc.heights, "sc_mean": sc.mean, "sc_mean_se": sc.mean_se,
                   "sc_mean_force": sc.mean_force, "sc_mean_cone": sc.mean_cone_sites,
                   "sc_top_mean": sc.top_layer_mean, "sc_top_se": sc.top_layer_se})
    for H, lm, m2, m2se, typ, typse, rec in zip(sc.heights, sc.layer_mean,
                                               sc.layer_second_moment, sc.layer_m2_se,
                                               sc.layer_log10_typical,
                                               sc.layer_log10_typical_se, sc.records):
        arrays[f"layer_mean_H{H}"] = lm
        arrays[f"layer_m2_H{H}"] = m2
        arrays[f"layer_m2_se_H{H}"] = m2se
        arrays[f"layer_typ_H{H}"] = typ
        arrays[f"layer_typ_se_H{H}"] = typse
        for key in SIGN_FIELDS:
            arrays[f"sg_{key}_H{H}"] = rec[key]

    arrays.update(_force_arrays(fd))
    meta = {**params, "apex_row": sc.apex_row, "scaling": sc.summary(),
            "identity": _identity_meta(ri, ri_unit), "seconds": time.perf_counter() - t0}
    save_data(workdir, arrays, meta)


def _identity_arrays(ri, ri_unit) -> dict:
    """The arrays of panel (a)'s two identities, as ``data.npz`` keeps them."""
    return {"id_force": ri.force, "id_vw": ri.virtual_work, "id_scale": ri.scale,
            "id_unit_force": ri_unit.force, "id_unit_vw": ri_unit.virtual_work}


def _identity_meta(ri, ri_unit) -> dict:
    return {"n_bonds": ri.n_bonds, "max_abs_deviation": ri.max_abs_deviation,
            "max_rel_deviation": ri.max_rel_deviation, "exact_matches": ri.exact_matches,
            "unit_n_bonds": ri_unit.n_bonds, "unit_max_abs_deviation": ri_unit.max_abs_deviation,
            "unit_exact_matches": ri_unit.exact_matches}


def _force_arrays(fd) -> dict:
    """The arrays of panels (e)-(f)'s force distribution, as ``data.npz`` keeps them."""
    out = {"fd_depths": fd.depths, "fd_edges": fd.edges, "fd_density": fd.density,
           "fd_overflow": fd.overflow, "fd_zero": fd.zero_fraction,
           "fd_mean_force": fd.mean_force, "fd_sample_counts": fd.sample_counts}
    for j, q in enumerate(fd.q):
        out[f"fd_q{j}"] = q
    return out


def _as_saved(arrays: dict, meta: dict) -> tuple[dict, dict]:
    """``(arrays, meta)`` as :func:`load_data` reads them back after :func:`save_data`
    (arrays through ``np.asarray``, the meta through JSON)."""
    return {k: np.asarray(v) for k, v in arrays.items()}, jsonable(meta)


def _identities_then_paint(params: dict, workdir: Path, run) -> tuple:
    """:func:`_identities`, then panel (a) handed to the plot thread (if any)."""
    ri, ri_unit = _identities(params["identity_size"], params["seed"],
                              params["identity_weight_disorder"])
    paint_early(_paint_early, workdir, run, "identity", *_as_saved(
        _identity_arrays(ri, ri_unit),
        {"identity": _identity_meta(ri, ri_unit), "identity_size": params["identity_size"],
         "identity_weight_disorder": params["identity_weight_disorder"]}))
    return ri, ri_unit


def _forces_and_tails(params: dict, resume_dir: Path, workdir: Path | None = None, run=None):
    """Panels (e)-(f)'s force distribution, then its tail fits (memoised for the plot and
    the report of this run, see :func:`_tail_fits`).

    Fitted here, in the compute stage, so that on a shared pool they run while the other
    ensembles of the figure still compute, instead of in the serial plot stage.  The fits
    see the very arrays the plot stage loads back (``data.npz`` keeps dtypes and values), so
    the memo's digest is the same and the numbers are those of fitting in the plot.
    """
    fd = force_distribution(params["force_size"], params["force_size"], params["depths"],
                            params["force_samples"], params["seed"], q_min=Q_MIN,
                            bins=params["bins"], q_max=params["q_max"], resume_dir=resume_dir)
    _tail_fits(_tail_arrays(fd), None)
    if workdir is not None:
        paint_early(_paint_early, workdir, run, "forces", *_as_saved(
            _force_arrays(fd), {k: params[k] for k in ("force_size", "force_samples")}))
    return fd


def _tail_arrays(fd) -> dict:
    """The arrays of a force distribution that the tail fits read, as ``save_data`` keeps
    them."""
    out = {"fd_depths": np.asarray(fd.depths), "fd_sample_counts": np.asarray(fd.sample_counts)}
    for j, q in enumerate(fd.q):
        out[f"fd_q{j}"] = np.asarray(q)
    return out


def _identities(size: int, seed: int, weight_disorder: float) -> tuple:
    """Panel (a): the identity on one network with random weights and one with unit weights."""
    net = generate_network(size, size, seed=seed, weight_disorder=weight_disorder)
    return (response_identity(net), response_identity(generate_network(size, size, seed=seed)))


# --------------------------------------------------------------------------- analysis


def _per_realisation(a, j: int) -> list:
    """The values ``fd_q{j}`` split by realisation (sample order)."""
    q = a[f"fd_q{j}"]
    counts = np.asarray(a["fd_sample_counts"])[:, j]
    return np.split(q, np.cumsum(counts)[:-1])


#: The last tail fits, keyed by a digest of the data they were fitted to: the plot and the
#: report of one run fit the same data (a jackknife of nonlinear fits, about half a second),
#: so the second gets the first's results.
_TAIL_FITS: dict = {}


def _tail_fits(a, m) -> list[dict]:
    """Tail fits at each depth with jackknife errors over groups of realisations (memoised
    on the data: the same arrays give the same fits, computed once)."""
    h = hashlib.blake2b(digest_size=16)
    for k in ["fd_depths", "fd_sample_counts",
              *(f"fd_q{j}" for j in range(len(a["fd_depths"])))]:
        v = np.ascontiguousarray(a[k])
        h.update(f"{k}:{v.dtype.str}:{v.shape}".encode())
        h.update(v.tobytes())
    key = h.hexdigest()
    if key not in _TAIL_FITS:
        _TAIL_FITS.clear()
        _TAIL_FITS[key] = _fit_tails(a)
    return _TAIL_FITS[key]


def _fit_tails(a) -> list[dict]:
    out = []
    for j, d in enumerate(a["fd_depths"]):
        q = a[f"fd_q{j}"]
        t = fit_tail(q, Q_MIN)
        parts = _per_realisation(a, j)

        def stat(ps):
            try:
                tf = fit_tail(np.concatenate(ps), Q_MIN)
            except ValueError:
                return np.array([math.nan, math.nan])
            return np.array([tf.stretch_beta, tf.exp_scale])

        jk = jackknife(stat, parts, groups=JACKKNIFE_GROUPS)
        beta_se, scale_se = (float(e) for e in np.broadcast_to(jk.err, (2,)))
        jv = jackknife(lambda ps: float(np.var(np.concatenate(ps))), parts,
                       groups=JACKKNIFE_GROUPS)
        out.append({"depth": int(d), "fit": t, "beta_se": beta_se, "scale_se": scale_se,
                    "var": float(np.var(q)), "var_se": jv.err, "max": float(np.max(q)),
                    "n": len(q), "realisations": len(parts)})
    return out


def _scaling(a, m):
    """Per-height cone means, the trusted heights and the power-law fit over them."""
    H = np.asarray(a["heights"], dtype=float)
    rounding = np.array([np.max(np.abs(a[f"sg_sum_H{h}"] - a[f"sg_force_H{h}"]))
                         / max(float(np.mean(a[f"sg_force_H{h}"])), 1e-300)
                         for h in a["heights"]])
    trusted = rounding < TRUST_ROUNDING
    fit = None
    if trusted.sum() >= 2:
        fit = power_law_fit(H[trusted], a["sc_mean"][trusted], a["sc_mean_se"][trusted])
    return H, rounding, trusted, fit


def _instability(a, h):
    """Critical single-site overload ``w_c = f_b / max(-δy_i)`` per sample (units of w)."""
    return bond_critical_overload(a[f"sg_force_H{h}"], a[f"sg_maxneg_H{h}"])


def _median_interval(a, h) -> tuple[float, float]:
    """±1σ bootstrap interval (over realisations) of the median positive ``w_c`` at ``h``."""
    wc, _ = _instability(a, h)

    def med(w):
        w = w[np.isfinite(w) & (w > 0)]
        return float(np.median(w)) if w.size else math.nan

    if not np.isfinite(med(wc)):
        return math.nan, math.nan
    b = bootstrap(med, wc, n_boot=N_BOOT, seed=BOOT_SEED)
    return float(b.low), float(b.high)


def _density_errors(a, j: int) -> np.ndarray:
    """±1 s.e. of ``fd_density[j]`` from the scatter of the realisations' own histograms."""
    edges = a["fd_edges"]
    parts = _per_realisation(a, j)
    c = np.array([np.histogram(p, bins=edges)[0] for p in parts], dtype=float)
    if len(parts) < 2:
        return np.zeros(len(edges) - 1)
    total = float(sum(len(p) for p in parts))
    return pooled_count_error(c) / (total * np.diff(edges))


# --------------------------------------------------------------------------- plot


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    plt = pyplot()
    early = _take_early(workdir, a, m)
    if early is None:
        fig, axs = _new_figure(plt)
        painting, painted = None, ()
    else:
        fig, axs, painting, painted = early
    if "identity" not in painted:
        _panel_identity(axs, a, m)
    _panels_scaling(plt, axs, a, m)
    if "forces" not in painted:
        _panels_forces(plt, axs, a, m)
    plain_log_labels(fig)      # tick labels of the log axes without mathtext
    return save_figure(fig, workdir, layout=LAYOUT, painting=painting)


def _new_figure(plt):
    """The figure and its axes, laid out at once (:data:`LAYOUT`): the axes then hold the
    same positions, to the last bit, whether their panels are painted early or not."""
    fig, axs = plt.subplots(2, 3, figsize=(16, 9.5))
    fig.subplots_adjust(**LAYOUT)
    return fig, axs


def _cmap(plt):
    viridis = plt.get_cmap("viridis")

    def cmap(x):
        return viridis(0.85 * x)    # the palest yellow is unreadable on white
    return cmap


#: Panels painted early, by figure directory: ``{"run", "fig", "axs", "painting", "painted":
#: {group: (array keys, meta keys, their data_digest)}}`` (:func:`_paint_early`); only the
#: plot thread touches it.
_EARLY: dict = {}


def _paint_early(workdir: Path, run, group: str, a: dict, m: dict) -> None:
    """On the runner's plot thread, during the compute of run ``run``: paint the panels of
    ``group`` ("identity": (a); "forces": (e), (f)) from ``a`` and ``m`` (this compute's
    results as :func:`load_data` will read them) onto the figure of ``workdir``, created
    and laid out by the first group (:class:`isostat.figures._style.Painting`).  The plot
    stage paints the rest onto it (:func:`_take_early`).  A failure leaves no early figure
    (the plot stage then draws every panel)."""
    key = str(workdir)
    state = _EARLY.get(key)
    if state is not None and state["run"] is not run:        # a stale figure: drop it
        _drop_early(key)
        state = None
    if state is not None and state.get("failed"):
        return
    try:
        if state is None:
            plt = pyplot()
            fig, axs = _new_figure(plt)
            state = _EARLY[key] = {"run": run, "fig": fig, "axs": axs, "painted": {},
                                   "painting": Painting(fig, LAYOUT)}
        axs = state["axs"]
        if group == "identity":
            panels = _panel_identity(axs, a, m)
        else:
            panels = _panels_forces(pyplot(), axs, a, m)
        plain_log_labels(state["fig"])
        state["painting"].paint(panels)
        # what the panels were drawn from: the keys and their digest (checked by _take_early)
        state["painted"][group] = (tuple(a), tuple(m), data_digest(a, m))
    except Exception:
        _drop_early(key)
        _EARLY[key] = {"run": run, "failed": True}


def _drop_early(key: str) -> None:
    state = _EARLY.pop(key, None)
    if state is not None and "fig" in state:
        pyplot().close(state["fig"])


def _take_early(workdir: Path, a: dict, m: dict):
    """``(fig, axs, painting, painted groups)`` painted early for ``workdir`` from exactly
    these data (every array bit for bit, the meta as read), or ``None`` (none, or of other
    data: dropped)."""
    key = str(workdir)
    state = _EARLY.get(key)
    if state is None or "fig" not in state:
        _EARLY.pop(key, None)
        return None
    for keys_a, keys_m, digest in state["painted"].values():
        same = (all(k in a for k in keys_a) and all(k in m for k in keys_m)
                and data_digest({k: a[k] for k in keys_a}, {k: m[k] for k in keys_m}) == digest)
        if not same:
            _drop_early(key)
            return None
    del _EARLY[key]
    return state["fig"], state["axs"], state["painting"], set(state["painted"])


def _panel_identity(axs, a, m) -> list:
    """Panel (a): the identity on one network per weight law; its axes."""
    ax = axs[0][0]
    f, vw = a["id_force"], a["id_vw"]
    idm = m["identity"]
    ax.plot([0, f.max() * 1.05], [0, f.max() * 1.05], "-", color="0.6", lw=1, label="y = x")
    ax.scatter(vw, f, s=8, color="C0", alpha=0.7,
               label=f"{idm['n_bonds']} bonds, random weights "
                     f"(±{m['identity_weight_disorder']:g})")
    ax.set_xlabel(r"$\sum_i W_i\,\delta y_i^{(b)}$ per unit stretch of $b$  (units of w)")
    ax.set_ylabel(r"bond force $f_b$ from the top-down solve (units of w)")
    ax.set_title(f"(a) identity f_b = Σ W δy on {m['identity_size']}×{m['identity_size']}: "
                 f"max |dev| = {idm['max_abs_deviation']:.1e}\n(relative "
                 f"{idm['max_rel_deviation']:.1e}; unit weights: {idm['unit_exact_matches']}/"
                 f"{idm['unit_n_bonds']} bit-identical)", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    note_samples(ax, "one network per weight law (exact check, no ensemble)")
    return [ax]


def _panels_scaling(plt, axs, a, m) -> None:
    """Panels (b)-(d): the response's scaling with H and per layer, the instability."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    (_, bx, cx), (dx, _, _) = axs
    n = int(m["samples"])
    # (b) <δy> vs H
    H, rounding, trusted, fit = _scaling(a, m)
    mean, se = a["sc_mean"], a["sc_mean_se"]
    pos = mean > 0
    bx.errorbar(H[pos & trusted], mean[pos & trusted], yerr=se[pos & trusted], fmt="o",
                color="C0", capsize=3, label=r"$\langle\delta y^{(b)}\rangle$ over the cone")
    if (pos & ~trusted).any():
        bx.errorbar(H[pos & ~trusted], mean[pos & ~trusted], yerr=se[pos & ~trusted], fmt="o",
                    mfc="none", color="0.5", capsize=3,
                    label="float64 sum cannot resolve f_b (not fitted)")
    bx.plot(H, a["sc_mean_force"] / a["sc_mean_cone"], "+", color="C3", ms=14, mew=1.5,
            zorder=5, label=r"$\langle f_b\rangle / N_{\rm cone}$ (identity, unit weights)")
    hh = np.geomspace(H.min(), H.max(), 50)
    if fit is not None:
        bx.plot(hh, fit.prefactor * hh ** fit.exponent, "-", color="C0",
                label=f"fit: exponent {fit.exponent:.3f} ± {fit.exponent_se:.3f}")
    ref = mean[trusted & pos][-1] * H[trusted & pos][-1] if (trusted & pos).any() else 1.0
    bx.plot(hh, ref / hh, "k:", label=r"paper: $\propto H^{-1}$")
    bx.set_xscale("log")
    bx.set_yscale("log")
    bx.set_xticks(H)
    bx.xaxis.set_major_formatter(ScalarFormatter())
    bx.xaxis.set_minor_formatter(NullFormatter())
    bx.set_xlabel("system height H (rows; W = H)")
    bx.set_ylabel(r"$\langle\delta y^{(b)}\rangle$  (units of the stretch ε)")
    bx.set_title(f"(b) mean response to a unit stretch of a bottom bond\n"
                 f"({m['samples']} samples per H)", fontsize=9)
    bx.legend(fontsize=8, loc="lower left")
    note_samples(bx, f"n = {n} realisations per H", loc="upper right")

    # (c) second moment per layer
    sc = m["scaling"]
    cmap = _cmap(plt)
    for k, h in enumerate(a["heights"]):
        c = cmap(k / max(1, len(H) - 1))
        m2 = a[f"layer_m2_H{h}"]
        m2se = a[f"layer_m2_se_H{h}"]
        typ = a[f"layer_typ_H{h}"]
        typse = np.nan_to_num(a[f"layer_typ_se_H{h}"])
        ok = m2 > 0
        x = np.arange(len(m2))
        cx.semilogy(x[ok], m2[ok], "-", color=c, lw=1.2, label=f"H = {h}")
        lo = np.where(m2 - m2se > 0, m2 - m2se, m2 / 10)
        cx.fill_between(x[ok], lo[ok], (m2 + m2se)[ok], color=c, alpha=0.2, lw=0)
        cx.semilogy(x, 10.0 ** typ, "--", color=c, lw=0.9)
        cx.fill_between(x, 10.0 ** (typ - typse), 10.0 ** (typ + typse), color=c, alpha=0.12,
                        lw=0)
    cx.plot([], [], "k-", label=r"$\langle\delta y^2\rangle_h$")
    cx.plot([], [], "k--", label=r"typical $10^{\langle\log_{10}\overline{\delta y^2}\rangle}$")
    cx.set_xlabel("h (rows above the stretched bond)")
    cx.set_ylabel(r"second moment of $\delta y$ in layer h  (units of ε²)")
    cx.set_title(f"(c) second moment per layer: log10 slope "
                 f"{sc['second_moment_growth_log10_per_layer']:.4f} ± "
                 f"{sc['second_moment_growth_se']:.4f} per row\n(typical "
                 f"{sc['typical_second_moment_growth_log10_per_layer']:.4f} ± "
                 f"{sc['typical_second_moment_growth_se']:.4f}; H = {int(H[-1])}, "
                 f"h ≥ {m['growth_h_min']})", fontsize=9)
    cx.legend(fontsize=7, ncol=2, loc="upper left")
    note_samples(cx, f"n = {n} realisations per H; bands ±1 s.e.")

    # (d) instability: critical single-site overload
    med, q1, q3, frac, med_lo, med_hi = [], [], [], [], [], []
    for h in a["heights"]:
        wc, has = _instability(a, h)
        fin = wc[np.isfinite(wc)]
        pos_wc = fin[fin > 0]
        if pos_wc.size:
            med.append(np.median(pos_wc))
            q1.append(np.quantile(pos_wc, 0.25))
            q3.append(np.quantile(pos_wc, 0.75))
        else:
            for lst in (med, q1, q3):
                lst.append(np.nan)
        lo, hi = _median_interval(a, h)
        med_lo.append(lo)
        med_hi.append(hi)
        frac.append(float(np.mean(wc < 1.0)))
    med, q1, q3 = map(np.array, (med, q1, q3))
    dx.fill_between(H, q1, q3, color="C3", alpha=0.25, label="quartiles over samples")
    yerr = np.array([np.nan_to_num(med - np.array(med_lo)), np.nan_to_num(np.array(med_hi)
                                                                            - med)])
    dx.errorbar(H, med, yerr=np.maximum(yerr, 0), fmt="o-", color="C3", capsize=3,
                label=r"median $w_c = f_b / \max_i(-\delta y_i^{(b)})$ (±1σ bootstrap)")
    dx.set_yscale("log")
    dx.axhline(1.0, color="k", lw=0.8, ls=":", label="one grain weight")
    # the share of samples with w_c < w on its own axis (labels beside the markers sat on
    # the neighbouring markers at H = 12, 24, 50)
    sx = dx.twinx()
    sx.plot(H, 100 * np.asarray(frac), "D--", color="0.35", ms=4, lw=0.9, mfc="white",
            label="share of samples with $w_c < w$ (right axis)")
    sx.set_ylim(0, 100)
    sx.set_ylabel("share of samples with $w_c < w$ (%)", color="0.35")
    sx.grid(False)
    dx.set_xlabel("system height H (rows)")
    dx.set_ylabel(r"overload at one site making $b$ tensile, $w_c$  (units of w)")
    dx.set_title("(d) instability: smallest single-site overload that makes the stretched\n"
                 "bond tensile (linear response)", fontsize=9)
    h1, l1 = dx.get_legend_handles_labels()
    h2, l2 = sx.get_legend_handles_labels()
    # below the panel: inside, every corner holds data of one axis or the other
    sx.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14),
              ncol=2, frameon=False)
    note_samples(dx, f"n = {n} realisations per H", loc="upper right")


def _panels_forces(plt, axs, a, m) -> list:
    """Panels (e)-(f): the bond-force distribution and its tail's shape versus depth; their
    axes (the twin of (f) last)."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    _, (_, ex, fx) = axs
    cmap = _cmap(plt)
    # (e) P(f / <f>)
    tails = _tail_fits(a, m)
    edges = a["fd_edges"]
    centres = 0.5 * (edges[1:] + edges[:-1])
    for j, t in enumerate(tails):
        c = cmap(j / max(1, len(tails) - 1))
        p = a["fd_density"][j]
        nz = p > 0
        perr = _density_errors(a, j)
        ex.errorbar(centres[nz], p[nz], yerr=np.minimum(perr[nz], 0.999 * p[nz]), fmt="o-",
                    ms=3, lw=1.0, color=c, capsize=1.5, elinewidth=0.6,
                    label=f"depth {t['depth']} (⟨f⟩ = {a['fd_mean_force'][j]:.3g} w)")
        ex.set_yscale("log")
        tf = t["fit"]
        qq = np.linspace(tf.q_min, edges[-1], 40)
        ex.semilogy(qq, tf.tail_fraction / tf.exp_scale * np.exp(-(qq - tf.q_min) / tf.exp_scale),
                    "--", color=c, lw=0.9)
    ex.plot([], [], "k--", label=r"exponential tail fit, $q \geq 1$")
    ex.set_ylim(bottom=max(0.3 / (len(a["fd_q0"]) * (edges[1] - edges[0])), 1e-7))
    ex.set_xlabel(r"normalised bond force $q = f / \langle f\rangle_{\rm depth}$")
    ex.set_ylabel(r"$P(q)$  (per unit q)")
    ex.set_title(f"(e) bond-force distribution, {m['force_size']}×{m['force_size']}, "
                 f"{m['force_samples']} samples", fontsize=9)
    ex.legend(fontsize=7)
    note_samples(ex, f"n = {m['force_samples']} realisations; error bars ±1 s.e. over "
                     "realisations", loc="lower left")

    # (f) tail shape vs depth
    d = np.array([t["depth"] for t in tails], dtype=float)
    beta = np.array([t["fit"].stretch_beta for t in tails])
    bse = np.array([t["beta_se"] for t in tails])
    fx.errorbar(d, beta, yerr=np.nan_to_num(bse), fmt="o-", color="C0", capsize=3,
                label=r"stretched-exp. exponent $\beta$: $S(q) \propto e^{-(q/s)^\beta}$, $q\geq1$")
    fx.axhline(1.0, color="C3", ls=":", label="β = 1: exponential (paper's intro)")
    fx.axhline(2.0, color="C2", ls=":", label="β = 2: Gaussian")
    fx.set_xscale("log")
    fx.set_xlabel("depth below the top (rows)")
    fx.set_ylabel(r"tail exponent $\beta$")
    fx2 = fx.twinx()
    fx2.errorbar(d, [t["var"] for t in tails], yerr=np.nan_to_num([t["var_se"] for t in tails]),
                 fmt="s--", color="C1", capsize=3, label="variance of q (jackknife errors)")
    fx2.set_ylabel("variance of q = f/<f>", color="C1")
    fx2.grid(False)
    fx.set_title("(f) shape (β) and width of P(q) versus depth (jackknife errors over "
                 "realisations)",
                 fontsize=9)
    fx.set_xticks(d)
    fx.xaxis.set_major_formatter(ScalarFormatter())
    fx.xaxis.set_minor_formatter(NullFormatter())
    l1, l2 = fx.get_legend_handles_labels(), fx2.get_legend_handles_labels()
    # the ensemble size in the legend's title: a corner box sat on the first marker
    fx.legend(l1[0] + l2[0], l1[1] + l2[1], fontsize=7, loc="upper center", title_fontsize=7,
              title=f"n = {m['force_samples']} realisations; jackknife over "
                    f"{JACKKNIFE_GROUPS} groups of them")
    fx.set_ylim(0, max(2.6, float(np.nanmax(beta + np.nan_to_num(bse))) + 0.3))
    return [ex, fx, fx2]


# --------------------------------------------------------------------------- report


def report(workdir: Path):
    a, m = load_data(workdir)
    return build_report(a, m)


def build_report(a, m):
    """The :class:`isostat.figures.claims.FigureReport` of the data ``a``, ``m`` (as saved)."""
    M = C.Measured
    S = C.Sentence
    n = int(m["samples"])
    nf = int(m["force_samples"])
    idm = m["identity"]
    sc = m["scaling"]
    H, rounding, trusted, fit = _scaling(a, m)
    Htop = int(a["heights"][-1])
    H0 = int(a["heights"][0])
    tails = _tail_fits(a, m)
    deep, first = tails[-1], tails[0]

    # (1) identity: bit-exact with unit weights, to rounding with random weights
    c_exact = C.Claim.judged(
        "identity_exact", "f_b = Σ_i W_i δy_i^(b) exactly in an isostatic network (eq. 'sum'): "
        "the displacement field of a unit stretch of b is the response function of f_b",
        (M(f"share of bonds with f_b and Σ W δy bit-for-bit equal, unit weights, "
           f"{m['identity_size']}×{m['identity_size']} ({idm['unit_exact_matches']} of "
           f"{idm['unit_n_bonds']})", idm["unit_exact_matches"] / max(idm["unit_n_bonds"], 1),
           digits=4),),
        C.fraction_holds(idm["unit_exact_matches"], idm["unit_n_bonds"], what="bonds"))
    c_round = C.Claim.judged(
        "identity_rounding", "The same identity with random weights (holds to float64 "
        "rounding: the quantities are no longer dyadic rationals)",
        (M("max |f_b − Σ W δy| / Σ |W δy|, random weights", idm["max_rel_deviation"],
           digits=1),
         M("max |f_b − Σ W δy|", idm["max_abs_deviation"], unit="w", digits=1)),
        C.at_most(idm["max_rel_deviation"], math.nan, IDENTITY_REL_TOL, digits=1))

    # (2) <δy> ~ 1/H
    if fit is None:
        j_mean = C.not_comparable("fewer than two heights where float64 resolves f_b")
        mean_m = (M("exponent", math.nan, samples=n),)
    else:
        used = [int(h) for h in H[trusted]]
        j_mean = C.within(fit.exponent, fit.exponent_se, -1.0)
        j_mean = C.Judgement(j_mean.verdict, j_mean.rule,
                             j_mean.reason + f"; H = {used[0]}…{used[-1]}, χ²/dof "
                                             f"{fit.chi2_dof:.2g}")
        mean_m = (M("exponent of <δy^(b)>_H", fit.exponent, fit.exponent_se, n),
                  M(f"<f_b> at H = {H0}", a["sc_mean_force"][0], samples=n, unit="w"),
                  M(f"<f_b> at H = {Htop}", a["sc_mean_force"][-1], samples=n, unit="w"))
    c_mean = C.Claim.judged("mean_inverse_H", "<δy^(b)>_H ~ H^-1 (eq. 'deltav': <f_b> grows "
                            "linearly with depth and Σ_i W_i <δy_i> = <f_b>)", mean_m, j_mean)

    # (3) second moment grows exponentially
    g, gse = sc["second_moment_growth_log10_per_layer"], sc["second_moment_growth_se"]
    gt = sc["typical_second_moment_growth_log10_per_layer"]
    gtse = sc["typical_second_moment_growth_se"]
    c_m2 = C.Claim.judged(
        "second_moment_growth", "The second moment of P_H(δy) diverges as exp(H)",
        (M(f"d <log10 δy²>_h / dh (typical), H = {Htop}, h ≥ {m['growth_h_min']}", gt, gtse,
           n, "per row", 4),
         M("d log10 <δy²>_h / dh", g, gse, n, "per row", 4)),
        C.at_least(gt, gtse, 0.0, digits=4))

    # (4) symmetry of P_H(δy)
    npos = np.asarray(a[f"sg_npos_H{Htop}"], dtype=float)
    nneg = np.asarray(a[f"sg_nneg_H{Htop}"], dtype=float)
    nzero = np.asarray(a[f"sg_nzero_H{Htop}"], dtype=float)

    def imbalance(p, q):
        tot = p.sum() + q.sum()
        return abs(p.sum() / tot - 0.5) if tot else math.nan

    def share(p, q):
        tot = p.sum() + q.sum()
        return p.sum() / tot if tot else math.nan

    b_imb = bootstrap(imbalance, npos, nneg, n_boot=N_BOOT, seed=BOOT_SEED)
    b_share = bootstrap(share, npos, nneg, n_boot=N_BOOT, seed=BOOT_SEED)
    moving = npos.sum() + nneg.sum()
    still = nzero.sum() / max(moving + nzero.sum(), 1)
    c_sym = C.Claim.judged(
        "symmetric", "First moment → 0 while the second diverges, so P_H(δy) is approximately "
        "symmetric (large positive and negative δy equally likely)",
        (M(f"share of moving cone sites with δy > 0, H = {Htop}", float(b_share.value),
           float(b_share.err), n, digits=4),
         M("|share − 1/2|", float(b_imb.value), float(b_imb.err), n, digits=4)),
        C.at_most(float(b_imb.value), float(b_imb.err), SYMMETRY_TOLERANCE, digits=4))

    # (5) instability
    wc, has = _instability(a, Htop)
    frac_neg = float(has.mean())
    frac_neg_se = float(math.sqrt(frac_neg * (1 - frac_neg) / max(len(has) - 1, 1)))
    frac_small = float(np.mean(wc < 1.0))
    c_neg = C.Claim.judged(
        "negative_response", "A positive overload at a random site often produces a negative "
        "stress change on a bond (negative response function): isostatic packings are "
        "unstable",
        (M(f"share of stretched bonds with some δy_i < 0 in the cone, H = {Htop}", frac_neg,
           frac_neg_se, n),
         M("share of samples where one grain's weight (w_c < w) makes b tensile", frac_small,
           math.sqrt(frac_small * (1 - frac_small) / max(len(wc) - 1, 1)), n)),
        C.at_least(frac_neg, frac_neg_se, 0.5))

    def log_median(w):
        w = w[np.isfinite(w) & (w > 0)]
        return float(np.log10(np.median(w))) if w.size else math.nan

    wc0, _ = _instability(a, H0)
    b_top = bootstrap(log_median, wc, n_boot=N_BOOT, seed=BOOT_SEED)
    b_0 = bootstrap(log_median, wc0, n_boot=N_BOOT, seed=BOOT_SEED)
    c_fall = C.Claim.judged(
        "overload_falls", "The overload needed to make a bond tensile becomes very small in "
        "large systems (the response function is very large)",
        (M(f"log10 median w_c, H = {H0}", float(b_0.value), float(b_0.err), n, "log10 w"),
         M(f"log10 median w_c, H = {Htop}", float(b_top.value), float(b_top.err), n,
           "log10 w")),
        C.ordered([float(b_0.value), float(b_top.value)], [float(b_0.err), float(b_top.err)],
                  increasing=False, labels=[f"H = {H0}", f"H = {Htop}"]))

    # (6) tail of P(f)
    beta, bse = deep["fit"].stretch_beta, deep["beta_se"]
    if math.isfinite(beta) and math.isfinite(bse):
        j_tail = C.within(beta, bse, 1.0)
    else:
        j_tail = C.not_comparable("stretched-exponential fit or its jackknife error not finite")
    c_tail = C.Claim.judged(
        "force_tail", "(introduction) force distributions P(f) decay exponentially for large f "
        "(stretched exponent β = 1)",
        (M(f"β at depth {deep['depth']} (q = f/<f> ≥ {Q_MIN:g})", beta, bse, nf, digits=2),
         M(f"β at depth {first['depth']}", first["fit"].stretch_beta, first["beta_se"], nf,
           digits=2),
         M(f"var(q) at depth {first['depth']}", first["var"], first["var_se"], nf, digits=2),
         M(f"var(q) at depth {deep['depth']}", deep["var"], deep["var_se"], nf, digits=2)),
        j_tail)

    claims = (c_exact, c_round, c_mean, c_m2, c_sym, c_neg, c_fall, c_tail)
    untrusted = [int(h) for h in H[~trusted]]
    zero_frac = float(np.mean(a["fd_zero"]))
    sentences = (
        S("Stretching a bond b by ε and solving the isostatic network bottom-up gives a "
          "displacement field whose weighted sum Σ W_i δy_i is compared with the bond's "
          "compressive force from the independent top-down stress solve."),
        C.says(c_exact,
               yes="With unit weights the two are bit-for-bit equal on every bond ({reason}): "
                   "all quantities are dyadic rationals.",
               partly="", inconclusive="",
               no="With unit weights the two sides are not bit-for-bit equal on every bond "
                  "({reason}).",
               not_comparable="No bond was checked."),
        C.says(c_round,
               yes="With random weights they agree to rounding ({reason}): δy_i^(b) is the "
                   "response of f_b to an overload on site i.",
               partly="", inconclusive="",
               no="With random weights the deviation exceeds rounding ({reason}).",
               not_comparable="The random-weight check is missing."),
        S("Averaged over disorder the cone mean <δy^(b)> is therefore <f_b>/N_cone; <f_b> "
          "grows about linearly with H (the column above the bond) and N_cone as H², which "
          "gives the paper's 1/H."),
        C.says(c_mean,
               yes="The measured exponent is {value:.3f} ± {error:.3f}, the paper's −1 within "
                   "errors ({reason}).",
               partly="",
               inconclusive="The measured exponent is {value:.3f} ± {error:.3f}, between two "
                            "and three standard errors from −1 ({reason}).",
               no="The measured exponent is {value:.3f} ± {error:.3f}, not −1 ({reason}).",
               not_comparable="The exponent cannot be measured ({reason})."),
        C.says(c_m2,
               yes="The second moment grows exponentially: the typical log10 <δy²> by "
                   "{value:.4f} ± {error:.4f} per row, |δy| by half that in decades.",
               partly="",
               inconclusive="The growth of the second moment is not resolved ({reason}).",
               no="The second moment does not grow with h at this size ({reason}).",
               not_comparable="The second moment could not be measured."),
        C.says(c_sym,
               yes=f"The mean is a tiny remainder of large positive and negative responses: "
                   f"the share of δy > 0 among moving sites is within {SYMMETRY_TOLERANCE:g} "
                   "of 1/2 ({reason}).",
               partly="",
               inconclusive="The sign balance is not decided at this ensemble size "
                            "({reason}).",
               no=f"The sign imbalance exceeds {SYMMETRY_TOLERANCE:g} ({{reason}}).",
               not_comparable="No cone site moves."),
        S(f"At H = {Htop}, {100 * still:.0f} % of the cone sites do not move."),
        C.says(c_neg,
               yes="Most stretched bonds have sites of negative response ({reason}), so a "
                   "positive overload there makes the bond's stress fall.",
               partly="",
               inconclusive="The share of bonds with a negative response is not resolved "
                            "from one half ({reason}).",
               no="Fewer than half of the stretched bonds have sites of negative response "
                  "({reason}).",
               not_comparable="No response was measured."),
        C.says(c_fall,
               yes="The single-site overload w_c = f_b / max(−δy) that makes the stretched "
                   f"bond tensile falls from H = {H0} to H = {Htop} ({{reason}}; panel d): "
                   "the isostatic network cannot bear a generic load change without "
                   "rearranging.",
               partly="",
               inconclusive=f"The change of w_c between H = {H0} and H = {Htop} is not "
                            "resolved ({reason}).",
               no=f"w_c does not fall from H = {H0} to H = {Htop} ({{reason}}).",
               not_comparable="w_c could not be measured."),
        S(f"At H = {', '.join(map(str, untrusted))} the float64 sum Σ_cone δy no longer "
          "resolves f_b (terms of order 10^(0.02 H) cancel), so those cone means are shown "
          "but not fitted." if untrusted else ""),
        C.says(c_tail,
               yes="Deep in the pile the tail of P(f/<f>) is exponential ({reason}).",
               partly="",
               inconclusive="Deep in the pile the stretched exponent of the tail of P(f/<f>) "
                            "lies between two and three standard errors from β = 1 "
                            "({reason}).",
               no="The tail of P(f/<f>) is not exponential at these depths ({reason}).",
               not_comparable="The tail shape is not resolved at this size ({reason})."),
        S(f"The distribution normalised at each depth changes with depth: var(q) "
          f"{first['var']:.2f} at depth {first['depth']}, {deep['var']:.2f} at depth "
          f"{deep['depth']}; β {first['fit'].stretch_beta:.2f} → {beta:.2f} (1: exponential, "
          f"2: Gaussian). About {100 * zero_frac:.1f} % of bonds carry exactly zero force "
          "(L/R sites with F_x = 0): a finite weight at f = 0."),
    )
    numbers = {
        "identity_max_abs_deviation": idm["max_abs_deviation"],
        "identity_max_rel_deviation": idm["max_rel_deviation"],
        "identity_unit_exact_fraction": idm["unit_exact_matches"] / max(idm["unit_n_bonds"], 1),
        "mean_exponent": fit.exponent if fit is not None else math.nan,
        "mean_exponent_err": fit.exponent_se if fit is not None else math.nan,
        "mean_exponent_chi2_dof": fit.chi2_dof if fit is not None else math.nan,
        "second_moment_growth_log10_per_row": g, "second_moment_growth_err": gse,
        "typical_second_moment_growth_log10_per_row": gt,
        "typical_second_moment_growth_err": gtse,
        "positive_fraction_top": float(b_share.value),
        "positive_fraction_top_err": float(b_share.err),
        "log10_median_critical_overload_top": float(b_top.value),
        "log10_median_critical_overload_top_err": float(b_top.err),
        "fraction_overload_below_weight_top": frac_small,
        "fraction_with_negative_response_top": frac_neg,
        "tail_beta_deepest": beta, "tail_beta_deepest_err": bse,
        "tail_beta_shallowest": first["fit"].stretch_beta,
        "tail_exp_scale_deepest": deep["fit"].exp_scale,
        "force_variance_deepest": deep["var"], "force_variance_shallowest": first["var"],
        "zero_force_fraction": zero_frac,
    }
    for h, mu, r in zip(a["heights"], a["sc_mean"], rounding):
        numbers[f"mean_dy_H{int(h)}"] = float(mu)
        numbers[f"cone_sum_rounding_H{int(h)}"] = float(r)
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(v)}
    return C.FigureReport(NUMBER, TITLE, claims, sentences, numbers,
                          {"realisations per H": n, "force realisations": nf,
                           "identity networks": 2})


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    parts = [ensemble(ResponseScalingTask(H, H, N_BOUNDARY_ROWS), params["samples"],
                      nbytes=network_bytes(H, H)) for H in params["heights"]]
    Lf = params["force_size"]
    parts.append(ensemble(ForceDistributionTask(Lf, Lf, tuple(params["depths"]), (0,), 0.0),
                          params["force_samples"], nbytes=network_bytes(Lf, Lf)))
    return total(parts)
