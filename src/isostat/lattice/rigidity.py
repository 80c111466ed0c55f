"""Rigidity of generated contact networks, sampled over disorder (model §7 checks).

The pebble game of :mod:`isostat.rigidity.analysis` run on networks of the triangular
model: how many bonds are redundant, whether the network is isostatic, and
whether every overconstrained region reaches the boundary.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from isostat._validate import check_int, check_probability
from isostat.lattice.network import generate_network
from isostat.rigidity.analysis import analyze_rigidity

__all__ = ["NetworkRigidityTask"]


@dataclass(frozen=True)
class NetworkRigidityTask:
    """Ensemble task (:func:`isostat.ensemble.engine.run_ensemble`): the pebble game on one
    generated contact network (model §7 checks).

    Sample: ``generate_network(size, size, ov=ov, seed=seed)``, analysed with
    reverse (top-down) insertion for the counts; with ``check_regions`` the
    network is analysed again with bottom-up ("index") insertion, which flags
    each overconstrained site's *third* bond as the redundant one, and every
    such bond's overconstrained region is tested for reaching the boundary.

    Per-sample fields: ``n_overconstrained`` (sites with three bonds),
    ``n_redundant``, ``floppy_modes``, ``isostatic``, ``regions_reach_boundary``
    (True when there is nothing to check).
    """

    size: int
    ov: float = 0.0
    check_regions: bool = True
    name: str = field(default="network_rigidity", init=False)

    per_sample = ("n_overconstrained", "n_redundant", "floppy_modes", "isostatic",
                  "regions_reach_boundary")
    summed = ()

    def __post_init__(self):
        check_int("size", self.size, minimum=3)
        check_probability("ov", self.ov)

    def params(self) -> dict:
        return {"size": self.size, "ov": self.ov, "check_regions": self.check_regions}

    def estimated_sample_seconds(self) -> float:
        """Pebble game: about 3e-6 s per site; checking the regions of an overconstrained
        network costs about five times that (10 and 55 ms at L = 60 measured)."""
        per_site = 1.5e-5 if (self.check_regions and self.ov > 0) else 3e-6
        return per_site * self.size ** 2 + 1e-3

    def sample(self, seed) -> dict:
        net = generate_network(self.size, self.size, ov=self.ov, seed=seed)
        res = analyze_rigidity(net.framework(), order="reverse")
        reach = True
        if self.check_regions and res.n_redundant:
            bottom_up = analyze_rigidity(net.framework(), order="index")
            reach = bool(np.all(bottom_up.overconstrained_regions().reaches_boundary))
        return {"n_overconstrained": int(net.n_overconstrained),
                "n_redundant": int(res.n_redundant), "floppy_modes": int(res.floppy_modes),
                "isostatic": bool(res.isostatic), "regions_reach_boundary": reach}
