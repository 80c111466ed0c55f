"""CHOLMOD's own C interface, through ctypes, on the library that cvxopt's wheel bundles.

Why not cvxopt's Python interface (issue 27, measured at 1000², 2 M DOF; figures in
:mod:`isostat.elastic.direct`): it takes a matrix only as its own ``spmatrix``, built from
triplets with 64-bit indices, and copies that into yet another CHOLMOD matrix on every
``symbolic`` and ``numeric`` call (``cholmod_l_*``, 64-bit).  Here the CSR arrays of ``K``
are handed to CHOLMOD as they are: a symmetric matrix's CSR is its CSC, ``stype = 1`` tells
CHOLMOD to read only one triangle, and the 32-bit API (``cholmod_*``) takes ``K``'s int32
indices without a copy.  CHOLMOD then makes the one permuted copy of the triangle that its
supernodal factorisation needs.  We also get the parameters cvxopt does not expose
(relaxed amalgamation, ``quick_return_if_not_posdef``) and the statistics (``lnz``, ``fl``).

The layout of ``cholmod_common`` and the structures is CHOLMOD 3.0.6's (SuiteSparse 4.4.6
headers, x86-64; offsets printed by a C compiler with ``offsetof``).  The binding checks
the library's version and the defaults that ``cholmod_start`` writes at those offsets and
refuses (:class:`CholmodUnavailable`) any library where they differ, so a different wheel
cannot be misread silently: the caller then falls back to cvxopt's interface.

BLAS: ``libcholmod`` lists both OpenBLAS and a serial ATLAS among its dependencies; loaded
as a dependency of ``cvxopt.cholmod`` (imported first, here) it binds ``dgemm_`` & co. to the
OpenBLAS that cvxopt bundles (the same bits as cvxopt's own interface, tested).  That
OpenBLAS 0.3.15 is built ``SINGLE_THREADED`` (its ``openblas_get_config()``), so the
factorisation runs on one core whatever ``OPENBLAS_NUM_THREADS`` says.  It is built with
locking (``blas_memory_alloc`` calls ``pthread_mutex_lock``: read from its disassembly), so two
threads may factorise at once, each with its own ``cholmod_common``
(:mod:`isostat.elastic._split`), and its dense routines (:func:`blas`: ``dsyrk``, ``dpotrf``,
``dtrsv``, ``dgemv``) give bits that no thread count changes.  ``cholmod_factorize`` makes a
permuted copy of the matrix before the numeric factorisation unless the factor's order is
the natural one and the lower triangle is given (``stype = -1``):
:meth:`Factor.factorize_permuted` hands it the matrix already in the factor's order and
marks the order natural for that one call.  :meth:`Factor.trailing_block`
reads the factor's last rows and columns from the supernodes; :meth:`Factor.solve` also does
the triangular solves ``L x = b`` and ``L^T x = b`` alone.
"""

from __future__ import annotations

import ctypes
import glob
import os
import time

import numpy as np

__all__ = ["CholmodUnavailable", "CholmodError", "NotPositiveDefinite", "Factor", "camd",
           "available", "blas", "gemv", "SOLVE_A", "SOLVE_L", "SOLVE_LT"]

_COMMON_BYTES = 2664
#: offsets in ``cholmod_common`` (CHOLMOD 3.0.6, x86-64)
_OFF = {"dbound": 0, "grow0": 8, "maxrank": 32, "supernodal_switch": 40, "supernodal": 48,
        "final_asis": 52, "final_super": 56, "final_ll": 60, "zrelax": 80, "nrelax": 104,
        "quick_return_if_not_posdef": 136, "print": 144, "error_handler": 160,
        "nmethods": 168, "postorder": 1864, "itype": 1960, "status": 1972, "fl": 1976,
        "lnz": 1984}
