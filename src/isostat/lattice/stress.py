"""Stress response to one stretched bond and its decay with distance (paper §3).

References
----------
C. F. Moukarzel (1998), §3 ("On isostatic systems, stresses are uncorrelated").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from isostat._validate import check_int, check_real
from isostat.elastic.framework import Framework
from isostat.elastic.system import (ElasticSolution, Method, bond_elongations, bond_force_changes,
                                    solve_elastic)
from isostat.lattice.geometry import N_BOUNDARY_ROWS
from isostat.lattice.network import generate_network

__all__ = ["ElasticResponse", "StressResponse", "DecayProfile", "StressDecayTask",
           "elastic_response", "stress_response", "decay_profile"]


@dataclass(frozen=True)
class ElasticResponse:
    """Elastic response of a framework to rest-length changes (:func:`elastic_response`).

    Attributes
    ----------
    u : ndarray, shape (n, 2)
        Displacements of all joints (fixed ones zero).
    elongation : ndarray, shape (m,)
        ``δl_b = d_b · (u_{b1} - u_{b0})``.
    force_change : ndarray, shape (m,)
        ``δf_b = k_b (eps_b - δl_b)``, compression positive.
    residual : float
        ``||K u - b|| / ||b||``.
    trusted : bool
        The solve's trust flag (:class:`isostat.elastic.system.ElasticSolution`).
    solution : ElasticSolution
        The full record (forward error, method, back-end).
    """

    u: np.ndarray
    elongation: np.ndarray
    force_change: np.ndarray
    residual: float
    trusted: bool
    solution: ElasticSolution


def elastic_response(framework, rest_length_change: np.ndarray, *,
                     method: Method = "dense") -> ElasticResponse:
    """Minimise ``E = 1/2 Σ k_b (δl_b - eps_b)²`` over the free joints.

    A thin view of :func:`isostat.elastic.system.solve_elastic` (default its dense reference
    method: for small frameworks such as pantographs) with the bond elongations and force
    changes (formerly pantograph's own dense least-squares solve).

    Parameters
    ----------
    framework : Framework
        Fixed joints held at rest.
    rest_length_change : ndarray, shape (m,)
    method : {"auto", "direct", "pcg", "cg", "dense"}

    Returns
    -------
    ElasticResponse
    """
    eps = np.asarray(rest_length_change, dtype=float)
    if eps.shape != (framework.n_bonds,):
        raise ValueError(f"rest_length_change must have shape ({framework.n_bonds},), "
                         f"got {eps.shape}")
    sol = solve_elastic(framework, rest_length_change=eps, method=method)
    u = np.asarray(sol.displacements)
    dl = bond_elongations(framework, u)
    return ElasticResponse(u, dl, framework.stiffness * (eps - dl), float(sol.residual),
                           bool(sol.trusted), sol)

@dataclass(frozen=True)
class StressResponse:
    """Change of every bond force and joint position when one bond is stretched.

    Attributes
    ----------
    bond : int
        Index of the stretched bond.
    eps : float
        Its rest-length change.
    force_change : ndarray, shape (m,)
        ``δf_b = k_b (eps_b - δl_b)``, compression positive (model §3).
    displacements : ndarray, shape (n, 2)
    solution : ElasticSolution
    """

    bond: int
    eps: float
    force_change: np.ndarray
    displacements: np.ndarray
    solution: ElasticSolution


def stress_response(framework: Framework, bond: int, eps: float = 1.0, *,
                    method: Method = "direct", rtol: float = 1e-10, **solver_options
                    ) -> StressResponse:
    """Stretch bond ``bond`` by ``eps`` and return the change of every bond force.

    On an isostatic network (``O_v = 0``) every bond, the stretched one included,
    reaches its new rest length: **no** force changes (stresses are uncorrelated).
    With overconstraints the self-stress of the overconstrained region spreads the
    change over long distances while the displacements decay fast.

    References
    ----------
    Moukarzel (1998), §3 ("On isostatic systems, stresses are uncorrelated").
    """
    bond = check_int("bond", bond, minimum=0, maximum=framework.n_bonds - 1)
    eps = check_real("eps", eps)
    e = np.zeros(framework.n_bonds)
    e[bond] = eps
    sol = solve_elastic(framework, rest_length_change=e, method=method, rtol=rtol,
                        **solver_options)
    df = bond_force_changes(framework, sol.displacements, e)
    return StressResponse(bond, eps, df, sol.displacements, sol)


@dataclass(frozen=True)
class DecayProfile:
    """Radially binned decay of a response with the distance from the stretched bond.

    Attributes
    ----------
    edges : ndarray, shape (nbins + 1,)
        Bin edges in distance (bond lengths) from the stretched bond's midpoint.
    distance : ndarray, shape (nbins,)
        Mean distance in each bin.
    force_change : ndarray, shape (nbins,)
        Mean ``|δf|`` of the bonds whose midpoints fall in the bin (the stretched
        bond itself excluded).
    displacement : ndarray, shape (nbins,)
        Mean ``|δ|`` of the joints in the bin.
    bond_counts, joint_counts : ndarray, shape (nbins,), int64
    """

    edges: np.ndarray
    distance: np.ndarray
    force_change: np.ndarray
    displacement: np.ndarray
    bond_counts: np.ndarray
    joint_counts: np.ndarray


def decay_profile(framework: Framework, response: StressResponse, *, bin_width: float = 1.0,
                  max_distance: float | None = None) -> DecayProfile:
    """Mean ``|δf|`` and ``|δ|`` versus distance from the stretched bond (minimum image in x)."""
    bin_width = check_real("bin_width", bin_width, minimum=0.0, strict_minimum=True)
    pos = framework.positions
    vec = framework.bond_vectors()
    mid_all = pos[framework.bonds[:, 0]] + 0.5 * vec
    centre = mid_all[response.bond]

    def dist(p):
        d = p - centre
        if framework.period_x is not None:
            d[:, 0] -= framework.period_x * np.round(d[:, 0] / framework.period_x)
        return np.hypot(d[:, 0], d[:, 1])

    rb = dist(mid_all.copy())
    rj = dist(pos.copy())
    top = float(max(rb.max(), rj.max())) if max_distance is None else float(max_distance)
    edges = np.arange(0.0, top + bin_width, bin_width)
    nb = len(edges) - 1
    others = np.ones(framework.n_bonds, dtype=bool)
    others[response.bond] = False
    ib = np.clip(np.digitize(rb[others], edges) - 1, 0, nb - 1)
    ij = np.clip(np.digitize(rj, edges) - 1, 0, nb - 1)
    inb = rb[others] < edges[-1]
    inj = rj < edges[-1]
    bc = np.bincount(ib[inb], minlength=nb)
    jc = np.bincount(ij[inj], minlength=nb)
    fsum = np.bincount(ib[inb], weights=np.abs(response.force_change[others])[inb], minlength=nb)
    usum = np.bincount(ij[inj], weights=np.hypot(*response.displacements.T)[inj], minlength=nb)
    dsum = np.bincount(ib[inb], weights=rb[others][inb], minlength=nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        return DecayProfile(edges, dsum / bc, fsum / bc, usum / jc, bc, jc)


@dataclass(frozen=True)
class StressDecayTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): one bond stretched at the
    bottom of a network, the response measured layer by layer inside its influence cone.

    Sample ``k`` draws a ``width × height`` network with overconstraint density ``ov``,
    picks at random (same generator) one of the bonds below site
    ``(width // 2, apex_row)``, stretches it by ``eps = 1`` and solves the elastic
    problem (:func:`stress_response`).  Layer ``h`` is row ``apex_row + h``; its cone
    sites are those of :meth:`isostat.lattice.geometry.Lattice.cone_mask` (a 120° cone whose apex
    is the stretched bond's upper site — where the paper measures ``P_h(δy)``).

    Per-sample fields (``L = height - apex_row`` layers)

    * ``layer_displacement`` (L,) — mean ``|δ|`` (units of ε) over the cone sites of layer h;
    * ``layer_force_change`` (L,) — mean ``|δf|`` (units of k ε) over the bonds whose upper
      site is a cone site of layer h, the stretched bond excluded;
    * ``max_other_force_change`` — ``max |δf|`` over every other bond of the network;
    * ``residual``, ``trusted`` — the elastic solve's record.

    No summed fields.

    References
    ----------
    Moukarzel (1998), §3 (stresses uncorrelated on isostatic networks, correlated and
    with fast-decaying displacements on overconstrained ones) and Fig. "deltaov".
    """

    width: int
    height: int
    ov: float = 0.0
    apex_row: int = 2
    method: str = "direct"
    name: str = field(default="stress_decay", init=False)

    per_sample = ("layer_displacement", "layer_force_change", "max_other_force_change",
                  "residual", "trusted")
    summed = ()

    def __post_init__(self) -> None:
        check_int("width", self.width, minimum=2)
        check_int("apex_row", self.apex_row, minimum=N_BOUNDARY_ROWS)
        check_int("height", self.height, minimum=self.apex_row + 2)
        check_real("ov", self.ov, minimum=0.0, maximum=1.0)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "ov": self.ov,
                "apex_row": self.apex_row, "method": self.method}

    def estimated_sample_seconds(self) -> float:
        """Rough wall time of one sample on one core (a sparse direct solve)."""
        sites = float(self.width) * float(self.height)
        return 1e-5 * sites * (max(sites, 1e4) / 1e4) ** 0.3 + 1e-3

    def sample(self, seed) -> dict:
        W, H, r = self.width, self.height, self.apex_row
        i0 = W // 2
        rng = np.random.default_rng(seed)
        net = generate_network(W, H, ov=self.ov, seed=rng)
        kinds = np.flatnonzero(net.has_bond()[r, i0])
        kind = int(kinds[rng.integers(len(kinds))])
        b = net.bond_arrays()
        bond = int(np.flatnonzero((b.upper == r * W + i0) & (b.kind == kind))[0])
        fw = net.framework()
        resp = stress_response(fw, bond, 1.0, method=self.method)
        cone = net.lattice.cone_mask(i0, r)
        u = np.hypot(*resp.displacements.T).reshape(H, W)
        layers = np.arange(r, H)
        disp = np.array([u[row][cone[row]].mean() for row in layers])
        df = np.abs(resp.force_change)
        others = np.ones(len(df), dtype=bool)
        others[bond] = False
        upper_row = b.upper // W
        in_cone = cone.reshape(-1)[b.upper] & others
        fsum = np.bincount(upper_row[in_cone], weights=df[in_cone], minlength=H)[r:]
        fcount = np.bincount(upper_row[in_cone], minlength=H)[r:]
        with np.errstate(invalid="ignore", divide="ignore"):
            fmean = np.where(fcount > 0, fsum / np.maximum(fcount, 1), np.nan)
        return {"layer_displacement": disp, "layer_force_change": fmean,
                "max_other_force_change": float(df[others].max(initial=0.0)),
                "residual": float(resp.solution.residual),
                "trusted": bool(resp.solution.trusted)}
