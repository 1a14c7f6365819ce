"""The ROS graph of a run, written once (no rclpy here).

Each node of a run is one `GraphNode`: its name (namespace /acrv), the package and executable
that start it, the topics it reads and publishes, and the flight-software configuration
sections its parameters hold. A run's graph (`RunGraph`) is the flight software, the node
driving the steps (the plant; in a regression replay the replay plant, which publishes the
recorded truth in the plant's place) and the recorder. The tables the other modules use are
derived here: which node publishes a topic, who reads it, the start order, the nodes of the
parameter file and each node's sections.

The sensor topics (`topics.SENSOR_TOPIC_TYPES`) are in the graph as the plant's outputs and the
navigation's inputs; they are published and read in the sensor mode (navigation mode ins_gnss)
only.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Final, get_type_hints

from acrv_gnc.flight_software import FlightSoftwareConfig
from acrv_gnc.schedule import Rates
from acrv_gnc.topics import (
    ALL_TOPIC_TYPES,
    ATTITUDE_REFERENCE,
    CLOCK,
    GUIDANCE_COMMAND,
    NAV_STATE,
    PLANT_STATE,
    RCS_COMMAND,
    SENSOR_TOPIC_TYPES,
    TORQUE_COMMAND,
)


@dataclass(frozen=True)
class ConfigSection:
    """A flight-software configuration section: one core's parameters.

    name: the section (`flight_software.<name>` in a run configuration, `<name>.<field>` in a
    node's ROS parameters); config: the core's config dataclass (its defaults are the
    parameters'); rate_key: the `Rates` field (Hz) that sets the section's `rate_hz`, None if the
    section has no rate.
    """

    name: str
    config: type[Any]
    rate_key: str | None = None


#: section -> the `Rates` field setting its rate_hz: the ITAE bank filter runs at the attitude
#: rate inside the guidance node (acrv_gnc.flight_software.GuidanceTask)
_RATE_KEYS: Final[dict[str, str]] = {
    "itae": "attitude_hz",
    "reference": "reference_hz",
    "attitude_controller": "attitude_hz",
    "modulator": "modulator_hz",
}

_SECTION_CLASSES = get_type_hints(FlightSoftwareConfig)
#: every flight-software section, in FlightSoftwareConfig's order (its fields but the rates are
#: the sections)
SECTIONS: Final[dict[str, ConfigSection]] = {
    f.name: ConfigSection(f.name, _SECTION_CLASSES[f.name], _RATE_KEYS.get(f.name))
    for f in fields(FlightSoftwareConfig)
    if _SECTION_CLASSES[f.name] is not Rates
}


@dataclass(frozen=True)
class GraphNode:
    """One node of a run's graph.

    name: the node's name (namespace /acrv); package, executable: what `ros2 run` starts;
    inputs: the topics it subscribes to; outputs: the topics it publishes; section_names: the
    flight-software sections its ROS parameters hold, in the parameter file's order.
    """

    name: str
    package: str
    executable: str
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    section_names: tuple[str, ...] = ()

    @property
    def command(self) -> tuple[str, str]:
        """(package, executable)."""
        return (self.package, self.executable)

    @property
    def sections(self) -> dict[str, type]:
        """Section name -> config class, of the sections the node's parameters hold."""
        return {name: SECTIONS[name].config for name in self.section_names}


_SENSORS = tuple(SENSOR_TOPIC_TYPES)
#: what a node driving the steps publishes: the truth, /clock (for tools) and the sensor topics
_DRIVER_OUTPUTS = (PLANT_STATE, CLOCK, *_SENSORS)

#: the 6-DOF plant: integrates the thruster commands, publishes truth and the sensors
PLANT: Final = GraphNode("plant", "acrv_sim", "plant_node", (RCS_COMMAND,), _DRIVER_OUTPUTS)
#: the regression replay's plant (`./acrv replay --fsw`): the recorded truth in lockstep with the
#: thruster commands, which it does not integrate
REPLAY_PLANT: Final = GraphNode(
    "replay_plant", "acrv_sim", "replay_plant_node", (RCS_COMMAND,), _DRIVER_OUTPUTS
)
#: the bag writer: every topic a run may record
RECORDER: Final = GraphNode("recorder", "acrv_sim", "recorder_node", tuple(ALL_TOPIC_TYPES))

#: truth (or the sensors) -> navigation solution
NAVIGATION: Final = GraphNode(
    "navigation",
    "acrv_gnc",
    "navigation_node",
    (PLANT_STATE, *_SENSORS),
    (NAV_STATE,),
    ("navigation",),
)
#: trajectory guidance and the ITAE bank filter; the modulator's E and c and the attitude law's
#: H2, eps and J0 bound the bank manoeuvre about the commanded axis (itae.axis_limits)
GUIDANCE: Final = GraphNode(
    "guidance",
    "acrv_gnc",
    "guidance_node",
    (NAV_STATE,),
    (GUIDANCE_COMMAND,),
    ("guidance", "itae", "modulator", "attitude_controller"),
)
#: guidance command + navigation -> reference quaternion and rate (Eq. 40-47)
REFERENCE: Final = GraphNode(
    "reference",
    "acrv_gnc",
    "reference_node",
    (NAV_STATE, GUIDANCE_COMMAND),
    (ATTITUDE_REFERENCE,),
    ("reference",),
)
#: the sliding-manifold law of Theorem 2 -> continuous torque command
ATTITUDE_CONTROLLER: Final = GraphNode(
    "attitude_controller",
    "acrv_gnc",
    "attitude_controller_node",
    (NAV_STATE, ATTITUDE_REFERENCE),
    (TORQUE_COMMAND,),
    ("attitude_controller",),
)
#: continuous torque -> thruster pulses (Fig. 7)
MODULATOR: Final = GraphNode(
    "modulator",
    "acrv_gnc",
    "modulator_node",
    (TORQUE_COMMAND,),
    (RCS_COMMAND,),
    ("modulator",),
)

#: the flight-software nodes, in the order of the data flow (each after the publishers of its
#: inputs, the driver aside)
FLIGHT_SOFTWARE: Final = (NAVIGATION, GUIDANCE, REFERENCE, ATTITUDE_CONTROLLER, MODULATOR)


@dataclass(frozen=True)
class RunGraph:
    """The nodes of one run: the node driving the steps, the flight software and the recorder.

    The driver steps the lockstep once every node and reader of the graph is there; its exit
    after the last step completes the run. recorder: None for a run that records nothing
    (`ros2 launch ... record:=false`).
    """

    driver: GraphNode
    flight_software: tuple[GraphNode, ...] = FLIGHT_SOFTWARE
    recorder: GraphNode | None = RECORDER

    @property
    def nodes(self) -> tuple[GraphNode, ...]:
        """The driver, the flight software in data-flow order, the recorder (what every node
        waits for before step 0: `wait_for_nodes`)."""
        return (self.driver, *self.flight_software, *self._recorded())

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(node.name for node in self.nodes)

    @property
    def start_order(self) -> tuple[GraphNode, ...]:
        """The order the runner starts the processes in (all at once; the driver's start-up
        handshake waits for every node and every reader before step 0): the recorder first, the
        flight software in data-flow order (each after the publishers of its inputs but the
        driver's), the driver last (it drives the steps)."""
        return (*self._recorded(), *self.flight_software, self.driver)

    def publisher_of(self) -> dict[str, str]:
        """Topic -> the node publishing it."""
        return {topic: node.name for node in self.nodes for topic in node.outputs}

    def readers(self) -> dict[str, tuple[str, ...]]:
        """Topic -> the nodes reading it, in graph order."""
        return readers_of(self.nodes)

    def _recorded(self) -> tuple[GraphNode, ...]:
        return () if self.recorder is None else (self.recorder,)


def readers_of(nodes: tuple[GraphNode, ...]) -> dict[str, tuple[str, ...]]:
    """Topic -> the names of the `nodes` reading it, in the order of `nodes` (topics no node
    reads left out), the topics in `topics.ALL_TOPIC_TYPES` order."""
    readers = {t: tuple(n.name for n in nodes if t in n.inputs) for t in ALL_TOPIC_TYPES}
    return {topic: names for topic, names in readers.items() if names}


#: `./acrv run`'s graph (and the launch's): the plant drives the steps
ENTRY: Final = RunGraph(PLANT)
#: `./acrv replay --fsw`'s graph: the replay plant drives the steps in the plant's place
REPLAY: Final = RunGraph(REPLAY_PLANT)
#: every run graph
RUN_GRAPHS: Final = (ENTRY, REPLAY)

#: node name -> (package, executable) of the nodes `ros2 launch` and `./acrv node` start: the
#: plant and the flight software
NODES: Final[dict[str, tuple[str, str]]] = {n.name: n.command for n in (PLANT, *FLIGHT_SOFTWARE)}
#: the nodes of `./acrv run`'s graph (what each node waits for by default)
RUN_GRAPH: Final = ENTRY.names
#: topic -> the nodes (namespace /acrv) that read it, in any run's graph: a publisher waits until
#: those of them the run has are matched before its first sample (volatile QoS: a sample sent
#: before a reader is matched is not resent to it). A tool's use_sim_time node also reads /clock
#: (best effort, for its clock only: not waited for).
READERS: Final = readers_of((PLANT, *FLIGHT_SOFTWARE, REPLAY_PLANT, RECORDER))
#: flight-software node -> its sections (the parameter file's nodes and sections, in its order)
NODE_SECTIONS: Final[dict[str, tuple[str, ...]]] = {
    n.name: n.section_names for n in FLIGHT_SOFTWARE
}