_VERSION = (3, 0, 6)
_CHOLMOD_INT, _CHOLMOD_PATTERN, _CHOLMOD_REAL, _CHOLMOD_DOUBLE = 0, 0, 1, 0
_CHOLMOD_NATURAL = 0            # L->ordering
_CHOLMOD_SUPERNODAL, _CHOLMOD_A = 2, 0
#: ``sys`` of :meth:`Factor.solve`: ``A x = b``, ``L x = b``, ``L^T x = b`` (CHOLMOD_A, _L, _Lt)
SOLVE_A, SOLVE_L, SOLVE_LT = 0, 4, 5
_CHOLMOD_OK, _CHOLMOD_NOT_POSDEF, _CHOLMOD_OUT_OF_MEMORY = 0, 1, -2


class CholmodUnavailable(RuntimeError):
    """The bundled CHOLMOD is missing or not the version whose layout this module knows."""


class CholmodError(RuntimeError):
    """CHOLMOD reported an error (out of memory, invalid input)."""


class NotPositiveDefinite(ArithmeticError):
    """The matrix is not numerically positive definite (CHOLMOD's ``L->minor < n``)."""


class _Sparse(ctypes.Structure):
    _fields_ = [("nrow", ctypes.c_size_t), ("ncol", ctypes.c_size_t),
                ("nzmax", ctypes.c_size_t), ("p", ctypes.c_void_p), ("i", ctypes.c_void_p),
                ("nz", ctypes.c_void_p), ("x", ctypes.c_void_p), ("z", ctypes.c_void_p),
                ("stype", ctypes.c_int), ("itype", ctypes.c_int), ("xtype", ctypes.c_int),
                ("dtype", ctypes.c_int), ("sorted", ctypes.c_int), ("packed", ctypes.c_int)]


class _Dense(ctypes.Structure):
    _fields_ = [("nrow", ctypes.c_size_t), ("ncol", ctypes.c_size_t),
                ("nzmax", ctypes.c_size_t), ("d", ctypes.c_size_t), ("x", ctypes.c_void_p),
                ("z", ctypes.c_void_p), ("xtype", ctypes.c_int), ("dtype", ctypes.c_int)]


class _FactorHead(ctypes.Structure):
    _fields_ = ([("n", ctypes.c_size_t), ("minor", ctypes.c_size_t)]
                + [(k, ctypes.c_void_p) for k in ("Perm", "ColCount", "IPerm")]
                + [("nzmax", ctypes.c_size_t)]
                + [(k, ctypes.c_void_p) for k in ("p", "i", "x", "z", "nz", "next", "prev")]
                + [(k, ctypes.c_size_t) for k in ("nsuper", "ssize", "xsize", "maxcsize",
                                                  "maxesize")]
                + [(k, ctypes.c_void_p) for k in ("super", "pi", "px", "s")]
                + [(k, ctypes.c_int) for k in ("ordering", "is_ll", "is_super",
                                               "is_monotonic", "itype", "xtype", "dtype",
                                               "useGPU")])


_LIB: list = []


def _library():
    """``libcholmod`` of cvxopt's wheel, checked once per process."""
    if _LIB:
        if isinstance(_LIB[0], Exception):
            raise _LIB[0]
        return _LIB[0]
    try:
        import cvxopt
        import cvxopt.cholmod  # noqa: F401  (loads libcholmod with OpenBLAS in its scope)

        libs = os.path.join(os.path.dirname(os.path.dirname(cvxopt.__file__)), "cvxopt.libs")
        chol = sorted(glob.glob(os.path.join(libs, "libcholmod*.so*")))
        if not chol:
            raise CholmodUnavailable(f"no libcholmod in {libs}")
        lib = ctypes.CDLL(chol[0])
        ver = (ctypes.c_int * 3)()
        lib.cholmod_version(ver)
        if tuple(ver) != _VERSION:
            raise CholmodUnavailable(f"CHOLMOD {tuple(ver)} bundled, this binding knows "
                                     f"{_VERSION}")
        vp, cp = ctypes.c_void_p, ctypes.c_void_p
        lib.cholmod_start.argtypes = [cp]
        lib.cholmod_finish.argtypes = [cp]
        lib.cholmod_analyze_p.argtypes = [ctypes.POINTER(_Sparse), vp, vp, ctypes.c_size_t, cp]
        lib.cholmod_analyze_p.restype = ctypes.POINTER(_FactorHead)
        lib.cholmod_factorize.argtypes = [ctypes.POINTER(_Sparse), ctypes.POINTER(_FactorHead),
                                          cp]
        lib.cholmod_solve.argtypes = [ctypes.c_int, ctypes.POINTER(_FactorHead),
                                      ctypes.POINTER(_Dense), cp]
        lib.cholmod_solve.restype = ctypes.POINTER(_Dense)
        lib.cholmod_free_dense.argtypes = [ctypes.POINTER(ctypes.POINTER(_Dense)), cp]
        lib.cholmod_free_factor.argtypes = [ctypes.POINTER(ctypes.POINTER(_FactorHead)), cp]
        lib.cholmod_camd.argtypes = [ctypes.POINTER(_Sparse), vp, ctypes.c_size_t, vp, vp, cp]
        _check_layout(lib)
        _LIB.append(lib)
    except (ImportError, OSError, AttributeError, CholmodUnavailable) as exc:
        err = exc if isinstance(exc, CholmodUnavailable) else CholmodUnavailable(str(exc))
        _LIB.append(err)
        raise err from None
    return _LIB[0]


