"""Regression references: the numpy implementations of the cores as they were before the numba
fast paths, copied verbatim (imports pointed at each other) from the commit before the compiled
kernels. `tests/acrv_gnc/test_compiled_cores_regression.py` checks that the kernels agree with
them to round-off: proof that compiling changed nothing, not that the laws are right (they share
the product's quaternion helpers and configs; the laws are tested against the paper elsewhere).
"""
