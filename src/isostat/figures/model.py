"""Figure 2 — the model (paper Fig. "twodim"): a drawn network with its L/S/R
configurations, force thickness, the influence cone and a displacement field."""

from __future__ import annotations

from pathlib import Path

import numpy as np

NUMBER = 2
NAME = "model"
TITLE = "The model: isostatic contact network, forces, influence cone, displacements"
PRESETS = {
    "test": {"width": 8, "height": 9, "seed": 4, "stats_size": 40, "stats_seed": 1},
    "quick": {"width": 14, "height": 16, "seed": 4, "stats_size": 300, "stats_seed": 1},
    "paper": {"width": 14, "height": 16, "seed": 4, "stats_size": 1000, "stats_seed": 1},
    "large": {"width": 14, "height": 16, "seed": 4, "stats_size": 2000, "stats_seed": 1},
}


def compute(params: dict, workdir: Path, log=print) -> None:
    from isostat.isostatic import displacements
    from isostat.lattice import Lattice
    from isostat.network import generate_network
    from isostat.perturbation import BoundaryShift
    from isostat.reproduce import save_data

    W, H = params["width"], params["height"]
    net = generate_network(W, H, seed=params["seed"])
    i0 = W // 2
    field = displacements(net, BoundaryShift(i0))
    cone = Lattice(W, H).cone_mask(i0, apex_row=1)
    cone[1, i0] = True
    moved_outside = int(np.sum(((field.dx != 0) | (field.dy != 0)) & ~cone))
    big = generate_network(params["stats_size"], params["stats_size"], seed=params["stats_seed"])
    counts = big.configuration_counts()
    n_free = sum(counts.values())
    meta = {
        "width": W, "height": H, "i0": i0,
        "min_force": float(big.forces.min()),
        "max_force_residual_rel": float(np.abs(big.force_residual()).max() / big.total_weight()),
        "reaction_over_weight": big.boundary_reaction() / big.total_weight(),
        "moved_outside_cone": moved_outside,
        "fraction_S": counts["S"] / n_free, "fraction_L": counts["L"] / n_free,
        "fraction_R": counts["R"] / n_free, "stats_sites": n_free,
        "Dy": field.susceptibility_y,
    }
    save_data(workdir, {"config": net.config, "overconstrained": net.overconstrained,
                        "forces": net.forces, "weights": net.weights, "dx": field.dx,
                        "dy": field.dy}, meta)


def plot(workdir: Path) -> Path:
    from isostat.figures._style import pyplot, save_figure
    from isostat.isostatic import DisplacementField
    from isostat.lattice import Lattice
    from isostat.network import ContactNetwork
    from isostat.perturbation import BoundaryShift
    from isostat.plot import draw_network
    from isostat.reproduce import load_data

    a, meta = load_data(workdir)
    plt = pyplot()
    H, W = a["config"].shape
    net = ContactNetwork(Lattice(W, H), a["config"], a["overconstrained"], a["forces"],
                         a["weights"])
    field = DisplacementField(a["dx"], a["dy"], a["dx"] * np.sqrt(3), BoundaryShift(meta["i0"]),
                              "data")
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2))
    draw_network(net, ax=axes[0], title="(a) configurations S, L, R; line width ∝ force")
    draw_network(net, field=field, ax=axes[1], cone_apex=(meta["i0"], 1),
                 title="(b) displacements of a unit boundary shift; 120° cone")
    return save_figure(fig, workdir)


def report(workdir: Path):
    from isostat.reproduce import ClaimRow, FigureReport, load_data

    _, m = load_data(workdir)
    n = m["stats_sites"]
    sig = (0.25 / n) ** 0.5
    rows = [
        ClaimRow("The rule builds compression-only networks (only f > 0 allowed)",
                 f"min bond force {m['min_force']:.3g} over {n} sites",
                 "yes" if m["min_force"] >= 0 else "no"),
        ClaimRow("Each site is in equilibrium; the load reaches the rigid boundary",
                 f"max |net force| / total weight = {m['max_force_residual_rel']:.1e}; "
                 f"reaction / weight = {m['reaction_over_weight']:.12f}",
                 "yes" if m["max_force_residual_rel"] < 1e-12 else "no"),
        ClaimRow("S chosen with probability 1/2; L and R otherwise by the sign of F_x",
                 f"S {m['fraction_S']:.4f} ± {sig:.4f}, L {m['fraction_L']:.4f}, "
                 f"R {m['fraction_R']:.4f}",
                 "yes" if abs(m["fraction_S"] - 0.5) < 5 * sig else "no"),
        ClaimRow("Only sites inside the 120° cone of the shifted site can move",
                 f"{m['moved_outside_cone']} sites moved outside the cone",
                 "yes" if m["moved_outside_cone"] == 0 else "no"),
    ]
    para = ("The paper orients the triangular lattice with a principal axis vertical, so that "
            "every site has three lower neighbours and the isostatic configurations L, S, R can "
            "be chosen top-down while keeping every force compressive. Panel (a) shows such a "
            "network with bond widths proportional to force; panel (b) the exact displacement "
            "field induced by shifting one boundary site upwards, confined to its 120° "
            "influence cone. The L:R balance reflects the mirror symmetry of the rule; "
            "L and R are less frequent than S because S is chosen first with probability 1/2.")
    numbers = {k: v for k, v in m.items() if isinstance(v, (int, float))}
    return FigureReport(NUMBER, TITLE, rows, para, numbers)
