"""The DDS environment of a run's processes: loopback only unless --network (acrv_sim.engines.dds).

That no socket of a live run binds beyond 127.0.0.1 is checked on a real run in
`test_run_e2e.py::test_live_graph_has_six_nodes_with_their_topics`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from acrv_sim.engines.dds import dds_environment

NS = {"dds": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_loopback_run_gets_a_profile_that_allows_only_127_0_0_1(tmp_path: Path) -> None:
    env = dds_environment(17, False, tmp_path, base={"ROS_STATIC_PEERS": "10.0.0.5"})
    assert env["ROS_DOMAIN_ID"] == "17"
    assert env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"
    # SYSTEM_DEFAULT: rmw_fastrtps applies the profile as it is (LOCALHOST adds its own transport)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert "ROS_STATIC_PEERS" not in env
    root = ET.parse(env["FASTRTPS_DEFAULT_PROFILES_FILE"]).getroot()
    udp = [
        d
        for d in root.iter(f"{{{NS['dds']}}}transport_descriptor")
        if d.findtext("dds:type", namespaces=NS) == "UDPv4"
    ]
    assert len(udp) == 1
    allowed = [a.text for a in udp[0].iter(f"{{{NS['dds']}}}address")]
    assert allowed == ["127.0.0.1"]
    participant = root.find(".//dds:participant", NS)
    assert participant is not None and participant.get("is_default_profile") == "true"
    assert participant.findtext("dds:rtps/dds:useBuiltinTransports", namespaces=NS) == "false"
    addresses = {a.text for a in participant.iter(f"{{{NS['dds']}}}address")}
    assert addresses == {"127.0.0.1"}
    assert participant.find(".//dds:metatrafficMulticastLocatorList", NS) is None
    # data between the run's processes goes over shared memory: a participant-wide list of
    # data locators would replace the transports' own, shared memory's among them
    shm = [
        d
        for d in root.iter(f"{{{NS['dds']}}}transport_descriptor")
        if d.findtext("dds:type", namespaces=NS) == "SHM"
    ]
    assert len(shm) == 1
    used = [t.text for t in participant.iter(f"{{{NS['dds']}}}transport_id")]
    assert shm[0].findtext("dds:transport_id", namespaces=NS) in used
    assert participant.find(".//dds:defaultUnicastLocatorList", NS) is None


def test_network_run_uses_the_subnet_and_the_users_own_profile(tmp_path: Path) -> None:
    base = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml", "RMW_IMPLEMENTATION": "x"}
    env = dds_environment(3, True, tmp_path, base=base)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/mine.xml"
    assert not list(tmp_path.iterdir())


def test_another_rmw_falls_back_to_its_localhost_mode(tmp_path: Path) -> None:
    env = dds_environment(3, False, tmp_path, base={"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in env
