"""Pictures of the commands' results: what a physicist plots first of each.

Each function takes the records a command produces (the JSON objects of ``isostat CMD
--json``, as dicts; a sweep's ``points``) or the library's own result records, draws
into a new figure (or ``ax``), and with ``path`` saves it exactly there (PNG, PDF or
SVG by the suffix) and closes it.  matplotlib is imported inside the functions only,
so importing this module costs nothing.

==========================  ===================================================
function                    draws
==========================  ===================================================
plot_susceptibility         ``<D_y>`` against H, log scale, one curve per O_v
plot_distribution           ``P_h(|dy|)`` at each h, the fitted power law on its
                            window
plot_ladder_profile         ``<u(x)>`` and ``exp<ln u(x)>`` of one ladder run, the
                            fitted exponentials
plot_ladder                 decay lengths against O_v (a sweep), mean field
plot_percolation            spanning probability against p per L, p_c; with
                            ``--sizes`` the finite-size scaling of ``<p*>_L``
plot_instability            critical overload and cascade size against H
==========================  ===================================================

A ``null`` of the JSON (``None``) is read as NaN and not drawn.
"""

from __future__ import annotations

import math

from isostat.io import atomic_savefig

__all__ = ["plot_susceptibility", "plot_distribution", "plot_ladder_profile", "plot_ladder",
           "plot_percolation", "plot_instability"]

#: log10 values beyond this are drawn as log10 on a linear axis (float64 ends at 1e308).
_LOG10_DRAWABLE = 300.0


def _num(value) -> float:
    """A record's number as a float (``None``, the JSON null, as NaN)."""
    if value is None:
        return math.nan
    return float(value)


def _pyplot(ax, path):
    import matplotlib

    if ax is None and path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _figure_axes(ax, path, figsize=(6.4, 4.6)):
    """``(pyplot, figure, axes)``: a new figure of ``figsize`` inches, or ``ax`` and its figure."""
    plt = _pyplot(ax, path)
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize)
    else:
        fig = ax.figure
    return plt, fig, ax


def _finish(fig, path, plt):
    if path is not None:
        atomic_savefig(fig, path, dpi=130)
        plt.close(fig)
    return fig


def _plain_log_ticks(ax, which: str = "xy") -> None:
    """Plain numbers (0.2, 0.3, 4, 6) on log axes spanning less than two decades, where
    matplotlib would write ``2 x 10^-1`` on minor ticks."""
    from matplotlib.ticker import FuncFormatter

    def minor(value, _):                 # 2, 3 and 5 of each decade only
        lead = value / 10.0 ** math.floor(math.log10(value) + 1e-9)
        return f"{value:g}" if min(abs(lead - d) for d in (2, 3, 5)) < 1e-6 else ""

    for name in which:
        axis = ax.xaxis if name == "x" else ax.yaxis
        lo, hi = (ax.get_xlim() if name == "x" else ax.get_ylim())
        scale = ax.get_xscale() if name == "x" else ax.get_yscale()
        if scale == "log" and lo > 0 and hi / lo < 100:
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(FuncFormatter(minor))


def _groups(records, keys):
    """``{key tuple: [records sorted by insertion]}`` of the records, keys in first-seen order."""
    out: dict = {}
    for rec in records:
        out.setdefault(tuple(rec.get(k) for k in keys), []).append(rec)
    return out


def _varying(records, key) -> bool:
    return len({repr(r.get(key)) for r in records}) > 1


def _label(parts) -> str:
    return ", ".join(p for p in parts if p)


