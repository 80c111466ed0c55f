"""Tests of isostat.ensemble."""
