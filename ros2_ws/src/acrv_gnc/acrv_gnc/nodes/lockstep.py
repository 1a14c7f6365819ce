"""The explicit step protocol shared by every ACRV node (why: docs/design.md, Step protocol).

The plant publishes its state for step k; each flight-software node computes its step-k output
as soon as its step-k inputs have arrived (matched by the `step` field, never by arrival time) and
publishes it; the plant advances only when the actuator command for k is back. No timers drive
the computation, so the result does not depend on scheduling: same inputs, same outputs.

A steady-clock watchdog ends a node whose input does not arrive within `input_timeout_s` (plus
`DOWNSTREAM_TIMEOUT_MARGIN_S`, so that the plant reports a stall first), with a log line naming
the input and the step, and exit status 3 (the runner reports it).

The API a third-party Python node builds on (`__all__`; docs/node_contract.md, section 6) is
kept stable: `LockstepNode` (its constructor, `SECTIONS`, `PARAMETERS`, `add_input`,
`add_output`, `compute`, `publish`, `section_config`, `parameters`, `sections`), `run_node`,
`STEP_QOS` and the exit statuses; tests/acrv_gnc/test_lockstep_api.py holds their signatures.
"""

from __future__ import annotations

import contextlib
import functools
import os
import signal
import sys
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NoReturn, TypeVar

import rclpy
import rclpy.utilities
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions

from acrv_gnc.cdr import MessageCodec, codec_for
from acrv_gnc.graph import READERS, RUN_GRAPH
from acrv_gnc.nodes.integrity import CHECK_PERIOD_S, EXIT_FOREIGN_WRITER, WriterGuard
from acrv_gnc.params import ConfigT, ParamValue, config_from_params, config_to_params
from acrv_gnc.schedule import Rates, stamp_ns
from acrv_gnc.topics import NAMESPACE, PLANT_STATE, USE_SIM_TIME

__all__ = ["EXIT_CONFIG", "EXIT_TIMEOUT", "STEP_QOS", "LockstepNode", "run_node"]

#: Step-chain topics: nothing may be lost (a lost step breaks determinism), so reliable, and a
#: deep history so the recorder may lag the chain without losing samples. Volatile: a late
#: `ros2 topic echo` (which adopts the publisher's QoS) starts at the current step instead of
#: replaying the history; that no reader of the run misses step 0 is the start-up handshake's
#: job (`readers_matched`).
STEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: /clock as rclpy's TimeSource expects it (it subscribes best-effort, depth 1; a reliable
#: publisher serves both it and the lossless recorder).
CLOCK_PUBLISH_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

EXIT_TIMEOUT = 3
EXIT_CONFIG = 4


class InputTimeoutError(RuntimeError):
    """An expected input did not arrive in time."""


@dataclass
class InputSpec:
    """One subscribed topic: its message type and a function giving the step it is needed at;
    or, for a topic whose messages carry no `step` (standard sensor messages), the steps tick k
    needs (`needed_steps`; the tick gets their values as a list), the step of a message
    (`step_of` its values) and `decode`, the values of a message object."""

    topic: str
    msg_type: type
    needed_step: Callable[[int], int]
    needed_steps: Callable[[int], list[int]] | None = None
    step_of: Callable[[dict[str, Any]], int] | None = None
    decode: Callable[[Any], dict[str, Any]] | None = None


#: the step-protocol parameters of every lockstep node (name -> default)
LOCKSTEP_PARAMETERS: dict[str, ParamValue] = {
    "initial_time_s": 0.0,  # sim time of step 0, s
    "input_timeout_s": 10.0,  # longest wait for an input once flying, s
    "startup_timeout_s": 120.0,  # longest wait for step 0 and the first tick after it, s
    # the nodes (namespace /acrv) of the run's graph: the readers its outputs wait for
    "wait_for_nodes": list(RUN_GRAPH),
}


def step_timeout_s(step: int, rates: Rates, startup_s: float, input_s: float) -> float:
    """Longest wait (s) for the inputs of `step`: the start-up timeout through the first round
    trip of the chain (step 0 and the next control tick, one tick more with an actuation delay),
    the input timeout from then on. The first round trip is where every process calls its
    compiled kernels for the first time, and on a cold numba cache each compiles them then
    (seconds per process on two shared cores)."""
    first_round_trip = (1 + rates.actuation_delay_ticks) * rates.control_period_steps
    return startup_s if step <= first_round_trip else input_s


