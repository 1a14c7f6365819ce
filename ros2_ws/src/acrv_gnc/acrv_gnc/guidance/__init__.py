"""Trajectory guidance of the ACRV (paper Ref. 3): energy-scheduled time-varying LQ in the vertical
plane about the minimum-heat-load reference, variable-structure bank reversals toward the target.

Pure numpy, batch-capable, no rclpy and no simulator import. The reference trajectory data file is
package data (``data/reference_trajectory.npz``), made offline by ``./acrv design-trajectory``.
"""

from acrv_gnc.guidance.core import GuidanceConfig, GuidanceCore, GuidanceOutput
from acrv_gnc.guidance.lq import solve_riccati
from acrv_gnc.guidance.reference import (
    DEFAULT_REFERENCE_PATH,
    ReferenceAtEnergy,
    ReferenceTrajectory,
)

__all__ = [
    "DEFAULT_REFERENCE_PATH",
    "GuidanceConfig",
    "GuidanceCore",
    "GuidanceOutput",
    "ReferenceAtEnergy",
    "ReferenceTrajectory",
    "solve_riccati",
]
