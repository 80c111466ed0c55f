"""Diff the numbers of two ``isostat reproduce`` runs (issue 25, part 7).

Compares the ``report.json`` of two output directories with
:func:`isostat.figures.runner.compare_reports`: every entry of every figure's
``numbers`` exactly (the float's ``repr``), every claim row (claim,
measurement, verdict, why) and every paragraph.  Prints one line per figure
and ``N of N numbers identical``; exit status 0 when the runs agree to the last
digit, 1 otherwise (each difference printed).

Usage::

    isostat reproduce --preset quick --workers 1 --out run-1
    isostat reproduce --preset quick --workers 2 --out run-2
    python benchmarks/compare_reproduce.py run-1 run-2
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from isostat.figures.runner import compare_reports


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first")
    ap.add_argument("second")
    args = ap.parse_args(argv)
    same, total, diffs = compare_reports(args.first, args.second)
    report = json.loads((Path(args.first) / "report.json").read_text())
    for fig in sorted(report, key=int):
        bad = sum(1 for d in diffs if d.startswith(f"figure {fig} ") or
                  d.startswith(f"figure {fig}:"))
        print(f"figure {fig:>2}: {len(report[fig]['numbers'])} numbers, "
              f"{len(report[fig]['rows'])} rows, "
              f"{'identical' if not bad else f'{bad} differences'}")
    for d in diffs:
        print(d)
    print(f"{same} of {total} numbers identical; "
          f"{'no other difference' if len(diffs) == total - same else 'rows or paragraphs differ'}")
    return 0 if not diffs else 1


if __name__ == "__main__":
    sys.exit(main())
