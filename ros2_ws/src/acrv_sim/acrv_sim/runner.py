"""`./acrv run`: start the six nodes and the recorder as processes, fly, stop, summarise.

Process supervision only; what the nodes compute lives in the cores. Every run directory holds
`config.yaml` (the resolved configuration), `params.yaml` (the ROS parameter file the nodes were
started with; `ros2 launch`/`ros2 run --params-file` take it too), `logs/<node>.log`, `bag/`
(rosbag2 v9 + MCAP) and `summary.json`.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from acrv_gnc.topics import NODES

EXIT_INTERRUPTED = 130
RECORDER = ("acrv_sim", "recorder_node")
#: start order: the recorder first (it must see step 0), the plant last (it drives the steps)
START_ORDER = ("recorder", "navigation", "guidance", "reference", "attitude_controller", "modulator", "plant")


class RunError(RuntimeError):
    """A run could not be started or did not complete."""


@dataclass
class NodeProcess:
    name: str
    process: subprocess.Popen[str]
    log_path: Path
    log_file: IO[str]
    exit_code: int | None = None


@dataclass
class RosRunResult:
    completed: bool
    interrupted: bool
    failure: str | None
    wall_time_s: float
    recorded_counts: dict[str, int] = field(default_factory=dict)


def executable_path(package: str, executable: str) -> Path:
    """The installed console script of a package (what `ros2 run package executable` starts)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError as error:
        msg = f"package {package} is not built/installed (run ./acrv setup): {error}"
        raise RunError(msg) from error
    path = prefix / "lib" / package / executable
    if not path.exists():
        msg = f"{path} not found: rebuild the workspace (./acrv setup)"
        raise RunError(msg)
    return path


def pick_domain_id() -> int:
    """An isolated ROS_DOMAIN_ID for this run (10..99; distinct for concurrent runs)."""
    return 10 + (os.getpid() * 31 + int(time.time())) % 90


