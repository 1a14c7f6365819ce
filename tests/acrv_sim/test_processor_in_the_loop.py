"""Processor-in-the-loop: one run split across two hosts, still in lockstep.

The two hosts are network namespaces joined by a veth pair, made and removed by the tests
(addresses on that private link only). The plant and the recorder run in one (`./acrv run
--network --only plant,recorder`), the five flight-software nodes in the other, each started
with the command the runner prints (`./acrv node NAME ...`) plus `--interface`, so every sample
crosses the link over UDP (no shared memory). Needs root and iproute2 (`ip netns`).
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from acrv_gnc.topics import TOPIC_TYPES
from acrv_sim.recording.bag import read_raw
from acrv_sim.recording.flight_log import load_flight_log
from support.netns import Hosts, available, ip, pids, two_hosts
from support.ros import Lines

FLIGHT_SOFTWARE = ("navigation", "guidance", "reference", "attitude_controller", "modulator")
SHORT_FLIGHT = ["--set", "termination.max_time_s=30", "--seed", "7"]
PROGRESS = re.compile(r"t = +([0-9.]+) s ")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.ros,
    pytest.mark.skipif(not available(), reason="needs root and iproute2 (network namespaces)"),
]


def _start_split_run(
    hosts: Hosts, out: Path, *args: str, progress: bool = False
) -> tuple[subprocess.Popen[str], Lines, list[subprocess.Popen[str]]]:
    """The runner on the desktop, and each flight-software node on the target with the command
    the runner printed for it (plus --interface: the target's end of the link)."""
    runner = hosts.popen(
        hosts.desktop,
        [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(out),
         *([] if progress else ["--quiet"]),
         "--network", "--interface", hosts.desktop_address, "--peers", hosts.target_address,
         "--only", "plant,recorder", *args],
        env={**os.environ, "ACRV_PROGRESS_PERIOD_S": "0.5"},
    )  # fmt: skip
    lines = Lines(runner)
    printed = lines.wait_for(lambda ln: ln.strip().startswith("./acrv node modulator"), 60)
    commands = {}
    for line in lines.lines:
        words = shlex.split(line.strip())
        if words[:2] == ["./acrv", "node"]:
            commands[words[2]] = words
    assert printed and set(commands) == set(FLIGHT_SOFTWARE), lines.lines
    nodes = []
    for name in FLIGHT_SOFTWARE:
        cmd = [sys.executable, "-m", "acrv_sim.cli", *commands[name][1:]]
        log = out.parent / f"{out.name}_{name}.log"
        nodes.append(hosts.popen(hosts.target, [*cmd, "--interface", hosts.target_address], log))
    return runner, lines, nodes


def _payloads(run_dir: Path) -> dict[str, list[tuple[int, bytes]]]:
    return read_raw(run_dir / "bag", list(TOPIC_TYPES))


def test_split_run_flies_in_lockstep_and_records_the_single_host_bag(tmp_path: Path) -> None:
    local = tmp_path / "local"
    result = subprocess.run(
        [sys.executable, "-m", "acrv_sim.cli", "run", "--out", str(local), "--quiet",
         *SHORT_FLIGHT],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    split = tmp_path / "split"
    with two_hosts() as hosts:
        runner, lines, nodes = _start_split_run(hosts, split, *SHORT_FLIGHT)
        runner.wait(timeout=900)
        stderr = lines.text()
        assert runner.returncode == 0, stderr[-3000:]
        for node in nodes:
            node.wait(timeout=60)
        codes = [node.returncode for node in nodes]
        logs = [(split.parent / f"split_{n}.log").read_text()[-500:] for n in FLIGHT_SOFTWARE]
        assert codes == [0] * len(nodes), logs
        assert "interface 10.231." in stderr and "unicast discovery to" in stderr
        profile = (split / "fastdds_network.xml").read_text()
        assert hosts.desktop_address in profile and "SHM" not in profile
        assert not pids(hosts.desktop) and not pids(hosts.target)
    a, b = _payloads(local), _payloads(split)
    for topic in TOPIC_TYPES:
        assert len(a[topic]) > 0, topic
        assert sorted(a[topic]) == sorted(b[topic]), topic


def test_cutting_the_link_ends_the_run_naming_the_remote_nodes(tmp_path: Path) -> None:
    out = tmp_path / "cut"
    input_timeout_s = 10.0
    with two_hosts() as hosts:
        runner, lines, nodes = _start_split_run(
            hosts, out, "--set", "termination.max_time_s=400", "--realtime", "4.0",
            "--input-timeout", str(input_timeout_s), progress=True,
        )  # fmt: skip
        # flying across the link: past step 0 (whose wait is the join timeout, not the input
        # timeout) and a few seconds of sim time
        lines.wait_for(lambda ln: (m := PROGRESS.search(ln)) and float(m.group(1)) >= 4.0, 180)
        ip("-n", hosts.desktop, "link", "set", hosts.desktop_link, "down")
        cut = time.monotonic()
        try:
            runner.wait(timeout=input_timeout_s + 60)
        except subprocess.TimeoutExpired:
            raise AssertionError((out / "logs" / "plant.log").read_text()[-2000:]) from None
        ended_after_s = time.monotonic() - cut
        stderr = lines.text()
        assert runner.returncode == 1, stderr[-3000:]
        failure = next(ln for ln in stderr.splitlines() if "failed:" in ln)
        assert "remote node" in failure and "(step " in failure, failure
        assert any(name in failure for name in FLIGHT_SOFTWARE), failure
        # the plant waits input_timeout_s for its command, then the runner stops the rest
        assert ended_after_s < input_timeout_s + 20, ended_after_s
        for node in nodes:
            node.wait(timeout=input_timeout_s + 30)  # each times out on its own side
        # on the target the plant is lost, not ended: each node says so and exits 3
        for name, node in zip(FLIGHT_SOFTWARE, nodes, strict=True):
            log = (out.parent / f"cut_{name}.log").read_text()
            gone = re.search(r"gone from the graph: ([\w, ]+)", log)
            assert node.returncode == 3 and gone and "plant" in gone.group(1), log[-800:]
        assert not pids(hosts.desktop) and not pids(hosts.target)
    log = load_flight_log(out)
    assert len(log["/acrv/plant/state"]["step"]) > 100


def test_a_remote_node_that_is_killed_is_named(tmp_path: Path) -> None:
    """SIGKILL on the target (no goodbye to the graph): the plant times out on its command and
    names the node whose discovery lease ran out, not the one it was waiting on."""
    out = tmp_path / "killed"
    with two_hosts() as hosts:
        runner, lines, nodes = _start_split_run(
            hosts, out, "--set", "termination.max_time_s=400", "--realtime", "4.0",
            progress=True,
        )  # fmt: skip
        lines.wait_for(lambda ln: (m := PROGRESS.search(ln)) and float(m.group(1)) >= 4.0, 180)
        navigation = nodes[FLIGHT_SOFTWARE.index("navigation")]
        # `ip netns exec` execs the command, so this is the node's own process
        os.kill(navigation.pid, signal.SIGKILL)
        runner.wait(timeout=90)
        stderr = lines.text()
        assert runner.returncode == 1, stderr[-3000:]
        failure = next(ln for ln in stderr.splitlines() if "failed:" in ln)
        assert "remote node navigation left the graph" in failure, failure
        for node in nodes:
            node.wait(timeout=60)
        assert not pids(hosts.desktop) and not pids(hosts.target)
    assert len(load_flight_log(out)["/acrv/plant/state"]["step"]) > 100
