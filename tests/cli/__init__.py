"""Tests of isostat.cli."""
