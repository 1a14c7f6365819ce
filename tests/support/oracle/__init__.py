"""Test oracles: the numpy implementations of the cores as they were before the numba fast paths.

Copied verbatim (imports pointed at each other) from the commit before the compiled kernels, so
tests can check the fast paths agree with the previous formulas to round-off.
"""
