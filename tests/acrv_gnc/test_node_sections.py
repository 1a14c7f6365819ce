"""Each flight-software node reads only the configuration sections it declares as ROS parameters.

A task given the whole FlightSoftwareConfig (guidance, modulator) inside a node sees only the
node's declared sections; any other section raises when read. Without that, a node reading an
undeclared section flies that section's defaults while the in-process engine flies the
configured values (the guidance's axis-shaped bank limits read the modulator's c: the ROS graph
missed by 0.690 km where the in-process engine missed by 0.160 km).
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from acrv_gnc.flight_software import (
    FlightSoftwareConfig,
    GuidanceTask,
    ModulatorTask,
    node_flight_software_config,
)
from acrv_gnc.nodes.attitude_controller_node import AttitudeControllerNode
from acrv_gnc.nodes.guidance_node import GuidanceNode
from acrv_gnc.nodes.modulator_node import ModulatorNode
from acrv_gnc.nodes.navigation_node import NavigationNode
from acrv_gnc.nodes.reference_node import ReferenceNode
from acrv_gnc.schedule import Rates
from acrv_sim.config.run_config import resolve_run_config, ros_parameters

NODES = {
    "navigation": NavigationNode,
    "guidance": GuidanceNode,
    "reference": ReferenceNode,
    "attitude_controller": AttitudeControllerNode,
    "modulator": ModulatorNode,
}


@pytest.mark.parametrize("name", sorted(NODES))
def test_the_parameter_file_gives_each_node_exactly_the_sections_it_declares(name: str) -> None:
    params = ros_parameters(resolve_run_config(), scenario_file=Path("s.yaml"), bag_path=Path("b"))
    sections = {f.name for f in fields(FlightSoftwareConfig)} - {"rates"}
    given = {key for key in params[f"/acrv/{name}"]["ros__parameters"] if key in sections}
    assert given == set(NODES[name].SECTIONS)


@pytest.mark.parametrize(
    ("name", "task"), [("guidance", GuidanceTask), ("modulator", ModulatorTask)]
)
def test_a_task_builds_from_its_nodes_declared_sections(name: str, task: type) -> None:
    sections = {section: cls() for section, cls in NODES[name].SECTIONS.items()}
    task(node_flight_software_config(name, Rates(), sections))


@pytest.mark.parametrize("missing", ["modulator", "attitude_controller"])
def test_the_guidance_reading_an_undeclared_section_raises_naming_it(missing: str) -> None:
    sections = {s: cls() for s, cls in GuidanceNode.SECTIONS.items() if s != missing}
    with pytest.raises(AttributeError, match=f"reads {missing}\\."):
        GuidanceTask(node_flight_software_config("guidance", Rates(), sections))


def test_an_unknown_section_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown flight-software sections"):
        node_flight_software_config("guidance", Rates(), {"autopilot": object()})