#: a lockstep node waits this much longer for an input than the plant (the driver) waits for its
#: command: any stall of the chain holds the plant's command too, so the plant reports it first,
#: naming the nodes gone from the graph, while the graph is still as the stall left it (a node
#: downstream of a lost one that timed out first would have left too and be named beside it).
DOWNSTREAM_TIMEOUT_MARGIN_S = 2.0


def readers_matched(
    node: Node, outputs: Sequence[tuple[str, Any]], graph: Sequence[str]
) -> list[str]:
    """The start-up handshake of a publisher: what it still waits for before its first sample
    (empty: go). For each (topic, publisher) of `outputs`: every reader of the topic that the
    run's `graph` has (graph.READERS) is in the graph with a subscription, and the publisher
    is matched to every reader the graph shows (a sample published before a reader is matched
    never reaches it; the graph may list a node before its endpoints)."""
    waiting: list[str] = []
    for topic, publisher in outputs:
        readers = node.get_subscriptions_info_by_topic(topic)
        reading = {r.node_name for r in readers if r.node_namespace == NAMESPACE}
        expected = set(READERS.get(topic, ())) & set(graph)
        waiting += [f"{name} to read {topic}" for name in sorted(expected - reading)]
        matched = publisher.get_subscription_count()
        if matched < len(readers):
            waiting.append(f"{len(readers) - matched} reader(s) of {topic} to match")
    return waiting


def gone_from_graph(node: Node, graph: Sequence[str]) -> str:
    """'; gone from the graph: a, b' for the nodes of `graph` this node no longer sees (a node
    that ended, or one across a link that is down, once its discovery lease ran out), or ''."""
    names = {n for n, ns in node.get_node_names_and_namespaces() if ns == NAMESPACE}
    gone = [name for name in graph if name not in names and name != node.get_name()]
    return f"; gone from the graph: {', '.join(gone)}" if gone else ""


#: a node whose driver (the publisher of the plant state) leaves the graph between these many
#: seconds after the last step stops with exit 0: the driver ended and said goodbye (how a node
#: on another computer learns that the flight is over). A driver that vanishes later was lost
#: (killed, link down: its discovery lease ran out, >= 8 s on a networked run) and the node
#: times out instead, naming what is gone.
DRIVER_ENDED_WINDOW_S = (1.0, 4.0)


def driver_waits_for(
    node: Node, outputs: Sequence[tuple[str, Any]], graph: Sequence[str], command_topic: str
) -> list[str]:
    """What the node driving the steps (the plant) still waits for before step 0: every node of
    the run's `graph`, a publisher of the command it waits on, and its own outputs' handshake."""
    names = {n for n, ns in node.get_node_names_and_namespaces() if ns == NAMESPACE}
    waiting = [f"node {name}" for name in graph if name not in names]
    if node.count_publishers(command_topic) == 0:
        waiting.append(f"a publisher of {command_topic}")
    return waiting + readers_matched(node, outputs, graph)


def section_defaults(section: str, cls: type) -> dict[str, ParamValue]:
    """`section.<field>` -> default of a core config dataclass, as the node declares them."""
    return {f"{section}.{key}": value for key, value in config_to_params(cls()).items()}


def start_up_descriptor(
    name: str, default: ParamValue, *, dynamic: bool = False
) -> ParameterDescriptor:
    """A parameter's own descriptor (rclpy writes the name and type into the object it is given,
    so none is shared): read-only, since every ACRV node reads its parameters once, at start-up
    (`ros2 param set` is refused instead of answering "successful" and changing nothing).
    `dynamic`: a core parameter that may be a scalar or a per-axis list, or optional."""
    text = "(unset)" if isinstance(default, list) and not default else repr(default)
    return ParameterDescriptor(
        name=name,
        description=f"read at start-up only (--ros-args -p / --params-file); default {text}",
        read_only=True,
        dynamic_typing=dynamic,
    )


def declare_parameter_table(node: Node, table: Mapping[str, ParamValue]) -> dict[str, Any]:
    """Declare every parameter of `table` (name -> default) on `node`, read-only with its own
    descriptor (`start_up_descriptor`); their values."""
    return {
        name: node.declare_parameter(name, default, start_up_descriptor(name, default)).value
        for name, default in table.items()
    }


