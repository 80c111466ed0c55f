"""The tests of isostat: one folder per subpackage, cross-cutting tests at the root."""
