"""A contact network and its exact response to a boundary shift.

The top-down generation rule (model §3) builds an isostatic network of
compressive forces; one boundary site is pushed up by one unit and the
displacement field is propagated exactly, bottom-up (model §4).
"""

import sys

import matplotlib.pyplot as plt

from isostat.lattice import BoundaryShift, displacements, generate_network
from isostat.plot import draw_network

net = generate_network(24, 24, ov=0.0, p_sym=0.5, seed=3)
field = displacements(net, BoundaryShift(i0=12))
print(f"forces >= 0: {bool(net.forces.min() >= 0)}")
print(f"D_y = sum of dy^2 over the free sites = {field.susceptibility_y:.6g}")

fig = draw_network(net, field=field, cone_apex=(12, 1),
                   title="exact response to a unit shift of boundary site 12")
fig.savefig(sys.argv[1], dpi=90, bbox_inches="tight")
plt.close(fig)
