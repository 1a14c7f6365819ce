"""Every command that puts a graph on a domain takes or checks the domain lock `./acrv run`
takes: the plain replay, `./acrv node` and the launch file refuse a domain another run holds
(a run that waits for a node lets that node join). Each test has a private lock directory."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from acrv_gnc.topics import NAV_STATE, TOPIC_TYPES
from acrv_sim.engines.domain_lock import DomainBusyError, hold_for_node, invited, try_lock
from acrv_sim.engines.launch_plan import LaunchArgumentError, hold_launch_domain
from acrv_sim.recording.bag import BagWriter, TopicSpec, bag_qos

DOMAIN = 100


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "acrv_sim.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ),
    )


def _one_nav_bag(path: Path) -> Path:
    from acrv_msgs.msg import NavState
    from rclpy.serialization import serialize_message

    writer = BagWriter(path, [TopicSpec(NAV_STATE, TOPIC_TYPES[NAV_STATE], bag_qos(reliable=True))])
    writer.write(NAV_STATE, 0, serialize_message(NavState()))
    writer.close()
    return path


def test_replay_refuses_a_domain_a_run_holds(private_locks: Path, tmp_path: Path) -> None:
    bag = _one_nav_bag(tmp_path / "bag")
    lock = try_lock(DOMAIN)
    assert lock is not None
    try:
        result = _cli("replay", str(bag), "--domain", str(DOMAIN), "--rate", "0", "--quiet")
    finally:
        lock.release()
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"acrv: error: --domain: {DOMAIN}: in use by another run (pid "), line


def test_node_joins_only_a_run_that_waits_for_it(private_locks: Path) -> None:
    lock = try_lock(DOMAIN)
    assert lock is not None
    try:
        with pytest.raises(DomainBusyError, match="does not wait for navigation"):
            hold_for_node(DOMAIN, "navigation")  # a run that waits for nobody
        lock.invite(["navigation", "guidance"])
        assert invited(DOMAIN) == ["navigation", "guidance"]
        assert hold_for_node(DOMAIN, "navigation") is None  # joins the run
        with pytest.raises(DomainBusyError, match="does not wait for modulator"):
            hold_for_node(DOMAIN, "modulator")
    finally:
        lock.release()
    own = hold_for_node(DOMAIN, "modulator")  # a free domain: the node holds it
    assert own is not None and os.get_inheritable(own.fd)
    try:
        assert try_lock(DOMAIN) is None  # a run on it now is refused
    finally:
        own.release()


def test_node_command_refuses_a_held_domain_in_one_line(
    private_locks: Path, tmp_path: Path
) -> None:
    params = tmp_path / "params.yaml"  # a well-formed parameter file: only the domain is wrong
    params.write_text("/acrv/navigation:\n  ros__parameters:\n    use_sim_time: false\n")
    lock = try_lock(DOMAIN)
    assert lock is not None
    try:
        result = _cli("node", "navigation", "--params", str(params), "--domain", str(DOMAIN))
    finally:
        lock.release()
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"acrv: error: --domain: {DOMAIN}: in use by another run"), line


def test_launch_takes_the_lock_of_its_domain(private_locks: Path) -> None:
    environ = {"ROS_DOMAIN_ID": str(DOMAIN)}
    held = hold_launch_domain(environ)
    try:
        assert try_lock(DOMAIN) is None  # `./acrv run --domain 100` is refused meanwhile
        with pytest.raises(LaunchArgumentError, match=f"ROS_DOMAIN_ID: {DOMAIN}: in use"):
            hold_launch_domain(environ)  # a second launch on the domain
    finally:
        held.release()
    with pytest.raises(LaunchArgumentError, match="ROS_DOMAIN_ID=x"):
        hold_launch_domain({"ROS_DOMAIN_ID": "x"})