def plot_susceptibility(records, ax=None, *, path=None):
    """``<D_y>`` against the height H, log scale, one curve per (O_v, W, p_sym).

    Parameters
    ----------
    records : list of dict
        Records of ``isostat susceptibility --json`` (one run, or the ``points`` of a sweep
        over ``--height``/``--ov``/``--width``): ``height``, ``ov``, ``width``,
        ``log10_Dy_mean`` and its uncertainty ``log10_Dy_mean_err`` (decades), drawn as
        error bars; ``log10_Dy_median`` as open markers.
    ax : matplotlib Axes, optional
    path : str or path-like, optional

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    Moukarzel (1998), Fig. 3 (``D_y`` against ``H`` for several ``O_v``).
    """
    plt, fig, ax = _figure_axes(ax, path)
    import numpy as np

    recs = [r for r in records]
    values = [_num(r.get("log10_Dy_mean")) for r in recs]
    finite = [v for v in values if math.isfinite(v)]
    as_log10 = bool(finite) and max(abs(v) for v in finite) > _LOG10_DRAWABLE
    several_w = _varying(recs, "width")
    several_p = _varying(recs, "p_sym")
    for (ov, width, p_sym), group in _groups(recs, ("ov", "width", "p_sym")).items():
        group = sorted(group, key=lambda r: r["height"])
        h = np.array([r["height"] for r in group], dtype=float)
        m = np.array([_num(r.get("log10_Dy_mean")) for r in group])
        e = np.array([_num(r.get("log10_Dy_mean_err")) for r in group])
        med = np.array([_num(r.get("log10_Dy_median")) for r in group])
        ok = np.isfinite(m)
        e = np.where(np.isfinite(e), e, 0.0)
        label = _label([f"$O_v = {_num(ov):g}$", f"W = {width}" if several_w else "",
                        f"$p_S = {_num(p_sym):g}$" if several_p else ""])
        if as_log10:
            line = ax.errorbar(h[ok], m[ok], yerr=e[ok], fmt="o-", ms=4, capsize=3, label=label)
            okm = np.isfinite(med)
            ax.plot(h[okm], med[okm], "o", mfc="none", color=line[0].get_color(), ms=6)
        else:
            y = 10.0 ** m[ok]
            lo, hi = y - 10.0 ** (m[ok] - e[ok]), 10.0 ** (m[ok] + e[ok]) - y
            line = ax.errorbar(h[ok], y, yerr=[lo, hi], fmt="o-", ms=4, capsize=3, label=label)
            okm = np.isfinite(med)
            ax.plot(h[okm], 10.0 ** med[okm], "o", mfc="none", color=line[0].get_color(), ms=7)
    if not as_log10:
        ax.set_yscale("log")
        _plain_log_ticks(ax, "y")
        ax.set_ylabel(r"$\langle D_y\rangle = \langle\sum_i \delta y_i^2\rangle$"
                      " (units of the boundary shift$^2$)")
    else:
        ax.set_ylabel(r"$\log_{10}\langle D_y\rangle$ (units of the boundary shift$^2$)")
    ax.set_xlabel("height $H$ (rows)")
    samples = sorted({r.get("samples") for r in recs})
    widths = sorted({r.get("width") for r in recs})
    ax.set_title(_label([f"W = {widths[0]}" if len(widths) == 1 else "",
                         f"{samples[0]} samples per point" if len(samples) == 1 else ""])
                 + "; filled: mean (error bar: its s.e.), open: median", fontsize=9)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path, plt)


