"""Fault injection with real processes and real signals: whatever hits which process of a run,
the run ends with the right exit status and a one-line reason naming the culprit, no process of
the run survives it, no Fast DDS shared-memory file leaks, and the bag opens (rosbags AnyReader,
the flight log reader of `./acrv report`), with a summary.json.

The flights are short (they are stopped a few simulated seconds in); independent cases run two
at a time to keep the file within its time budget on a 2-core machine.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader

from acrv_gnc.graph import NODES
from acrv_sim.engines import shm
from acrv_sim.engines.domain_lock import try_lock
from acrv_sim.recording.flight_log import load_flight_log
from support.ros import REPO_ROOT

pytestmark = pytest.mark.slow
#: The tests that judge the Fast DDS shared-memory files their run leaves run by themselves
#: (`./acrv test` runs the `alone` tests before its parallel part): Fast DDS names its port
#: segments by port number alone (fastrtps_port7004), so a run on another domain at the same time
#: maps the same files, and one of its deliberately killed nodes would leave them to this run.
ALONE = pytest.mark.alone

#: long enough never to end by itself before the fault (it is injected ~2 s of sim time in)
FLIGHT = ["--set", "termination.max_time_s=200", "--realtime", "4.0"]
EXECUTABLES = {exe: name for name, (_, exe) in {**NODES, "recorder": ("", "recorder_node")}.items()}


class Run:
    """`./acrv run` (the wrapper) or `python -m acrv_sim.cli run` (the runner), in its own
    session like a terminal job; stderr collected by a thread."""

    def __init__(self, out: Path, *args: str, launcher: str = "wrapper") -> None:
        self.out = out
        if launcher == "wrapper":
            cmd = [str(REPO_ROOT / "acrv"), "run"]
        else:
            cmd = [sys.executable, "-P", "-m", "acrv_sim.cli", "run"]
        self.process = subprocess.Popen(
            [*cmd, "--out", str(out), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        self.lines: list[str] = []
        self.flying = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stderr is not None
        for line in self.process.stderr:
            self.lines.append(line)
            # 10 s of flight: the recorder has matched every topic by then. (Earlier, on a loaded
            # machine, it can still be discovering some: an interrupt at 2.5 s left a bag with
            # /acrv/nav/state and /acrv/rcs/command empty; the start-up handshake does not wait
            # for the recorder's subscriptions to match, which is the graph issue's handshake.)
            if line.startswith("t = ") and float(line.split()[2]) >= 10.0:
                self.flying.set()
        self.flying.set()

    def wait_flying(self, timeout_s: float = 240.0) -> None:
        assert self.flying.wait(timeout_s), "the run did not start flying"
        assert self.process.poll() is None, f"the run ended early:\n{self.stderr}"

    def finish(self, timeout_s: float = 180.0) -> int:
        try:
            self.process.wait(timeout=timeout_s)
        finally:
            if self.process.poll() is None:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self._reader.join(timeout=10)
        assert self.process.stdout is not None
        self.process.stdout.close()
        return self.process.returncode

    @property
    def stderr(self) -> str:
        return "".join(self.lines)

    @property
    def reason(self) -> str:
        """The runner's last line ('acrv run: failed: ...' / 'acrv run: interrupted ...')."""
        return [ln for ln in self.lines if ln.startswith("acrv run:")][-1].strip()


def run_pids(run_dir: Path) -> dict[int, str]:
    """Live processes of a run (by its directory in their command line or environment):
    pid -> node name ('runner' for the runner/wrapper)."""
    marker = str(run_dir.resolve()).encode()
    pids: dict[int, str] = {}
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            stat = (proc / "stat").read_text()
            if stat[stat.rindex(")") + 2] == "Z":
                continue
            cmdline = (proc / "cmdline").read_bytes()
            environ = (proc / "environ").read_bytes() if marker not in cmdline else b""
        except OSError:
            continue
        if marker not in cmdline and b"ACRV_RUN_DIR=" + marker + b"\0" not in environ:
            continue
        args = [a.decode(errors="replace") for a in cmdline.split(b"\0") if a]
        names = [
            EXECUTABLES[os.path.basename(a)] for a in args if os.path.basename(a) in EXECUTABLES
        ]
        pids[int(proc.name)] = names[0] if names else "runner"
    return pids