class LockstepNode(Node, ABC):
    """Base of the flight-software nodes: collects inputs by step, computes in step order.

    Subclasses name their core config sections in `SECTIONS` (their node's in `acrv_gnc.graph`;
    built from the ROS parameters `section.<field>` into `self.sections`), any other parameter
    in `PARAMETERS`, call `add_input` for each subscription (the node's inputs in the graph) and
    `add_output` for each output (its outputs there), and implement
    `compute(step, inputs)`; nothing is computed before every output is matched to its readers
    (`readers_matched`). The node computes at the control ticks: steps 0, period,
    2 period, ... (period = plant steps per control tick, from `rates.*`).
    """

    #: core config sections: section name -> config dataclass (its defaults are the parameters')
    SECTIONS: ClassVar[dict[str, type]] = {}
    #: the node's own further parameters (name -> default)
    PARAMETERS: ClassVar[dict[str, ParamValue]] = {}

    @classmethod
    def parameter_defaults(cls) -> dict[str, ParamValue]:
        """Every parameter the node declares, with its default (what `--help` lists)."""
        table: dict[str, ParamValue] = {"use_sim_time": USE_SIM_TIME}
        table |= section_defaults("rates", Rates) | LOCKSTEP_PARAMETERS
        for section, config_cls in cls.SECTIONS.items():
            table |= section_defaults(section, config_cls)
        return table | cls.PARAMETERS

    def __init__(self, name: str) -> None:
        super().__init__(
            name,
            namespace="/acrv",
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, USE_SIM_TIME)],
            automatically_declare_parameters_from_overrides=False,
        )
        self.rates = self.section_config("rates", Rates)
        self.plant_rate_hz = self.rates.plant_hz
        protocol = declare_parameter_table(self, LOCKSTEP_PARAMETERS)
        self.initial_time_s = float(protocol["initial_time_s"])
        self.input_timeout_s = float(protocol["input_timeout_s"])
        self.startup_timeout_s = float(protocol["startup_timeout_s"])
        self.wait_for_nodes = list(protocol["wait_for_nodes"])
        self._outputs: list[tuple[str, Any]] = []
        self._waiting: list[str] | None = None  # the handshake, until it is done ([] = done)
        self.sections: dict[str, Any] = {
            section: self.section_config(section, config_cls)
            for section, config_cls in self.SECTIONS.items()
        }
        self.parameters = declare_parameter_table(self, self.PARAMETERS)
        self.period_steps = self.rates.control_period_steps
        self.next_step = 0
        self._inputs: list[InputSpec] = []
        self._buffers: dict[str, dict[int, Any]] = {}
        self._decoders: dict[str, MessageCodec] = {}
        self._input_subscriptions: dict[str, Any] = {}
        self.writers = WriterGuard(self, [], [])
        self._last_writer_check = 0.0
        self._last_progress = time.monotonic()
        self.failure: str | None = None
        self.exit_code = EXIT_TIMEOUT  # with a failure
        self.done = False
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watchdog = self.create_timer(0.25, self._check_timeout, clock=steady)

    # -- parameters -------------------------------------------------------------------------

    def section_config(self, section: str, cls: type[ConfigT]) -> ConfigT:
        """A core config built from ROS parameters `section.<field>` (defaults = the core's)."""
        values = self.declare_config_parameters(section, config_to_params(cls()))
        return config_from_params(cls, values)

    def declare_config_parameters(
        self, prefix: str, params: dict[str, ParamValue]
    ) -> dict[str, Any]:
        """Declare one ROS parameter per config field (default = the core's default); read back."""
        values: dict[str, Any] = {}
        for key, default in params.items():
            name = f"{prefix}.{key}" if prefix else key
            if isinstance(default, list) and not default:
                # "None" (optional and unset): declared untyped, given as a list when used.
                descriptor = start_up_descriptor(name, default, dynamic=True)
                value = self.declare_parameter(name, None, descriptor).value
                values[key] = (
                    []
                    if value is None
                    else (value if isinstance(value, (bool, int, float, str)) else list(value))
                )
            else:
                descriptor = start_up_descriptor(name, default, dynamic=True)
                value = self.declare_parameter(name, default, descriptor).value
                values[key] = (
                    list(value) if not isinstance(value, (bool, int, float, str)) else value
                )
        return values

    # -- outputs and the start-up handshake -------------------------------------------------

    def add_output(self, msg_type: type, topic: str) -> Any:
        """A step-chain publisher (STEP_QOS) whose readers the handshake waits for."""
        publisher = self.create_publisher(msg_type, topic, STEP_QOS)
        self._outputs.append((topic, publisher))
        self.writers.outputs.append(topic)
        return publisher

    def outputs_ready(self) -> bool:
        """True once every output is matched to its readers (checked until it first is)."""
        if self._waiting == []:
            return True
        self._waiting = readers_matched(self, self._outputs, self.wait_for_nodes)
        return not self._waiting

    # -- inputs -----------------------------------------------------------------------------

    def add_input(
        self, topic: str, msg_type: type, needed_step: Callable[[int], int] | None = None
    ) -> None:
        """Subscribe to `topic`; `needed_step(k)` is the step of it that tick k uses (default k)."""
        spec = InputSpec(topic, msg_type, needed_step or (lambda k: k))
        self._inputs.append(spec)
        self._buffers[topic] = {}
        self._decoders[topic] = codec_for(msg_type)
        self.writers.inputs.append(topic)
        self._input_subscriptions[topic] = self.create_subscription(
            msg_type, topic, functools.partial(self._on_message, topic), STEP_QOS, raw=True
        )

    def add_step_window_input(
        self,
        topic: str,
        msg_type: type,
        needed_steps: Callable[[int], list[int]],
        step_of: Callable[[dict[str, Any]], int],
        decode: Callable[[Any], dict[str, Any]],
    ) -> None:
        """Subscribe to a topic without a `step` field: tick k waits for the messages of the
        steps `needed_steps(k)` (those of steps up to k are dropped after the tick); `decode`
        gives a message object's values, `step_of` their step. Its writer is checked as an
        `add_input` topic's (`integrity.WriterGuard`, per sample by that step)."""
        spec = InputSpec(topic, msg_type, lambda k: k, needed_steps, step_of, decode)
        self._inputs.append(spec)
        self._buffers[topic] = {}
        self.writers.inputs.append(topic)
        self._input_subscriptions[topic] = self.create_subscription(
            msg_type, topic, functools.partial(self._on_object, spec), STEP_QOS
        )

    def _on_object(self, spec: InputSpec, message: Any) -> None:
        assert spec.decode is not None and spec.step_of is not None
        if self.done:
            return
        values = spec.decode(message)
        step = spec.step_of(values)
        subscription = self._input_subscriptions[spec.topic]
        problem = self.writers.sample_problem(spec.topic, subscription, step)
        if problem is not None:
            self._foreign_writer(problem)
            return
        self._buffers[spec.topic][step] = values
        self._advance()

    def _on_message(self, topic: str, raw: bytes) -> None:
        if self.done:
            return
        values = self._decoders[topic].decode(raw)
        step = int(values["step"])
        problem = self.writers.sample_problem(topic, self._input_subscriptions[topic], step)
        if problem is not None:
            self._foreign_writer(problem)
            return
        self._buffers[topic][step] = values
        self._advance()

    def _foreign_writer(self, problem: str) -> None:
        """End the node: a writer that is not the run's is on its topics (nothing of it used)."""
        self.failure = f"{self.get_fully_qualified_name()}: foreign writer: {problem}"
        self.exit_code = EXIT_FOREIGN_WRITER
        self.get_logger().error(self.failure)  # type: ignore[no-untyped-call]
        self.done = True

    def _check_writers(self) -> None:
        now = time.monotonic()
        if now - self._last_writer_check < CHECK_PERIOD_S:
            return
        self._last_writer_check = now
        problem = self.writers.check()
        if problem is not None:
            self._foreign_writer(problem)

    @staticmethod
    def _steps_needed(spec: InputSpec, k: int) -> list[int]:
        return spec.needed_steps(k) if spec.needed_steps is not None else [spec.needed_step(k)]

    def _advance(self) -> None:
        if not self.outputs_ready():
            return  # the inputs wait in their buffers; the watchdog checks again
        while not self.done:
            k = self.next_step
            needed = {spec.topic: self._steps_needed(spec, k) for spec in self._inputs}
            if any(
                step not in self._buffers[topic]
                for topic, steps in needed.items()
                for step in steps
            ):
                return
            inputs = {
                spec.topic: (
                    [self._buffers[spec.topic][s] for s in needed[spec.topic]]
                    if spec.needed_steps is not None
                    else self._buffers[spec.topic][needed[spec.topic][0]]
                )
                for spec in self._inputs
            }
            self.compute(k, inputs)
            self.next_step = k + self.period_steps
            self._last_progress = time.monotonic()
            for spec in self._inputs:
                buffer = self._buffers[spec.topic]
                if spec.needed_steps is not None:
                    stale = [s for s in buffer if s <= k]
                else:
                    oldest_needed = spec.needed_step(self.next_step)
                    stale = [s for s in buffer if s < oldest_needed]
                for old in stale:
                    del buffer[old]

    @abstractmethod
    def compute(self, step: int, inputs: dict[str, Any]) -> None:
        """Compute and publish the outputs of tick `step`."""

    def missing_inputs(self) -> list[str]:
        k = self.next_step
        return [
            f"{spec.topic} (step {step})"
            for spec in self._inputs
            for step in self._steps_needed(spec, k)
            if step not in self._buffers[spec.topic]
        ]

    def _check_timeout(self) -> None:
        if not self.done:
            self._check_writers()
        if self._waiting != [] and not self.done:
            self._advance()
        limit = step_timeout_s(
            self.next_step,
            self.rates,
            self.startup_timeout_s,
            self.input_timeout_s + DOWNSTREAM_TIMEOUT_MARGIN_S,
        )
        waited = time.monotonic() - self._last_progress
        if self.done:
            return
        first, last = DRIVER_ENDED_WINDOW_S
        if self.next_step > 0 and first < waited < last and self.count_publishers(PLANT_STATE) == 0:
            self.get_logger().info(  # type: ignore[no-untyped-call]
                f"no publisher of {PLANT_STATE} is left after step {self.next_step - 1}: the "
                "flight is over"
            )
            self.done = True
            return
        if waited <= limit:
            return
        missing = ", ".join(self._waiting or self.missing_inputs()) or "nothing (node stalled)"
        self.failure = (
            f"{self.get_fully_qualified_name()}: timed out after {waited:.1f} s waiting for "
            f"{missing} at step {self.next_step}{gone_from_graph(self, self.wait_for_nodes)}"
        )
        self.get_logger().error(self.failure)  # type: ignore[no-untyped-call]
        self.done = True

    def publish(
        self,
        publisher: Any,
        step: int,
        values: dict[str, Any],
        stamp_time_s: float | None = None,
    ) -> None:
        """Serialize `values` as the publisher's message type, stamped (sim time of `step` by
        default), and publish the bytes."""
        if stamp_time_s is None:
            ns = stamp_ns(step, self.plant_rate_hz, self.initial_time_s)
        else:
            ns = round(float(stamp_time_s) * 1e9)
        raw = codec_for(publisher.msg_type).encode(
            values, step=step, sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
        )
        publisher.publish(raw)