def ros_environment(domain_id: int, network: bool, log_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET" if network else "LOCALHOST"
    env["ROS_LOG_DIR"] = str(log_dir / "ros")
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return env


def _reader_thread(stream: IO[str], lines: queue.Queue[str]) -> None:
    for line in stream:
        lines.put(line)


def _format_progress(progress: dict[str, Any]) -> str:
    rtf = progress.get("real_time_factor")
    return (
        f"t = {progress['sim_time_s']:7.1f} s  altitude {progress['altitude_km']:7.2f} km  "
        f"speed {progress['speed_km_s']:6.3f} km/s  load {progress['load_factor_g']:4.2f} g  "
        f"x{rtf if rtf is not None else '-'} real time"
    )


class RosRun:
    """One `--engine ros` run: processes, progress, orderly stop."""

    def __init__(
        self,
        run_dir: Path,
        params_file: Path,
        *,
        domain_id: int,
        network: bool,
        show_progress: bool = True,
        completion_timeout_s: float = 3600.0,
    ) -> None:
        self.run_dir = run_dir
        self.params_file = params_file
        self.domain_id = domain_id
        self.log_dir = run_dir / "logs"
        self.env = ros_environment(domain_id, network, self.log_dir)
        self.show_progress = show_progress
        self.completion_timeout_s = completion_timeout_s
        self.processes: dict[str, NodeProcess] = {}
        self._recorder_lines: queue.Queue[str] = queue.Queue()
        self.recorded_counts: dict[str, int] = {}
        self.last_progress: dict[str, Any] | None = None

    # -- processes ------------------------------------------------------------------------

    def _start(self, name: str) -> None:
        package, executable = RECORDER if name == "recorder" else NODES[name]
        path = executable_path(package, executable)
        log_path = self.log_dir / f"{name}.log"
        log_file = log_path.open("w")
        cmd = [sys.executable, str(path), "--ros-args", "--params-file", str(self.params_file)]
        process = subprocess.Popen(
            cmd,
            env=self.env,
            stdout=subprocess.PIPE if name == "recorder" else log_file,
            stderr=log_file,
            text=True,
            start_new_session=True,  # Ctrl-C reaches the runner only; it stops the nodes in order
        )
        self.processes[name] = NodeProcess(name, process, log_path, log_file)
        if name == "recorder":
            assert process.stdout is not None
            threading.Thread(
                target=_reader_thread, args=(process.stdout, self._recorder_lines), daemon=True
            ).start()

    def _wait_recorder_ready(self, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._check_unexpected_exit(exclude=())
            try:
                line = self._recorder_lines.get(timeout=0.1)
            except queue.Empty:
                continue
            if json.loads(line).get("ready"):
                return
        msg = f"the recorder did not start within {timeout_s:.0f} s (see {self.log_dir / 'recorder.log'})"
        raise RunError(msg)

    def _drain_recorder_lines(self) -> None:
        while True:
            try:
                line = self._recorder_lines.get_nowait()
            except queue.Empty:
                return
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if "progress" in record:
                self.last_progress = record["progress"]
                if self.show_progress:
                    print(_format_progress(record["progress"]), file=sys.stderr, flush=True)
            if "recorded" in record:
                self.recorded_counts = record["recorded"]

    def _last_log_line(self, name: str) -> str:
        try:
            lines = [ln for ln in self.processes[name].log_path.read_text().splitlines() if ln.strip()]
        except OSError:
            return ""
        errors = [ln for ln in lines if "error" in ln.lower()]
        return (errors or lines or [""])[-1].strip()

    def _check_unexpected_exit(self, exclude: tuple[str, ...]) -> None:
        for name, node in self.processes.items():
            if name in exclude:
                continue
            code = node.process.poll()
            if code is not None:
                node.exit_code = code
                reason = self._last_log_line(name)
                how = f"signal {-code}" if code < 0 else f"status {code}"
                msg = f"node {name} exited unexpectedly ({how}): {reason}"
                raise RunError(msg)

    def _stop(self, names: tuple[str, ...], timeout_s: float = 15.0) -> None:
        for name in names:
            node = self.processes.get(name)
            if node is not None and node.process.poll() is None:
                node.process.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout_s
        for name in names:
            node = self.processes.get(name)
            if node is None:
                continue
            try:
                node.process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                node.process.kill()
                node.process.wait()
            node.exit_code = node.process.returncode

    def stop_all(self) -> None:
        """Stop the flight software and plant, then let the recorder drain and close the bag."""
        others = tuple(n for n in START_ORDER if n != "recorder")
        self._stop(others)
        self._stop(("recorder",), timeout_s=60.0)
        self._drain_recorder_lines()
        for node in self.processes.values():
            node.log_file.close()

    # -- the run ----------------------------------------------------------------------------

    def fly(self) -> RosRunResult:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        started = time.monotonic()
        failure: str | None = None
        completed = interrupted = False
        try:
            self._start("recorder")
            self._wait_recorder_ready()
            for name in START_ORDER[1:]:
                self._start(name)
            plant = self.processes["plant"].process
            deadline = time.monotonic() + self.completion_timeout_s
            while True:
                self._drain_recorder_lines()
                code = plant.poll()
                if code is not None:
                    if code == 0:
                        completed = True
                    else:
                        reason = self._last_log_line("plant")
                        failure = f"node plant exited with status {code}: {reason}"
                    break
                self._check_unexpected_exit(exclude=("plant",))
                if time.monotonic() > deadline:
                    failure = f"the run did not complete within {self.completion_timeout_s:.0f} s"
                    break
                time.sleep(0.05)
        except RunError as error:
            failure = str(error)
        except KeyboardInterrupt:
            interrupted = True
            failure = "interrupted (SIGINT)"
        finally:
            try:
                self.stop_all()
            except KeyboardInterrupt:
                self.stop_all()
        return RosRunResult(
            completed=completed and failure is None,
            interrupted=interrupted,
            failure=failure,
            wall_time_s=time.monotonic() - started,
            recorded_counts=self.recorded_counts,
        )
