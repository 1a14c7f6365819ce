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
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from acrv_gnc.graph import ENTRY, RunGraph
from acrv_gnc.nodes.integrity import EXIT_FOREIGN_WRITER
from acrv_gnc.schedule import FLIGHT_COMPLETE
from acrv_sim.engines.dds import NetworkSettings
from acrv_sim.terminal import ProgressLine

if TYPE_CHECKING:
    from acrv_sim.campaigns.dispersions import CaseDraw
    from acrv_sim.config.run_config import RunConfig

#: exit status of a run stopped by a signal: 128 + the signal number, as a shell reports it
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
EXIT_TIMEOUT = 3  # acrv_gnc.nodes.lockstep.EXIT_TIMEOUT (no rclpy import here)


@dataclass(frozen=True)
class RunProcesses:
    """The processes of a run (`acrv_gnc.graph.RunGraph`): node name -> (package, executable),
    in start order.

    The first node is the recorder, the last the driver (it steps the lockstep once every node
    and reader of the graph is there; its exit 0 completes the run). `publisher_of` names the node publishing
    each topic, to name the culprit when a node times out waiting for it.
    """

    nodes: dict[str, tuple[str, str]]
    publisher_of: dict[str, str]

    @classmethod
    def of(cls, graph: RunGraph) -> RunProcesses:
        """The processes of one of `acrv_gnc.graph`'s run graphs, in its start order (a graph
        with a recorder: the runner records every run)."""
        if graph.recorder is None:
            msg = f"the graph driven by {graph.driver.name} has no recorder"
            raise ValueError(msg)
        return cls({n.name: n.command for n in graph.start_order}, graph.publisher_of())

    @property
    def recorder(self) -> str:
        return next(iter(self.nodes))

    @property
    def driver(self) -> str:
        return next(reversed(self.nodes))


#: `./acrv run`'s graph: the recorder, the five flight-software nodes, the plant
ENTRY_GRAPH = RunProcesses.of(ENTRY)
_WAITING_FOR = re.compile(r"waiting for (/[\w/]+)")
_GONE = re.compile(r"gone from the graph: ([\w, ]+)")


class RunError(RuntimeError):
    """A run could not be started or did not complete."""


class RunInterrupted(BaseException):
    """SIGINT, SIGTERM or SIGHUP reached the runner (raised in the main thread)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class SignalGuard:
    """SIGINT, SIGTERM and SIGHUP alike: the first raises RunInterrupted (once), later ones are
    only noted, so the orderly stop that follows is not itself interrupted."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.armed = True
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, _frame: object) -> None:
        if self.signum is None:
            self.signum = signum
        if self.armed:
            self.armed = False
            raise RunInterrupted(signum)

    def install(self) -> SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def disarm(self) -> None:
        self.armed = False

    def restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()


def _load_prctl() -> Any:
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl
    except (OSError, AttributeError):
        return None


_PRCTL = _load_prctl()
_PR_SET_PDEATHSIG = 1