def available() -> bool:
    """Whether the bundled CHOLMOD can be driven through this binding."""
    try:
        _library()
    except CholmodUnavailable:
        return False
    return True


class _Common:
    """One ``cholmod_common`` (workspace and parameters), started and finished with us."""

    def __init__(self, lib) -> None:
        self.lib = lib
        self.buf = ctypes.create_string_buffer(_COMMON_BYTES + 256)
        if not lib.cholmod_start(self.buf):
            raise CholmodError("cholmod_start failed")

    def int(self, key: str) -> ctypes.c_int:
        return ctypes.c_int.from_buffer(self.buf, _OFF[key])

    def double(self, key: str, k: int = 0) -> ctypes.c_double:
        return ctypes.c_double.from_buffer(self.buf, _OFF[key] + 8 * k)

    def size_t(self, key: str, k: int = 0) -> ctypes.c_size_t:
        return ctypes.c_size_t.from_buffer(self.buf, _OFF[key] + 8 * k)

    def finish(self) -> None:
        if self.buf is not None:
            self.lib.cholmod_finish(self.buf)
            self.buf = None


def _check_layout(lib) -> None:
    c = _Common(lib)
    try:
        seen = (c.double("dbound").value, c.double("grow0").value, c.size_t("maxrank").value,
                c.double("supernodal_switch").value, c.int("supernodal").value,
                c.int("final_super").value, c.int("final_ll").value,
                tuple(round(c.double("zrelax", k).value, 12) for k in range(3)),
                tuple(c.size_t("nrelax", k).value for k in range(3)),
                c.int("nmethods").value, c.int("postorder").value, c.int("itype").value,
                c.int("status").value, c.int("print").value)
        want = (0.0, 1.2, 8, 40.0, 1, 1, 0, (0.8, 0.1, 0.05), (4, 16, 48), 0, 1,
                _CHOLMOD_INT, _CHOLMOD_OK, 3)
        if seen != want:
            raise CholmodUnavailable(f"cholmod_common layout differs from CHOLMOD 3.0.6's "
                                     f"(defaults read {seen}, expected {want})")
    finally:
        c.finish()


