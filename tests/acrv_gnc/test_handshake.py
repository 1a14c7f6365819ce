"""The start-up handshake (acrv_gnc.nodes.lockstep.readers_matched / driver_waits_for).

The step topics are volatile, so a sample published before a reader is matched never reaches
it: a publisher may send step 0 only when every reader of its topic that the run has is in the
graph and matched. Checked here on stand-ins for the graph queries; on a live run by every
end-to-end test (a lost step 0 would stall the lockstep).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from acrv_gnc.nodes.lockstep import driver_waits_for, readers_matched
from acrv_gnc.topics import NAV_STATE, PLANT_STATE, RCS_COMMAND


@dataclass
class Reader:
    node_name: str
    node_namespace: str = "/acrv"


@dataclass
class Publisher:
    matched: int

    def get_subscription_count(self) -> int:
        return self.matched


@dataclass
class Graph:
    readers: dict[str, list[Reader]]
    nodes: list[str] = field(default_factory=list)
    command_publishers: int = 1

    def get_subscriptions_info_by_topic(self, topic: str) -> list[Reader]:
        return self.readers.get(topic, [])

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]:
        return [(n, "/acrv") for n in self.nodes]

    def count_publishers(self, topic: str) -> int:
        return self.command_publishers


NAV_READERS = [Reader(n) for n in ("guidance", "reference", "attitude_controller", "recorder")]
RUN = [
    "plant",
    "navigation",
    "guidance",
    "reference",
    "attitude_controller",
    "modulator",
    "recorder",
]


def wait(graph: Any, matched: int, run: list[str] = RUN) -> list[str]:
    return readers_matched(graph, [(NAV_STATE, Publisher(matched))], run)


def test_go_only_when_every_reader_is_seen_and_matched() -> None:
    assert wait(Graph({NAV_STATE: NAV_READERS}), matched=4) == []
    assert wait(Graph({NAV_STATE: NAV_READERS}), matched=3) == [
        "1 reader(s) of /acrv/nav/state to match"
    ]


def test_a_reader_the_graph_does_not_show_yet_is_waited_for() -> None:
    # the publisher is matched to all it sees, but the recorder's subscription is not listed yet
    graph = Graph({NAV_STATE: NAV_READERS[:3]})
    assert wait(graph, matched=3) == ["recorder to read /acrv/nav/state"]
    # ... unless the run has no recorder (record:=false)
    assert wait(graph, matched=3, run=[n for n in RUN if n != "recorder"]) == []


def test_a_late_extra_reader_such_as_an_echo_is_waited_for_until_matched() -> None:
    graph = Graph({NAV_STATE: [*NAV_READERS, Reader("_ros2cli_1234", "/")]})
    assert wait(graph, matched=4) == ["1 reader(s) of /acrv/nav/state to match"]
    assert wait(graph, matched=5) == []


def test_the_driver_also_waits_for_every_node_and_the_command_publisher() -> None:
    readers = {PLANT_STATE: [Reader("navigation"), Reader("recorder")]}
    outputs = [(PLANT_STATE, Publisher(2))]
    complete = Graph(readers, nodes=RUN)
    assert driver_waits_for(complete, outputs, RUN, RCS_COMMAND) == []
    partial = Graph(readers, nodes=[n for n in RUN if n != "modulator"], command_publishers=0)
    assert driver_waits_for(partial, outputs, RUN, RCS_COMMAND) == [
        "node modulator",
        f"a publisher of {RCS_COMMAND}",
    ]