def plot_distribution(rows, ax=None, *, title: str = "", path=None):
    """``P_h(|dy|)`` at each height h (log-log), with the fitted power law on its window.

    Parameters
    ----------
    rows : list of isostat.lattice.observables.HeightDistribution
        Of :func:`isostat.lattice.analyse_distribution` (``isostat distribution``):
        ``log10_centre``, ``log10_density_positive`` / ``_negative`` (per cone site, per
        unit dy), ``theta``, ``theta_err``, ``fit_window``, ``zero_weight``.  Filled
        markers: dy > 0, open: dy < 0; the fit (slope ``-theta``) is drawn over its window
        only, through the weighted mean of the window's points.
    ax : matplotlib Axes, optional
    title : str
        Appended to the default title.
    path : str or path-like, optional

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    Moukarzel (1998), Fig. 5 (``P_h(delta y)`` and its power law ``|delta y|^-theta``).
    """
    plt, fig, ax = _figure_axes(ax, path, figsize=(6.8, 4.8))
    import numpy as np

    for row in rows:
        c = np.asarray(row.log10_centre, dtype=float)
        dp = np.asarray(row.log10_density_positive, dtype=float)
        dn = np.asarray(row.log10_density_negative, dtype=float)
        okp, okn = np.isfinite(dp), np.isfinite(dn)
        theta, err = _num(row.theta), _num(row.theta_err)
        lo, hi = (_num(v) for v in row.fit_window)
        fit = (f"$\\theta = {theta:.3f} \\pm {err:.3f}$" if math.isfinite(theta)
               else "no fit (cutoff below $10^3$: no window)" if not math.isfinite(lo)
               else "no fit (< 3 bins in the window)")
        label = f"h = {row.height}: {fit}, $P(\\delta y = 0) = {_num(row.zero_weight):.3f}$"
        (line,) = ax.plot(c[okp], dp[okp], "o-", ms=3.5, lw=0.8, label=label)
        colour = line.get_color()
        ax.plot(c[okn], dn[okn], "o", ms=4, mfc="none", color=colour, lw=0)
        if math.isfinite(theta) and math.isfinite(lo) and math.isfinite(hi):
            sel = okp & (c >= lo) & (c <= hi)
            if sel.any():
                b = float(np.mean(dp[sel] + theta * c[sel]))
                xs = np.array([lo, hi])
                ax.plot(xs, b - theta * xs, "-", color=colour, lw=3, alpha=0.45)
    ax.plot([], [], "o", color="0.4", ms=3.5, label=r"$\delta y > 0$")
    ax.plot([], [], "o", color="0.4", ms=4, mfc="none", label=r"$\delta y < 0$")
    ax.plot([], [], "-", color="0.4", lw=3, alpha=0.45,
            label=r"fit $\propto |\delta y|^{-\theta}$ over its window")
    ax.set_xlabel(r"$\log_{10}|\delta y|$ ($\delta y$ in units of the boundary shift)")
    ax.set_ylabel(r"$\log_{10} P_h(|\delta y|)$ (per cone site, per unit $\delta y$)")
    ax.set_title(("distribution of induced displacements at height h above the shifted site"
                  + (f"\n{title}" if title else "")), fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7.5)
    return _finish(fig, path, plt)