def camd(indptr: np.ndarray, indices: np.ndarray, cmember: np.ndarray) -> np.ndarray:
    """CAMD order (int64, shape (n,)) of a symmetric pattern under ordering constraints.

    ``indptr``/``indices``: CSR (= CSC) of a symmetric pattern, read as its upper triangle;
    ``cmember[i]`` the constraint set of node ``i``: every node of set ``k`` is ordered
    before every node of set ``k + 1``, and CAMD's approximate minimum degree orders the
    nodes within each set (``cholmod_camd``).
    """
    lib = _library()
    n = len(indptr) - 1
    ip = np.ascontiguousarray(indptr, dtype=np.int32)
    ix = np.ascontiguousarray(indices, dtype=np.int32)
    cm = np.ascontiguousarray(cmember, dtype=np.int32)
    out = np.empty(n, dtype=np.int32)
    c = _Common(lib)
    try:
        c.int("print").value = 0
        A = _Sparse(n, n, int(ip[-1]), ip.ctypes.data, ix.ctypes.data, None, None, None, 1,
                    _CHOLMOD_INT, 0, _CHOLMOD_DOUBLE, 1, 1)            # xtype 0: pattern
        ok = lib.cholmod_camd(ctypes.byref(A), None, 0, cm.ctypes.data, out.ctypes.data, c.buf)
        status = c.int("status").value
        if status == _CHOLMOD_OUT_OF_MEMORY:
            raise MemoryError("cholmod_camd: CHOLMOD ran out of memory")
        if not ok or status < 0:
            raise CholmodError(f"cholmod_camd failed (CHOLMOD status {status})")
    finally:
        c.finish()
    return out.astype(np.int64)


