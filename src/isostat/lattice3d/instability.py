"""Critical overload of the top-centre grain of a 3D pile (model §9 with the 2D definition).

The 2D definition (:func:`isostat.lattice.instability.critical_overload`, paper §4.1),
carried to the body-centred pile unchanged: an extra weight ``Δw`` on one site changes
every bond force by ``Δw φ_b`` (configurations fixed; ``φ`` is one top-down stress pass
of a unit load), and the **critical overload** ``Δw_c / w`` is the smallest ratio
``f_b / (-φ_b)`` over bonds with ``f_b > 0`` and ``φ_b < 0`` below the site.  Bonds with
``f_b == 0`` and ``φ_b < 0`` are *marginal* (any ``Δw > 0`` opens them; counted, not in
the minimum), as in 2D.

What the 3D geometry fixes (choices stated):

* the loaded site is the centre of the top layer, ``(W // 2, W // 2, H - 1)``;
* the **depth** of a bond is ``r0 - r`` with ``r`` the layer of its upper site (0 = the
  loaded site's own three supports), in *layers* (``Δz = 1/2``), as 2D's rows;
* its lateral position is two offsets ``(dx, dy)`` of its upper site from the loaded one,
  in lattice spacings ``a`` (minimum image; half-integers on layers of the other parity);
  the response lives in the downward square pyramid ``|dx|, |dy| <= depth / 2``;
* at ``O_v = 0`` only (an overconstrained 3D pile's response needs the elastic solve; not
  offered here).

Memory: the pile in full (42 B per site, :data:`isostat.lattice3d.network.PILE_BYTES_PER_SITE`)
plus three layers of the response.

References
----------
C. F. Moukarzel (1998), §4.1; model §9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isostat._validate import ResourceEstimate, check_int, check_probability
from isostat.lattice3d import _instability_kernels as ik
from isostat.lattice3d.geometry import N_BOUNDARY_LAYERS, Lattice3D
from isostat.lattice3d.network import PILE_BYTES_PER_SITE, Pile, generate_pile
from isostat.stats import mean_sem, weighted_linear_fit

__all__ = ["CriticalOverload3D", "critical_overload", "force_response", "fit_depth_decay",
           "DepthDecay3D", "CriticalOverloadTask3D", "estimated_instability_resources"]

#: The response ring is divided by ``2**RESCALE_LOG2`` when it outgrows it (exact).
RESCALE_LOG2 = 512
#: Wall seconds per site of one sample (generation in full + the response pass), one
#: core, measured on the shared development machine (W = H = 100: ~0.1 s), rounded up.
SECONDS_PER_SITE = 2.0e-7
_LOG10_2 = math.log10(2.0)


@dataclass(frozen=True)
class CriticalOverload3D:
    """Smallest extra weight on one site of a 3D pile that drives a loaded bond tensile.

    Attributes
    ----------
    value, log10 : float
        ``Δw_c / w`` and its ``log10`` (``inf`` if no bond is driven toward tension).
    layer, j, i, kind : int
        Upper site and bond kind (0 = D, 1–4 = Q) of the arg-min bond (-1 if none).
    depth : int
        ``load_layer - layer``.
    dx, dy : float
        Lateral offsets of its upper site from the loaded site, in spacings ``a``.
    layer_log10 : ndarray, shape (H,)
        Per layer: ``log10`` of the smallest ratio over its bonds (``inf`` where none and
        above the loaded layer).
    layer_driven, layer_marginal : ndarray, shape (H,), int64
        Bonds with ``φ < 0``, and of those the ones with ``f == 0``.
    force, response : float
        ``f_b`` and ``φ_b`` of the arg-min bond (``φ_b`` ``-inf`` past float64's range).
    rescaled : bool
        The response outgrew ``2**RESCALE_LOG2`` and was rescaled (exact powers of two).
    """

    value: float
    log10: float
    layer: int
    j: int
    i: int
    kind: int
    depth: int
    dx: float
    dy: float
    layer_log10: np.ndarray = field(repr=False)
    layer_driven: np.ndarray = field(repr=False)
    layer_marginal: np.ndarray = field(repr=False)
    load_layer: int = 0
    load_i: int = 0
    load_j: int = 0
    force: float = math.nan
    response: float = math.nan
    rescaled: bool = False

    @property
    def found(self) -> bool:
        return self.layer >= 0

    @property
    def n_marginal(self) -> int:
        return int(self.layer_marginal.sum())

    def depth_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """``(depth, log10 Δw_c(depth))`` for depths 0 … load_layer - 2."""
        layers = np.arange(self.load_layer, N_BOUNDARY_LAYERS - 1, -1)
        return self.load_layer - layers, self.layer_log10[layers]


def _offset(k: int, r: int, k0: int, r0: int, W: int) -> float:
    """Lateral offset in spacings ``a`` (minimum image) of index ``k`` on layer ``r``."""
    d = (2 * k + r % 2 - 2 * k0 - r0 % 2) % (2 * W)
    if d > W:
        d -= 2 * W
    return 0.5 * d


def _load_site(W: int, H: int, load_layer, load_i, load_j) -> tuple[int, int, int]:
    r0 = H - 1 if load_layer is None else check_int("load_layer", load_layer,
                                                     N_BOUNDARY_LAYERS, H - 1)
    i0 = W // 2 if load_i is None else check_int("load_i", load_i, 0, W - 1)
    j0 = W // 2 if load_j is None else check_int("load_j", load_j, 0, W - 1)
    return r0, i0, j0


def _check_pile(pile: Pile) -> None:
    if not isinstance(pile, Pile):
        raise TypeError(f"pile must be an isostat.lattice3d.Pile, got {type(pile).__name__}")
    if not pile.is_isostatic:
        raise ValueError(f"the 3D critical overload needs an isostatic pile (O_v = 0); this "
                         f"one has {pile.n_overconstrained} overconstrained sites")


def force_response(pile: Pile, *, load_layer: int | None = None, load_i: int | None = None,
                   load_j: int | None = None) -> np.ndarray:
    """``φ`` of every bond, shape (H, W, W, 5): the force change per unit extra weight on the
    loaded site, configurations fixed (zero on absent bonds and outside the cone).

    Raises ``OverflowError`` where the response outgrows ``2**RESCALE_LOG2`` (use
    :func:`critical_overload`, which rescales).
    """
    _check_pile(pile)
    W, H = pile.width, pile.height
    r0, i0, j0 = _load_site(W, H, load_layer, load_i, load_j)
    phi = np.zeros((H, W, W, 5))
    e = ik.critical_overload_pass(W, pile.config, pile.forces, r0, i0, j0, RESCALE_LOG2,
                                  np.full(H, np.inf), np.zeros(H, np.int64),
                                  np.zeros(H, np.int64), np.full(4, -1, np.int64),
                                  np.zeros(4), phi)
    if e:
        raise OverflowError(f"the response outgrew 2**{RESCALE_LOG2} (pile of {H} layers)")
    return phi


def critical_overload(pile_or_width, height: int | None = None, *, seed=0, p_sym: float = 0.5,
                      load_layer: int | None = None, load_i: int | None = None,
                      load_j: int | None = None) -> CriticalOverload3D:
    """Critical overload of the top-centre grain (or another site) of one isostatic 3D pile.

    Parameters
    ----------
    pile_or_width : Pile or int
        A generated isostatic :class:`~isostat.lattice3d.network.Pile`, or ``W`` (then
        ``height``, ``seed`` and ``p_sym`` generate one with
        :func:`~isostat.lattice3d.network.generate_pile`).
    height : int
        ``H`` (layers in all, boundary included) when a width is given.
    load_layer, load_i, load_j : int, optional
        The loaded site (default ``(W // 2, W // 2, H - 1)``).

    Returns
    -------
    CriticalOverload3D

    Examples
    --------
    >>> c = critical_overload(8, 10, seed=2)
    >>> c.found, 0 < c.value < 1e3, c.depth >= 0
    (True, True, True)
    """
    if isinstance(pile_or_width, Pile):
        pile = pile_or_width
    else:
        if height is None:
            raise ValueError("height is required with a width (or pass a Pile)")
        lat = Lattice3D(pile_or_width, height)
        check_probability("p_sym", p_sym)
        pile = generate_pile(lat.width, lat.height, p_sym=p_sym, seed=seed)
    _check_pile(pile)
    W, H = pile.width, pile.height
    r0, i0, j0 = _load_site(W, H, load_layer, load_i, load_j)
    row_log2 = np.full(H, np.inf)
    nd = np.zeros(H, np.int64)
    nm = np.zeros(H, np.int64)
    bi = np.full(4, -1, np.int64)
    bv = np.zeros(4)
    e = ik.critical_overload_pass(W, pile.config, pile.forces, r0, i0, j0, RESCALE_LOG2,
                                  row_log2, nd, nm, bi, bv, np.zeros((0, 1, 1, 1)))
    layer_log10 = row_log2 * _LOG10_2
    r, j, i, k = (int(x) for x in bi)
    if r < 0:
        value = log10 = math.inf
        dx = dy = force = resp = math.nan
    else:
        log10 = float(bv[0]) * _LOG10_2
        value = 10.0 ** log10
        dx = _offset(i, r, i0, r0, W)
        dy = _offset(j, r, j0, r0, W)
        force = float(bv[1])
        resp = float(bv[2]) * 2.0 ** bv[3] if bv[3] < 1000 else -math.inf
    return CriticalOverload3D(value=value, log10=log10, layer=r, j=j, i=i, kind=k,
                              depth=(r0 - r) if r >= 0 else -1, dx=dx, dy=dy,
                              layer_log10=layer_log10, layer_driven=nd, layer_marginal=nm,
                              load_layer=r0, load_i=i0, load_j=j0, force=force,
                              response=resp, rescaled=bool(e))


@dataclass(frozen=True)
class DepthDecay3D:
    """``<log10 Δw_c(depth)> = intercept - rate · depth`` over a depth window (decades per
    layer); ``rate_err`` from the scatter of the per-sample slopes (mean ± std/sqrt(n))."""

    rate: float
    rate_err: float
    intercept: float
    depth_min: int
    depth_max: int
    samples: int
    depths: np.ndarray = field(repr=False)
    mean_log10: np.ndarray = field(repr=False)
    sem_log10: np.ndarray = field(repr=False)


def fit_depth_decay(layer_log10: np.ndarray, load_layer: int, depth_min: int = 1,
                    depth_max: int | None = None) -> DepthDecay3D:
    """Decay rate of the per-depth critical overload, samples ``(n >= 2, H)`` of
    :attr:`CriticalOverload3D.layer_log10` (the 2D estimator of
    :func:`isostat.lattice.instability.fit_depth_decay`, per layer)."""
    a = np.asarray(layer_log10, dtype=float)
    if a.ndim != 2 or a.shape[0] < 2:
        raise ValueError("layer_log10 must have shape (n_samples >= 2, H)")
    dmax = load_layer - N_BOUNDARY_LAYERS if depth_max is None else int(depth_max)
    depths = np.arange(int(depth_min), dmax + 1)
    if len(depths) < 2:
        raise ValueError(f"the depth window {depth_min}..{dmax} must hold at least two depths")
    v = a[:, load_layer - depths]
    v = np.where(np.isfinite(v), v, np.nan)
    slopes = [weighted_linear_fit(depths[np.isfinite(row)], row[np.isfinite(row)]).slope
              for row in v]
    _, err, _ = mean_sem(slopes)
    mean = np.nanmean(v, axis=0)
    n = np.sum(np.isfinite(v), axis=0)
    sem = np.nanstd(v, axis=0) / np.sqrt(np.maximum(n, 1))
    ok = np.isfinite(mean)
    fit = weighted_linear_fit(depths[ok], mean[ok])
    return DepthDecay3D(rate=-fit.slope, rate_err=err, intercept=fit.intercept,
                        depth_min=int(depth_min), depth_max=int(dmax), samples=a.shape[0],
                        depths=depths, mean_log10=mean, sem_log10=sem)


def estimated_instability_resources(width: int, height: int,
                                    samples: int = 1) -> ResourceEstimate:
    """Peak memory (bytes) and wall time (s, one core) of ``samples`` 3D critical overloads.

    >>> estimated_instability_resources(1000, 1000).bytes > 4e10
    True
    """
    W, H, n = max(int(width), 2), max(int(height), 3), max(int(samples), 1)
    sites = float(W) ** 2 * H
    return ResourceEstimate(PILE_BYTES_PER_SITE * sites + 3 * 24.0 * W * W + 8.0 * 4 * H * n,
                            SECONDS_PER_SITE * sites * n)


@dataclass(frozen=True)
class CriticalOverloadTask3D:
    """One sample: the critical overload of the top-centre grain of a ``W × W × H`` pile
    (``O_v = 0``), for :func:`isostat.ensemble.engine.run_ensemble`.

    Per-sample fields: ``log10_critical``, ``critical_depth``, ``critical_dx``,
    ``critical_dy``, ``n_marginal``, ``layer_log10_critical`` (H,).
    """

    width: int
    height: int
    p_sym: float = 0.5
    name: str = field(default="instability3d", init=False)

    per_sample = ("log10_critical", "critical_depth", "critical_dx", "critical_dy",
                  "n_marginal", "layer_log10_critical")
    summed = ()

    def __post_init__(self) -> None:
        Lattice3D(self.width, self.height)
        check_probability("p_sym", self.p_sym)

    def params(self) -> dict:
        return {"width": self.width, "height": self.height, "p_sym": self.p_sym}

    def estimated_sample_seconds(self) -> float:
        return estimated_instability_resources(self.width, self.height).seconds

    def sample(self, seed) -> dict:
        c = critical_overload(self.width, self.height, seed=seed, p_sym=self.p_sym)
        return {"log10_critical": c.log10, "critical_depth": c.depth, "critical_dx": c.dx,
                "critical_dy": c.dy, "n_marginal": c.n_marginal,
                "layer_log10_critical": c.layer_log10}