def plot_ladder_profile(ensemble, ax=None, *, path=None):
    """The response profile of one ladder run: ``<u(x)>`` (error bars: its s.e.) and
    ``exp<ln |u(x)|>`` against x, log scale, with the fitted exponentials ``exp(-x/xi)``
    over their fit windows.

    Parameters
    ----------
    ensemble : isostat.lattice.ladder.LadderEnsemble
    ax : matplotlib Axes, optional
    path : str or path-like, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt, fig, ax = _figure_axes(ax, path)
    import numpy as np

    x = np.asarray(ensemble.x, dtype=float)
    um = np.abs(np.asarray(ensemble.u_mean, dtype=float))
    se = np.asarray(ensemble.u_mean_stderr, dtype=float)
    ut = np.asarray(ensemble.u_typical, dtype=float)
    for name, u, fit, style in (("mean $\\langle u(x)\\rangle$", um, ensemble.mean_fit, "o"),
                                ("typical $e^{\\langle\\ln|u(x)|\\rangle}$", ut,
                                 ensemble.typical_fit, "s")):
        ok = np.isfinite(u) & (u > 0)
        xi, dxi = _num(fit.decay_length), _num(fit.uncertainty)
        text = (f"$\\xi = {xi:.3g} \\pm {dxi:.2g}$" if math.isfinite(xi) and math.isfinite(dxi)
                else f"$\\xi = {xi:.3g}$" if math.isfinite(xi) else "no decay length")
        if u is um:
            lo = np.clip(se[ok], 0, um[ok] * (1 - 1e-12))
            line = ax.errorbar(x[ok], um[ok], yerr=[lo, se[ok]], fmt=style, ms=3.5,
                               capsize=2, label=f"{name}: {text}")
            colour = line[0].get_color()
        else:
            (ln,) = ax.plot(x[ok], u[ok], style, ms=3.5, mfc="none", label=f"{name}: {text}")
            colour = ln.get_color()
        a, b = (int(v) for v in fit.window)
        sel = ok & (x >= a) & (x <= b)
        if math.isfinite(xi) and 0 < xi and sel.any():
            c = float(np.mean(np.log(u[sel]) + x[sel] / xi))
            xs = np.array([a, b], dtype=float)
            ax.plot(xs, np.exp(c - xs / xi), "-", color=colour, lw=3, alpha=0.45)
    mf = _num(getattr(ensemble, "mean_field", math.nan))
    ax.set_yscale("log")
    ax.set_xlabel("distance $x$ along the ladder (bond lengths)")
    ax.set_ylabel(r"displacement response $u(x)$ (units of the imposed shift)")
    ax.set_title(f"ladder L = {ensemble.length}, $O_v = {ensemble.ov:g}$, "
                 f"{ensemble.samples} samples; mean field $\\xi = {mf:.3g}$; "
                 "bands: fits over their windows", fontsize=9)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path, plt)


def plot_ladder(records, ax=None, *, path=None):
    """Decay lengths of the ladder against O_v (a sweep), log-log, one colour per length:
    mean (filled) and typical (open) with their bootstrap errors, the mean-field
    prediction as a dashed line.

    Parameters
    ----------
    records : list of dict
        Records of ``isostat ladder --json``: ``ov``, ``length``, ``decay_length_mean``,
        ``decay_length_typical`` and their ``_uncertainty``, ``mean_field_decay_length``.
    ax : matplotlib Axes, optional
    path : str or path-like, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt, fig, ax = _figure_axes(ax, path)
    import numpy as np

    positive = True
    for (length,), group in _groups(records, ("length",)).items():
        group = sorted(group, key=lambda r: _num(r["ov"]))
        ov = np.array([_num(r["ov"]) for r in group])
        positive &= bool(np.all(ov > 0))
        colour = None
        for key, style, what in (("decay_length_mean", "o", "mean"),
                                 ("decay_length_typical", "s", "typical")):
            y = np.array([_num(r.get(key)) for r in group])
            e = np.array([_num(r.get(f"{key}_uncertainty")) for r in group])
            ok = np.isfinite(y)
            line = ax.errorbar(ov[ok], y[ok], yerr=np.where(np.isfinite(e), e, 0.0)[ok],
                               fmt=style + "-", ms=4, capsize=3, color=colour,
                               mfc=None if what == "mean" else "none",
                               label=f"L = {length}, {what} profile")
            colour = line[0].get_color()
        mf = np.array([_num(r.get("mean_field_decay_length")) for r in group])
        ok = np.isfinite(mf)
        if ok.any():
            ax.plot(ov[ok], mf[ok], "--", color="0.3", lw=1,
                    label=r"mean field $\xi$ ($\kappa^2 = 1/3$)" if length == records[0]["length"]
                    else None)
    if positive:
        ax.set_xscale("log")
        ax.set_yscale("log")
        _plain_log_ticks(ax)
    ax.set_xlabel(r"density of overconstraints $O_v$")
    ax.set_ylabel(r"decay length $\xi$ (bond lengths)")
    ax.set_title("ladder toy model: decay length of the response", fontsize=9)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path, plt)


def _thresholds_by_size(records) -> dict:
    out: dict = {}
    for rec in records:
        by = rec.get("thresholds_by_size")
        if by:
            for size, values in by.items():
                out[int(size)] = [_num(v) for v in values]
        elif rec.get("thresholds") is not None:
            out[int(rec["size"])] = [_num(v) for v in rec["thresholds"]]
    return dict(sorted(out.items()))


