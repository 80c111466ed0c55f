"""Exact displacement response of isostatic 3D piles (model §9, ``O_v = 0``).

Every unperturbed bond keeps its length, so each free site's displacement follows
from its three supports by a 3×3 solve, bottom-up, exactly (in the scaled variables
``(X, Y, Z) = (a u_x, a u_y, u_z)`` each step adds, subtracts and halves).  Two routes:

* :func:`displacements` — full ``(H, W, W)`` fields of a given :class:`~isostat.lattice3d.network.Pile`,
  by the compiled kernel, the NumPy reference or exact fractions.
* :func:`stream_realisation` — generation and propagation streamed: pass 1 generates
  top-down with three layers of forces in memory and keeps the configurations packed
  at 4 bits per site; pass 2 propagates bottom-up with three layers of displacements,
  each layer rescaled by a power of two (exact) once it exceeds ``2**rescale_log2``,
  its exponent kept, so heights far beyond float64's range work.  Memory:
  ``ceil(W²/2)`` bytes per layer (0.5 byte per site) plus ``120 W²`` bytes of rings
  (:func:`stream_plan`).

References
----------
Model §9 and §4–5; C. F. Moukarzel (1998), §3.1.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from isostat._progress import Progress
from isostat._validate import check_choice, check_int, check_memory, check_probability, check_real
from isostat.lattice.exact import HeightHistograms, histogram_edges
from isostat.lattice3d import _kernels, _reference
from isostat.lattice3d.geometry import N_BOUNDARY_LAYERS, SPACING, SUPPORTS, Lattice3D
from isostat.lattice3d.network import Pile, pile_keys
from isostat.lattice3d.rational import displacements_exact

__all__ = ["DisplacementField3D", "StreamResult3D", "StreamPlan3D", "displacements",
           "stream_realisation", "stream_plan", "pack_config"]

LOG10_2 = math.log10(2.0)
#: A layer is rescaled once its largest entry exceeds 2**RESCALE_LOG2 (squares of such
#: values summed over 10**9 sites stay far below float64's 2**1024).
RESCALE_LOG2 = 400
#: Sites per kernel call between progress updates.
_CHUNK_SITES = 4_000_000


def pack_config(config: np.ndarray) -> np.ndarray:
    """Configurations (H, W, W) packed two per byte, shape (H, ceil(W²/2)), uint8."""
    H = config.shape[0]
    flat = config.reshape(H, -1).astype(np.uint8)
    if flat.shape[1] % 2:
        flat = np.concatenate([flat, np.zeros((H, 1), dtype=np.uint8)], axis=1)
    return (flat[:, 0::2] | (flat[:, 1::2] << 4)).astype(np.uint8)


@dataclass(frozen=True)
class DisplacementField3D:
    """Displacements of every site, shape (H, W, W) each (boundary layers included).

    ``dx, dy, dz`` true displacements; ``X, Y, Z`` the scaled exact variables as stored
    (true ``Z = Z · 2**exponent[r]``); ``exponent`` (H,) the layers' power-of-two scales
    (zero unless a layer exceeded ``2**rescale_log2``).
    """

    dx: np.ndarray
    dy: np.ndarray
    dz: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    exponent: np.ndarray
    method: str

    @property
    def susceptibility_z(self) -> float:
        """``D_z = Σ δz_i²`` over free sites (model §9)."""
        return float(np.sum(self.dz[N_BOUNDARY_LAYERS:] ** 2))


def _check_apex(W: int, i0, j0) -> tuple[int, int]:
    i0 = W // 2 if i0 is None else check_int("i0", i0, minimum=0, maximum=W - 1)
    j0 = W // 2 if j0 is None else check_int("j0", j0, minimum=0, maximum=W - 1)
    return i0, j0


def _run_propagation(packed, W, H, i0, j0, amount, rescale_log2, rows, edges0, bpd, nb,
                     store, bar=None):
    X = np.zeros((3, W, W))
    Y = np.zeros((3, W, W))
    Z = np.zeros((3, W, W))
    Z[1, j0, i0] = amount
    exps = np.zeros(3, dtype=np.int64)
    out = {k: np.full(H, -np.inf) for k in ("sum_z2", "sum_xy2", "max_z")}
    for k in ("layer_exp", "n_cone", "n_zero", "n_pos"):
        out[k] = np.zeros(H, dtype=np.int64)
    hz = np.zeros(len(rows), dtype=np.int64)
    hp = np.zeros((len(rows), nb), dtype=np.int64)
    hn = np.zeros((len(rows), nb), dtype=np.int64)
    hist_state = np.zeros(1, dtype=np.int64)
    step = max(1, _CHUNK_SITES // (W * W))
    r = N_BOUNDARY_LAYERS
    while r < H:
        top = min(H - 1, r + step - 1)
        _kernels.propagate_layers(W, r, top, packed, 0, X, Y, Z, exps, i0, j0, rescale_log2,
                                  rows, hist_state, edges0, bpd, out["sum_z2"], out["sum_xy2"],
                                  out["max_z"], out["layer_exp"], out["n_cone"], out["n_zero"],
                                  out["n_pos"], hz, hp, hn, store)
        if bar is not None:
            bar.update(top - r + 1)
        r = top + 1
    out.update(hist_zero=hz, hist_pos=hp, hist_neg=hn)
    return out


def displacements(pile: Pile, *, i0: int | None = None, j0: int | None = None,
                  amount: float = 1.0, method: str = "numba",
                  rescale_log2: int = RESCALE_LOG2) -> DisplacementField3D:
    """Exact displacement field of an isostatic pile: site ``(i0, j0, 1)`` (default
    ``(W // 2, W // 2, 1)``) shifted by ``(0, 0, amount)``, every other boundary site fixed.

    Parameters
    ----------
    pile : Pile
        Must be isostatic (no redundant bond).
    method : {"numba", "numpy", "rational"}
        Compiled kernel, NumPy reference, or exact fractions (small piles).
    rescale_log2 : int
        Layer rescaling threshold (numba and numpy; tests lower it).

    Examples
    --------
    >>> from isostat.lattice3d.network import generate_pile
    >>> field = displacements(generate_pile(4, 6, seed=3))
    >>> field.dz.shape
    (6, 4, 4)
    """
    check_choice("method", method, ("numba", "numpy", "rational"))
    if not pile.is_isostatic:
        raise ValueError(f"the exact engine needs an isostatic pile, this one has "
                         f"{pile.n_overconstrained} overconstrained sites (O_v > 0 needs the "
                         f"3D elastic solve)")
    W, H = pile.width, pile.height
    i0, j0 = _check_apex(W, i0, j0)
    amount = check_real("amount", amount)
    rescale_log2 = check_int("rescale_log2", rescale_log2, minimum=2, maximum=480)
    if method == "numba":
        store = np.zeros((H, W, W, 3))
        res = _run_propagation(pack_config(pile.config), W, H, i0, j0, amount, rescale_log2,
                               np.zeros(0, dtype=np.int64), 0.0, 1, 2, store)
        store[1, j0, i0, 2] = amount
        X, Y, Z = store[..., 0], store[..., 1], store[..., 2]
        exps = res["layer_exp"]
    elif method == "numpy":
        res = _reference.propagate(pile.config, i0, j0, amount, rescale_log2, [], 0.0, 1, 2)
        X, Y, Z, exps = res["X"], res["Y"], res["Z"], res["exps"]
    else:
        U = displacements_exact(pile.config, W, H, i0, j0, amount)
        A = np.array([[[[float(v) for v in site] for site in row] for row in layer]
                      for layer in U])
        X, Y, Z = A[..., 0], A[..., 1], A[..., 2]
        exps = np.zeros(H, dtype=np.int64)
    scale = np.exp2(exps.astype(float))[:, None, None]
    return DisplacementField3D(X * scale / SPACING, Y * scale / SPACING, Z * scale,
                               X, Y, Z, np.asarray(exps), method)


@dataclass(frozen=True)
class StreamPlan3D:
    """Memory of one streamed realisation: ``packed_bytes`` (0.5 byte per site),
    ``ring_bytes`` (the larger of the generation rings, ``120 W²``, and the propagation
    rings, ``72 W²``: they are never alive together) and the per-layer outputs."""

    width: int
    height: int
    packed_bytes: int
    ring_bytes: int
    nbytes: int

    @property
    def bytes_per_site(self) -> float:
        return self.nbytes / (self.width ** 2 * self.height)


def stream_plan(width: int, height: int) -> StreamPlan3D:
    """The memory :func:`stream_realisation` allocates, before any work.

    >>> stream_plan(1000, 1000).packed_bytes
    500000000
    """
    W, H = int(width), int(height)
    packed = H * ((W * W + 1) // 2)
    rings = 120 * W * W
    outputs = 8 * 8 * H
    return StreamPlan3D(W, H, packed, rings, packed + rings + outputs)


@dataclass(frozen=True)
class StreamResult3D:
    """One realisation streamed by :func:`stream_realisation` (logarithms throughout).

    Attributes
    ----------
    width, height : int
    log10_Dz, log10_D : float
        ``log10 D_z`` (``D_z = Σ δz²`` over free sites) and ``log10 D`` (``Σ |δ|²``);
        ``-inf`` when nothing moved.
    layer_log10_sum_dz2 : ndarray, shape (H,)
        ``log10 Σ δz²`` of each layer.
    layer_log10_max_dz : ndarray, shape (H,)
        ``log10 max |δz|`` of each layer (the cutoff ``δ_M`` of one sample).
    layer_cone, layer_zero, layer_positive : ndarray, shape (H,), int64
        Cone sites, and those with ``δz == 0`` and ``δz > 0``, per layer.
    histograms : HeightHistograms or None
        ``P_h(δz)`` counts (the 2D record; ``rows`` are layers).
    config_counts : ndarray, shape (8,), int64
        Free sites by configuration code.
    zero_force_bonds, support_bonds : int
        Support bonds carrying exactly zero force, and all support bonds (``3 W² (H-2)``).
    boundary_reaction, total_weight : float
    log2_scale : int
        Largest power of two by which a layer was rescaled.
    seconds : float
    """

    width: int
    height: int
    log10_Dz: float
    log10_D: float
    layer_log10_sum_dz2: np.ndarray
    layer_log10_max_dz: np.ndarray
    layer_cone: np.ndarray
    layer_zero: np.ndarray
    layer_positive: np.ndarray
    histograms: HeightHistograms | None
    config_counts: np.ndarray
    zero_force_bonds: int
    support_bonds: int
    boundary_reaction: float
    total_weight: float
    log2_scale: int
    seconds: float

    @property
    def zero_force_share(self) -> float:
        return self.zero_force_bonds / self.support_bonds

    @property
    def oblique_fraction(self) -> float:
        return float(self.config_counts[:4].sum() / self.config_counts.sum())


def _log10_sum(log2_terms: np.ndarray) -> float:
    t = log2_terms[np.isfinite(log2_terms)]
    if t.size == 0:
        return -math.inf
    m = t.max()
    return float((m + np.log2(np.sum(np.exp2(t - m)))) * LOG10_2)


def stream_realisation(width: int, height: int, *, p_sym: float = 0.5, weight: float = 1.0,
                       seed=0, i0: int | None = None, j0: int | None = None,
                       hist_heights=(), hist_log10_min: float = -20.0,
                       hist_log10_max: float | None = None, bins_per_decade: int = 4,
                       rescale_log2: int = RESCALE_LOG2, progress: bool = False,
                       method: str = "numba") -> StreamResult3D:
    """Generate an isostatic 3D pile and propagate the default perturbation, streaming.

    The pile is identical to ``generate_pile(width, height, seed=seed, p_sym=p_sym,
    weight=weight)`` (same random streams), so results can be cross-checked.

    Parameters
    ----------
    width, height : int
        ``W >= 2``, ``H >= 3``.
    p_sym, weight, seed
        As in :func:`isostat.lattice3d.network.generate_pile` (``O_v = 0``).
    i0, j0 : int, optional
        Apex ``(i0, j0, 1)``, default ``(W // 2, W // 2)``.
    hist_heights : sequence of int
        Heights ``h >= 1`` above the apex (layer ``1 + h``) at which to histogram
        ``log10 |δz|`` over the cone.
    hist_log10_min, hist_log10_max, bins_per_decade
        Histogram range and resolution (default max: ``max(40, 0.06 H)``).
    rescale_log2 : int
        Layer rescaling threshold (tests lower it).
    progress : bool
        Progress (layers generated and propagated) on stderr.
    method : {"numba", "numpy"}
        Compiled kernels or the NumPy reference (small piles; bit for bit the same).

    Returns
    -------
    StreamResult3D
    """
    lattice = Lattice3D(width, height)
    W, H = lattice.width, lattice.height
    p_sym = check_probability("p_sym", p_sym)
    weight = check_real("weight", weight, minimum=0.0, strict_minimum=True)
    check_choice("method", method, ("numba", "numpy"))
    i0, j0 = _check_apex(W, i0, j0)
    bins_per_decade = check_int("bins_per_decade", bins_per_decade, minimum=1)
    rescale_log2 = check_int("rescale_log2", rescale_log2, minimum=2, maximum=480)
    heights = np.array(sorted({check_int("hist_heights", h, minimum=1, maximum=H - 2)
                               for h in hist_heights}), dtype=np.int64)
    rows = heights + 1
    if hist_log10_max is None:
        hist_log10_max = max(40.0, 0.06 * H)
    edges = histogram_edges(hist_log10_min, hist_log10_max, bins_per_decade)
    nb = len(edges) + 1
    plan = stream_plan(W, H)
    check_memory(plan.nbytes, f"a {W} x {W} x {H} streamed 3D realisation")

    t0 = time.perf_counter()
    keys = pile_keys(seed)
    stats = np.zeros(10, dtype=np.int64)
    reaction = np.zeros(1)
    if method == "numpy":
        config, _, forces, react = _reference.generate(W, H, keys[0], keys[1], p_sym, 0.0, weight)
        free = forces[N_BOUNDARY_LAYERS:]
        sup = np.zeros(free.shape, dtype=bool)
        sup[:] = SUPPORTS[config[N_BOUNDARY_LAYERS:]]
        stats[:8] = np.bincount(config[N_BOUNDARY_LAYERS:].ravel(), minlength=8)
        stats[8] = int(((free == 0.0) & sup).sum())
        stats[9] = int(sup.sum())
        reaction[0] = react
        out = _reference.propagate(config, i0, j0, 1.0, rescale_log2, list(rows),
                                   float(edges[0]), bins_per_decade, nb)
        out["layer_exp"] = out["exps"]
    else:
        packed = np.zeros((H, (W * W + 1) // 2), dtype=np.uint8)
        bar = Progress(2 * (H - N_BOUNDARY_LAYERS), "layers", enabled=progress)
        with bar:
            fD = np.zeros((3, W, W))
            fQ = np.zeros((3, 4, W, W))
            empty3 = np.zeros((0, 1, 1), dtype=np.uint8)
            step = max(1, _CHUNK_SITES // (W * W))
            r = H - 1
            while r >= N_BOUNDARY_LAYERS:
                bottom = max(N_BOUNDARY_LAYERS, r - step + 1)
                _kernels.generate_layers(W, r, bottom, np.uint64(keys[0]), np.uint64(keys[1]),
                                         p_sym, 0.0, weight, fD, fQ, packed, 0, empty3,
                                         np.zeros((0, 1, 1), dtype=np.int8),
                                         np.zeros((0, 1, 1, 5)), stats, reaction)
                bar.update(r - bottom + 1)
                r = bottom - 1
            del fD, fQ
            out = _run_propagation(packed, W, H, i0, j0, 1.0, rescale_log2, rows,
                                   float(edges[0]), bins_per_decade, nb,
                                   np.zeros((0, 1, 1, 3)), bar)
    seconds = time.perf_counter() - t0
    sz2 = out["sum_z2"]
    # D = Σ δz² + Σ (X² + Y²) / a², a² = 3/2
    log10_Dz = _log10_sum(sz2[N_BOUNDARY_LAYERS:])
    log10_D = _log10_sum(np.concatenate([sz2[N_BOUNDARY_LAYERS:],
                                         out["sum_xy2"][N_BOUNDARY_LAYERS:] - math.log2(1.5)]))
    hist = None
    if len(rows):
        hist = HeightHistograms(heights, rows, edges, out["hist_zero"], out["hist_pos"],
                                out["hist_neg"], out["n_cone"][rows].copy())
    return StreamResult3D(W, H, log10_Dz, log10_D, sz2 * LOG10_2, out["max_z"] * LOG10_2,
                          out["n_cone"], out["n_zero"], out["n_pos"], hist, stats[:8].copy(),
                          int(stats[8]), int(stats[9]), float(reaction[0]),
                          weight * W * W * (H - N_BOUNDARY_LAYERS),
                          int(np.max(out["layer_exp"])), seconds)
