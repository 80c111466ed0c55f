"""Saving and loading networks and results (NumPy ``.npz`` + JSON metadata).

Format of a saved :class:`~isostat.network.ContactNetwork` (``.npz``):

=================  ===============  ==========================================
key                shape, dtype     meaning
=================  ===============  ==========================================
``config``         (H, W) uint8     0 = S, 1 = L, 2 = R, 3 = boundary row
``overconstrained``(H, W) bool      third bond present (zero force)
``forces``         (H, W, 3) f8     compressive force on D, LL, LR bonds
``weights``        (H, W) f8        grain weights
``metadata``       () str           JSON: format, version, p_sym, ov, keys,
                                    plus whatever the caller adds
=================  ===============  ==========================================
"""

from __future__ import annotations

import functools
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["save_network", "load_network", "provenance", "atomic_write_bytes"]

FORMAT = "isostat.network/1"


@functools.lru_cache(maxsize=1)
def _git_revision() -> str | None:
    """Short git revision of the source tree, if it is a checkout (asked once per process)."""
    try:
        here = Path(__file__).resolve().parent
        return subprocess.run(["git", "-C", str(here), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def provenance() -> dict:
    """Package version, git revision (if any), Python, machine and time: for result files."""
    from isostat import __version__

    return {
        "isostat_version": __version__, "git_revision": _git_revision(),
        "python": sys.version.split()[0], "numpy": np.__version__,
        "machine": platform.machine(), "node": platform.node(), "cpus": os.cpu_count(),
        "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file + rename): never half a file."""
    path = Path(path)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def save_network(path: str | os.PathLike, network, **metadata) -> None:
    """Save a contact network to ``path`` (``.npz``), with provenance in ``metadata``."""
    meta = {"format": FORMAT, "p_sym": network.p_sym, "ov": network.ov,
            "keys": None if network.keys is None else [str(k) for k in network.keys],
            **provenance(), **metadata}
    import io as _io

    buf = _io.BytesIO()
    np.savez_compressed(buf, config=network.config, overconstrained=network.overconstrained,
                        forces=network.forces, weights=network.weights,
                        metadata=np.array(json.dumps(meta)))
    atomic_write_bytes(path, buf.getvalue())


def load_network(path: str | os.PathLike):
    """Load a network saved by :func:`save_network`; returns ``(network, metadata)``."""
    from isostat.lattice import Lattice
    from isostat.network import ContactNetwork

    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["metadata"]))
        if meta.get("format") != FORMAT:
            raise ValueError(f"{path}: not an isostat network file (format {meta.get('format')!r})")
        config = data["config"]
        H, W = config.shape
        keys = None if meta.get("keys") is None else tuple(int(k) for k in meta["keys"])
        net = ContactNetwork(Lattice(W, H), config.copy(), data["overconstrained"].copy(),
                             data["forces"].copy(), data["weights"].copy(),
                             float(meta.get("p_sym", "nan")), float(meta.get("ov", "nan")), keys)
    return net, meta
