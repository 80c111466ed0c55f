"""``--seeds`` of the error-validation benchmarks: comma-separated seeds and inclusive ranges."""

from __future__ import annotations


def seed_ranges(spec: str) -> list[int]:
    """``"11-15,101,103-104"`` -> ``[11, 12, 13, 14, 15, 101, 103, 104]``."""
    out = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out
