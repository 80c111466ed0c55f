"""One module per figure of ``isostat reproduce`` (compute stage, plot stage, report).

See :mod:`isostat.reproduce` for the interface each module implements.
"""
