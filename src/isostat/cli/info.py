"""``isostat info``: version, Python, numba threading and cache, optional back-ends.

Reports, without changing anything: numba's threading layer is *not* started
here (the package's kernels are serial; starting the layer just to name it
would spawn the thread pool the default path avoids), so an uninitialised
layer reads "not started (serial kernels)".
"""

from __future__ import annotations

import argparse

from isostat import __version__, elastic
from isostat.cli._common import emit_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="versions, numba threading and cache, available back-ends",
                       description="Show the isostat and Python versions, numba's threading "
                                   "layer and thread count, the kernel cache directory, the "
                                   "elastic solver back-ends that import here (and which one "
                                   "'auto' picks), and whether Dask is available.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def collect() -> dict:
    """The facts ``isostat info`` reports, as a JSON-ready dict (schema ``info``)."""
    import platform
    import sys

    record = {"isostat_version": __version__, "python": sys.version.split()[0],
              "python_implementation": platform.python_implementation(),
              "platform": platform.platform(), "numpy": _version("numpy"),
              "scipy": _version("scipy")}
    record.update(_numba_facts())
    record.update(_backend_facts())
    record["dask"] = _version("distributed") is not None
    record["dask_version"] = _version("distributed")
    return record


def run(args: argparse.Namespace) -> int:
    record = collect()
    if args.json:
        emit_json(record)
        return 0
    width = max(len(k) for k in record)
    for key, value in record.items():
        if isinstance(value, dict):
            value = ", ".join(f"{k}: {v}" for k, v in value.items())
        elif isinstance(value, list):
            value = ", ".join(map(str, value))
        print(f"{key:>{width}}: {'-' if value is None else value}")
    return 0


def _version(dist: str) -> str | None:
    from importlib import metadata
    from importlib.util import find_spec

    if find_spec(dist) is None:
        return None
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


def _numba_facts() -> dict:
    import numba
    from numba.np.ufunc import parallel

    # numba.threading_layer() raises before the layer is started, and
    # numba.get_num_threads() would start it: read the configuration instead.
    if getattr(parallel, "_is_initialized", False):
        layer = numba.threading_layer()
    else:
        layer = "not started (serial kernels)"
    return {"numba": numba.__version__, "numba_threading_layer": layer,
            "numba_threading_layer_requested": str(numba.config.THREADING_LAYER),
            "numba_num_threads": int(numba.config.NUMBA_NUM_THREADS),
            "kernel_cache_dir": kernel_cache_dir()}


def kernel_cache_dir() -> str | None:
    """Where numba caches isostat's compiled kernels (``@njit(cache=True)``).

    numba tries its locators in order: ``NUMBA_CACHE_DIR`` if set, the
    ``__pycache__`` next to the source if writable, else the user-wide cache
    directory; the first whose directory can be created and written wins
    (numba.core.caching.CacheImpl).  The same walk is done here for
    ``isostat/_kernels.py``.
    """
    from importlib.util import find_spec

    from numba.core import caching

    spec = find_spec("isostat.lattice._kernels")
    if spec is None or not spec.origin:
        return None
    for cls in _locator_classes(caching):
        try:
            locator = cls.from_function(_dummy, spec.origin)
        except Exception:       # a locator that cannot describe a plain source file
            continue
        if locator is None:
            continue
        try:
            locator.ensure_cache_path()
        except OSError:
            continue
        return locator.get_cache_path()
    return None


def _dummy():  # pragma: no cover - only its identity is used by numba's locators
    pass


def _backend_facts() -> dict:
    # isostat.elastic.solvers owns the back-end choice (read through the lazy face: only
    # `isostat info` loads it)
    threshold = elastic.solvers.SMALL_DIRECT_DOF
    small, large = elastic.direct_backends(threshold), elastic.direct_backends(None)
    return {"elastic_backends": list(small.available),
            "elastic_backends_missing": dict(small.missing),
            "elastic_auto": {"small": small.auto, "large": large.auto,
                             "threshold_dof": threshold}}


def _locator_classes(caching) -> list:
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")
    return list(impl._locator_classes)