def plot_percolation(records, *, path=None):
    """Rigidity percolation: the spanning probability against the bond fraction p, one curve
    per size L, and p_c.

    ``--p`` records: ``P_span(p)`` with its error bars.  ``--sweep`` records: each
    sample's threshold ``p*`` gives the spanning probability as their cumulative
    distribution (a step curve per L), the estimate ``pc_estimate +- pc_error`` as a band;
    with ``--sizes`` a second panel draws the finite-size scaling ``<p*>_L = p_c + A
    L^(-1/nu)`` against ``L^(-1/nu)`` with the fitted line.  The published ``p_c`` (Jacobs
    & Thorpe 1995) is the dashed line.

    Parameters
    ----------
    records : list of dict
        Records of ``isostat percolation --json`` (one run, or a sweep's ``points``).
    path : str or path-like, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot(None, path)
    import numpy as np

    records = list(records)
    sweep = [r for r in records if "thresholds" in r]
    fss = next((r for r in sweep if r.get("fss")), None)
    if fss is not None:
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.4))
    else:
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        bx = None
    ref = next((_num(r.get("p_c_reference")) for r in records if r.get("p_c_reference")),
               math.nan)
    for rec in records:
        if "results" not in rec:
            continue
        rows = rec["results"]
        p = np.array([_num(r["p"]) for r in rows])
        y = np.array([_num(r["spanning_probability"]) for r in rows])
        e = np.array([_num(r.get("spanning_probability_error")) for r in rows])
        ax.errorbar(p, y, yerr=np.where(np.isfinite(e), e, 0.0), fmt="o-", ms=4, capsize=3,
                    label=f"L = {rec['size']} ({rec['samples']} samples, "
                          f"{rec.get('boundary', 'open')})")
    for size, values in _thresholds_by_size(sweep).items():
        t = np.sort(np.array([v for v in values if math.isfinite(v)]))
        if t.size:
            ax.step(np.concatenate([[t[0]], t]), np.arange(t.size + 1) / t.size, where="post",
                    label=f"L = {size} ({t.size} samples)")
    for rec in sweep[:1] if fss is None else [fss]:
        pc, err = _num(rec.get("pc_estimate")), _num(rec.get("pc_error"))
        if math.isfinite(pc):
            how = "finite-size scaling" if rec.get("fss") else f"mean $p^*$ at L = {rec['size']}"
            ax.axvspan(pc - err, pc + err, color="tab:red", alpha=0.2, lw=0)
            ax.axvline(pc, color="tab:red", lw=1.2,
                       label=f"$p_c = {pc:.4f} \\pm {err:.4f}$ ({how})")
    if math.isfinite(ref):
        ax.axvline(ref, color="k", ls="--", lw=1,
                   label=f"$p_c = {ref:g}$ (Jacobs & Thorpe 1995)")
    ax.set_xlabel("fraction of bonds present $p$")
    ax.set_ylabel("probability that a rigid cluster spans")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title("rigidity percolation, bond-diluted triangular lattice", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    if bx is not None:
        f = fss["fss"]
        inv_nu, pc, amp = _num(f.get("inv_nu")), _num(f.get("p_c")), _num(f.get("amplitude"))
        rows = fss.get("by_size", [])
        L = np.array([_num(r["size"]) for r in rows])
        m = np.array([_num(r["mean"]) for r in rows])
        me = np.array([_num(r.get("mean_error")) for r in rows])
        if math.isfinite(inv_nu):
            x = L ** -inv_nu
            bx.errorbar(x, m, yerr=np.where(np.isfinite(me), me, 0.0), fmt="o", ms=5,
                        capsize=3, label=r"$\langle p^*\rangle_L$ (error bar: its s.e.)")
            for xi, Li, mi in zip(x, L, m):
                bx.annotate(f"L = {Li:g}", (xi, mi), textcoords="offset points",
                            xytext=(6, -10), fontsize=7)
            if math.isfinite(pc) and math.isfinite(amp):
                xs = np.linspace(0.0, float(x.max()) * 1.05, 50)
                bx.plot(xs, pc + amp * xs, "-", color="tab:red", lw=1,
                        label=f"fit $p_c + A L^{{-1/\\nu}}$, $\\nu = {_num(f.get('nu')):.3f} "
                              f"\\pm {_num(f.get('nu_error')):.3f}$")
                bx.errorbar([0.0], [pc], yerr=[_num(f.get("p_c_error"))], fmt="s",
                            color="tab:red", capsize=3,
                            label=f"$p_c = {pc:.4f} \\pm {_num(f.get('p_c_error')):.4f}$"
                                  + ("" if f.get("trusted") else " (fit NOT trusted)"))
            if math.isfinite(ref):
                bx.axhline(ref, color="k", ls="--", lw=1, label="Jacobs & Thorpe 1995")
        bx.set_xlabel(r"$L^{-1/\nu}$")
        bx.set_ylabel(r"mean threshold $\langle p^*\rangle_L$")
        bx.set_title("finite-size scaling of the threshold", fontsize=9)
        bx.grid(True, alpha=0.3)
        bx.legend(fontsize=8)
    fig.tight_layout()
    return _finish(fig, path, plt)


def plot_instability(records, *, path=None):
    """Instability against the height H: (a) the critical single-site overload
    ``dW_c / w`` (geometric mean over realisations, error bar its s.e. in log10; open
    markers the median), log scale; (b) the sites rearranged by the overload
    ``--overload`` (mean, error bar its s.e.).  One curve per (O_v, W) and overload.

    Parameters
    ----------
    records : list of dict
        Records of ``isostat instability --json`` (one run, or a sweep's ``points``).
    path : str or path-like, optional

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    Moukarzel (1998), §4.1 (the critical overload vanishes as the system grows).
    """
    plt = _pyplot(None, path)
    import numpy as np

    records = list(records)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.4))
    several_w = _varying(records, "width")
    heights = [r["height"] for r in records]
    for (ov, width), group in _groups(records, ("ov", "width")).items():
        group = sorted(group, key=lambda r: r["height"])
        seen = {}
        for r in group:              # one point per height (the overload does not change it)
            seen.setdefault(r["height"], r)
        rows = list(seen.values())
        h = np.array([r["height"] for r in rows], dtype=float)
        m = np.array([_num(r.get("critical_overload_mean_log10")) for r in rows])
        e = np.array([_num(r.get("critical_overload_mean_log10_sem")) for r in rows])
        med = np.array([_num(r.get("critical_overload_log10_median")) for r in rows])
        ok = np.isfinite(m)
        e = np.where(np.isfinite(e), e, 0.0)
        y = 10.0 ** m[ok]
        label = _label([f"$O_v = {_num(ov):g}$", f"W = {width}" if several_w else ""])
        line = ax.errorbar(h[ok], y, yerr=[y - 10.0 ** (m[ok] - e[ok]),
                                           10.0 ** (m[ok] + e[ok]) - y],
                           fmt="o-", ms=4, capsize=3, label=label)
        okm = np.isfinite(med)
        ax.plot(h[okm], 10.0 ** med[okm], "o", mfc="none", ms=7, color=line[0].get_color())
    for (ov, width, load), group in _groups(records, ("ov", "width", "overload")).items():
        group = sorted(group, key=lambda r: r["height"])
        h = np.array([r["height"] for r in group], dtype=float)
        s = np.array([_num(r.get("rearranged_sites_mean")) for r in group])
        se = np.array([_num(r.get("rearranged_sites_sem")) for r in group])
        ok = np.isfinite(s)
        bx.errorbar(h[ok], s[ok], yerr=np.where(np.isfinite(se), se, 0.0)[ok], fmt="s-",
                    ms=4, capsize=3,
                    label=_label([f"$O_v = {_num(ov):g}$", f"W = {width}" if several_w else "",
                                  f"$\\Delta W / w = {_num(load):g}$"]))
    wide = len(heights) and max(heights) >= 8 * min(heights)
    for a in (ax, bx):
        if wide:
            a.set_xscale("log")
        a.set_xlabel("height $H$ (rows)")
        a.grid(True, which="major", alpha=0.3)
        a.legend(fontsize=8)
    ax.set_yscale("log")
    _plain_log_ticks(ax, "y")
    ax.set_ylabel(r"critical overload $\Delta W_c / w$ (top-middle site)")
    ax.set_title("(a) smallest extra weight that makes a bond tensile;\nfilled: geometric "
                 "mean (error bar: s.e.), open: median", fontsize=9)
    bx.set_ylabel("sites that change support (mean per realisation)")
    bx.set_title("(b) rearrangement cascade of the overload $\\Delta W$", fontsize=9)
    samples = sorted({r.get("samples") for r in records})
    widths = sorted({r.get("width") for r in records})
    fig.suptitle(_label([f"W = {widths[0]}" if len(widths) == 1 else "",
                         f"{samples[0]} realisations per point" if len(samples) == 1 else ""]),
                 fontsize=9)
    fig.tight_layout()
    return _finish(fig, path, plt)
