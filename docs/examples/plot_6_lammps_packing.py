"""A packing made by LAMMPS, read back from the files LAMMPS wrote.

``generate_packing_lammps`` runs the same set-up through the LAMMPS Python
module and dumps the final state (atoms, per-contact forces, data file);
``read_packing`` reads the dump, takes the contacts from the force dump and
cross-checks them against the geometry.
"""

import sys

import matplotlib.pyplot as plt

from isostat.packing import analyze_packing, generate_packing_lammps, read_packing
from isostat.plot import plot_contact_network

run = generate_packing_lammps(120, stiffness=1e4, seed=2, dump="pile")
pf = read_packing("pile.dump", forces="pile.pairs")
a = analyze_packing(pf.packing, pf.contacts)
c = pf.cross_check
print(f"LAMMPS {run.version}: {run.packing.steps} steps, residual "
      f"{run.packing.max_force_residual:.2e} w")
print(f"force dump: {c.dump_pairs} pairs, geometry {c.geometric_pairs}, common {c.common}; "
      f"stiffness estimated {pf.packing.stiffness:.6g}")
print(f"{a.count.contacts} contacts, Maxwell {a.count.maxwell_count}, excess "
      f"{a.count.excess_contacts}, rattlers {a.count.n_rattlers}")
fig = plot_contact_network(pf.packing, a)
fig.savefig(sys.argv[1], dpi=90, bbox_inches="tight")
plt.close(fig)
