"""Tests of isostat.elastic."""
