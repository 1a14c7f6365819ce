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
START_ORDER = (
    "recorder",
    "navigation",
    "guidance",
    "reference",
    "attitude_controller",
    "modulator",
    "plant",
)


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
            lines = [
                ln for ln in self.processes[name].log_path.read_text().splitlines() if ln.strip()
            ]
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


def write_run_files(
    run_dir: Path,
    config: Any,
    realtime: float,
    input_timeout_s: float,
    dispersion_file: Path | None = None,
) -> Path:
    """config.yaml (everything), scenario.yaml (the plant's part) and params.yaml (ROS).

    dispersion_file: a Monte Carlo case draw (acrv_sim.dispersions): the plant applies it (its
    `dispersion_file` parameter), the navigation node gets its biases (`truth_bias`).
    """
    from acrv_sim.run_config import dump_ros_parameters, ros_parameters
    from acrv_sim.scenario import to_yaml

    (run_dir / "config.yaml").write_text(config.to_yaml())
    scenario_file = run_dir / "scenario.yaml"
    scenario_file.write_text(to_yaml(config.scenario))
    params = ros_parameters(
        config,
        scenario_file=scenario_file.resolve(),
        bag_path=(run_dir / "bag").resolve(),
        realtime_factor=realtime,
        input_timeout_s=input_timeout_s,
    )
    if dispersion_file is not None:
        from acrv_sim.dispersions import load_case_file, navigation_bias_vector

        plant = params["/acrv/plant"]["ros__parameters"]
        plant["dispersion_file"] = str(dispersion_file.resolve())
        draw = load_case_file(dispersion_file).draws[0]
        navigation = params["/acrv/navigation"]["ros__parameters"]
        navigation["truth_bias"] = [float(v) for v in navigation_bias_vector(draw)]
    params_file = run_dir / "params.yaml"
    params_file.write_text(dump_ros_parameters(params))
    return params_file


def summarise(record: Any, config: Any, *, wall_time_s: float, engine: str) -> dict[str, Any]:
    import numpy as np

    from acrv_sim.summary import flight_summary

    target = config.scenario["target"]
    return flight_summary(
        record,
        target_latitude_rad=float(np.radians(target["latitude_deg"])),
        target_longitude_rad=float(np.radians(target["longitude_deg"])),
        end_altitude_m=float(config.scenario["termination"]["altitude_m"]),
        wall_time_s=wall_time_s,
        engine=engine,
        seed=config.seed,
        config_hash=config.hash(),
    )


def _print_inprocess_progress(
    step: int, outputs: dict[str, Any], started: float, plant_hz: float
) -> None:
    if step % 1000:
        return
    t = step / plant_hz
    wall = time.monotonic() - started
    print(
        _format_progress(
            {
                "sim_time_s": t,
                "altitude_km": float(outputs["altitude_m"][0]) / 1000.0,
                "speed_km_s": float(outputs["speed_relative_m_s"][0]) / 1000.0,
                "load_factor_g": float(outputs["load_factor_g"][0]),
                "real_time_factor": round(t / wall, 1) if wall > 0 else None,
            }
        ),
        file=sys.stderr,
        flush=True,
    )


