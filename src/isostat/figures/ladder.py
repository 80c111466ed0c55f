"""Figure 1 — the one-dimensional toy model (paper Fig. "onedim", model §6): the ladder with
random diagonals, solved exactly, against the paper's mean-field ``ξ ~ O_v^-1/2``."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from isostat.ensemble.engine import current_options, run_ensemble
from isostat.figures import claims as C
from isostat.figures._estimate import ensemble, total
from isostat.figures._style import note_samples, pyplot, save_figure
from isostat.figures.data import load_data, save_data
from isostat.lattice import ladder as lib
from isostat.lattice.ladder import (U_FLOOR, LadderTask, decay_exponent, gap_decay_length,
                                    mean_field_decay_length, summarise_ladder)

NUMBER = 1
NAME = "ladder"
TITLE = "Ladder toy model: decay of induced displacements, exact versus mean field"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Fig. 6 (the ladder toy model)"
PRESETS = {
    "test": {"length": 40, "ov": [0.05, 0.2], "samples": 6, "lengths_ov0": [10, 20],
             "seed": 1},
    "quick": {"length": 400, "ov": [0.01, 0.02, 0.05, 0.1, 0.2, 0.5], "samples": 60,
              "lengths_ov0": [10, 20, 50, 100, 200], "seed": 1},
    "paper": {"length": 2000, "ov": [0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5], "samples": 400,
              "lengths_ov0": [10, 20, 50, 100, 200, 500, 1000], "seed": 1},
    "large": {"length": 10000, "ov": [0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5],
              "samples": 400, "lengths_ov0": [10, 100, 1000, 10000], "seed": 1},
}


#: Samples per checkpoint block of this figure's ensembles: their samples take milliseconds,
#: and with the engine's default (about 64 blocks a run) writing checkpoints would cost more
#: than computing.  Any block size gives the same bits; a kill loses at most one block.
CHECKPOINT_BLOCK = 32


def _checkpoint_options():
    """The command's options (``with engine(...)``) with the fixed checkpoint block size."""
    return replace(current_options(), block_size=CHECKPOINT_BLOCK)


#: D = L at O_v = 0 is exact up to rounding: L unit terms of relative rounding ~eps each.
D_EXACT_RTOL = 1e-12


def compute(params: dict, workdir: Path, log=print) -> None:
    arrays: dict = {}
    meta = dict(params)
    fits, ensembles = [], []
    L, n, seed = params["length"], params["samples"], params["seed"]
    for ov in params["ov"]:
        # One master seed for every O_v: realisation k has nested diagonal sets across O_v
        # (coupled points), so the exponent's error resamples realisations in all of them.
        res = run_ensemble(LadderTask(L, ov), n, seed, resume_dir=workdir / "runs" / f"ov{ov:g}",
                           options=_checkpoint_options())
        ens = summarise_ladder(L, ov, res.data, seed=seed)
        ensembles.append(ens)
        tag = f"ov{ov:g}"
        arrays[f"x_{tag}"] = ens.x
        arrays[f"u_mean_{tag}"] = ens.u_mean
        arrays[f"u_mean_err_{tag}"] = ens.u_mean_stderr
        arrays[f"u_typical_{tag}"] = ens.u_typical
        arrays[f"u_typical_log_err_{tag}"] = ens.u_typical_log_stderr
        fits.append({"ov": ov, "xi_mean": ens.mean_fit.decay_length,
                     "xi_mean_err": ens.mean_fit.uncertainty,
                     "window_mean": list(ens.mean_fit.window),
                     "xi_typical": ens.typical_fit.decay_length,
                     "xi_typical_err": ens.typical_fit.uncertainty,
                     "window_typical": list(ens.typical_fit.window),
                     "xi_mean_field": mean_field_decay_length(ov),
                     "xi_gap": gap_decay_length(ov), "untrusted": ens.untrusted,
                     "max_residual": ens.max_residual, "samples": ens.samples})
        log(f"    O_v = {ov:g}: ξ_mean = {ens.mean_fit.decay_length:.3g}, "
            f"ξ_typ = {ens.typical_fit.decay_length:.3g}")
    meta["fits"] = fits
    for which in ("mean", "typical"):
        ex = decay_exponent(ensembles, which=which, max_ov=EXPONENT_MAX_OV, n_boot=EXPONENT_BOOT,
                            seed=seed)
        meta[f"exponent_{which}"] = {"value": ex.value, "err": ex.err,
                                     "failed": ex.failed, "n_realisations": ex.n_realisations}
    D0 = []
    for Lz in params["lengths_ov0"]:
        # No disorder at O_v = 0 (no diagonals): one realisation is the ensemble.
        res = run_ensemble(LadderTask(Lz, 0.0), 1, seed,
                           resume_dir=workdir / "runs" / f"ov0_L{Lz}")
        D0.append(float(res.data["susceptibility"][0]))
    arrays["lengths_ov0"] = np.array(params["lengths_ov0"])
    arrays["D_ov0"] = np.array(D0)
    save_data(workdir, arrays, meta)