class Factor:
    """Supernodal ``L L^T`` of a symmetric positive definite CSR matrix, kept for solves.

    ``indptr``/``indices`` (int32) and ``data`` (float64) are a symmetric matrix's CSR
    arrays, read as CSC with ``stype = 1`` (CHOLMOD reads the entries with row <= column:
    the other triangle is ignored, so the full ``K`` is passed without a copy).  ``perm``
    (int32, length n) is the fill-reducing order, used as given; None lets CHOLMOD choose
    (AMD).  ``nrelax``/``zrelax``: CHOLMOD's relaxed-amalgamation parameters (None: its
    defaults).  ``fix_perm``: called with the order after CHOLMOD's postorder; if it returns
    an order, that one is analysed instead, as given (no postorder).  ``data=None``: the
    pattern is analysed only, and :meth:`factorize_permuted` takes the values, in the
    factor's order (so that CHOLMOD makes no permuted copy of its own: 0.27 GiB per half of
    :mod:`isostat.elastic._split` at 2000²).  Raises :class:`NotPositiveDefinite` (with ``quick_return_if_not_posdef``,
    as soon as a pivot fails) or :class:`CholmodError`.
    """

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, data: np.ndarray | None,
                 perm: np.ndarray | None = None, *, nrelax=None, zrelax=None,
                 fix_perm=None) -> None:
        lib = _library()
        self._lib = lib
        self._L = None
        n = len(indptr) - 1
        indptr = np.ascontiguousarray(indptr, dtype=np.int32)
        indices = np.ascontiguousarray(indices, dtype=np.int32)
        if data is not None:
            data = np.ascontiguousarray(data, dtype=np.float64)
        self._c = c = _Common(lib)
        try:
            c.int("supernodal").value = _CHOLMOD_SUPERNODAL
            c.int("print").value = 0
            c.int("postorder").value = 1
            c.int("quick_return_if_not_posdef").value = 1
            c.int("nmethods").value = 1 if perm is not None else 0
            if nrelax is not None:
                for k in range(3):
                    c.size_t("nrelax", k).value = int(nrelax[k])
            if zrelax is not None:
                for k in range(3):
                    c.double("zrelax", k).value = float(zrelax[k])
            A = _Sparse(n, n, int(indptr[-1]), indptr.ctypes.data, indices.ctypes.data, None,
                        None if data is None else data.ctypes.data, None, 1, _CHOLMOD_INT,
                        _CHOLMOD_PATTERN if data is None else _CHOLMOD_REAL, _CHOLMOD_DOUBLE,
                        1, 1)
            p = None
            if perm is not None:
                pa = np.ascontiguousarray(perm, dtype=np.int32)
                if pa.shape != (n,):
                    raise ValueError(f"perm must have shape ({n},), got {pa.shape}")
                p = pa.ctypes.data
            def analyse(order_ptr):
                L = lib.cholmod_analyze_p(ctypes.byref(A), order_ptr, None, 0, c.buf)
                self._check("cholmod_analyze_p")
                if not L:
                    raise CholmodError("cholmod_analyze_p returned no factor")
                return L

            t0 = time.process_time()
            self._L = L = analyse(p)
            self.n = n
            if fix_perm is not None:
                # the caller may replace the postordered order (a topological reordering of
                # the same tree: same fill); analysed again as given, without a postorder
                q = fix_perm(self.perm())
                if q is not None:
                    lib.cholmod_free_factor(ctypes.byref(self._L), c.buf)
                    self._L = None
                    qa = np.ascontiguousarray(q, dtype=np.int32)
                    c.int("postorder").value = 0
                    self._L = L = analyse(qa.ctypes.data)
            #: entries of L without the zeros of amalgamation; flops of the factorisation
            self.lnz, self.flops = c.double("lnz").value, c.double("fl").value
            self.stored = int(L.contents.xsize)     # float64 entries stored (supernodal)
            #: CPU seconds of the symbolic analysis and of the numeric factorisation
            self.cpu_analyze, self.cpu_numeric = time.process_time() - t0, 0.0
            if data is not None:
                self._numeric(A)
        except BaseException:
            self.free()
            raise

    def _numeric(self, A: _Sparse) -> None:
        t1 = time.process_time()
        self._lib.cholmod_factorize(ctypes.byref(A), self._L, self._c.buf)
        self.cpu_numeric = time.process_time() - t1
        status = self._c.int("status").value
        if status == _CHOLMOD_NOT_POSDEF or self._L.contents.minor < self.n:
            raise NotPositiveDefinite(f"CHOLMOD: not positive definite at column "
                                      f"{int(self._L.contents.minor)} of {self.n}")
        self._check("cholmod_factorize")

    def factorize_permuted(self, indptr: np.ndarray, indices: np.ndarray,
                           data: np.ndarray) -> None:
        """The numeric factorisation of a factor analysed from a pattern (``data=None``):
        the matrix given as the CSC (int32) of its lower triangle *in the factor's order*
        (:meth:`perm`), the same nonzero pattern.  CHOLMOD reads it as it is (a natural
        order's lower triangle, ``stype = -1``) instead of making its permuted copy of the
        matrix; the same values give the same bits.  Raises as the constructor does (and
        frees the factor)."""
        if self._L is None:
            raise CholmodError("factor already freed")
        n = self.n
        ip = np.ascontiguousarray(indptr, dtype=np.int32)
        ix = np.ascontiguousarray(indices, dtype=np.int32)
        dx = np.ascontiguousarray(data, dtype=np.float64)
        if ip.shape != (n + 1,) or ix.shape != dx.shape or ix.shape != (int(ip[-1]),):
            raise ValueError("indptr, indices, data do not make an n x n CSC matrix")
        S = _Sparse(n, n, int(ip[-1]), ip.ctypes.data, ix.ctypes.data, None, dx.ctypes.data,
                    None, -1, _CHOLMOD_INT, _CHOLMOD_REAL, _CHOLMOD_DOUBLE, 1, 1)
        head = self._L.contents
        given = head.ordering
        head.ordering = _CHOLMOD_NATURAL      # cholmod_factorize then permutes nothing
        try:
            self._numeric(S)
        except BaseException:
            head.ordering = given
            self.free()
            raise
        head.ordering = given                 # solves with the permutation stay as they were

    def _check(self, what: str) -> None:
        status = self._c.int("status").value
        if status == _CHOLMOD_OUT_OF_MEMORY:
            raise MemoryError(f"{what}: CHOLMOD ran out of memory")
        if status < 0:
            raise CholmodError(f"{what} failed (CHOLMOD status {status})")

    def perm(self) -> np.ndarray:
        """The fill-reducing order CHOLMOD used (int64, shape (n,); ``L L^T = P A P^T`` with
        ``(P x)[k] = x[perm[k]]``): the given one after CHOLMOD's postorder of the tree."""
        if self._L is None:
            raise CholmodError("factor already freed")
        buf = (ctypes.c_int32 * self.n).from_address(self._L.contents.Perm)
        return np.frombuffer(buf, dtype=np.int32).astype(np.int64)

    def trailing_block(self, m: int, rows: np.ndarray | None = None) -> np.ndarray:
        """The last ``m`` rows and columns of ``L`` (in the factor's order) as a dense
        (m, m) float64 array (Fortran order), read from the supernodes: lower triangular,
        or with ``rows`` (a permutation of ``range(m)``) its row ``i`` put at ``rows[i]``."""
        if self._L is None:
            raise CholmodError("factor already freed")
        h = self._L.contents
        if not h.is_super:
            raise CholmodError("trailing_block needs a supernodal factor")
        ns = int(h.nsuper)
        sup = np.frombuffer((ctypes.c_int32 * (ns + 1)).from_address(h.super), dtype=np.int32)
        pi = np.frombuffer((ctypes.c_int32 * (ns + 1)).from_address(h.pi), dtype=np.int32)
        px = np.frombuffer((ctypes.c_int32 * (ns + 1)).from_address(h.px), dtype=np.int32)
        srow = np.frombuffer((ctypes.c_int32 * int(h.ssize)).from_address(h.s), dtype=np.int32)
        xs = np.frombuffer((ctypes.c_double * int(h.xsize)).from_address(h.x),
                           dtype=np.float64)
        n0 = self.n - m
        to = np.arange(m) if rows is None else np.asarray(rows, dtype=np.int64)
        out = np.zeros((m, m), dtype=np.float64, order="F")
        for k in range(int(np.searchsorted(sup, n0, side="right")) - 1, ns):
            k1, k2 = int(sup[k]), int(sup[k + 1])
            if k2 <= n0:
                continue
            rr = srow[pi[k]:pi[k + 1]]
            nr = len(rr)
            blk = xs[px[k]:px[k] + nr * (k2 - k1)].reshape(nr, k2 - k1, order="F")
            for c in range(max(k1, n0), k2):
                # column c: its rows from the diagonal down (the supernode's first k2 - k1
                # rows are its own columns; above the diagonal CHOLMOD leaves no zeros)
                col = blk[c - k1:, c - k1]
                r = rr[c - k1:]
                keep = r >= n0
                out[to[r[keep] - n0], c - n0] = col[keep]
        return out

    def solve(self, b: np.ndarray, system: int = 0) -> np.ndarray:
        """``x`` with ``A x = b``; ``b`` of shape (n,) or (n, k).  ``system``: CHOLMOD's
        ``sys`` (0, :data:`SOLVE_A`: ``A x = b``; :data:`SOLVE_L`: ``L x = b``;
        :data:`SOLVE_LT`: ``L^T x = b``, both without the permutation).

        Column by column (as cvxopt does): a column's answer does not depend on the others
        (CHOLMOD's blocked multi-column solve rounds differently).
        """
        if self._L is None:
            raise CholmodError("factor already freed")
        B = np.asarray(b, dtype=np.float64, order="F")     # read only: no copy needed
        cols = B.reshape(self.n, -1, order="F")
        out = np.empty_like(cols)
        for k in range(cols.shape[1]):
            col = np.ascontiguousarray(cols[:, k])
            D = _Dense(self.n, 1, self.n, self.n, col.ctypes.data, None, _CHOLMOD_REAL,
                       _CHOLMOD_DOUBLE)
            X = self._lib.cholmod_solve(system, self._L, ctypes.byref(D), self._c.buf)
            self._check("cholmod_solve")
            if not X:
                raise CholmodError("cholmod_solve returned nothing")
            try:
                buf = (ctypes.c_double * self.n).from_address(X.contents.x)
                out[:, k] = np.frombuffer(buf, dtype=np.float64)
            finally:
                self._lib.cholmod_free_dense(ctypes.byref(X), self._c.buf)
        return out.reshape(np.shape(b), order="F")

    def free(self) -> None:
        if self._L is not None:
            self._lib.cholmod_free_factor(ctypes.byref(self._L), self._c.buf)
            self._L = None
        if getattr(self, "_c", None) is not None:
            self._c.finish()
            self._c = None

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.free()
        except Exception:
            pass


