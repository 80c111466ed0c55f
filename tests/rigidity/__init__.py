"""Tests of isostat.rigidity."""
