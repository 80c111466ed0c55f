"""Seeds: the one seeding scheme of the package, and the one normalisation of a ``seed``.

A realisation is a pure function of ``(parameters, seed)``.  Sample ``k`` of an
ensemble with master seed ``S`` is seeded by ``SeedSequence(S, spawn_key=(k,))``
(:func:`sample_seed`), so any sample can be recomputed alone, whatever the
scheduling.  Functions that take a ``seed`` accept a non-negative ``int``, a
:class:`numpy.random.SeedSequence` or (where they draw directly) a
:class:`numpy.random.Generator`; the helpers below are the one place where that
is turned into what the function needs, with one error message.
"""

from __future__ import annotations

import numpy as np

__all__ = ["sample_seed", "as_seed_sequence", "as_generator", "int_seed"]


def sample_seed(seed: int, index: int) -> np.random.SeedSequence:
    """Seed of sample ``index`` of an ensemble with master ``seed``.

    Equal to ``SeedSequence(seed).spawn(n)[index]`` for any ``n > index``, so
    any sample can be recomputed alone, whatever the scheduling.

    Examples
    --------
    >>> s = sample_seed(7, 3)
    >>> s.entropy, s.spawn_key
    (7, (3,))
    """
    return np.random.SeedSequence(seed, spawn_key=(index,))


def _check_int_seed(seed, parameter: str) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"{parameter} must be a numpy Generator, SeedSequence or non-negative "
                         f"int, got {seed!r}")
    if seed < 0:
        raise ValueError(f"{parameter} as a seed must be >= 0, got {seed}")
    return int(seed)


def as_seed_sequence(seed, parameter: str = "seed") -> np.random.SeedSequence:
    """``seed`` (a SeedSequence or a non-negative int) as a :class:`~numpy.random.SeedSequence`."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    return np.random.SeedSequence(_check_int_seed(seed, parameter))


def as_generator(seed, parameter: str = "seed") -> np.random.Generator:
    """``seed`` (a Generator, SeedSequence or non-negative int) as a Generator.

    A Generator is returned as it is (its state advances with the caller's draws).
    """
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(as_seed_sequence(seed, parameter))


def int_seed(seed, parameter: str = "seed") -> int:
    """A 32-bit int seed drawn from ``seed`` (SeedSequence or int), for int-seeded functions.

    The first word of the sequence's state: the same sample always gets the same
    int, and different samples of an ensemble get independent ones.
    """
    return int(as_seed_sequence(seed, parameter).generate_state(1, dtype=np.uint32)[0])