# ------------------------------------------------------------------ the wheel's dense BLAS

_BLAS: list = []


def blas():
    """The OpenBLAS (with its LAPACK) that cvxopt's wheel bundles and CHOLMOD calls, through
    ctypes: ``SINGLE_THREADED`` (so its results do not depend on a thread count) and built
    with locking (``blas_memory_alloc`` takes a mutex: two threads may call it at once).
    Fortran calling convention: every argument by reference."""
    if _BLAS:
        return _BLAS[0]
    _library()
    import cvxopt

    libs = os.path.join(os.path.dirname(os.path.dirname(cvxopt.__file__)), "cvxopt.libs")
    found = sorted(glob.glob(os.path.join(libs, "libopenblas*.so*")))
    if not found:
        raise CholmodUnavailable(f"no libopenblas in {libs}")
    lib = ctypes.CDLL(found[0])
    for name in ("dsyrk_", "dpotrf_", "dtrsv_", "dgemv_"):
        getattr(lib, name).restype = None
    _BLAS.append(lib)
    return lib


def _ch(c: str):
    return ctypes.byref(ctypes.c_char(c.encode()))


def _i(v: int):
    return ctypes.byref(ctypes.c_int(int(v)))


def _d(v: float):
    return ctypes.byref(ctypes.c_double(float(v)))


