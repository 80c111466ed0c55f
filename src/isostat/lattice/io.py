"""Saving and loading contact networks (NumPy ``.npz`` with JSON metadata inside).

Format of a saved :class:`~isostat.lattice.network.ContactNetwork` (``.npz``):

===================  ===============  ==========================================
key                  shape, dtype     meaning
===================  ===============  ==========================================
``config``           (H, W) uint8     0 = S, 1 = L, 2 = R, 3 = boundary row
``overconstrained``  (H, W) bool      third bond present (zero force)
``forces``           (H, W, 3) f8     compressive force on D, LL, LR bonds
``weights``          (H, W) f8        grain weights
``metadata``         () str           JSON: format, version, p_sym, ov, keys,
                                      plus whatever the caller adds
===================  ===============  ==========================================
"""

from __future__ import annotations

import io
import json
import os

import numpy as np

from isostat.io import atomic_write_bytes, provenance
from isostat.lattice.geometry import Lattice
from isostat.lattice.network import ContactNetwork

__all__ = ["save_network", "load_network", "FORMAT"]

#: The ``format`` field of a saved network's metadata.
FORMAT = "isostat.lattice.network/1"


def save_network(path: str | os.PathLike, network, **metadata) -> None:
    """Save a contact network to ``path`` (``.npz``), with provenance in ``metadata``."""
    meta = {"format": FORMAT, "p_sym": network.p_sym, "ov": network.ov,
            "keys": None if network.keys is None else [str(k) for k in network.keys],
            **provenance(), **metadata}
    buf = io.BytesIO()
    np.savez_compressed(buf, config=network.config, overconstrained=network.overconstrained,
                        forces=network.forces, weights=network.weights,
                        metadata=np.array(json.dumps(meta)))
    atomic_write_bytes(path, buf.getvalue())


def load_network(path: str | os.PathLike):
    """Load a network saved by :func:`save_network`; returns ``(network, metadata)``."""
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
