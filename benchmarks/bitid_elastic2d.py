"""2D bit-identity check of the dimension-generic elastic core (issue 28 part 3): hashes of K, A,
rigid modes, load vectors, nested-dissection orders, every solver's displacements, exact ranks
and pebble counts on lattice networks and random free / doubly periodic frameworks.  Run it under
both trees and diff: PYTHONPATH=<tree>/src python benchmarks/bitid_elastic2d.py > <tree>.txt
"""
import hashlib
import numpy as np
from isostat.lattice import generate_network
from isostat.lattice.solve import perturbation_arrays
from isostat.lattice.perturbation import default_perturbation
from isostat.elastic import linalg, system as S, direct
from isostat.elastic.framework import Framework
from isostat.rigidity import analysis
out = {}
def h(name, a):
    a = np.ascontiguousarray(a)
    out[name] = hashlib.sha1(a.tobytes()).hexdigest()[:16] + str(a.shape)
for (W, H, ov, seed) in [(30, 30, 0.05, 1), (20, 24, 0.0, 2), (40, 40, 0.1, 5)]:
    net = generate_network(W, H, ov=ov, seed=seed)
    fw = net.framework()
    tag = f"{W}x{H}_{ov}_{seed}"
    sysm = S.assemble(fw)
    h(tag+"K.data", sysm.K.data); h(tag+"K.ind", sysm.K.indices); h(tag+"K.ptr", sysm.K.indptr)
    A = linalg.compatibility_matrix(fw); h(tag+"A", A.toarray())
    h(tag+"Aall", linalg.compatibility_matrix(fw, "all").toarray())
    h(tag+"rbm", linalg.rigid_body_modes(fw)); h(tag+"rbmf", linalg.rigid_body_modes(fw, restrict_to_free=True))
    out[tag+"mc"] = str(linalg.maxwell_count(fw)); out[tag+"mcfree"] = str(linalg.maxwell_count(fw, pinned=False))
    ub, _ = perturbation_arrays(net, default_perturbation(W))
    b = S.load_vector(fw, ub, None, system=sysm); h(tag+"b", b)
    h(tag+"ndo", direct.nested_dissection_order(fw.positions[sysm.free_joints], sysm.K, fw.period_x))
    for m in ("direct", "pcg", "cg", "dense"):
        kw = {} if m != "direct" else {}
        for be in (["cholmod", "superlu", "cholespy", "pardiso"] if m == "direct" else ["auto"]):
            try:
                sol = S.solve_elastic(fw, boundary_displacement=ub, method=m, backend=be, system=sysm)
            except Exception as e:
                out[tag+m+be] = "ERR " + str(e)[:60]; continue
            h(tag+m+be+"u", sol.displacements); out[tag+m+be+"r"] = repr((sol.residual, sol.forward_error, sol.iterations, sol.trusted, sol.reason, sol.method))
            h(tag+m+be+"df", S.bond_force_changes(fw, sol.displacements))
    if W <= 30:
        out[tag+"exact"] = str((linalg.exact_rank(fw), linalg.exact_rank(fw, joints="all", positions="generic", seed=3)))
        r = analysis.analyze_rigidity(fw); out[tag+"peb"] = str((r.n_redundant, r.floppy_modes, r.n_clusters))
# packing-like free body & slides / doubly periodic
rng = np.random.default_rng(0)
pos = rng.random((60, 2)) * 5
from scipy.spatial import Delaunay
tri = Delaunay(pos); e = set()
for s in tri.simplices:
    for i in range(3):
        a, b = sorted((s[i], s[(i+1)%3])); e.add((a, b))
fw = Framework(pos, np.array(sorted(e)))
loads = rng.normal(size=(60, 2)); loads -= loads.mean(0)
for m in ("direct", "pcg", "dense"):
    sol = S.solve_elastic(fw, loads=loads, method=m)
    h("free"+m, sol.displacements); out["free"+m+"r"] = repr((sol.residual, sol.forward_error, sol.trusted))
h("freeZ", linalg.declared_zero_modes(fw))
nr = analysis.numerical_rigidity(fw); out["nr"] = str((nr.rank, nr.n_redundant, nr.floppy_modes)); h("nrfm", nr.floppy_motions)
fwp = Framework(pos, np.array(sorted(e)), period_x=5.0, period_y=5.0)
h("perA", linalg.compatibility_matrix(fwp, "all").toarray()); h("perZ", linalg.rigid_body_modes(fwp))
out["perexact"] = str(linalg.exact_rank(fwp, joints="all", positions="generic"))
for k in sorted(out): print(k, out[k])
