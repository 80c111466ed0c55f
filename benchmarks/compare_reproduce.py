"""Diff the numbers of two ``isostat reproduce`` runs (issue 25, part 7).

Reads ``report.json`` of two output directories and compares, figure by
figure, every entry of ``numbers`` (exactly: the float's ``repr``), every
claim row (claim, measurement, verdict, why) and the paragraph.  Prints one
line per figure and a total ``N of N numbers identical``; exit status 0 when
everything is identical, 1 otherwise (each difference printed).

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


def load(out) -> dict:
    return json.loads((Path(out) / "report.json").read_text())


def compare(a: dict, b: dict) -> tuple[int, int, list[str]]:
    """``(identical numbers, numbers compared, differences)`` between two ``report.json``."""
    same = total = 0
    diffs: list[str] = []
    for fig in sorted(set(a) | set(b), key=int):
        if fig not in a or fig not in b:
            diffs.append(f"figure {fig}: only in {'the first' if fig in a else 'the second'} run")
            continue
        na, nb = a[fig]["numbers"], b[fig]["numbers"]
        for key in sorted(set(na) | set(nb)):
            total += 1
            va, vb = na.get(key), nb.get(key)
            if va is not None and vb is not None and repr(float(va)) == repr(float(vb)):
                same += 1
            else:
                diffs.append(f"figure {fig} number {key}: {va!r} != {vb!r}")
        ra = [(r["claim"], r["measurement"], r["verdict"], r["agreement"]) for r in a[fig]["rows"]]
        rb = [(r["claim"], r["measurement"], r["verdict"], r["agreement"]) for r in b[fig]["rows"]]
        if ra != rb:
            for x, y in zip(ra, rb):
                if x != y:
                    diffs.append(f"figure {fig} row: {x} != {y}")
            if len(ra) != len(rb):
                diffs.append(f"figure {fig}: {len(ra)} rows != {len(rb)} rows")
        if a[fig]["paragraph"] != b[fig]["paragraph"]:
            diffs.append(f"figure {fig}: the paragraphs differ")
    return same, total, diffs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first")
    ap.add_argument("second")
    args = ap.parse_args(argv)
    a, b = load(args.first), load(args.second)
    same, total, diffs = compare(a, b)
    for fig in sorted(set(a) & set(b), key=int):
        n = len(a[fig]["numbers"])
        bad = sum(1 for d in diffs if d.startswith(f"figure {fig} "))
        print(f"figure {fig:>2}: {n} numbers, {len(a[fig]['rows'])} rows, "
              f"{'identical' if not bad else f'{bad} differences'}")
    for d in diffs:
        print(d)
    print(f"{same} of {total} numbers identical; rows and paragraphs "
          f"{'identical' if not any(' row' in d or 'paragraph' in d for d in diffs) else 'differ'}")
    return 0 if not diffs else 1


if __name__ == "__main__":
    sys.exit(main())