#: Largest O_v in the exponent fit (beyond it the decay length is a few bonds).
EXPONENT_MAX_OV = 0.2
#: Bootstrap replicates of the exponent (its error is then known to ~5 %).
EXPONENT_BOOT = 200


def plot(workdir: Path) -> Path:
    a, m = load_data(workdir)
    plt = pyplot()
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(15, 4.4))
    cmap = plt.get_cmap("plasma")
    fits = m["fits"]
    for k, f in enumerate(fits):
        tag = f"ov{f['ov']:g}"
        c = cmap(k / max(1, len(fits)))
        x = a[f"x_{tag}"]
        mu, se = a[f"u_mean_{tag}"], a[f"u_mean_err_{tag}"]
        # Below U_FLOOR a float64 solve no longer resolves u (rounding, not data).
        ok = mu > U_FLOOR
        ax.semilogy(x[ok], mu[ok], "-", color=c, label=f"$O_v$ = {f['ov']:g}")
        ax.fill_between(x[ok], np.maximum(mu[ok] - se[ok], U_FLOOR), mu[ok] + se[ok],
                        color=c, alpha=0.25, lw=0)
        typ, tse = a[f"u_typical_{tag}"], a[f"u_typical_log_err_{tag}"]
        okt = typ > U_FLOOR
        ax.semilogy(x[okt], typ[okt], "--", color=c, lw=0.8)
        ax.fill_between(x[okt], typ[okt] * np.exp(-tse[okt]), typ[okt] * np.exp(tse[okt]),
                        color=c, alpha=0.15, lw=0)
    ax.set_ylim(U_FLOOR, 2)
    ax.set_xlabel("position x along the ladder (bond lengths)")
    ax.set_ylabel(r"$u(x)/\Delta l$")
    ax.set_title(r"(a) mean $\langle u\rangle$ (solid), typical $e^{\langle\ln u\rangle}$ "
                 "(dashed); bands: ±1 s.e.", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    n = fits[0]["samples"] if fits else 0
    note_samples(ax, f"n = {n} realisations per $O_v$", loc="lower left")
    ov = np.array([f["ov"] for f in fits])
    for key, fmt, label in (("xi_mean", "o", r"$\xi$ from $\langle u\rangle$"),
                            ("xi_typical", "s", r"$\xi$ from $e^{\langle \ln u\rangle}$")):
        y = np.array([f[key] for f in fits])
        e = np.array([f[key + "_err"] for f in fits])
        bx.errorbar(ov, y, yerr=np.where(np.isfinite(e), e, 0.0), fmt=fmt, capsize=2,
                    label=label + " (bootstrap s.e.)")
    grid = np.geomspace(ov.min(), ov.max(), 50)
    bx.plot(grid, [math.sqrt(3 / g) for g in grid], "k-", lw=1,
            label=r"mean field $\xi=(\kappa^2 O_v)^{-1/2}$, $\kappa^2=1/3$")
    bx.plot(grid, [-1 / math.log1p(-g) for g in grid], "k:", lw=1,
            label=r"rare gaps $-1/\ln(1-O_v)$")
    bx.set_xscale("log")
    bx.set_yscale("log")
    bx.set_xlabel(r"density of diagonals $O_v$")
    bx.set_ylabel(r"decay length $\xi$ (bond lengths)")
    bx.set_title(r"(b) $\xi$ against $O_v$")
    bx.legend(fontsize=7, loc="upper right")
    note_samples(bx, f"n = {n} realisations per point", loc="lower left")
    cx.plot(a["lengths_ov0"], a["D_ov0"], "o", label=r"exact, $O_v = 0$")
    cx.plot(a["lengths_ov0"], a["lengths_ov0"], "k:", label=r"$D = L$")
    cx.set_xscale("log")
    cx.set_yscale("log")
    cx.set_xlabel("ladder length L (cells)")
    cx.set_ylabel(r"$D = \sum_i |\delta_i|^2$  ($\Delta l = 1$)")
    cx.set_title(r"(c) $D$ against $L$ at $O_v=0$")
    cx.legend(loc="upper left")
    note_samples(cx, "no disorder at $O_v = 0$: one exact solve per L (no error bar)")
    return save_figure(fig, workdir)


def report(workdir: Path):
    a, m = load_data(workdir)
    fits = m["fits"]
    n = int(fits[0]["samples"]) if fits else 0
    em, et = m["exponent_mean"], m["exponent_typical"]
    L = a["lengths_ov0"].astype(float)
    D = a["D_ov0"]
    n_exact = int(np.sum(np.abs(D - L) <= D_EXACT_RTOL * L))
    untrusted = sum(int(f["untrusted"]) for f in fits)
    window = f"O_v ≤ {EXPONENT_MAX_OV:g}, L = {m['length']}"
    exponent = C.Claim.judged(
        "xi_exponent", "After averaging over disorder u'' = κ² O_v u, so ξ(O_v) ~ O_v^-1/2",
        (C.Measured(f"d ln ξ_mean / d ln O_v ({window})", em["value"], em["err"], n, digits=2),
         C.Measured("d ln ξ_typical / d ln O_v", et["value"], et["err"], n, digits=2)),
        C.within(em["value"], em["err"], -0.5, digits=2))
    by_ov = sorted(fits, key=lambda f: f["ov"])
    diverges = C.Claim.judged(
        "xi_diverges", "ξ diverges as O_v → 0 (O_v = 0 is a critical point)",
        tuple(C.Measured(f"ξ_mean(O_v = {f['ov']:g})", f["xi_mean"], f["xi_mean_err"], n,
                         digits=3) for f in by_ov),
        C.ordered([f["xi_mean"] for f in by_ov], [f["xi_mean_err"] for f in by_ov],
                  increasing=False, labels=[f"{f['ov']:g}" for f in by_ov]))
    linear = C.Claim.judged(
        "D_linear", "At O_v = 0, D diverges linearly with system size",
        tuple(C.Measured(f"D(L = {int(x)})", d, math.nan, 1, digits=6) for x, d in zip(L, D)),
        C.fraction_holds(n_exact, len(L), what=f"lengths with D = L to {D_EXACT_RTOL:g}"))
    solved = C.Claim.judged(
        "solved", "Every realisation is solved to float64 accuracy",
        (C.Measured("untrusted realisations", untrusted, math.nan, n * len(fits), digits=0),
         C.Measured("max relative residual", max(f["max_residual"] for f in fits), math.nan,
                    n * len(fits), digits=1)),
        C.fraction_holds(n * len(fits) - untrusted, n * len(fits), what="realisations"),
        kind="method check")
    claims = (exponent, diverges, linear, solved)
    S = C.Sentence
    sentences = (
        S("The ladder is solved exactly, realisation by realisation, by a sparse direct "
          "solve of its elastic equations (no mean-field step)."),
        C.says(solved, yes="Every realisation is solved to float64 accuracy ({measurement}).",
               partly="", inconclusive="",
               no="Not every realisation was solved to float64 accuracy ({reason}).",
               not_comparable=""),
        S("Each diagonal acts on the horizontal displacement of its top site like an on-site "
          "spring of stiffness κ² = 1/3; replacing the random springs by their average gives "
          "the paper's u'' = κ² O_v u and ξ = (κ² O_v)^-1/2. In the exact model between two "
          "diagonals lie ~1/O_v soft bonds in series, so each diagonal cuts u by a large "
          "factor (typical decay length ~ 1/(O_v ln(1/O_v))), and the mean <u(x)> is carried "
          "by rare realisations with no diagonal over a distance x, probability "
          "(1 - O_v)^x, which points to ξ_mean → -1/ln(1 - O_v) ~ 1/O_v as O_v → 0 (an "
          "argument, drawn dotted in panel b, not fitted"
          + (f"; at O_v = {by_ov[0]['ov']:g} the measured ξ_mean is "
             f"{by_ov[0]['xi_mean']:.3g} against {by_ov[0]['xi_gap']:.3g}: at L = "
             f"{m['length']} the mean levels off near (1 - O_v)^L = "
             f"{(1 - by_ov[0]['ov']) ** m['length']:.2g}, the share of realisations without "
             "any diagonal (u = 1 all along), so it is not one exponential there"
             if by_ov else "") + ")."),
        C.says(diverges,
               yes="ξ grows monotonically as O_v falls ({reason}): O_v = 0 is a critical "
                   "point, as the paper says.",
               partly="ξ grows as O_v falls, but not every step is resolved ({reason}).",
               inconclusive="No step of ξ between neighbouring O_v is resolved beyond two "
                            "errors ({reason}).",
               no="ξ does not grow monotonically as O_v falls ({reason}).",
               not_comparable="ξ is not measured at enough O_v ({reason})."),
        C.says(linear, yes="At O_v = 0 every top site moves by Δl, so D = L exactly: the "
                           "linear divergence the paper states.",
               partly="", inconclusive="",
               no="At O_v = 0, D is not L at every length ({reason}).", not_comparable=""),
        C.says(exponent,
               yes="The effective exponent of ξ_mean is {value:.2f} ± {error:.2f}, "
                   "compatible with the mean-field -1/2.",
               partly="",
               inconclusive="The effective exponent of ξ_mean is {value:.2f} ± {error:.2f}: "
                            "between two and three errors from the mean-field -1/2, so the "
                            "errors do not decide ({reason}).",
               no=f"ξ diverges faster than O_v^-1/2: effective exponents "
                  f"{em['value']:.2f} ± {em['err']:.2f} (mean) and {et['value']:.2f} ± "
                  f"{et['err']:.2f} (typical) over {window}, drifting towards -1 with "
                  "logarithmic corrections as O_v → 0 ({reason}). The mean-field equation "
                  "describes a weakly disordered medium, which this ladder is not; the "
                  "difference is a property of the exact model, not of the solver.",
               not_comparable="The exponent is not measured ({reason})."),
        S(f"Errors are bootstrap standard errors over the {n} realisations per O_v; the "
          "O_v ensembles share their realisations (nested diagonal sets), so the exponent's "
          "error resamples them jointly."),
    )
    numbers = {"xi_mean_exponent": em["value"], "xi_mean_exponent_err": em["err"],
               "xi_typical_exponent": et["value"], "xi_typical_exponent_err": et["err"]}
    for f in fits:
        for key in ("xi_mean", "xi_mean_err", "xi_typical", "xi_typical_err"):
            numbers[f"{key}_ov{f['ov']:g}"] = f[key]
    numbers = {k: float(v) for k, v in numbers.items() if v is not None and math.isfinite(v)}
    return C.FigureReport(NUMBER, TITLE, claims, sentences, numbers,
                          {"realisations per O_v": n,
                           "realisations at O_v = 0 (no disorder)": 1})


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    L, n = params["length"], params["samples"]
    parts = [ensemble(LadderTask(L, ov), n, nbytes=lib.estimated_resources(L, n).bytes)
             for ov in params["ov"]]
    parts += [ensemble(LadderTask(Lz, 0.0), 1, nbytes=lib.estimated_resources(Lz, 1).bytes)
              for Lz in params["lengths_ov0"]]
    return total(parts)
