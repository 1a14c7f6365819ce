"""Shared test set-up: make the workspace sources importable (pure cores need no ROS build)."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
for package in ("acrv_gnc", "acrv_sim"):
    source_dir = str(REPO_ROOT / "ros2_ws" / "src" / package)
    if source_dir not in sys.path:
        sys.path.insert(0, source_dir)

NESC_DIR = (
    REPO_ROOT / "tests" / "data" / "nesc"
)  # copy of shared/validation/nesc (NASA/TM-2015-218675)


#: test node id -> the Fast DDS shared-memory files it left behind (removed; see the fixture)
_LEFT_IN_SHM: dict[str, list[str]] = {}
_LEFT_IN_SHM_PROPERTY = "fast_dds_files_left_in_shm"


@pytest.fixture(autouse=True)
def _fast_dds_files_left_by_the_test(request: pytest.FixtureRequest) -> Iterator[None]:
    """Every test leaves /dev/shm as it found it. A run's own runner removes what its killed
    processes leave (`acrv_sim.engines.shm`); a test that starts ROS processes itself has no
    runner after it, so the Fast DDS files that appeared during the test and that no live
    process holds are removed here and named in the session's summary (which test left them)."""
    from acrv_sim.engines import shm

    before = shm.snapshot()
    yield
    left = shm.remove_orphaned(before)
    if left:  # on the test's report, so that under pytest-xdist the controller sees them too
        request.node.user_properties.append((_LEFT_IN_SHM_PROPERTY, left))


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Tests marked `alone(first=True)` run before every other test (stable order otherwise):
    they measure how busy the machine is, and the other `alone` tests load it for minutes."""
    items.sort(key=lambda item: not _runs_first(item))


def _runs_first(item: pytest.Item) -> bool:
    marker = item.get_closest_marker("alone")
    return bool(marker is not None and marker.kwargs.get("first", False))


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.when != "teardown":
        return
    for name, value in report.user_properties:
        if name == _LEFT_IN_SHM_PROPERTY:
            _LEFT_IN_SHM[report.nodeid] = list(value)


@pytest.fixture(autouse=True)
def _working_directory_restored() -> Iterator[None]:
    """A test that changes the working directory (``os.chdir``) without restoring it would make
    every later test's relative path (``ros2_ws/src/...``) point elsewhere; such a test fails
    here, and the directory is put back for the tests after it."""
    before = os.getcwd()
    yield
    after = os.getcwd()
    if after != before:
        os.chdir(before)
        pytest.fail(f"the test left the working directory at {after} (use monkeypatch.chdir)")


@pytest.fixture
def private_locks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private XDG_RUNTIME_DIR: the domain locks a test takes are its own."""
    runtime_dir = tmp_path / "xdg-runtime"
    runtime_dir.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(runtime_dir))
    return runtime_dir


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if not _LEFT_IN_SHM:
        return
    terminalreporter.section("Fast DDS files left in /dev/shm (removed)")
    for nodeid, names in _LEFT_IN_SHM.items():
        terminalreporter.write_line(f"{nodeid}: {', '.join(names)}")
