"""Exact against elastic response, and what overconstraints do.

The same boundary shift solved by the sparse elastic solver (model §4) agrees
with the exact propagation on an isostatic network; with overconstraints
(``ov > 0``) only the elastic solver applies, and the response is screened.
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

from isostat.lattice import generate_network, lattice_response

W = H = 24
net = generate_network(W, H, ov=0.0, seed=5)
exact = lattice_response(net, solver="exact")
elastic = lattice_response(net, solver="direct")
print(f"isostatic: exact vs elastic max |dy| difference "
      f"{np.max(np.abs(exact.dy - elastic.dy)):.2e} (trusted={elastic.trusted})")

fig, axes = plt.subplots(1, 3, figsize=(11, 3.6))
for ax, (title, dy) in zip(axes, [("exact, ov = 0", exact.dy), ("elastic, ov = 0", elastic.dy)]):
    ax.imshow(np.log10(1e-12 + np.abs(dy)), origin="lower", vmin=-6, vmax=4, cmap="magma")
    ax.set_title(title)
net_ov = generate_network(W, H, ov=0.2, seed=5)
over = lattice_response(net_ov, solver="direct")
print(f"ov = 0.2: D_y = {np.sum(over.dy**2):.4g} versus {np.sum(exact.dy**2):.4g} at ov = 0")
im = axes[2].imshow(np.log10(1e-12 + np.abs(over.dy)), origin="lower", vmin=-6, vmax=4,
                    cmap="magma")
axes[2].set_title("elastic, ov = 0.2")
fig.colorbar(im, ax=axes, label="log10 |dy|", shrink=0.8)
fig.savefig(sys.argv[1], dpi=90, bbox_inches="tight")
plt.close(fig)
