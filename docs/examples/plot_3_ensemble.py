"""A disorder ensemble of the susceptibility, on a laptop.

``run_ensemble`` runs independent samples (sample ``k`` has seed
``SeedSequence(S, spawn_key=(k,))``) in-process, on a process pool, or on a
Dask cluster (``options=EnsembleOptions(scheduler="tcp://HOST:8786")``) with
bit-identical results.
"""

import sys

import matplotlib.pyplot as plt
import numpy as np

from isostat.ensemble import run_ensemble
from isostat.lattice import SusceptibilityTask

result = run_ensemble(SusceptibilityTask(width=16, height=32), samples=48, seed=1)
log10_dy = np.asarray(result.data["log10_Dy"], dtype=float)
finite = np.isfinite(log10_dy)
print(f"{result.samples} samples on executor {result.executor!r}; "
      f"mean log10 D_y = {np.mean(log10_dy[finite]):.3f}")

fig, ax = plt.subplots(figsize=(5, 3.2))
ax.hist(log10_dy[finite], bins=16, color="C0")
ax.set_xlabel("log10 D_y")
ax.set_ylabel("samples")
ax.set_title("W = 16, H = 32, O_v = 0")
fig.savefig(sys.argv[1], dpi=90, bbox_inches="tight")
plt.close(fig)
