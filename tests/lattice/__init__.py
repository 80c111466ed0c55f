"""Tests of isostat.lattice."""
