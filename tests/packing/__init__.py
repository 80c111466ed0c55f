"""Tests of isostat.packing."""
