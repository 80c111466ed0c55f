"""Tolerances shared by the tests, derived from float64's machine epsilon and stated once."""

import numpy as np

EPS = np.finfo(np.float64).eps
#: Force balance and virtual-work identities sum O(10) terms of magnitude up to
#: the total weight above a site; allow 64 ulps of that scale.
ROUNDING = 64 * EPS
