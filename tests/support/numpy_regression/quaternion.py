"""The quaternion helpers the regression copies use: the product module itself (it was not rewritten for
speed, so it is the reference; the compiled kernels elsewhere are what the regression copies check)."""

from acrv_gnc.quaternion import (  # noqa: F401
    Omega,
    cross,
    dcm_from_quaternion,
    inertial_to_body_dcm,
    normalize,
    omega_times,
    omega_transpose_times,
    quaternion_conjugate,
    quaternion_derivative,
    quaternion_from_dcm,
    quaternion_from_E,
    quaternion_from_rotation_vector,
    quaternion_multiply,
    rotate_vector,
    same_hemisphere,
    skew,
)