def wait_until_delivered(node: Node, timeout_s: float = 5.0) -> None:
    """Before a node that ends normally exits: wait (at most `timeout_s`) until every reliable
    reader has acknowledged everything the node published, so the recorder has the last
    samples before their writer is gone."""
    if not node.context.ok():  # stopped by a signal: rclpy is already shut down
        return
    deadline = time.monotonic() + timeout_s
    for publisher in node.publishers:
        left = max(0.0, deadline - time.monotonic())
        publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))


def make_executor() -> Any:
    """rclpy's events executor (C++ event queue; about half the per-message latency of the
    SingleThreadedExecutor, measured here) where available, else the single-threaded one."""
    try:
        from rclpy.experimental.events_executor import EventsExecutor
    except ImportError:
        return SingleThreadedExecutor()
    return EventsExecutor()


@contextlib.contextmanager
def profiled(name: str) -> Iterator[None]:
    """cProfile the block into $ACRV_PROFILE_DIR/<name>.prof when that variable is set."""
    directory = os.environ.get("ACRV_PROFILE_DIR")
    if not directory:
        yield
        return
    import cProfile

    profile = cProfile.Profile()
    profile.enable()
    try:
        yield
    finally:
        profile.disable()
        os.makedirs(directory, exist_ok=True)
        profile.dump_stats(os.path.join(directory, f"{name}.prof"))


