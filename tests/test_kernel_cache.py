"""Compiled kernels are cached on disk for every install, a read-only one included."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import isostat

PROBE = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import isostat.lattice.exact as iso
from isostat.lattice import _kernels
assert iso.__file__.startswith(sys.argv[1]), iso.__file__
iso.stream_realisation(50, 50, seed=0)
print(json.dumps({"hits": sum(_kernels.stream_generate.stats.cache_hits.values())
                          + sum(_kernels.stream_displace.stats.cache_hits.values()),
                  "misses": sum(_kernels.stream_generate.stats.cache_misses.values())
                            + sum(_kernels.stream_displace.stats.cache_misses.values())}))
"""


def _unprivileged_prefix() -> list[str]:
    """A command prefix that runs as a user who cannot write the copied package."""
    if os.geteuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root without setpriv: cannot make the package unwritable")
    prefix = [setpriv, "--reuid=nobody", "--regid=nogroup", "--clear-groups"]
    # The interpreter must be usable by nobody: under a 0700 home (root's, typically) a
    # virtual environment is not.  Depending on the system nobody cannot execute it, or it
    # starts but cannot read pyvenv.cfg and runs as the bare base interpreter without the
    # environment's packages; either way the probe would fail for that reason, not the cache.
    check = "import sys, numba, numpy; print(sys.prefix)"
    try:
        probe = subprocess.run(prefix + [sys.executable, "-c", check], capture_output=True,
                               text=True, timeout=120, cwd=tempfile.gettempdir())
    except OSError as exc:
        pytest.skip(f"cannot run {sys.executable} as nobody through setpriv: {exc}")
    seen = probe.stdout.strip().splitlines()[-1:] if probe.returncode == 0 else []
    if seen != [sys.prefix]:
        why = (" ".join(probe.stderr.split())[-200:] or f"exit status {probe.returncode}"
               if probe.returncode else f"it runs as sys.prefix {seen[0] if seen else '?'}, "
                                        f"not {sys.prefix}")
        pytest.skip(f"the unprivileged user 'nobody' cannot use this interpreter, "
                    f"{sys.executable} (a virtual environment under a private home?): {why}")
    return prefix


def test_read_only_install_caches_kernels_in_the_user_cache_directory():
    root = Path(tempfile.mkdtemp(prefix="isostat-ro-"))
    try:
        site = root / "site"
        home = root / "home"
        home.mkdir()
        shutil.copytree(Path(isostat.__file__).parent, site / "isostat",
                        ignore=shutil.ignore_patterns("__pycache__"))
        prefix = _unprivileged_prefix()
        os.chmod(root, 0o755)
        if prefix:
            os.chown(home, 65534, 65534)          # nobody owns only its home
        else:
            for path in [site, *site.rglob("*")]:
                path.chmod(path.stat().st_mode & ~0o222)
        (root / "probe.py").write_text(PROBE)
        os.chmod(root / "probe.py", 0o644)
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE_DIR")}
        env.update(HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"))
        cmd = prefix + [sys.executable, str(root / "probe.py"), str(site)]
        runs = [json.loads(subprocess.run(cmd, env=env, capture_output=True, text=True,
                                          check=True).stdout.splitlines()[-1])
                for _ in range(2)]
        assert not list(site.rglob("*.nbi")), "the read-only package directory was written"
        cached = list((home / ".cache").rglob("*.nbi"))
        assert cached, "no kernel cache in the user's cache directory"
        assert runs[0]["misses"] >= 1                   # compiled once...
        assert runs[1]["misses"] == 0 and runs[1]["hits"] >= 2   # ...then loaded from disk
    finally:
        shutil.rmtree(root, ignore_errors=True)
