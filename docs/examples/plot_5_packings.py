"""Disk packings become isostatic as the grains stiffen.

Polydisperse frictionless disks under gravity on a rigid floor, relaxed to
static equilibrium at a soft and a stiff contact stiffness; the contacts are
coloured by the rigid cluster the pebble game assigns them (thick: redundant).
"""

import sys

import matplotlib.pyplot as plt

from isostat.packing import analyze_packing, generate_packing
from isostat.plot import plot_contact_network

fig, axes = plt.subplots(1, 2, figsize=(10, 5.5))
for ax, k in zip(axes, (1e2, 1e6)):
    p = generate_packing(120, stiffness=k, seed=2)
    a = analyze_packing(p)
    print(f"k = {k:.0e}: {a.count.contacts} contacts, Maxwell count {a.count.maxwell_count}, "
          f"excess {a.count.excess_contacts}, redundant bonds {a.redundant_bonds}, "
          f"isostatic {a.isostatic}")
    plot_contact_network(p, a, ax=ax)
    ax.set_title(f"k = {k:.0e} w/d: excess contacts {a.count.excess_contacts}", fontsize=10)
fig.savefig(sys.argv[1], dpi=90, bbox_inches="tight")
plt.close(fig)