_USAGE = """usage: {program} [-h] [--ros-args [--params-file FILE] [-p NAME:=VALUE ...] ...]

{doc}
ROS parameters (name = default; `ros2 param list` / `describe` on the running node; set with
-p NAME:=VALUE or --params-file FILE; `./acrv params --out FILE` writes those of the whole graph
with the run's values):
{parameters}
The nodes step together with /acrv/plant: start the graph with `./acrv run` or
`ros2 launch acrv_sim entry.launch.py`.
"""


def format_parameters(defaults: Mapping[str, Any]) -> str:
    """One line per parameter, `  name = default` ('(unset)' for an optional one)."""
    lines = []
    for name, value in defaults.items():
        text = "(unset)" if isinstance(value, list) and not value else repr(value)
        lines.append(f"  {name} = {text}")
    return "\n".join(lines) + "\n" if lines else "  (none)\n"


def usage_requested(
    argv: Sequence[str] | None, doc: str | None, parameters: Mapping[str, Any] | None = None
) -> bool:
    """Print the usage of this node executable (its description and its parameters with their
    defaults) and return True when -h/--help comes before any --ros-args (ROS arguments after
    it are rclpy's); nothing is initialised then."""
    args = list(argv) if argv is not None else sys.argv
    own = args[1 : args.index("--ros-args")] if "--ros-args" in args else args[1:]
    if not ({"-h", "--help"} & set(own)):
        return False
    program = os.path.basename(args[0]) if args else "node"
    text = _USAGE.format(
        program=program,
        doc=(doc or "").strip() + "\n",
        parameters=format_parameters(parameters or {}),
    )
    print(text, end="", flush=True)
    return True