def run_command(args: Any) -> int:
    """`./acrv run`: returns the exit status (0 complete, 1 failed, 2 bad config, 130 Ctrl-C)."""
    from acrv_sim.run_config import ConfigError, load_run_config
    from acrv_sim.summary import format_summary

    case = None
    try:
        if getattr(args, "case", None):
            from acrv_sim.montecarlo import CampaignError, case_inputs

            if args.config is not None or args.set or args.seed is not None:
                msg = "--case flies the campaign's own configuration; drop --config/--set/--seed"
                raise RunError(msg)
            try:
                config, case = case_inputs(args.case)
            except CampaignError as error:
                raise RunError(str(error)) from error
        else:
            config = load_run_config(args.config, args.set, args.seed)
        run_dir = prepare_run_dir(args.out)
    except (ConfigError, RunError) as error:
        print(f"acrv run: error: {error}", file=sys.stderr)
        return 2
    dispersion_file = None
    if case is not None:
        from acrv_sim.dispersions import write_case_file

        dispersion_file = write_case_file(run_dir / "dispersion.json", case)
    params_file = write_run_files(
        run_dir, config, args.realtime, args.input_timeout, dispersion_file
    )
    print(f"acrv run: {args.engine} engine, output in {run_dir}", file=sys.stderr, flush=True)
    failure: str | None = None
    interrupted = False
    record = None
    if args.engine == "inprocess":
        from acrv_sim.engine import InProcessFlight

        started = time.monotonic()
        try:
            if case is not None:
                from acrv_sim.dispersions import BatchDispersion

                applied = BatchDispersion([case])
                flight = InProcessFlight(
                    config,
                    plant_setup=applied.plant_setup,
                    navigation_input=applied.navigation_input,
                )
            else:
                flight = InProcessFlight(config)
            plant_hz = flight.rates.plant_hz
            result = flight.fly(
                None
                if args.quiet
                else lambda k, o: _print_inprocess_progress(k, o, started, plant_hz)
            )
            record = result.records[0]
        except KeyboardInterrupt:
            interrupted, failure = True, "interrupted (SIGINT)"
        wall_time_s = time.monotonic() - started
    else:
        from acrv_sim.flight_log import flight_record, load_flight_log

        domain = args.domain if args.domain is not None else pick_domain_id()
        print(
            f"acrv run: ROS_DOMAIN_ID={domain} ({'network' if args.network else 'localhost only'})",
            file=sys.stderr,
            flush=True,
        )
        ros_run = RosRun(
            run_dir,
            params_file,
            domain_id=domain,
            network=args.network,
            show_progress=not args.quiet,
        )
        outcome = ros_run.fly()
        failure, interrupted, wall_time_s = (
            outcome.failure,
            outcome.interrupted,
            outcome.wall_time_s,
        )
        try:
            log = load_flight_log(run_dir)
            if log[next(iter(log.topics))]:
                record = flight_record(log)
        except (FileNotFoundError, KeyError, IndexError) as error:
            failure = failure or f"bag unreadable: {error}"
    summary: dict[str, Any] = {}
    if record is not None and len(record.time_s):
        summary = summarise(record, config, wall_time_s=wall_time_s, engine=args.engine)
        if failure:
            summary["completed"] = False
            summary["end_condition"] = "interrupted" if interrupted else "failed"
            summary["failure"] = failure
        (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(format_summary(summary))
    if interrupted:
        print(f"acrv run: interrupted; partial summary and bag kept in {run_dir}", file=sys.stderr)
        return EXIT_INTERRUPTED
    if failure:
        print(f"acrv run: failed: {failure}", file=sys.stderr)
        return 1
    if not summary:
        print("acrv run: failed: no plant state was recorded", file=sys.stderr)
        return 1
    return 0


def register(subparsers: Any, handlers: dict[str, Any]) -> None:
    parser = subparsers.add_parser(
        "run",
        help="fly the nominal entry (six ROS 2 nodes + recorder), record a bag, print the summary",
        description="Fly an entry with the six ACRV nodes in lockstep and record it.",
    )
    parser.add_argument(
        "--config", type=Path, help="run configuration YAML (scenario + flight_software)"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting (repeatable)",
    )
    parser.add_argument("--out", type=Path, help="run directory (default runs/<UTC time>/)")
    parser.add_argument("--seed", type=int, help="random seed (navigation errors; dispersions)")
    parser.add_argument(
        "--realtime",
        type=float,
        default=0.0,
        metavar="FACTOR",
        help="pace sim time against the wall clock (1.0 = real time; 0 = as fast as possible)",
    )
    parser.add_argument("--engine", choices=("ros", "inprocess"), default="ros")
    parser.add_argument("--domain", type=int, help="ROS_DOMAIN_ID (default: a fresh one per run)")
    parser.add_argument(
        "--network", action="store_true", help="allow DDS discovery beyond localhost"
    )
    parser.add_argument(
        "--input-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="seconds a node waits for an input before the run fails",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument(
        "--case",
        metavar="DIR:INDEX",
        help="re-fly case INDEX of the Monte Carlo campaign in DIR (its config and dispersions)",
    )
    handlers["run"] = run_command


def params_command(args: Any) -> int:
    """`./acrv params`: print or write the ROS 2 parameter file of a configuration."""
    from acrv_sim.run_config import (
        ConfigError,
        dump_ros_parameters,
        load_run_config,
        ros_parameters,
    )

    try:
        config = load_run_config(args.config, args.set, args.seed)
    except ConfigError as error:
        print(f"acrv params: error: {error}", file=sys.stderr)
        return 2
    params = ros_parameters(config, scenario_file=Path(""), bag_path=Path("acrv_bag"))
    params["/acrv/plant"]["ros__parameters"]["scenario_file"] = ""
    header = (
        "# ROS 2 parameters of the ACRV nodes for the nominal entry (generated by\n"
        "# `./acrv params --out ros2_ws/src/acrv_sim/config/entry_params.yaml`; do not edit by hand).\n"
        "# Use: ros2 launch acrv_sim entry.launch.py, or ros2 run ... --ros-args --params-file FILE\n"
    )
    text = header + dump_ros_parameters(params)
    if args.out is None:
        print(text, end="")
    else:
        args.out.write_text(text)
    return 0


def register_params(subparsers: Any, handlers: dict[str, Any]) -> None:
    parser = subparsers.add_parser(
        "params", help="write the ROS 2 parameter file of a configuration"
    )
    parser.add_argument("--config", type=Path)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--seed", type=int)
    parser.add_argument("--out", type=Path)
    handlers["params"] = params_command
