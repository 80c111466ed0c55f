"""A packing's contact network as a VTK XML UnstructuredGrid (``.vtu``) for ParaView.

Written with the standard library only (``xml.etree``), ASCII data arrays, atomically
(:func:`isostat.io.atomic_write_bytes`).  Layout:

Points (``z = 0``)
    the grains ``0 … n-1`` first (point ``g`` is grain ``g``), then one extra point per
    floor contact at ``(x_i, 0)`` directly below grain ``i``, then one extra point per
    contact that crosses a periodic side: the image of grain ``j`` at ``x_i + branch``,
    so that no line spans the box.
Point data
    ``radius`` (0 at a floor point), ``grain_id`` (the grain itself, the grain above a
    floor point, the imaged grain), ``rattler`` (0/1), ``rigid_cluster`` (the rigid
    cluster of the grain when all its contacts lie in one, else -1; -1 at floor
    points), ``point_kind`` (0 grain, 1 floor point, 2 periodic image).
Cells
    one ``VTK_LINE`` (type 3) per contact, in the order of the
    :class:`~isostat.packing.contacts.PackingContacts`.
Cell data
    ``force``, ``overlap``, ``chain_id`` (-1: none), ``rigid_cluster`` (-1: none, e.g.
    a rattler's contact), ``floor`` (0/1), ``periodic`` (0/1: drawn to an image point).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import numpy as np

from isostat.io import atomic_write_bytes
from isostat.packing.contacts import PackingContacts, _alive, _rattlers
from isostat.packing.stress import _geometry

__all__ = ["VTK_LINE", "write_vtu", "contact_rigid_clusters", "grain_rigid_clusters"]

#: VTK cell type of a two-point line.
VTK_LINE = 3


def contact_rigid_clusters(analysis, contacts: PackingContacts) -> np.ndarray:
    """Rigid cluster of every contact, shape (m,), int64 (``-1``: none).

    ``analysis`` is the :class:`~isostat.packing.analysis.PackingAnalysis` of these
    contacts: its framework's bonds after the anchor (bond 0) are the contacts between
    non-rattlers, in order; a rattler's contact is in no cluster.
    """
    m = contacts.n_contacts
    out = -np.ones(m, dtype=np.int64)
    if analysis.rigidity is None or m == 0:
        return out
    alive = _alive(contacts, np.asarray(analysis.count.rattlers, dtype=bool))
    labels = np.asarray(analysis.rigidity.cluster_labels, dtype=np.int64)[1:]
    if len(labels) != int(alive.sum()):
        raise ValueError(f"analysis has {len(labels)} contact bonds, these contacts "
                         f"{int(alive.sum())} between non-rattlers: not the same contacts")
    out[alive] = labels
    return out


def grain_rigid_clusters(n_grains: int, contacts: PackingContacts,
                         contact_clusters: np.ndarray) -> np.ndarray:
    """Rigid cluster of every grain, shape (n,), int64.

    A grain's cluster is the one all its clustered contacts share; ``-1`` for a grain
    without any, and for a pivot whose contacts lie in several clusters.
    """
    cc = np.asarray(contact_clusters, dtype=np.int64)
    lo = np.full(n_grains, np.iinfo(np.int64).max)
    hi = np.full(n_grains, -1, dtype=np.int64)
    has = cc >= 0
    grains = np.concatenate([contacts.i[has], contacts.j[has]])
    labs = np.concatenate([cc[has], cc[has]])
    keep = grains >= 0
    np.minimum.at(lo, grains[keep], labs[keep])
    np.maximum.at(hi, grains[keep], labs[keep])
    return np.where((hi >= 0) & (lo == hi), hi, -1).astype(np.int64)


def _per_contact(name, values, m, default):
    if values is None:
        return np.full(m, default, dtype=np.int64)
    if hasattr(values, "contact_chain"):          # a ForceChains record
        values = values.contact_chain
    a = np.asarray(values)
    if a.shape != (m,) or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"{name} must be {m} integers (one per contact), got "
                         f"shape {a.shape} of {a.dtype}")
    return a.astype(np.int64)


def _ascii(values) -> str:
    a = np.asarray(values)
    if np.issubdtype(a.dtype, np.floating):
        # repr: the shortest text that reads back to the same float64
        return " ".join(map(repr, a.ravel().tolist()))
    return " ".join(map(str, a.ravel().tolist()))


def _array(parent, name, vtk_type, values, components=1):
    el = ET.SubElement(parent, "DataArray", type=vtk_type, Name=name, format="ascii")
    if components > 1:
        el.set("NumberOfComponents", str(components))
    el.text = _ascii(values)
    return el


def write_vtu(path: str | os.PathLike, packing, contacts: PackingContacts, *, chains=None,
              clusters=None, rattlers=None) -> dict:
    """Write the contact network to ``path`` as a VTK XML UnstructuredGrid (ASCII ``.vtu``).

    Parameters
    ----------
    path : str or path-like
        Written exactly there, atomically.
    packing : isostat.packing.gravity.Packing or isostat.packing.isotropic.IsotropicPacking
    contacts : isostat.packing.contacts.PackingContacts
    chains : ForceChains or int array (m,), optional
        Chain id of every contact (``-1``: none; default all ``-1``).
    clusters : PackingAnalysis or int array (m,), optional
        Rigid cluster of every contact (a :class:`PackingAnalysis` of these contacts is
        turned into one by :func:`contact_rigid_clusters`; default all ``-1``).
    rattlers : bool array (n,), optional
        Default: the rattlers of these contacts (as :func:`count_contacts` finds them).

    Returns
    -------
    dict
        ``points``, ``cells``, ``floor_points``, ``image_points``: what was written.

    Examples
    --------
    >>> import tempfile, os
    >>> from isostat.packing import generate_packing, find_contacts
    >>> p = generate_packing(20, stiffness=1e7, seed=3)
    >>> c = find_contacts(p)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     info = write_vtu(os.path.join(d, "p.vtu"), p, c)
    >>> info["cells"] == c.n_contacts
    True
    """
    pos, radii, _, periods = _geometry(packing)
    pos = np.asarray(pos, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    n = len(pos)
    m = contacts.n_contacts
    ci = np.asarray(contacts.i, dtype=np.int64)
    cj = np.asarray(contacts.j, dtype=np.int64)
    chain = _per_contact("chains", chains, m, -1)
    if clusters is not None and hasattr(clusters, "rigidity"):
        clusters = contact_rigid_clusters(clusters, contacts)
    cluster = _per_contact("clusters", clusters, m, -1)
    if rattlers is None:
        rattlers = _rattlers(n, contacts)
    rattlers = np.asarray(rattlers, dtype=bool)
    if rattlers.shape != (n,):
        raise ValueError(f"rattlers must be {n} booleans, got shape {rattlers.shape}")
    floor = cj < 0
    # periodic images: the minimum-image branch vector differs from the raw difference
    gg = ~floor
    raw = pos[cj[gg]] - pos[ci[gg]]
    branch = raw.copy()
    for ax in range(2):
        if np.isfinite(periods[ax]):
            branch[:, ax] -= periods[ax] * np.round(raw[:, ax] / periods[ax])
    wraps = np.any(branch != raw, axis=1)
    periodic = np.zeros(m, dtype=bool)
    periodic[np.nonzero(gg)[0][wraps]] = True
    n_floor, n_image = int(floor.sum()), int(wraps.sum())
    floor_pts = np.column_stack([pos[ci[floor], 0], np.zeros(n_floor)])
    image_pts = pos[ci[gg][wraps]] + branch[wraps]
    points = np.vstack([pos, floor_pts, image_pts]) if n + n_floor + n_image else np.zeros((0, 2))
    second = np.empty(m, dtype=np.int64)
    second[floor] = n + np.arange(n_floor)
    second[gg] = cj[gg]
    second[periodic] = n + n_floor + np.arange(n_image)
    connectivity = np.column_stack([ci, second]).ravel()

    grain_cluster = grain_rigid_clusters(n, contacts, cluster)
    radius = np.concatenate([radii, np.zeros(n_floor), radii[cj[periodic]]])
    grain_id = np.concatenate([np.arange(n), ci[floor], cj[periodic]]).astype(np.int64)
    kind = np.concatenate([np.zeros(n), np.ones(n_floor), np.full(n_image, 2)]).astype(np.uint8)
    p_rattler = rattlers[grain_id].astype(np.uint8) if len(grain_id) else np.zeros(0, np.uint8)
    p_cluster = np.where(kind == 1, -1, grain_cluster[grain_id] if len(grain_id) else 0)

    root = ET.Element("VTKFile", type="UnstructuredGrid", version="1.0",
                      byte_order="LittleEndian", header_type="UInt64")
    grid = ET.SubElement(root, "UnstructuredGrid")
    piece = ET.SubElement(grid, "Piece", NumberOfPoints=str(len(points)), NumberOfCells=str(m))
    pd = ET.SubElement(piece, "PointData", Scalars="radius")
    _array(pd, "radius", "Float64", radius)
    _array(pd, "grain_id", "Int64", grain_id)
    _array(pd, "rattler", "UInt8", p_rattler)
    _array(pd, "rigid_cluster", "Int64", p_cluster.astype(np.int64))
    _array(pd, "point_kind", "UInt8", kind)
    cd = ET.SubElement(piece, "CellData", Scalars="force")
    _array(cd, "force", "Float64", np.asarray(contacts.force, dtype=np.float64))
    _array(cd, "overlap", "Float64", np.asarray(contacts.overlap, dtype=np.float64))
    _array(cd, "chain_id", "Int64", chain)
    _array(cd, "rigid_cluster", "Int64", cluster)
    _array(cd, "floor", "UInt8", floor.astype(np.uint8))
    _array(cd, "periodic", "UInt8", periodic.astype(np.uint8))
    pts = ET.SubElement(piece, "Points")
    xyz = np.column_stack([points, np.zeros(len(points))])
    _array(pts, "Points", "Float64", xyz, components=3)
    cells = ET.SubElement(piece, "Cells")
    _array(cells, "connectivity", "Int64", connectivity)
    _array(cells, "offsets", "Int64", 2 * np.arange(1, m + 1, dtype=np.int64))
    _array(cells, "types", "UInt8", np.full(m, VTK_LINE, dtype=np.uint8))
    data = b'<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode").encode("utf-8") + b"\n"
    atomic_write_bytes(path, data)
    return {"points": int(len(points)), "cells": int(m), "floor_points": n_floor,
            "image_points": n_image}