def _module_doc(factory: Callable[..., Any]) -> str | None:
    return getattr(sys.modules.get(getattr(factory, "__module__", ""), None), "__doc__", None)


def _parameter_defaults(factory: Callable[..., Any]) -> dict[str, Any]:
    defaults = getattr(factory, "parameter_defaults", None)
    return dict(defaults()) if callable(defaults) else {}


def exit_process(code: int) -> NoReturn:
    """End the process with `code` now, once the node has cleaned up (outputs delivered, files
    closed, node destroyed, rclpy shut down, which closes the DDS participant and the ROS log):
    stdout and stderr are flushed and Python's interpreter teardown is skipped. That teardown
    (the finalisers of numba, numpy and rclpy's modules) takes seconds on a loaded machine,
    more than launch's 5 s between its SIGINT and its SIGTERM."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def run_node(node_factory: Callable[[], Node], argv: Sequence[str] | None = None) -> int:
    """Initialise rclpy, spin the node until it is done or interrupted, shut down and end the
    process with its exit status (`exit_process`; with -h/--help: the usage, return 0, nothing
    started)."""
    if usage_requested(argv, _module_doc(node_factory), _parameter_defaults(node_factory)):
        return 0
    with profiled(getattr(node_factory, "__name__", "node")):
        code = _run_node(node_factory, argv)
    exit_process(code)


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def stop_on_signals() -> dict[str, Any]:
    """SIGINT, SIGTERM and SIGHUP set the returned flag's "requested" (rclpy's own handlers are
    off, see `init_without_signal_handlers`) and mark the node given as its "node" done: the
    node finishes the step it is computing, its further callbacks return at once (the executor
    may hold a queue of them), and it stops at its next spin, within 0.1 s."""
    stop: dict[str, Any] = {"requested": False, "node": None}

    def request_stop(signum: int, _frame: object) -> None:
        if stop["node"] is not None:
            stop["node"].done = True
        stop["requested"] = True

    for signum in STOP_SIGNALS:
        signal.signal(signum, request_stop)
    return stop


def ignore_stop_signals() -> None:
    """From here on the node is stopping: a further SIGINT/SIGTERM/SIGHUP is ignored, so the
    teardown ends with the node's own exit status. A launch that shuts down when the plant exits
    signals the other nodes while they are already ending on their own (the flight is over); a
    signal at the end of the teardown would otherwise end the process by the signal (Python
    restores the default action as it exits), which launch reports as "process has died"."""
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)


def init_without_signal_handlers(argv: Sequence[str] | None) -> None:
    """rclpy.init with the node's own signal handling (`stop_on_signals`) instead of rclpy's,
    which shuts the context down under the executor and, once rclpy is shut down, leaves a late
    signal to Python's KeyboardInterrupt."""
    rclpy.init(
        args=list(argv) if argv is not None else sys.argv,
        signal_handler_options=SignalHandlerOptions.NO,
    )


