"""Tests of isostat.figures."""
