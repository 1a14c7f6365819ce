"""The run's ROS graph written once (acrv_gnc.graph): its invariants, and that what the nodes,
the runner and the parameter file do is what it says.

The graph's claims are checked against the code they describe: which topics each node's source
subscribes to and publishes (read from the node modules), which executables the packages
install (their setup.py), the sections each node class declares and the parameter file gives
it (`./acrv params`' builder).
"""

from __future__ import annotations

import ast
import re
from dataclasses import fields
from pathlib import Path

import pytest

from acrv_gnc import topics
from acrv_gnc.flight_software import FlightSoftwareConfig
from acrv_gnc.graph import (
    ENTRY,
    FLIGHT_SOFTWARE,
    NODE_SECTIONS,
    NODES,
    PLANT,
    READERS,
    RECORDER,
    REPLAY,
    REPLAY_PLANT,
    RUN_GRAPH,
    RUN_GRAPHS,
    SECTIONS,
    GraphNode,
    RunGraph,
)
from acrv_gnc.nodes.attitude_controller_node import AttitudeControllerNode
from acrv_gnc.nodes.guidance_node import GuidanceNode
from acrv_gnc.nodes.modulator_node import ModulatorNode
from acrv_gnc.nodes.navigation_node import NavigationNode
from acrv_gnc.nodes.reference_node import ReferenceNode
from acrv_sim.config.run_config import resolve_run_config, ros_parameters
from acrv_sim.engines.launch_plan import entry_launch_plan
from acrv_sim.engines.runner import ENTRY_GRAPH, RunProcesses

SRC = Path(__file__).resolve().parents[2] / "ros2_ws" / "src"
EVERY_NODE = (PLANT, *FLIGHT_SOFTWARE, RECORDER, REPLAY_PLANT)
NODE_CLASSES = {
    "navigation": NavigationNode,
    "guidance": GuidanceNode,
    "reference": ReferenceNode,
    "attitude_controller": AttitudeControllerNode,
    "modulator": ModulatorNode,
}
#: the launch's graph without the recorder (record:=false)
UNRECORDED = RunGraph(PLANT, FLIGHT_SOFTWARE, recorder=None)
GRAPHS = {"entry": ENTRY, "replay": REPLAY, "unrecorded": UNRECORDED}


def test_the_run_graphs_are_the_entry_and_the_replay() -> None:
    assert RUN_GRAPHS == (ENTRY, REPLAY)
    assert ENTRY.driver is PLANT and REPLAY.driver is REPLAY_PLANT
    assert ENTRY.recorder is RECORDER and REPLAY.recorder is RECORDER


def test_names_and_executables_are_unique() -> None:
    assert len({n.name for n in EVERY_NODE}) == len(EVERY_NODE)
    assert len({n.command for n in EVERY_NODE}) == len(EVERY_NODE)


@pytest.mark.parametrize("name", sorted(GRAPHS))
def test_every_input_is_the_output_of_exactly_one_node_of_the_graph(name: str) -> None:
    graph = GRAPHS[name]
    for node in graph.nodes:
        for topic in node.inputs:
            publishers = [n.name for n in graph.nodes if topic in n.outputs]
            assert len(publishers) == 1, (node.name, topic, publishers)


@pytest.mark.parametrize("name", ["entry", "replay"])
def test_every_output_is_read_in_a_recorded_graph(name: str) -> None:
    graph = GRAPHS[name]
    read = {topic for node in graph.nodes for topic in node.inputs}
    assert {topic for node in graph.nodes for topic in node.outputs} <= read


@pytest.mark.parametrize("name", sorted(GRAPHS))
def test_publisher_of_names_each_topics_one_publisher(name: str) -> None:
    graph = GRAPHS[name]
    publisher_of = graph.publisher_of()
    for node in graph.nodes:
        for topic in node.outputs:
            assert publisher_of[topic] == node.name
    assert set(publisher_of) == {t for n in graph.nodes for t in n.outputs}


def test_readers_is_the_inverse_of_the_inputs_over_every_node() -> None:
    inverse: dict[str, set[str]] = {}
    for node in EVERY_NODE:
        for topic in node.inputs:
            inverse.setdefault(topic, set()).add(node.name)
    assert {topic: set(names) for topic, names in READERS.items()} == inverse
    assert all(len(set(names)) == len(names) for names in READERS.values())


