"""Shared test set-up: make the workspace sources importable (pure cores need no ROS build)."""

from __future__ import annotations

import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
for package in ("acrv_gnc", "acrv_sim"):
    source_dir = str(REPO_ROOT / "ros2_ws" / "src" / package)
    if source_dir not in sys.path:
        sys.path.insert(0, source_dir)

NESC_DIR = (
    REPO_ROOT / "tests" / "data" / "nesc"
)  # copy of shared/validation/nesc (NASA/TM-2015-218675)