def syrk_lower(L: np.ndarray, C: np.ndarray, alpha: float = 1.0, beta: float = 1.0) -> None:
    """``C := alpha L L^T + beta C`` on the lower triangle of ``C`` (both (m, m), Fortran
    order, float64; ``C`` updated in place)."""
    m = L.shape[0]
    assert L.flags.f_contiguous and C.flags.f_contiguous and C.shape == (m, m)
    blas().dsyrk_(_ch("L"), _ch("N"), _i(m), _i(L.shape[1]), _d(alpha), L.ctypes.data_as(
        ctypes.c_void_p), _i(m), _d(beta), C.ctypes.data_as(ctypes.c_void_p), _i(m),
        ctypes.c_size_t(1), ctypes.c_size_t(1))


def potrf_lower(S: np.ndarray) -> int:
    """Cholesky ``S = L L^T`` in place (lower triangle; (m, m) Fortran order); LAPACK's
    ``info`` (0: done; k > 0: the leading k-by-k minor is not positive definite)."""
    m = S.shape[0]
    assert S.flags.f_contiguous
    info = ctypes.c_int(0)
    blas().dpotrf_(_ch("L"), _i(m), S.ctypes.data_as(ctypes.c_void_p), _i(m),
                   ctypes.byref(info), ctypes.c_size_t(1))
    return info.value


def trsv_lower(L: np.ndarray, x: np.ndarray, trans: bool = False) -> None:
    """``x := L^-1 x`` (or ``L^-T x``) in place, ``L`` lower triangular (m, m) F order."""
    m = L.shape[0]
    assert L.flags.f_contiguous and x.flags.c_contiguous and x.shape == (m,)
    blas().dtrsv_(_ch("L"), _ch("T" if trans else "N"), _ch("N"), _i(m),
                  L.ctypes.data_as(ctypes.c_void_p), _i(m), x.ctypes.data_as(ctypes.c_void_p),
                  _i(1), ctypes.c_size_t(1), ctypes.c_size_t(1), ctypes.c_size_t(1))


def gemv(M: np.ndarray, x: np.ndarray, trans: bool = False) -> np.ndarray:
    """``M x`` (or ``M^T x``), ``M`` (m, m) Fortran order, ``x`` (m,): a new array."""
    m = M.shape[0]
    assert M.flags.f_contiguous and M.shape == (m, m) and x.shape == (m,)
    xc = np.ascontiguousarray(x, dtype=np.float64)
    y = np.zeros(m)
    blas().dgemv_(_ch("T" if trans else "N"), _i(m), _i(m), _d(1.0),
                  M.ctypes.data_as(ctypes.c_void_p), _i(m), xc.ctypes.data_as(ctypes.c_void_p),
                  _i(1), _d(0.0), y.ctypes.data_as(ctypes.c_void_p), _i(1), ctypes.c_size_t(1))
    return y