@pytest.mark.parametrize("name", ["entry", "replay"])
def test_a_graphs_readers_are_those_of_its_nodes(name: str) -> None:
    graph = GRAPHS[name]
    names = set(graph.names)
    assert graph.readers() == {
        topic: tuple(r for r in readers if r in names)
        for topic, readers in READERS.items()
        if any(r in names for r in readers)
    }


def test_the_recorder_reads_every_topic_a_bag_may_hold() -> None:
    assert set(RECORDER.inputs) == set(topics.recorded_topic_types(sensors=True))
    assert RECORDER.outputs == ()


def test_the_replay_plant_publishes_and_reads_what_the_plant_does() -> None:
    assert set(REPLAY_PLANT.outputs) == set(PLANT.outputs)
    assert set(REPLAY_PLANT.inputs) == set(PLANT.inputs)


@pytest.mark.parametrize("name", sorted(GRAPHS))
def test_the_start_order(name: str) -> None:
    """What the runner needs (RunProcesses: the first process is the recorder, the last the
    driver): the recorder first, the driver last, the flight software between, each node after
    the publishers of its inputs except the driver (whose loop through the plant the lockstep
    closes)."""
    graph = GRAPHS[name]
    order = [n.name for n in graph.start_order]
    assert sorted(order) == sorted(graph.names)
    assert order[-1] == graph.driver.name
    if graph.recorder is not None:
        assert order[0] == graph.recorder.name
    publisher_of = graph.publisher_of()
    for position, node in enumerate(graph.start_order[:-1]):
        if node is graph.recorder:
            continue
        for topic in node.inputs:
            publisher = publisher_of[topic]
            if publisher != graph.driver.name:
                assert order.index(publisher) < position, (node.name, topic, publisher)


def test_the_runners_processes_are_the_graphs_in_start_order() -> None:
    assert list(ENTRY_GRAPH.nodes) == [n.name for n in ENTRY.start_order]
    assert ENTRY_GRAPH.recorder == "recorder" and ENTRY_GRAPH.driver == "plant"
    assert ENTRY_GRAPH.nodes["plant"] == ("acrv_sim", "plant_node")
    replay = RunProcesses.of(REPLAY)
    assert replay.recorder == "recorder" and replay.driver == "replay_plant"
    assert replay.publisher_of[topics.IMU] == "replay_plant"
    with pytest.raises(ValueError, match="no recorder"):
        RunProcesses.of(UNRECORDED)  # the runner records every run


def test_derived_names() -> None:
    assert list(NODES) == ["plant", *(n.name for n in FLIGHT_SOFTWARE)]
    assert RUN_GRAPH == ("plant", *(n.name for n in FLIGHT_SOFTWARE), "recorder")
    assert NODE_SECTIONS == {n.name: n.section_names for n in FLIGHT_SOFTWARE}


def test_the_sections_are_the_flight_software_configs() -> None:
    names = [f.name for f in fields(FlightSoftwareConfig) if f.name != "rates"]
    assert list(SECTIONS) == names
    defaults = FlightSoftwareConfig()
    for name, section in SECTIONS.items():
        assert section.name == name
        assert isinstance(getattr(defaults, name), section.config)


def test_a_section_has_a_rate_key_when_its_core_has_a_rate_and_runs_at_its_tick() -> None:
    """The modulator's rate is its substep's (a ThrusterCommand each), every other core's the
    control tick's; the rates made unlike their defaults so the two are told apart."""
    control = ["rates.attitude_hz=25", "rates.reference_hz=25", "rates.navigation_hz=25"]
    config = resolve_run_config(overrides=[*control, "rates.modulator_hz=50"])
    rates = config.rates
    control_hz = rates.plant_hz / rates.control_period_steps
    substep_hz = rates.plant_hz / rates.command_period_steps
    assert (control_hz, substep_hz) == (25.0, 50.0)
    for name, section in SECTIONS.items():
        has_rate = "rate_hz" in {f.name for f in fields(section.config)}
        assert (section.rate_key is not None) == has_rate, name
        if has_rate:
            expected = substep_hz if name == "modulator" else control_hz
            assert config.flight_software[name]["rate_hz"] == expected, name


def test_every_section_is_flown_by_a_node() -> None:
    """A section no node holds would be flown from its defaults on the ROS graph."""
    assert {s for n in FLIGHT_SOFTWARE for s in n.section_names} == set(SECTIONS)


