"""CPU seconds of one figure's serial stages, new code against a baseline checkout (issue 25,
part 7): what ``isostat reproduce N`` does in its own process besides the ensembles.

Each run is a fresh interpreter that times (``time.process_time``: CPU, which a loaded shared
machine inflates less than wall time) the command's imports up to its first compute (the CLI,
the runner and the chosen figure's estimate), matplotlib's set-up, and the figure's ``plot``
and ``report`` stages on a copy of saved data (a ``reproduce --out`` directory).  Runs
alternate (new, baseline, new, ...); the medians are printed side by side.

Usage::

    isostat reproduce --preset quick --out DIR            # once, any code
    python benchmarks/bench_serial_stages.py --data DIR --figure 7 --baseline ../base/src --runs 3
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

INNER = r'''
import json, shutil, sys, time
t0 = time.process_time()
from isostat.cli import main  # noqa: F401  (what the command imports first)
import isostat.figures.runner as runner
number = int(sys.argv[1])
runner.estimated_resources("quick", [number])
t_imp = time.process_time() - t0
from pathlib import Path
from isostat.figures import _style
mod = runner.figure_modules()[number]
src = Path(sys.argv[2]) / f"fig{number:02d}_{mod.NAME}"
wd = Path(sys.argv[3])
shutil.rmtree(wd, ignore_errors=True)
shutil.copytree(src, wd)
t1 = time.process_time()
_style.pyplot()
import matplotlib.pyplot  # noqa: F401
t2 = time.process_time()
mod.plot(wd)
t3 = time.process_time()
mod.report(wd)
t4 = time.process_time()
print(json.dumps({"imports": t_imp, "matplotlib": t2 - t1, "plot": t3 - t2, "report": t4 - t3}))
'''


def run_once(src: str, figure: int, data: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="isostat-serial-") as tmp:
        out = subprocess.run([sys.executable, "-c", INNER, str(figure), data, f"{tmp}/wd"],
                             env={**os.environ, "PYTHONPATH": src}, capture_output=True,
                             text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a reproduce --out directory with the figure")
    ap.add_argument("--figure", type=int, default=7)
    ap.add_argument("--baseline", default=None, metavar="SRC", help="another checkout's src")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    variants = [("new", str(HERE.parent / "src"))]
    if args.baseline:
        variants.append(("baseline", str(Path(args.baseline).resolve())))
    print(f"# figure {args.figure}; load before {os.getloadavg()}; {args.runs} run(s) each")
    runs = {name: [] for name, _ in variants}
    for _ in range(args.runs):
        for name, src in variants:
            rec = run_once(src, args.figure, args.data)
            runs[name].append(rec)
            print(f"{name}: " + ", ".join(f"{k} {v:.2f} s" for k, v in rec.items()), flush=True)
    keys = ("imports", "matplotlib", "plot", "report")
    print("\nmedian CPU s: " + " | ".join(keys) + " | sum")
    for name, recs in runs.items():
        med = {k: statistics.median(r[k] for r in recs) for k in keys}
        print(f"  {name:8s} " + " | ".join(f"{med[k]:.2f}" for k in keys)
              + f" | {sum(med.values()):.2f}")
    print(f"# load after {os.getloadavg()}")


if __name__ == "__main__":
    main()
