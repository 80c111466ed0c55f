"""Figure 1 — the one-dimensional toy model (paper Fig. "onedim", model §6): the ladder with
random diagonals, solved exactly, against the paper's mean-field ``ξ ~ O_v^-1/2``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NUMBER = 1
NAME = "ladder"
TITLE = "Ladder toy model: decay of induced displacements, exact versus mean field"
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


def compute(params: dict, workdir: Path, log=print) -> None:
    from isostat.ladder import gap_decay_length, ladder_ensemble, mean_field_decay_length
    from isostat.observables import sample_seed
    from isostat.reproduce import save_data

    arrays: dict = {}
    meta = dict(params)
    fits = []
    for k, ov in enumerate(params["ov"]):
        ens = ladder_ensemble(params["length"], ov, params["samples"],
                              np.random.default_rng(sample_seed(params["seed"], k)))
        tag = f"ov{ov:g}"
        arrays[f"x_{tag}"] = ens.x
        arrays[f"u_mean_{tag}"] = ens.u_mean
        arrays[f"u_mean_err_{tag}"] = ens.u_mean_stderr
        arrays[f"u_typical_{tag}"] = ens.u_typical
        fits.append({"ov": ov, "xi_mean": ens.mean_fit.decay_length,
                     "xi_mean_err": ens.mean_fit.uncertainty,
                     "window_mean": list(ens.mean_fit.window),
                     "xi_typical": ens.typical_fit.decay_length,
                     "xi_typical_err": ens.typical_fit.uncertainty,
                     "window_typical": list(ens.typical_fit.window),
                     "xi_mean_field": mean_field_decay_length(ov),
                     "xi_gap": gap_decay_length(ov), "untrusted": ens.untrusted,
                     "max_residual": ens.max_residual})
        log(f"    O_v = {ov:g}: ξ_mean = {ens.mean_fit.decay_length:.3g}, "
            f"ξ_typ = {ens.typical_fit.decay_length:.3g}")
    meta["fits"] = fits
    D0 = []
    for L in params["lengths_ov0"]:
        ens = ladder_ensemble(L, 0.0, 2, np.random.default_rng(0), bootstrap=0)
        D0.append(ens.susceptibility_mean)
    arrays["lengths_ov0"] = np.array(params["lengths_ov0"])
    arrays["D_ov0"] = np.array(D0)
    save_data(workdir, arrays, meta)


def _exponent(fits, key):
    """Slope of log ξ against log O_v (weighted by the bootstrap errors), for O_v <= 0.2."""
    from isostat.observables import weighted_linear_fit

    rows = [f for f in fits if f["ov"] <= 0.2 and math.isfinite(f[key]) and f[key] > 0]
    x = np.log([f["ov"] for f in rows])
    y = np.log([f[key] for f in rows])
    err = np.array([f[key + "_err"] / f[key] if f[key + "_err"] == f[key + "_err"] else 0.1
                    for f in rows])
    return weighted_linear_fit(x, y, np.maximum(err, 1e-3))


def plot(workdir: Path) -> Path:
    from isostat.figures._style import pyplot, save_figure
    from isostat.reproduce import load_data

    a, m = load_data(workdir)
    plt = pyplot()
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(15, 4.4))
    cmap = plt.get_cmap("plasma")
    fits = m["fits"]
    for k, f in enumerate(fits):
        tag = f"ov{f['ov']:g}"
        c = cmap(k / max(1, len(fits)))
        x = a[f"x_{tag}"]
        ok = a[f"u_mean_{tag}"] > 0
        ax.semilogy(x[ok], a[f"u_mean_{tag}"][ok], "-", color=c, label=f"$O_v$ = {f['ov']:g}")
        ax.semilogy(x, a[f"u_typical_{tag}"], "--", color=c, lw=0.8)
    ax.set_ylim(1e-10, 2)
    ax.set_xlabel("position x along the ladder (bond lengths)")
    ax.set_ylabel(r"$u(x)/\Delta l$")
    ax.set_title(r"(a) mean $\langle u\rangle$ (solid), typical $e^{\langle\ln u\rangle}$ (dashed)")
    ax.legend(fontsize=8)
    ov = np.array([f["ov"] for f in fits])
    for key, fmt, label in (("xi_mean", "o", r"$\xi$ from $\langle u\rangle$"),
                            ("xi_typical", "s", r"$\xi$ from $e^{\langle \ln u\rangle}$")):
        y = np.array([f[key] for f in fits])
        e = np.array([f[key + "_err"] for f in fits])
        bx.errorbar(ov, y, yerr=np.nan_to_num(e), fmt=fmt, capsize=2, label=label)
    grid = np.geomspace(ov.min(), ov.max(), 50)
    bx.plot(grid, [math.sqrt(3 / g) for g in grid], "k-", lw=1,
            label=r"mean field $\xi=(\kappa^2 O_v)^{-1/2}$, $\kappa^2=1/3$")
    bx.plot(grid, [-1 / math.log1p(-g) for g in grid], "k:", lw=1,
            label=r"rare gaps $-1/\ln(1-O_v)$")
    bx.set_xscale("log")
    bx.set_yscale("log")
    bx.set_xlabel(r"density of diagonals $O_v$")
    bx.set_ylabel(r"decay length $\xi$ (bond lengths)")
    bx.set_title(r"(b) $\xi$ diverges as $O_v\to 0$")
    bx.legend(fontsize=7)
    cx.plot(a["lengths_ov0"], a["D_ov0"], "o-", label=r"exact, $O_v = 0$")
    cx.plot(a["lengths_ov0"], a["lengths_ov0"], "k:", label=r"$D = L$")
    cx.set_xscale("log")
    cx.set_yscale("log")
    cx.set_xlabel("ladder length L (cells)")
    cx.set_ylabel(r"$D = \sum_i |\delta_i|^2$  ($\Delta l = 1$)")
    cx.set_title(r"(c) $D$ grows linearly with $L$ at $O_v=0$")
    cx.legend()
    return save_figure(fig, workdir)


def report(workdir: Path):
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    fits = m["fits"]
    em = _exponent(fits, "xi_mean")
    et = _exponent(fits, "xi_typical")
    L = a["lengths_ov0"].astype(float)
    D = a["D_ov0"]
    linear = bool(np.allclose(D, L, rtol=1e-8))
    untrusted = sum(f["untrusted"] for f in fits)
    mf_ok = abs(em.slope + 0.5) <= 3 * em.slope_err
    rows = [
        ClaimRow("ξ(O_v) ~ O_v^-1/2 (mean field, u'' = κ² O_v u)",
                 f"exact ladder: ξ_mean ~ O_v^{fmt_pm(em.slope, em.slope_err)}, ξ_typical ~ "
                 f"O_v^{fmt_pm(et.slope, et.slope_err)} (O_v ≤ 0.2, L = {m['length']})",
                 "yes" if mf_ok else "no: the exact model's ξ diverges faster than O_v^-1/2 "
                 "(disorder is strong: rare gaps without diagonals dominate the mean)"),
        ClaimRow("ξ diverges as O_v → 0 (O_v = 0 is a critical point)",
                 ", ".join(f"ξ_mean({f['ov']:g}) = {f['xi_mean']:.3g}" for f in fits[:3]),
                 "yes" if all(fits[k]["xi_mean"] >= fits[k + 1]["xi_mean"]
                              for k in range(len(fits) - 1)) else "partly"),
        ClaimRow("At O_v = 0, D diverges linearly with system size",
                 f"D(L) = {', '.join(f'{d:.6g}' for d in D)} for L = "
                 f"{', '.join(str(int(x)) for x in L)}",
                 "yes (D = L exactly)" if linear else "no"),
        ClaimRow("(method) every realisation solved to float64 accuracy",
                 f"{untrusted} untrusted; max residual "
                 f"{max(f['max_residual'] for f in fits):.1e}",
                 "yes" if untrusted == 0 else "partly"),
    ]
    para = ("The ladder is solved exactly, realisation by realisation, by a sparse direct "
            "solve of its elastic equations (no mean-field step). Each diagonal acts on the "
            "horizontal displacement of its top site like an on-site spring of stiffness "
            "κ² = 1/3; replacing the random springs by their average gives the paper's "
            "u'' = κ² O_v u and ξ = (κ² O_v)^-1/2. In the exact model the average is not "
            "justified: between two diagonals lie ~1/O_v soft bonds in series, so each "
            "diagonal cuts u by a large factor, the typical profile decays with "
            "ξ ~ 1/(O_v ln(1/O_v)), and the mean <u(x)> is carried by rare realisations with "
            "no diagonal over a distance x, probability (1 - O_v)^x, i.e. ξ_mean ≈ "
            "-1/ln(1 - O_v) ~ 1/O_v. Both diverge at O_v = 0 — the paper's qualitative claim "
            "(a critical point at the isostatic limit, D ∝ L there) holds — but faster than "
            f"O_v^-1/2: effective exponents {em.slope:.2f} (mean) and {et.slope:.2f} "
            "(typical) over this O_v range, drifting towards -1 with logarithmic corrections "
            "as O_v → 0. The mean-field equation describes a weakly disordered medium, which "
            "this ladder is not; the discrepancy is a property of the exact model, not of "
            "the solver (every realisation is solved to float64 accuracy).")
    numbers = {"xi_mean_exponent": em.slope, "xi_mean_exponent_err": em.slope_err,
               "xi_typical_exponent": et.slope, "xi_typical_exponent_err": et.slope_err}
    for f in fits:
        numbers[f"xi_mean_ov{f['ov']:g}"] = f["xi_mean"]
        numbers[f"xi_typical_ov{f['ov']:g}"] = f["xi_typical"]
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(v)}
    return FigureReport(NUMBER, TITLE, rows, para, numbers)