def _run_node(node_factory: Callable[[], Node], argv: Sequence[str] | None) -> int:
    init_without_signal_handlers(argv)
    stop = stop_on_signals()
    node: Node | None = None
    code = 0
    try:
        try:
            node = node_factory()
        except ValueError as error:
            print(f"error: {error}", file=sys.stderr, flush=True)
            return EXIT_CONFIG
        stop["node"] = node
        if stop["requested"]:
            node.done = True  # type: ignore[attr-defined]
        executor = make_executor()
        executor.add_node(node)
        while rclpy.utilities.ok() and not getattr(node, "done", False) and not stop["requested"]:
            executor.spin_once(timeout_sec=0.1)
        failure = getattr(node, "failure", None)
        if failure:
            print(f"error: {failure}", file=sys.stderr, flush=True)
            code = int(getattr(node, "exit_code", EXIT_TIMEOUT))
    except ExternalShutdownException:
        code = 0
    finally:
        ignore_stop_signals()
        if node is not None:
            if code == 0 and not stop["requested"]:
                wait_until_delivered(node)
            node.destroy_node()  # type: ignore[no-untyped-call]
        rclpy.utilities.try_shutdown()
    return code


NodeT = TypeVar("NodeT", bound=Node)


def watch_writers(node: Node, writers: WriterGuard, stop: dict[str, Any]) -> None:
    """A steady-clock timer on `node` that checks its writers every `CHECK_PERIOD_S` and stops the
    drive (stop["requested"]) once a foreign writer is found (by it or by a refused sample)."""

    def check() -> None:
        if writers.problem is None:
            writers.check()
        if writers.problem is not None:
            stop["requested"] = True

    node.create_timer(CHECK_PERIOD_S, check, clock=Clock(clock_type=ClockType.STEADY_TIME))


def spin_until(
    executor: Any, condition: Callable[[], bool], timeout_s: float, stop: dict[str, Any]
) -> bool:
    """Spin until `condition()`; False on timeout or when a stop was requested."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if stop["requested"] or time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def run_driver_node(
    name: str,
    node_factory: Callable[[], NodeT],
    drive: Callable[[NodeT, Any, dict[str, Any]], int],
    config_errors: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError),
    argv: Sequence[str] | None = None,
) -> int:
    """main() of a node that drives the steps itself (the plant, the replay plant).

    SIGINT/SIGTERM/SIGHUP set stop["requested"] instead of tearing rclpy down, so `drive` finishes its
    step and returns 0 (an orderly stop: the drivers' `EXIT_STOPPED`); a configuration error exits 4
    with a one-line message;
    -h/--help prints the usage and exits 0. A node with a `writers` guard (`WriterGuard`) has it
    checked every `CHECK_PERIOD_S`: a foreign writer stops the drive the same way and the node
    exits with `EXIT_FOREIGN_WRITER`, naming it.
    """
    if usage_requested(argv, _module_doc(node_factory), _parameter_defaults(node_factory)):
        return 0
    exit_process(_run_driver_node(name, node_factory, drive, config_errors, argv))


def _run_driver_node(
    name: str,
    node_factory: Callable[[], NodeT],
    drive: Callable[[NodeT, Any, dict[str, Any]], int],
    config_errors: tuple[type[BaseException], ...],
    argv: Sequence[str] | None,
) -> int:
    init_without_signal_handlers(argv)
    stop = stop_on_signals()
    node: NodeT | None = None
    try:
        try:
            node = node_factory()
        except config_errors as error:
            print(f"error: {name}: {error}", file=sys.stderr, flush=True)
            return EXIT_CONFIG
        executor = make_executor()
        executor.add_node(node)
        writers = getattr(node, "writers", None)
        if isinstance(writers, WriterGuard):
            watch_writers(node, writers, stop)
        with profiled(type(node).__name__):
            code = drive(node, executor, stop)
        ignore_stop_signals()
        if isinstance(writers, WriterGuard) and writers.problem is not None:
            print(f"error: {name}: foreign writer: {writers.problem}", file=sys.stderr, flush=True)
            node.get_logger().error(  # type: ignore[no-untyped-call]
                f"{name}: foreign writer: {writers.problem}"
            )
            return EXIT_FOREIGN_WRITER
        if code == 0 and not stop["requested"]:  # a stop does not wait for readers that stop
            wait_until_delivered(node)
        return code
    finally:
        ignore_stop_signals()
        if node is not None:
            node.destroy_node()  # type: ignore[no-untyped-call]
        rclpy.utilities.try_shutdown()