def _child_setup(parent_pid: int) -> Any:
    """preexec_fn of a node: SIGTERM when the runner dies (PR_SET_PDEATHSIG), even if it is
    SIGKILLed; the node then stops as it would on Ctrl-C (the recorder closes the bag)."""

    def setup() -> None:
        if _PRCTL is not None:
            _PRCTL(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        if os.getppid() != parent_pid:  # the runner died before the prctl took effect
            os.kill(os.getpid(), signal.SIGTERM)

    return setup


def describe_exit(code: int) -> str:
    """'killed by SIGKILL' / 'exited with status 3'."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


def process_state(pid: int) -> str:
    """The one-letter state of a process in /proc (R, S, T = stopped, Z, ...; '' if gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return ""
    return stat[stat.rindex(")") + 2 :].split(" ", 1)[0]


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
    #: the signal that stopped the run (SIGINT, SIGTERM, SIGHUP), if any
    signal: int | None = None
    #: what the bag repair did, when the recorder died without closing the bag
    bag_repair: str | None = None
    #: Fast DDS shared-memory files of dead processes removed at the end
    shm_removed: list[str] = field(default_factory=list)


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


def foxglove_bridge_command(port: int, network: bool) -> list[str]:
    """The command line of the Foxglove bridge node on `port`, listening on 127.0.0.1 (every
    interface with `network`)."""
    path = executable_path("acrv_sim", "foxglove_bridge_node")
    host = "0.0.0.0" if network else "127.0.0.1"
    return [sys.executable, str(path), "--ros-args", "-p", f"port:={port}", "-p", f"host:={host}"]


def ros_environment(
    domain_id: int, network: bool, log_dir: Path, settings: NetworkSettings | None = None
) -> dict[str, str]:
    """The nodes' environment: the run's domain, loopback-only DDS unless `network` (the Fast DDS
    profile written in the run directory, acrv_sim.engines.dds), logs under `log_dir`."""
    from acrv_sim.engines.dds import dds_environment

    env = dds_environment(
        domain_id, network, log_dir.parent, settings=settings or NetworkSettings()
    )
    env["ROS_LOG_DIR"] = str(log_dir / "ros")
    env["PYTHONUNBUFFERED"] = "1"
    env["ACRV_RUN_DIR"] = str(log_dir.parent.resolve())
    return env


def _reader_thread(stream: IO[str], lines: queue.Queue[str]) -> None:
    try:
        for line in stream:
            lines.put(line)
    except (OSError, ValueError):
        return


def format_progress(progress: dict[str, Any]) -> str:
    rtf = progress.get("real_time_factor")
    return (
        f"t = {progress['sim_time_s']:7.1f} s  altitude {progress['altitude_km']:7.2f} km  "
        f"speed {progress['speed_km_s']:6.3f} km/s  load {progress['load_factor_g']:4.2f} g  "
        f"x{rtf if rtf is not None else '-'} real time"
    )


class RosRun:
    """One `--engine ros` run: processes, progress, orderly stop.

    Whatever ends the run (the end condition, a node that dies or times out, SIGINT/SIGTERM/
    SIGHUP to the runner), `fly` stops every node (SIGINT + SIGCONT, SIGKILL after a grace
    period), lets the recorder close the bag (or repairs the bag if the recorder died), and
    removes the Fast DDS shared-memory files its dead processes left. Each node runs in its own
    session (a Ctrl-C of the terminal reaches the runner only) with PR_SET_PDEATHSIG, so no node
    outlives a runner that is SIGKILLed.
    """

    def __init__(
        self,
        run_dir: Path,
        params_file: Path,
        *,
        domain_id: int,
        network: bool,
        graph: RunProcesses = ENTRY_GRAPH,
        show_progress: bool = True,
        foxglove_port: int | None = None,
        completion_timeout_s: float = 3600.0,
        inherit_fds: tuple[int, ...] = (),
        guard: SignalGuard | None = None,
        local_nodes: tuple[str, ...] | None = None,
        network_settings: NetworkSettings | None = None,
    ) -> None:
        self.run_dir = run_dir
        self.params_file = params_file
        self.domain_id = domain_id
        self.graph = graph
        self.log_dir = run_dir / "logs"
        self.network_settings = network_settings or NetworkSettings()
        self.env = ros_environment(domain_id, network, self.log_dir, self.network_settings)
        #: the nodes this runner starts (None: the whole graph); the others join from elsewhere
        #: on the domain (processor-in-the-loop), each with `./acrv node NAME`
        self.local_nodes = tuple(graph.nodes) if local_nodes is None else local_nodes
        self.network = network
        self.show_progress = show_progress
        #: the Foxglove bridge's port, if one runs beside the graph (not part of it: nothing
        #: waits for it, its exit does not end the run)
        self.foxglove_port = foxglove_port
        self.viewer: NodeProcess | None = None
        self.progress_line = ProgressLine(enabled=show_progress)
        self.completion_timeout_s = completion_timeout_s
        self.inherit_fds = inherit_fds
        self.guard = guard
        self.processes: dict[str, NodeProcess] = {}
        self._recorder_lines: queue.Queue[str] = queue.Queue()
        self.recorded_counts: dict[str, int] = {}
        self.last_progress: dict[str, Any] | None = None
        #: Fast DDS shared-memory files the run's processes mapped (see acrv_sim.engines.shm)
        self.shm_used: set[str] = set()

    def _note_shm_use(self) -> None:
        from acrv_sim.engines import shm

        nodes = [*self.processes.values(), *([self.viewer] if self.viewer else [])]
        live = [n.process.pid for n in nodes if n.process.poll() is None]
        self.shm_used |= shm.mapped_by(live)

    # -- processes ------------------------------------------------------------------------

    def _popen(self, cmd: list[str], stdout: Any, stderr: Any) -> subprocess.Popen[str]:
        return subprocess.Popen(
            cmd,
            env=self.env,
            stdout=stdout,
            stderr=stderr,
            text=True,
            start_new_session=True,  # Ctrl-C reaches the runner only; it stops the nodes in order
            pass_fds=self.inherit_fds,  # the domain lock: held until the last node has exited
            preexec_fn=_child_setup(os.getpid()),
        )

    def _start(self, name: str) -> None:
        path = executable_path(*self.graph.nodes[name])
        log_path = self.log_dir / f"{name}.log"
        log_file = log_path.open("w")
        cmd = [sys.executable, str(path), "--ros-args", "--params-file", str(self.params_file)]
        recorder = name == self.graph.recorder
        process = self._popen(cmd, subprocess.PIPE if recorder else log_file, log_file)
        self.processes[name] = NodeProcess(name, process, log_path, log_file)
        if recorder:
            assert process.stdout is not None
            threading.Thread(
                target=_reader_thread, args=(process.stdout, self._recorder_lines), daemon=True
            ).start()

    def _start_viewer(self) -> None:
        """The Foxglove bridge (acrv_sim/nodes/foxglove_bridge_node.py), logging to its own file."""
        assert self.foxglove_port is not None
        log_path = self.log_dir / "foxglove_bridge.log"
        log_file = log_path.open("w")
        cmd = foxglove_bridge_command(self.foxglove_port, self.network)
        process = self._popen(cmd, log_file, log_file)
        self.viewer = NodeProcess("foxglove_bridge", process, log_path, log_file)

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
            if not isinstance(record, dict):
                continue
            if "progress" in record:
                self.last_progress = record["progress"]
                self.progress_line.update(format_progress(record["progress"]))
            if "recorded" in record:
                self.recorded_counts = record["recorded"]

    def _log_lines(self, name: str) -> list[str]:
        try:
            text = self.processes[name].log_path.read_text(errors="replace")
        except OSError:
            return []
        return [ln.strip() for ln in text.splitlines() if ln.strip()]

    def _last_log_line(self, name: str) -> str:
        lines = self._log_lines(name)
        errors = [ln for ln in lines if "error" in ln.lower()]
        return (errors or lines or [""])[-1]

    def _stopped_nodes(self) -> list[str]:
        return [
            name
            for name, node in self.processes.items()
            if node.process.poll() is None and process_state(node.process.pid) in ("T", "t")
        ]

    def _timeout_line(self, name: str) -> str:
        """'timed out after 3.0 s waiting for /acrv/x (step k) at step k' from a node's log."""
        for line in reversed(self._log_lines(name)):
            if "timed out" in line:
                return line[line.index("timed out") :]
        return self._last_log_line(name)

    def explain_exit(self, name: str, code: int) -> str:
        """The one-line reason of a node's unexpected exit, naming the culprit node."""
        if code < 0:
            return f"node {name} {describe_exit(code)}"
        if code != EXIT_TIMEOUT:
            return f"node {name} {describe_exit(code)}: {self._last_log_line(name)}"
        detail = self._timeout_line(name)
        stopped = self._stopped_nodes()
        if stopped:
            return (
                f"node {stopped[0]} is not responding (process stopped, SIGSTOP): {name} {detail}"
            )
        waited = _WAITING_FOR.search(detail)
        gone = _GONE.search(detail)
        remote_gone = [n.strip() for n in (gone.group(1).split(",") if gone else []) if n.strip()]
        remote_gone = [n for n in remote_gone if n not in self.processes]
        if remote_gone:
            return (
                f"remote node {', '.join(remote_gone)} left the graph (process ended or link "
                f"down): {name} {detail}"
            )
        culprit = self.graph.publisher_of.get(waited.group(1)) if waited else None
        if culprit is not None and culprit != name and culprit not in self.processes:
            return f"remote node {culprit} stopped publishing {waited.group(1)}: {name} {detail}"  # type: ignore[union-attr]
        if culprit is not None and culprit != name and culprit in self.processes:
            code_of_culprit = self.processes[culprit].process.poll()
            if code_of_culprit is not None and code_of_culprit != EXIT_TIMEOUT:
                return f"node {culprit} {describe_exit(code_of_culprit)}: {name} {detail}"
            return f"node {culprit} stopped publishing {waited.group(1)}: {name} {detail}"  # type: ignore[union-attr]
        return f"node {name} {detail}"

    def _first_exit(self, exclude: tuple[str, ...]) -> tuple[str, int] | None:
        """The most telling exited node: killed by a signal, then any error, then a timeout."""
        exited = []
        for name, node in self.processes.items():
            if name in exclude:
                continue
            code = node.process.poll()
            if code is not None:
                node.exit_code = code
                exited.append((name, code))
        if not exited:
            return None
        return min(exited, key=lambda nc: 0 if nc[1] < 0 else (2 if nc[1] == EXIT_TIMEOUT else 1))

    def _check_unexpected_exit(self, exclude: tuple[str, ...]) -> None:
        first = self._first_exit(exclude)
        if first is not None:
            raise RunError(self.explain_exit(*first))

    def _signal_stop(self, names: tuple[str, ...]) -> None:
        for name in names:
            node = self.processes.get(name)
            if node is not None and node.process.poll() is None:
                try:
                    node.process.send_signal(signal.SIGINT)
                    node.process.send_signal(signal.SIGCONT)  # a stopped node handles it too
                except ProcessLookupError:
                    pass

    def _wait_stopped(self, names: tuple[str, ...], timeout_s: float) -> None:
        """Wait for `names` to exit (SIGKILL after `timeout_s`), noting their exit codes."""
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
        """Stop every node at once: the flight software and plant exit, the recorder keeps
        receiving until the graph has been quiet for its drain time, then closes the bag."""
        recorder = self.graph.recorder
        others = tuple(n for n in self.graph.nodes if n != recorder)
        self._note_shm_use()
        self._signal_stop((*others, recorder))
        self._wait_stopped(others, timeout_s=15.0)
        self._wait_stopped((recorder,), timeout_s=60.0)
        self._drain_recorder_lines()
        if self.viewer is not None:
            self.viewer.process.send_signal(signal.SIGINT)
            try:
                self.viewer.process.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                self.viewer.process.kill()
                self.viewer.process.wait()
            self.viewer.exit_code = self.viewer.process.returncode
            self.viewer.log_file.close()
        for node in self.processes.values():
            if node.process.stdout is not None:
                node.process.stdout.close()
            node.log_file.close()

    def _repair_bag_if_needed(self) -> str | None:
        from acrv_sim.recording.bag_repair import BagRepairError, describe, is_complete, repair_bag

        bag_dir = self.run_dir / "bag"
        recorder = self.processes.get(self.graph.recorder)
        # exit 5: the recorder closed the bag after refusing a foreign writer's topic
        clean = recorder is not None and recorder.exit_code in (0, EXIT_FOREIGN_WRITER)
        if not bag_dir.is_dir() or (clean and is_complete(bag_dir)):
            return None
        try:
            return describe(repair_bag(bag_dir))
        except (BagRepairError, OSError) as error:
            return f"bag repair failed: {error}"

    # -- the run ----------------------------------------------------------------------------

    def _supervise(self) -> tuple[bool, str | None]:
        """Start the graph and watch it: (completed, failure)."""
        if self.foxglove_port is not None:
            self._start_viewer()
        for name in self.graph.nodes:
            if name in self.local_nodes:
                self._start(name)
        plant = self.processes[self.graph.driver].process
        deadline = time.monotonic() + self.completion_timeout_s
        while True:
            flying = self.last_progress is not None
            self._drain_recorder_lines()
            if not flying and self.last_progress is not None:
                self._note_shm_use()  # every participant and port exists once the plant flies
            if plant.poll() == 0:
                if any(FLIGHT_COMPLETE in line for line in self._log_lines(self.graph.driver)):
                    return True, None
                return False, f"node {self.graph.driver} was stopped before the end of the flight"
            self._check_unexpected_exit(exclude=())
            if time.monotonic() > deadline:
                return False, f"the run did not complete within {self.completion_timeout_s:.0f} s"
            time.sleep(0.05)

    def fly(self) -> RosRunResult:
        from acrv_sim.engines import shm

        self.log_dir.mkdir(parents=True, exist_ok=True)
        started = time.monotonic()
        failure: str | None = None
        completed = interrupted = False
        own_guard = self.guard is None
        guard = self.guard if self.guard is not None else SignalGuard().install()
        shm_before = shm.snapshot()
        result = RosRunResult(False, False, None, 0.0)
        try:
            try:
                try:
                    completed, failure = self._supervise()
                except RunError as error:
                    failure = str(error)
            except (RunInterrupted, KeyboardInterrupt) as error:
                interrupted = True
                signum = getattr(error, "signum", signal.SIGINT)
                guard.signum = guard.signum or signum
                failure = f"interrupted ({signal.Signals(signum).name})"
            finally:
                guard.disarm()
                if self.last_progress is not None:
                    self.progress_line.close(format_progress(self.last_progress))
                self.stop_all()
        finally:
            result.bag_repair = self._repair_bag_if_needed()
            result.shm_removed = shm.remove_orphaned(shm_before, self.shm_used)
            if own_guard:
                guard.restore()
        if result.bag_repair and failure and not interrupted:
            failure = f"{failure} ({result.bag_repair})"
        result.completed = completed and failure is None
        result.interrupted = interrupted
        result.failure = failure
        result.wall_time_s = time.monotonic() - started
        result.recorded_counts = self.recorded_counts
        result.signal = guard.signum
        return result


# -- ./acrv run ------------------------------------------------------------------------------


def _default_run_dir() -> Path:
    return Path("runs") / time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())


def prepare_run_dir(out: Path | None) -> Path:
    run_dir = out if out is not None else _default_run_dir()
    if run_dir.exists() and any(run_dir.iterdir()):
        msg = f"output directory {run_dir} exists and is not empty; choose another --out"
        raise RunError(msg)
    run_dir.mkdir(parents=True, exist_ok=True)
    return run_dir


def prepare_run(
    out: Path | None,
    config: RunConfig,
    *,
    input_timeout_s: float,
    startup_timeout_s: float | None = None,
    realtime: float = 0.0,
    case: CaseDraw | None = None,
    graph: RunProcesses | None = None,
    node_parameters: dict[str, dict[str, Any] | None] | None = None,
) -> Path:
    """Make the run directory and write its files once: config.yaml (everything), scenario.yaml
    (the plant's part), params.yaml (ROS; its path is returned) and, for a Monte Carlo case,
    dispersion.json.

    out: a new or empty directory (default runs/<UTC time>/). case: a campaign draw
    (acrv_sim.campaigns.dispersions.CaseDraw): the plant applies it (its `dispersion_file` parameter), the
    navigation node gets its biases (`truth_bias`). node_parameters: node -> ROS parameters in
    place of the generated ones, None to leave the node out (the regression replay puts
    /acrv/replay_plant in /acrv/plant's place).
    """
    from acrv_sim.config.run_config import dump_ros_parameters, ros_parameters
    from acrv_sim.config.scenario import to_yaml

    run_dir = prepare_run_dir(out)
    (run_dir / "config.yaml").write_text(config.to_yaml())
    scenario_file = run_dir / "scenario.yaml"
    scenario_file.write_text(to_yaml(config.scenario))
    params = ros_parameters(
        config,
        scenario_file=scenario_file.resolve(),
        bag_path=(run_dir / "bag").resolve(),
        realtime_factor=realtime,
        input_timeout_s=input_timeout_s,
        startup_timeout_s=startup_timeout_s,
        graph=list((graph or ENTRY_GRAPH).nodes),
    )
    if config.fsw_config().navigation.mode == "ins_gnss":
        import numpy as np

        from acrv_sim.models.sensors import case_draws

        index = 0 if case is None else int(case.index)
        draws = case_draws(config.scenario.sensors, config.seed, np.array([index]))
        params["/acrv/plant"]["ros__parameters"]["case_index"] = index
        navigation_params = params["/acrv/navigation"]["ros__parameters"]
        navigation_params["initial_error"] = [float(v) for v in draws.initial_error[0]]
    if case is not None:
        from acrv_sim.campaigns.dispersions import (
            load_case_file,
            navigation_bias_vector,
            write_case_file,
        )

        dispersion_file = write_case_file(run_dir / "dispersion.json", case)
        plant = params["/acrv/plant"]["ros__parameters"]
        plant["dispersion_file"] = str(dispersion_file.resolve())
        draw = load_case_file(dispersion_file).draws[0]  # what the plant reads
        navigation = params["/acrv/navigation"]["ros__parameters"]
        navigation["truth_bias"] = [float(v) for v in navigation_bias_vector(draw)]
    for node, values in (node_parameters or {}).items():
        if values is None:
            params.pop(node, None)
        else:
            params[node] = {"ros__parameters": values}
    params_file = run_dir / "params.yaml"
    params_file.write_text(dump_ros_parameters(params))
    return params_file
