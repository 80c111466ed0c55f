"""Issue 27: extend the crossover study's O_v = 0.002 curve to H = 400 on the resume directory of
``isostat crossover --ov 0.002,0.005,0.01,0.02,0.05,0.1 --samples 24 --seed 1 --max-height 256
--resume /tmp/cx_run/resume`` (only the new point is computed) and print the combined analysis."""

import json, time, numpy as np
from isostat.ensemble.engine import EnsembleOptions
from isostat.lattice.crossover import crossover_ensembles, summarise_crossover
base = [6, 9, 15, 24, 39, 62, 100, 160, 256]

def main():
    opts = EnsembleOptions(workers=2)
    raws = {}
    t = time.time()
    for ov, hs in ((0.002, base + [400]), (0.005, base), (0.01, base), (0.02, base), (0.05, base), (0.1, base)):
        raws[ov] = crossover_ensembles([ov], 24, 1, heights=hs, resume_dir="/tmp/cx_run/resume", options=opts, log=print)
    print("seconds", time.time() - t)
    ovs = list(raws)
    extra = [{"untrusted": int(sum(np.sum(~np.asarray(x, bool)) for x in raws[o]["trusted"][0])), "max_float64_error": float(max(np.max(x) for x in raws[o]["float64_error"][0]))} for o in ovs]
    st = summarise_crossover(ovs, [raws[o]["heights"] for o in ovs], [raws[o]["widths"][0] for o in ovs], [raws[o]["log10_Dy"][0] for o in ovs], width_ratio=1.0, seed=1, extra_by_ov=extra)
    for p in st.points:
        print(p.ov, p.heights[-1], "l %.1f ± %.1f  half %.1f ± %.1f  mean %.1f ± %.1f  P %.2f ± %.2f sat %s unt %d f64 %.1e" % (p.saturation_length, p.saturation_length_err, p.saturation_length_half, p.saturation_length_half_err, p.saturation_length_mean, p.saturation_length_mean_err, p.log10_Dy_plateau, p.log10_Dy_plateau_err, p.saturated, p.untrusted_samples, p.max_float64_error))
        print("   T", np.round(p.log10_Dy_typical, 2).tolist())
    print("nu %.3f ± %.3f half %.3f ± %.3f mean %.3f ± %.3f range %s mu %.3f ± %.3f rms %.3f" % (st.nu, st.nu_err, st.nu_half, st.nu_half_err, st.nu_mean, st.nu_mean_err, st.nu_fit_range, st.plateau_exponent, st.plateau_exponent_err, st.collapse_rms))
    json.dump(st.record(), open("/tmp/cx_run/ext.json", "w"), default=float)


if __name__ == "__main__":
    main()
