"""Argument checks shared by the library: fail early, name the parameter and its range.

Every public entry point validates its inputs with these helpers *before* any
work starts, so that a bad call costs nothing and says exactly what is wrong.
"""

from __future__ import annotations

import collections
import numbers

__all__ = ["UnsupportedValueError", "check_choice", "check_int", "check_probability", "check_real",
           "check_memory", "available_memory", "ResourceEstimate"]


class ResourceEstimate(collections.namedtuple("ResourceEstimate", ["bytes", "seconds"])):
    """What a run will cost, estimated before it starts: peak ``bytes`` of the arrays it
    allocates and wall ``seconds`` on one core (the library's ``estimated_resources``
    functions return one; the command line refuses or announces from it).

    A ``collections.namedtuple`` rather than ``typing.NamedTuple``: this module is on the
    command line's start-up path, and ``typing`` costs ``isostat --help`` about 4 ms.
    """

    __slots__ = ()

    def __add__(self, other):   # a sweep: its points run in turn (memory is the largest)
        return ResourceEstimate(max(self.bytes, other.bytes), self.seconds + other.seconds)


class UnsupportedValueError(ValueError):
    """An option value outside its allowed set (also offered as
    ``isostat.elastic.UnsupportedValueError``).

    >>> raise UnsupportedValueError("joints", "some", ("free", "all"))
    Traceback (most recent call last):
    ...
    isostat._validate.UnsupportedValueError: joints must be one of 'free', 'all', got 'some'
    """

    def __init__(self, parameter: str, value, allowed) -> None:
        self.parameter = parameter
        self.value = value
        self.allowed = tuple(allowed)
        super().__init__(f"{parameter} must be one of {', '.join(map(repr, self.allowed))}, "
                         f"got {value!r}")


def check_choice(parameter: str, value, allowed) -> str:
    """Return ``value`` if it is in ``allowed``, else raise :class:`UnsupportedValueError`.

    >>> check_choice("joints", "free", ("free", "all"))
    'free'
    """
    if not isinstance(value, str) or value not in allowed:
        raise UnsupportedValueError(parameter, value, allowed)
    return value


def check_int(name: str, value, minimum: int | None = None, maximum: int | None = None) -> int:
    """Return ``value`` as ``int`` or raise ``ValueError`` naming ``name`` and the range.

    >>> check_int("width", 4, minimum=2)
    4
    >>> check_int("width", 1, minimum=2)
    Traceback (most recent call last):
    ...
    ValueError: width must be an integer >= 2, got 1
    """
    rng = _range_text(minimum, maximum)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ValueError(f"{name} must be an integer{rng}, got {value!r}")
    value = int(value)
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise ValueError(f"{name} must be an integer{rng}, got {value}")
    return value


def check_real(name: str, value, minimum: float | None = None, maximum: float | None = None,
               *, strict_minimum: bool = False) -> float:
    """Return ``value`` as a finite ``float`` in the range, or raise ``ValueError``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    lo = "" if minimum is None else (f" > {minimum:g}" if strict_minimum else f" >= {minimum:g}")
    hi = "" if maximum is None else f" <= {maximum:g}"
    if x != x or x in (float("inf"), float("-inf")):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if minimum is not None and (x < minimum or (strict_minimum and x == minimum)):
        raise ValueError(f"{name} must be{lo}{' and' if hi else ''}{hi}, got {value!r}")
    if maximum is not None and x > maximum:
        raise ValueError(f"{name} must be{lo}{' and' if lo else ''}{hi}, got {value!r}")
    return x


def check_probability(name: str, value) -> float:
    """A probability in the closed interval [0, 1].

    >>> check_probability("ov", 1.5)
    Traceback (most recent call last):
    ...
    ValueError: ov must be in [0, 1], got 1.5
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in [0, 1], got {value!r}") from None
    if not (0.0 <= x <= 1.0):
        raise ValueError(f"{name} must be in [0, 1], got {value!r}")
    return x


def _range_text(minimum, maximum) -> str:
    if minimum is not None and maximum is not None:
        return f" in [{minimum}, {maximum}]"
    if minimum is not None:
        return f" >= {minimum}"
    if maximum is not None:
        return f" <= {maximum}"
    return ""


def available_memory() -> float:
    """Bytes this process may still allocate: ``MemAvailable`` (Linux), capped by a cgroup
    limit or ``RLIMIT_AS`` where one is set; half the physical memory elsewhere."""
    import os
    import resource

    avail = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) * 1024.0
                    break
    except OSError:  # pragma: no cover - not Linux
        pass
    if avail is None:  # pragma: no cover
        avail = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")) / 2
    for cg in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = open(cg).read().strip()
        except OSError:
            continue
        if text.isdigit():
            avail = min(avail, float(text))
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        avail = min(avail, float(soft))
    return avail


def check_memory(needed_bytes: float, what: str) -> None:
    """``ValueError`` (with the estimate and the limit) when ``needed_bytes`` cannot fit.

    >>> check_memory(1e18, "a test")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: a test needs about 931322574.6 GiB of memory, more than the ... GiB available...
    """
    limit = available_memory()
    if needed_bytes > limit:
        raise ValueError(f"{what} needs about {needed_bytes / 2**30:.1f} GiB of memory, more "
                         f"than the {limit / 2**30:.1f} GiB available; use a smaller size")
