"""Rigidity of a network with overconstraints: redundant bonds and stressed regions.

The (2,3) pebble game on the bar-joint framework of a contact network with
overconstraining bonds (``ov > 0``): every redundant bond's overconstrained
region (Laman circuit) carries a self-stress and reaches down to the rigid
boundary (model §7).
"""

import sys

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from isostat.elastic import maxwell_count
from isostat.lattice import generate_network
from isostat.rigidity import analyze_rigidity

net = generate_network(20, 20, ov=0.05, seed=4)
fw = net.framework()
r = analyze_rigidity(fw)
m = maxwell_count(fw)
stressed = np.zeros(fw.n_bonds, dtype=bool)
stressed[r.overconstrained_bonds()] = True
print(f"Maxwell verdict {m.verdict!r} (excess {m.excess}); pebble game: "
      f"{r.n_redundant} redundant bonds, {r.floppy_modes} floppy modes, "
      f"{int(stressed.sum())} of {fw.n_bonds} bonds overconstrained")

a = np.asarray(fw.positions)[np.asarray(fw.bonds)[:, 0]]
segs = np.stack([a, a + np.asarray(fw.bond_vectors())], axis=1)
fig, ax = plt.subplots(figsize=(6, 4))
ax.add_collection(LineCollection(segs[~stressed], colors="0.7", linewidths=0.8))
ax.add_collection(LineCollection(segs[stressed], colors="C3", linewidths=1.6))
ax.autoscale()
ax.set_aspect("equal")
ax.set_title(f"overconstrained regions (red) of {r.n_redundant} redundant bonds, ov = 0.05")
fig.savefig(sys.argv[1], dpi=90, bbox_inches="tight")
plt.close(fig)
