"""Figure 3 — susceptibility D_y versus O_v and versus H (paper Fig. "results_ab")."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NUMBER = 3
NAME = "susceptibility"
TITLE = "Susceptibility D_y versus overconstraint density and system size"
PRESETS = {
    "test": {"a_heights": [12], "a_ov": [0.0, 0.1, 1.0], "b_ov": [0.0, 1.0], "b_heights": [12, 16],
             "samples": 3, "seed": 3, "executor": "serial"},
    "quick": {"a_heights": [12, 24, 50], "a_ov": [0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0],
              "b_ov": [0.0, 0.01, 0.02, 0.05, 1.0], "b_heights": [12, 24, 50, 70],
              "samples": 12, "seed": 3, "executor": "auto"},
    "paper": {"a_heights": [12, 24, 50, 100],
              "a_ov": [0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0],
              "b_ov": [0.0, 0.01, 0.02, 0.05, 1.0], "b_heights": [12, 24, 50, 100, 150, 200],
              "samples": 200, "seed": 3, "executor": "auto"},
    "large": {"a_heights": [12, 24, 50, 100, 200],
              "a_ov": [0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0],
              "b_ov": [0.0, 0.01, 0.02, 0.05, 1.0], "b_heights": [12, 24, 50, 100, 200, 400],
              "samples": 200, "seed": 3, "executor": "auto"},
}


def _points(params):
    pts = {(H, ov) for H in params["a_heights"] for ov in params["a_ov"]}
    pts |= {(H, ov) for H in params["b_heights"] for ov in params["b_ov"]}
    return sorted(pts)


def _key(H, ov):
    return f"H{H}_ov{ov:g}"


def compute(params: dict, workdir: Path, log=print) -> None:
    from isostat.ensemble import SusceptibilityTask, run_ensemble
    from isostat.reproduce import save_data

    arrays = {}
    for H, ov in _points(params):
        res = run_ensemble(SusceptibilityTask(H, H, ov=ov), params["samples"], params["seed"],
                           executor=params["executor"],
                           resume_dir=workdir / "runs" / _key(H, ov))
        for f in ("log10_Dy", "trusted", "residual"):
            arrays[f"{f}_{_key(H, ov)}"] = res.data[f]
        log(f"    H = {H}, O_v = {ov:g}: {res.seconds:.1f} s")
    save_data(workdir, arrays, dict(params))


def _summary(a, H, ov):
    from isostat.observables import bootstrap_log10_mean, summarize_log_values

    lv = a[f"log10_Dy_{_key(H, ov)}"]
    trusted = a[f"trusted_{_key(H, ov)}"].astype(bool)
    s = summarize_log_values(lv)
    lo, hi = bootstrap_log10_mean(lv, seed=H)
    return {"log10_mean": s.log10_mean, "lo": lo, "hi": hi, "err": (hi - lo) / 3.92,
            "untrusted": int((~trusted).sum()), "n": len(lv),
            "max_residual": float(np.max(a[f"residual_{_key(H, ov)}"]))}


def plot(workdir: Path) -> Path:
    from isostat.figures._style import pyplot, save_figure
    from isostat.reproduce import load_data

    a, m = load_data(workdir)
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8))
    for k, H in enumerate(m["a_heights"]):
        ovs = np.array(m["a_ov"], dtype=float)
        s = [_summary(a, H, ov) for ov in ovs]
        x = np.where(ovs > 0, ovs, min(ovs[ovs > 0]) / 3)   # O_v = 0 drawn at the left edge
        y = np.array([r["log10_mean"] for r in s])
        e = np.array([[r["log10_mean"] - r["lo"] for r in s], [r["hi"] - r["log10_mean"] for r in s]])
        ax.errorbar(x, y, yerr=e, fmt="o-", capsize=2, label=f"H = {H}")
    ax.set_xscale("log")
    ax.set_xlabel(r"density of overconstraints $O_v$ (leftmost points: $O_v = 0$)")
    ax.set_ylabel(r"$\log_{10}\langle D_y\rangle$")
    ax.set_title(r"(a) $D_y$ grows as $O_v\to 0$, faster for larger $H$")
    ax.legend()
    markers = ["o", "s", "D", "^", "v", "<", ">"]
    for k, ov in enumerate(m["b_ov"]):
        Hs = np.array(m["b_heights"], dtype=float)
        s = [_summary(a, int(H), ov) for H in Hs]
        y = np.array([r["log10_mean"] for r in s])
        e = np.array([[r["log10_mean"] - r["lo"] for r in s], [r["hi"] - r["log10_mean"] for r in s]])
        bx.errorbar(Hs, y, yerr=e, fmt=markers[k % 7] + "-", capsize=2,
                    mfc="none" if ov == 0 else None, label=f"$O_v$ = {ov:g}")
    bx.set_xlabel("system height H (rows; W = H)")
    bx.set_ylabel(r"$\log_{10}\langle D_y\rangle$")
    bx.set_title(r"(b) saturation for $O_v>0$, divergence at $O_v=0$")
    bx.legend()
    return save_figure(fig, workdir)


def report(workdir: Path):
    from isostat.observables import growth_rate, saturation
    from isostat.reproduce import ClaimRow, FigureReport, fmt_pm, load_data

    a, m = load_data(workdir)
    numbers = {}
    # (a) monotonic increase towards O_v = 0, steeper for larger H
    ratio = {}
    for H in m["a_heights"]:
        s0 = _summary(a, H, 0.0)
        s1 = _summary(a, H, max(m["a_ov"]))
        ratio[H] = s0["log10_mean"] - s1["log10_mean"]
        numbers[f"a_log10_ratio_H{H}"] = ratio[H]
    Hs = list(ratio)
    steeper = all(ratio[Hs[k + 1]] > ratio[Hs[k]] for k in range(len(Hs) - 1))
    # (b) saturation at O_v > 0, growth at O_v = 0
    sat_rows = []
    all_sat = True
    for ov in m["b_ov"]:
        s = [_summary(a, H, ov) for H in m["b_heights"]]
        y = [r["log10_mean"] for r in s]
        e = [r["err"] for r in s]
        if ov == 0:
            g = growth_rate(m["b_heights"], y, e)
            numbers["b_growth_ov0"] = g.slope
            numbers["b_growth_ov0_err"] = g.slope_err
            sat_rows.append(f"O_v = 0: log10<D_y> grows {fmt_pm(g.slope, g.slope_err, 4)}/row")
        else:
            sat = saturation(m["b_heights"], y, e)
            all_sat &= sat.saturated
            numbers[f"b_plateau_ov{ov:g}"] = sat.plateau_log10
            sat_rows.append(f"O_v = {ov:g}: {'plateau' if sat.saturated else 'no plateau yet'} "
                            f"log10 D_y = {sat.plateau_log10:.2f} from H ≈ {sat.saturation_height:g}")
    untrusted = sum(_summary(a, H, ov)["untrusted"] for H, ov in _points(m))
    total = sum(_summary(a, H, ov)["n"] for H, ov in _points(m))
    max_res = max(_summary(a, H, ov)["max_residual"] for H, ov in _points(m))
    numbers["untrusted_samples"] = float(untrusted)
    rows = [
        ClaimRow("D_y increases rapidly as O_v → 0, faster for larger H (diverges at O_v = 0 "
                 "as H → ∞)",
                 "log10[D_y(0)/D_y(O_v = %g)] = " % max(m["a_ov"])
                 + ", ".join(f"{ratio[H]:.2f} (H = {H})" for H in Hs),
                 "yes" if steeper and ratio[Hs[-1]] > 0 else "no"),
        ClaimRow("For O_v > 0, D_y saturates to a finite limit as H → ∞; at O_v = 0 it diverges",
                 "; ".join(sat_rows),
                 "yes" if all_sat and numbers.get("b_growth_ov0", 0) > 0 else
                 "partly: some O_v > 0 curves have not reached a plateau at these heights"),
        ClaimRow("(method) elastic solutions at O_v > 0 are accurate",
                 f"{untrusted} of {total} samples flagged untrusted; max relative residual "
                 f"{max_res:.1e}", "yes" if untrusted == 0 else "partly"),
    ]
    para = ("D_y = Σ δy² for the boundary shift, averaged over disorder, with the exact engine "
            "at O_v = 0 and the sparse elastic solver (direct factorisation) at O_v > 0. As in "
            "the paper, D_y rises steeply as overconstraints are removed, and the rise is "
            "larger for taller systems; at fixed O_v > 0 it levels off with H, while at "
            "O_v = 0 it grows exponentially. The paper shows <D_y>; its bootstrap errors are "
            "large at small O_v because D_y is broadly distributed there. O_v = 0 points are "
            "drawn at the left edge of the logarithmic O_v axis.")
    numbers = {k: v for k, v in numbers.items() if math.isfinite(v)}
    return FigureReport(NUMBER, TITLE, rows, para, numbers)
