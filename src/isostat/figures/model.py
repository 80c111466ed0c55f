"""Figure 2 — the model (paper Fig. "twodim"): a drawn network with its L/S/R
configurations, force thickness, the influence cone and a displacement field."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from isostat.ensemble.engine import run_ensemble
from isostat.figures import claims as C
from isostat.figures._estimate import ensemble, network_bytes, total
from isostat.figures._style import pyplot, save_figure
from isostat.figures.data import load_data, save_data
from isostat.lattice.exact import DisplacementField, displacements
from isostat.lattice.geometry import Lattice
from isostat.lattice.network import ContactNetwork, NetworkStatisticsTask, generate_network
from isostat.lattice.perturbation import BoundaryShift
from isostat.plot.network import draw_network
from isostat.stats import bootstrap

NUMBER = 2
NAME = "model"
TITLE = "The model: isostatic contact network, forces, influence cone, displacements"
#: The figure of Moukarzel (1998) this one reproduces (numbered as in the paper).
PAPER_FIGURE = "Fig. 7 (the model)"
PRESETS = {
    "test": {"width": 8, "height": 9, "seed": 4, "stats_size": 20, "stats_samples": 4,
             "stats_seed": 1},
    "quick": {"width": 14, "height": 16, "seed": 4, "stats_size": 100, "stats_samples": 9,
              "stats_seed": 1},
    "paper": {"width": 14, "height": 16, "seed": 4, "stats_size": 200, "stats_samples": 25,
              "stats_seed": 1},
    "large": {"width": 14, "height": 16, "seed": 4, "stats_size": 400, "stats_samples": 25,
              "stats_seed": 1},
}
#: Force balance sums O(10) terms of magnitude up to the total weight: 64 ulps of it.
BALANCE_TOL = 64 * float(np.finfo(float).eps)


def compute(params: dict, workdir: Path, log=print) -> None:
    W, H = params["width"], params["height"]
    # The drawn network: one realisation, shown, not averaged.
    net = generate_network(W, H, seed=params["seed"])
    i0 = W // 2
    field = displacements(net, BoundaryShift(i0))
    cone = Lattice(W, H).cone_mask(i0, apex_row=1)
    cone[1, i0] = True
    moving = (field.dx != 0) | (field.dy != 0)
    L = params["stats_size"]
    res = run_ensemble(NetworkStatisticsTask(L, L), params["stats_samples"], params["stats_seed"],
                       resume_dir=workdir / "runs" / "statistics")
    meta = {**params, "i0": i0, "moved": int(moving.sum()),
            "moved_outside_cone": int(np.sum(moving & ~cone)), "Dy": field.susceptibility_y}
    arrays = {"config": net.config, "overconstrained": net.overconstrained,
              "forces": net.forces, "weights": net.weights, "dx": field.dx, "dy": field.dy}
    arrays.update({f"stats_{k}": res.data[k] for k in NetworkStatisticsTask.per_sample})
    save_data(workdir, arrays, meta)


def plot(workdir: Path) -> Path:
    a, meta = load_data(workdir)
    plt = pyplot()
    H, W = a["config"].shape
    net = ContactNetwork(Lattice(W, H), a["config"], a["overconstrained"], a["forces"],
                         a["weights"])
    field = DisplacementField(a["dx"], a["dy"], a["dx"] * np.sqrt(3), BoundaryShift(meta["i0"]),
                              "data")
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2))
    draw_network(net, ax=axes[0],
                 title="(a) one realisation: configurations S, L, R; line width ∝ force")
    draw_network(net, field=field, ax=axes[1], cone_apex=(meta["i0"], 1),
                 title="(b) the same realisation: displacements of a unit boundary shift; "
                       "120° cone")
    return save_figure(fig, workdir)


def report(workdir: Path):
    a, m = load_data(workdir)
    st = {k[len("stats_"):]: v for k, v in a.items() if k.startswith("stats_")}
    n = len(st["n_S"])
    L = m["stats_size"]
    sites = int(np.sum(st["n_S"] + st["n_L"] + st["n_R"]))
    bonds = int(st["n_bonds"].sum())
    zero, zero_v, zero_top = (int(st[k].sum()) for k in ("n_zero", "n_zero_vertical_load",
                                                         "n_zero_top"))
    where = f"{n} networks of {L}×{L}, {bonds} bonds"

    def share(num, den):
        # pooled share; error: networks (the independent unit) resampled
        return bootstrap(lambda x, y: x.sum() / y.sum(), st[num], st[den], seed=1)

    zf = share("n_zero", "n_bonds")
    compressive = C.Claim.judged(
        "compressive", "Only compressive stresses are produced (no traction force between "
                       "grains)",
        (C.Measured("bonds with f < 0", int(st["n_negative"].sum()), math.nan, n, digits=0),),
        C.fraction_holds(bonds - int(st["n_negative"].sum()), bonds,
                         what=f"bonds with f ≥ 0 ({where})"))
    positive = C.Claim.judged(
        "positive", "Every contact of the network carries a nonzero compression force (f > 0; "
                    "a contact is a bond with nonzero force)",
        (C.Measured("share of bonds with f = 0 exactly", zf.value, zf.err, n, digits=4),
         C.Measured("of them: oblique support of an L/R site under a vertical load",
                    zero_v, math.nan, n, digits=0),
         C.Measured("of them in the top row", zero_top, math.nan, n, digits=0)),
        C.fraction_holds(bonds - zero, bonds, what=f"bonds with f > 0 ({where})"))
    worst = float(np.max(st["max_residual"]))
    balance = C.Claim.judged(
        "equilibrium", "Each site is in equilibrium and the load reaches the rigid boundary",
        (C.Measured("max |net force| / total weight", worst, math.nan, n, digits=1),
         C.Measured("max |reaction / weight - 1|",
                    float(np.max(np.abs(st["reaction_over_weight"] - 1))), math.nan, n,
                    digits=1)),
        C.at_most(max(worst, float(np.max(np.abs(st["reaction_over_weight"] - 1)))), 0.0,
                  BALANCE_TOL, digits=1), kind="method check")
    tot = st["n_S"] + st["n_L"] + st["n_R"]
    fs = bootstrap(lambda s_, t_: s_.sum() / t_.sum(), st["n_S"], tot, seed=1)
    fl = bootstrap(lambda s_, t_: s_.sum() / t_.sum(), st["n_L"], tot, seed=1)
    fr = bootstrap(lambda s_, t_: s_.sum() / t_.sum(), st["n_R"], tot, seed=1)
    p_s = C.Claim.judged(
        "p_S", "Configuration S is chosen with probability 1/2",
        (C.Measured("fraction of S sites", fs.value, fs.err, n, digits=4),),
        C.within(fs.value, fs.err, 0.5, digits=4), kind="method check")
    viol = int(st["n_rule_violations"].sum())
    n_lr = int(st["n_L"].sum() + st["n_R"].sum())
    rule = C.Claim.judged(
        "L_R_rule", "If S is not chosen, R is chosen when F_x > 0 and L when F_x < 0",
        (C.Measured("fraction of L sites", fl.value, fl.err, n, digits=4),
         C.Measured("fraction of R sites", fr.value, fr.err, n, digits=4),
         C.Measured("L/R sites against the sign of F_x", viol, math.nan, n, digits=0)),
        C.fraction_holds(n_lr - viol, n_lr, what="L and R sites on the side of F_x"),
        kind="method check")
    cone = C.Claim.judged(
        "cone", "If a site is shifted, only particles within its cone of influence can be "
                "displaced",
        (C.Measured("moving sites outside the cone", m["moved_outside_cone"], math.nan, 1,
                    digits=0),),
        C.fraction_holds(m["moved"] - m["moved_outside_cone"], m["moved"],
                         what=f"moving sites inside the 120° cone (the drawn {m['width']}×"
                              f"{m['height']} network)"))
    claims = (compressive, positive, balance, p_s, rule, cone)
    S = C.Sentence
    sentences = (
        S("The paper orients the triangular lattice with a principal axis vertical, so that "
          "every site has three lower neighbours and the isostatic configurations L, S, R can "
          "be chosen top-down. Panel (a) shows such a network with bond widths proportional "
          "to force; panel (b) the exact displacement field induced by shifting one boundary "
          "site upwards, with its 120° influence cone."),
        C.says(compressive, yes="No bond is tensile in any generated network ({reason}).",
               partly="", inconclusive="", no="Some bonds are tensile ({reason}).",
               not_comparable=""),
        C.says(positive,
               yes="Every bond carries a nonzero compression.",
               partly="", inconclusive="",
               no=f"But not every bond carries a nonzero force: {100 * zf.value:.2f} ± "
                  f"{100 * zf.err:.2f}% of the bonds carry exactly zero ({{reason}}).",
               not_comparable=""),
        S((f"All {zero} zero-force bonds are" if zero_v == zero else
           f"{zero_v} of the {zero} zero-force bonds are (the other {zero - zero_v} are not "
           "explained here)")
          + " the oblique support of an L or R site whose incoming force is exactly vertical: "
          "neither upper oblique neighbour presses on it, or their pushes cancel, as in the top "
          f"row where the load is the weight alone ({zero_top} of them). With F_x = 0 the rule "
          "picks L or R at random and the vertical D bond alone balances F; the oblique bond "
          "closes the site's rigid support (isostaticity needs it) but transmits nothing. In "
          "the paper's definition such a bond is no contact; in the model it is a zero-force "
          "bond of the rigid network. Its force is exactly 0.0, not a rounding residue."
          if zero else "No bond carries exactly zero force."),
        C.says(balance, yes="Every site is in equilibrium and the reactions on the rigid "
                            "boundary add up to the total weight, to float64 rounding.",
               partly="", inconclusive="",
               no="Force balance is violated beyond rounding ({reason}).",
               not_comparable=""),
        C.says(p_s, yes="S is chosen at rate {value:.4f} ± {error:.4f}, the rule's 1/2.",
               partly="",
               inconclusive="S is chosen at rate {value:.4f} ± {error:.4f}, between two and "
                            "three errors from 1/2 ({reason}).",
               no="S is chosen at rate {value:.4f} ± {error:.4f}, off 1/2 ({reason}).",
               not_comparable=""),
        C.says(rule, yes="Every L and R site sits on the side the sign of F_x prescribes; L and "
                         "R are equally frequent by the rule's mirror symmetry and less "
                         "frequent than S because S is drawn first.",
               partly="", inconclusive="",
               no="Some L/R sites are on the wrong side of F_x ({reason}).", not_comparable=""),
        C.says(cone, yes="No site outside the influence cone moves.",
               partly="", inconclusive="",
               no="Sites outside the cone move ({reason}).",
               not_comparable="Nothing moves in the drawn network."),
    )
    numbers = {"zero_force_share": zf.value, "zero_force_share_err": zf.err,
               "fraction_S": fs.value, "fraction_S_err": fs.err, "fraction_L": fl.value,
               "fraction_R": fr.value, "max_force_residual_rel": worst,
               "zero_force_bonds": zero, "zero_force_bonds_top_row": zero_top,
               "bonds": bonds, "sites": sites, "Dy_drawn": m["Dy"]}
    numbers = {k: float(v) for k, v in numbers.items() if math.isfinite(float(v))}
    return C.FigureReport(NUMBER, TITLE, claims, sentences, numbers,
                          {f"networks of {L}×{L} (statistics)": n, "drawn network": 1})


# --------------------------------------------------------------------------- size estimate


def estimated_resources(params: dict):
    """Memory (largest single sample) and one-core seconds of :func:`compute` for ``params``,
    before any work (:mod:`isostat.figures._estimate`; plot and report not counted)."""
    L = params["stats_size"]
    return total([ensemble(NetworkStatisticsTask(L, L), params["stats_samples"],
                           nbytes=network_bytes(L, L))])