@pytest.mark.parametrize("name", sorted(NODE_CLASSES))
def test_each_node_class_declares_its_graph_sections(name: str) -> None:
    node = next(n for n in FLIGHT_SOFTWARE if n.name == name)
    assert NODE_CLASSES[name].SECTIONS == node.sections
    assert list(NODE_CLASSES[name].SECTIONS) == list(node.section_names)


@pytest.mark.parametrize("navigation_mode", ["truth", "ins_gnss"])
def test_the_parameter_file_gives_each_node_exactly_its_graph_sections(
    navigation_mode: str,
) -> None:
    config = resolve_run_config(overrides=[f"flight_software.navigation.mode={navigation_mode}"])
    params = ros_parameters(config, scenario_file=Path("s.yaml"), bag_path=Path("bag"))
    assert set(params) == {f"/acrv/{n.name}" for n in ENTRY.nodes}
    for node in ENTRY.nodes:
        values = params[f"/acrv/{node.name}"]["ros__parameters"]
        assert [key for key in values if key in SECTIONS] == list(node.section_names), node.name
        if node in FLIGHT_SOFTWARE:
            assert values["wait_for_nodes"] == list(ENTRY.names)


def test_the_launch_starts_the_entry_graph() -> None:
    plan = entry_launch_plan()
    assert {(p.name, p.package, p.executable) for p in plan.nodes} == {
        (n.name, n.package, n.executable) for n in ENTRY.nodes
    }
    assert plan.ends_with == ENTRY.driver.name
    unrecorded = entry_launch_plan(record="false")
    assert {p.name for p in unrecorded.nodes} == set(UNRECORDED.names)


# -- the graph against the nodes' sources --------------------------------------------------------

#: call -> the position of its topic argument
_TOPIC_ARGUMENT = {
    "add_input": ("inputs", 0),
    "add_step_window_input": ("inputs", 0),
    "create_subscription": ("inputs", 1),
    "add_output": ("outputs", 1),
    "create_publisher": ("outputs", 1),
}


def node_source(node: GraphNode) -> Path:
    return SRC / node.package / node.package / "nodes" / f"{node.executable}.py"


def topics_in_source(path: Path) -> dict[str, set[str]]:
    """{"inputs": topics subscribed to, "outputs": topics published} of a node module: the topic
    constants of acrv_gnc.topics named in its subscription and publisher calls (a topic given
    by a variable is not seen)."""
    found: dict[str, set[str]] = {"inputs": set(), "outputs": set()}
    for call in ast.walk(ast.parse(path.read_text())):
        if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)):
            continue
        if call.func.attr not in _TOPIC_ARGUMENT:
            continue
        side, position = _TOPIC_ARGUMENT[call.func.attr]
        if len(call.args) > position and isinstance(call.args[position], ast.Name):
            name = call.args[position].id
            if isinstance(getattr(topics, name, None), str):
                found[side].add(getattr(topics, name))
    return found


@pytest.mark.parametrize("node", [*FLIGHT_SOFTWARE, PLANT], ids=lambda n: n.name)
def test_a_nodes_source_subscribes_and_publishes_its_graph_topics(node: GraphNode) -> None:
    found = topics_in_source(node_source(node))
    assert found["inputs"] == set(node.inputs)
    assert found["outputs"] == set(node.outputs)


@pytest.mark.parametrize("node", [REPLAY_PLANT, RECORDER], ids=lambda n: n.name)
def test_the_topics_a_nodes_source_names_are_in_the_graph(node: GraphNode) -> None:
    """The replay plant's sensor publishers and the recorder's subscriptions are made in loops
    over the topic tables (not seen here); what is named is the graph's."""
    found = topics_in_source(node_source(node))
    assert found["inputs"] <= set(node.inputs)
    assert found["outputs"] <= set(node.outputs)


@pytest.mark.parametrize("node", EVERY_NODE, ids=lambda n: n.name)
def test_each_executable_is_installed_by_its_package(node: GraphNode) -> None:
    setup = (SRC / node.package / "setup.py").read_text()
    entry = rf'"{node.executable} = {node.package}\.nodes\.{node.executable}:main"'
    assert re.search(entry, setup), f"{node.package}/setup.py has no {node.executable}"
    assert node_source(node).exists()