def node_pid(run_dir: Path, name: str) -> int:
    [pid] = [pid for pid, node in run_pids(run_dir).items() if node == name]
    return pid


def assert_no_survivors(run_dir: Path, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while (alive := run_pids(run_dir)) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not alive, f"processes of the run survived it: {alive}"


def shm_used_by(run_dir: Path) -> set[str]:
    """The Fast DDS shared-memory files the run's processes have mapped (read while flying)."""
    used = shm.mapped_by(set(run_pids(run_dir)))
    assert used, "the run's processes map no Fast DDS shared memory"
    return used


def assert_no_leaked_shm(used: set[str]) -> None:
    """None of the files the run used is left without a live owner (other runs' files may be
    around: they are not this run's to judge)."""
    deadline = time.monotonic() + 15.0  # a concurrent run sharing a port may still be cleaning up
    while (leaked := shm.orphaned(shm.snapshot(), used)) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert leaked == [], f"Fast DDS shared-memory files of dead processes leaked: {leaked}"


def assert_bag_opens(run_dir: Path, min_states: int = 100) -> int:
    with AnyReader([run_dir / "bag"]) as reader:
        count = int(reader.message_count)
    log = load_flight_log(run_dir)
    assert len(log["/acrv/plant/state"]["step"]) >= min_states
    assert count >= min_states
    return count


def wait_bag_flushed(run_dir: Path, size: int = 300_000, timeout_s: float = 120.0) -> None:
    """Until the recorder has pushed `size` bytes of chunks to the bag file."""
    [mcap] = list((run_dir / "bag").glob("*.mcap"))
    deadline = time.monotonic() + timeout_s
    while mcap.stat().st_size < size:
        assert time.monotonic() < deadline, "the recorder flushed nothing"
        time.sleep(0.1)


def summary_of(run_dir: Path) -> dict[str, Any]:
    return json.loads((run_dir / "summary.json").read_text())


def report_opens(run_dir: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-P", "-m", "acrv_sim.cli", "report", str(run_dir)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]


def in_pairs(cases: list[Any], check: Callable[[Any], None]) -> None:
    """Run independent fault cases two at a time (each is mostly waiting on its processes)."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        for future in [pool.submit(check, case) for case in cases]:
            future.result()


# -- signals to the runner / wrapper ----------------------------------------------------------


@ALONE
def test_ctrl_c_of_the_terminal_stops_every_process_and_keeps_bag_and_summary(
    tmp_path: Path,
) -> None:
    """SIGINT to the whole foreground process group of `./acrv run` (what Ctrl-C does)."""
    out = tmp_path / "ctrl_c"
    run = Run(out, *FLIGHT)
    run.wait_flying()
    used = shm_used_by(out)
    os.killpg(run.process.pid, signal.SIGINT)
    assert run.finish() == 130, run.stderr[-3000:]
    assert "interrupted (SIGINT)" in run.reason
    assert_no_survivors(out)
    assert_no_leaked_shm(used)
    assert_bag_opens(out)
    summary = summary_of(out)
    assert summary["completed"] is False and summary["end_condition"] == "interrupted"
    report_opens(out)


@ALONE
@pytest.mark.parametrize(
    "cases",
    [
        [("wrapper", signal.SIGINT, 130), ("wrapper", signal.SIGTERM, 143)],
        [("runner", signal.SIGTERM, 143), ("runner", signal.SIGHUP, 129)],
    ],
    ids=["wrapper-SIGINT+SIGTERM", "runner-SIGTERM+SIGHUP"],
)
def test_a_signal_to_the_wrapper_or_the_runner_stops_the_run_in_order(
    tmp_path: Path, cases: list[tuple[str, signal.Signals, int]]
) -> None:
    def check(case: tuple[str, signal.Signals, int]) -> None:
        launcher, signum, status = case
        out = tmp_path / f"{launcher}_{signum.name}"
        run = Run(out, *FLIGHT, launcher=launcher)
        run.wait_flying()
        used = shm_used_by(out)
        os.kill(run.process.pid, signum)  # the wrapper's pid is the runner's (exec)
        assert run.finish() == status, run.stderr[-3000:]
        assert f"interrupted ({signum.name})" in run.reason
        assert_no_survivors(out)
        assert_no_leaked_shm(used)
        assert_bag_opens(out)
        assert summary_of(out)["end_condition"] == "interrupted"

    in_pairs(cases, check)


# -- a node dies ----------------------------------------------------------------------------


@ALONE
def test_sigkill_of_each_node_ends_the_run_naming_it(tmp_path: Path) -> None:
    """SIGKILL of each of the seven node processes (the recorder too: its bag is repaired)."""

    def check(name: str) -> None:
        out = tmp_path / f"kill_{name}"
        run = Run(out, *FLIGHT)
        run.wait_flying()
        if name == "recorder":
            wait_bag_flushed(out)
        used = shm_used_by(out)
        os.kill(node_pid(out, name), signal.SIGKILL)
        assert run.finish() == 1, run.stderr[-3000:]
        assert f"node {name} killed by SIGKILL" in run.reason, run.reason
        assert_no_survivors(out)
        assert_no_leaked_shm(used)
        assert_bag_opens(out)
        summary = summary_of(out)
        assert summary["end_condition"] == "failed"
        assert f"node {name} killed by SIGKILL" in summary["failure"]
        if name == "recorder":
            assert "repaired" in run.stderr
            report_opens(out)

    in_pairs(["recorder", *NODES], check)


@ALONE
def test_sigkill_of_the_runner_takes_every_node_down(tmp_path: Path) -> None:
    """No node outlives a SIGKILLed runner (PR_SET_PDEATHSIG); the recorder closes the bag."""
    out = tmp_path / "runner_killed"
    run = Run(out, *FLIGHT, launcher="runner")
    run.wait_flying()
    nodes = run_pids(out)
    assert len(nodes) == 8, nodes
    used = shm_used_by(out)
    os.kill(run.process.pid, signal.SIGKILL)
    assert run.finish() == -signal.SIGKILL
    assert_no_survivors(out)
    assert_no_leaked_shm(used)  # the nodes stopped in order: they removed their own files
    assert (out / "bag" / "metadata.yaml").exists()
    assert_bag_opens(out)


@ALONE
def test_a_stopped_node_is_named(tmp_path: Path) -> None:
    """SIGSTOP of a node: the others time out waiting for it; the runner names the stopped one."""
    out = tmp_path / "stopped"
    # 10 s: long enough that a loaded machine does not time out before the node is stopped.
    run = Run(out, *FLIGHT, "--input-timeout", "10")
    run.wait_flying()
    used = shm_used_by(out)
    os.kill(node_pid(out, "guidance"), signal.SIGSTOP)
    assert run.finish() == 1, run.stderr[-3000:]
    assert "node guidance is not responding" in run.reason, run.reason
    assert "SIGSTOP" in run.reason
    assert_no_survivors(out)
    assert_no_leaked_shm(used)
    assert_bag_opens(out)
    assert summary_of(out)["end_condition"] == "failed"


# -- domain and arguments ---------------------------------------------------------------------


def _cli_run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-P", "-m", "acrv_sim.cli", "run", "--quiet", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def _cli_run_here(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    """`acrv run` in this process (argument checks come before any process is started)."""
    from acrv_sim.cli import main

    code = main(["run", "--quiet", *args])
    return code, capsys.readouterr().err


def test_a_domain_held_by_another_run_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The domain locks live in $XDG_RUNTIME_DIR/acrv-domains (acrv_sim.engines.domain_lock.lock_dir). A
    # private one for this test and the run it starts: domain 100 is free there whatever else runs
    # on this machine, so the test holds it itself and never has to skip.
    runtime_dir = tmp_path / "xdg-runtime"
    runtime_dir.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(runtime_dir))
    domain = 100
    lock = try_lock(domain)
    assert lock is not None, "the private lock directory is not private"
    try:
        result = _cli_run("--out", str(tmp_path / "busy"), "--domain", str(domain))
    finally:
        lock.release()
    assert result.returncode == 2
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f"acrv: error: --domain: {domain}: in use by another run")
    assert not (tmp_path / "busy" / "logs").exists()


def test_bad_run_arguments_are_refused_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    locked = tmp_path / "ro"
    locked.mkdir()
    locked.chmod(0o500)
    cases = [
        (["--domain", "102"], "--domain: 102: must be an integer 0..101"),
        (["--domain", "x"], "--domain: x: must be an integer 0..101"),
        (["--realtime", "nan"], "--realtime: nan: must be a finite number >= 0"),
        (["--realtime", "-1"], "--realtime: -1: must be a finite number >= 0"),
        (["--input-timeout", "0"], "--input-timeout: 0: must be a finite number of seconds > 0"),
        (["--input-timeout", "inf"], "--input-timeout: inf: must be a finite number"),
        (["--out", str(a_file)], f"--out: {a_file}: is an existing file"),
        (["--interface", "127.0.0.1"], "--interface: 127.0.0.1: needs --network"),
        (["--network", "--interface", "eth0"], "--interface: eth0: not an IPv4 address"),
        (["--network", "--interface", "192.0.2.1"], "--interface: 192.0.2.1: not an address of"),
        (["--peers", "10.0.0.2"], "--peers: 10.0.0.2: needs --network"),
        (["--only", "plant,recorder"], "--only: plant,recorder: needs --network"),
        (["--network", "--only", "plant"], "--only: plant: must include recorder"),
        (["--network", "--only", "plant,recorder,gps"], "--only: gps: not a part of the run"),
        (["--engine", "inprocess", "--only", "plant"], "--only: plant: needs --engine ros"),
        (["--join-timeout", "-3"], "--join-timeout: -3: must be a finite number of seconds > 0"),
    ]
    if os.geteuid() != 0:  # root writes anywhere
        cases.append((["--out", str(locked / "run")], f"--out: {locked / 'run'}: {locked}"))
    for args, expected in cases:
        out = [] if "--out" in args else ["--out", str(tmp_path / "never")]
        code, err = _cli_run_here(capsys, *out, *args)
        assert code == 2, (args, err)
        [line] = err.strip().splitlines()
        assert line.startswith(f"acrv: error: {expected}"), (args, line)
    assert not (tmp_path / "never").exists()


def test_bad_node_arguments_are_refused_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`./acrv node`: checked before the node is started (it execs the node only when valid)."""
    from acrv_sim.cli import main

    params = tmp_path / "params.yaml"  # well-formed: each case has one other thing wrong
    params.write_text("/acrv/navigation:\n  ros__parameters:\n    use_sim_time: false\n")
    cases = [
        (["plant", "--params", str(params)], "NAME: plant: expected one of navigation,"),
        (["navigation"], "--params/--run-dir: give one"),
        (["navigation", "--params", str(params), "--run-dir", str(tmp_path)], "--params/--run-dir"),
        (["navigation", "--params", str(tmp_path / "no.yaml")], "--params: "),
        (["navigation", "--run-dir", str(tmp_path / "none")], "--run-dir: "),
        (["navigation", "--params", str(params), "--domain", "300"], "--domain: 300: must be"),
        (["navigation", "--params", str(params), "--peers", "h"], "--peers: h: needs --network"),
    ]
    for args, expected in cases:
        if "--domain" not in args:
            args = [*args, "--domain", "5"]
        code = main(["node", *args])
        err = capsys.readouterr().err
        assert code == 2, (args, err)
        [line] = err.strip().splitlines()
        assert line.startswith(f"acrv: error: {expected}"), (args, line)
