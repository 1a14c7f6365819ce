"""What `ros2 launch acrv_sim entry.launch.py` starts, as plain data (no `launch` import here, so
the tests check it without ros2launch, which is not on PyPI).

The launch file turns the plan into `launch_ros` Node actions and ends the launch (Shutdown) when
the plan's `ends_with` node exits: the plant, whose exit is the end of the flight; the other
nodes are then stopped with SIGINT, as on Ctrl-C.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from acrv_gnc.graph import ENTRY, RECORDER, RunGraph
from acrv_gnc.topics import USE_SIM_TIME
from acrv_sim.engines.domain_lock import (
    DomainLock,
    busy_message,
    parse_domain,
    try_lock,
)

#: pace of the flight by default: real time, so `ros2 topic hz` shows the rates of the table in docs/graph.md
DEFAULT_REALTIME_FACTOR = 1.0


class LaunchArgumentError(ValueError):
    """A launch argument with a value that is not allowed."""


@dataclass(frozen=True)
class PlannedNode:
    """One node of the launch: its name (namespace /acrv), executable and parameter overrides
    (given after the parameter file, so they win)."""

    name: str
    package: str
    executable: str
    overrides: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class LaunchPlan:
    nodes: tuple[PlannedNode, ...]
    #: the node whose exit ends the launch
    ends_with: str


def parse_bool(name: str, text: str) -> bool:
    value = text.strip().lower()
    if value in ("true", "1", "yes", "on"):
        return True
    if value in ("false", "0", "no", "off"):
        return False
    raise LaunchArgumentError(f"{name}:={text}: expected true or false")


def parse_realtime_factor(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 0.0:
        raise LaunchArgumentError(
            f"realtime_factor:={text}: expected a finite number >= 0 (1.0 = real time, 0 = unpaced)"
        )
    return value


def hold_launch_domain(environ: Mapping[str, str]) -> DomainLock:
    """The lock of the launch's domain (ROS_DOMAIN_ID, default 0), as `./acrv run` takes it;
    the launch process holds it while it lives. LaunchArgumentError when the id is not allowed
    or another run holds the domain."""
    text = environ.get("ROS_DOMAIN_ID", "") or "0"
    try:
        domain = parse_domain(text)
    except ValueError as error:
        raise LaunchArgumentError(f"ROS_DOMAIN_ID={text}: {error}") from None
    lock = try_lock(domain)
    if lock is None:
        message = busy_message(domain, "ROS_DOMAIN_ID").replace(
            "or omit --domain", "for the launch (export ROS_DOMAIN_ID=...)"
        )
        raise LaunchArgumentError(message)
    return lock


def entry_launch_plan(
    record: str = "true", realtime_factor: str = "1.0", bag_path: str = "acrv_bag"
) -> LaunchPlan:
    """The nodes of the nominal entry from the launch arguments (as launch gives them: text).

    record:=false leaves the recorder out, and no node waits for it (`wait_for_nodes`);
    realtime_factor:= paces the plant (0 = as fast as possible).
    """
    recording = parse_bool("record", record)
    pace = parse_realtime_factor(realtime_factor)
    graph = ENTRY if recording else RunGraph(ENTRY.driver, ENTRY.flight_software, recorder=None)
    wait_for = list(graph.names)
    nodes = []
    if recording:
        # the recorder reads the parameter file too (which topics it records: `sensors`), quiet
        # on the launch console (no progress lines)
        recorder = {"bag_path": bag_path, "progress_period_steps": 0}
        nodes.append(PlannedNode(RECORDER.name, RECORDER.package, RECORDER.executable, recorder))
    for node in (graph.driver, *graph.flight_software):
        overrides: dict[str, Any] = {"use_sim_time": USE_SIM_TIME, "wait_for_nodes": wait_for}
        if node is graph.driver:
            overrides["realtime_factor"] = pace
        nodes.append(PlannedNode(node.name, node.package, node.executable, overrides))
    return LaunchPlan(tuple(nodes), ends_with=graph.driver.name)
