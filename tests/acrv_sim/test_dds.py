"""The DDS environment of a run's processes: loopback only unless --network (acrv_sim.engines.dds).

The networked profile (--interface, --peers) is flown across two network namespaces in
`test_processor_in_the_loop.py`. That no socket of a live run binds beyond 127.0.0.1 is checked on a real run in
`test_run_e2e.py::test_live_graph_has_six_nodes_with_their_topics`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from acrv_sim.engines.dds import (
    NETWORK_LEASE_DURATION_S,
    NETWORK_PROFILE_NAME,
    NetworkSettings,
    dds_environment,
    parse_interface,
    parse_peers,
)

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


def _transports(root: ET.Element) -> dict[str, ET.Element]:
    return {
        d.findtext("dds:transport_id", namespaces=NS) or "": d
        for d in root.iter(f"{{{NS['dds']}}}transport_descriptor")
    }


def test_network_run_with_an_interface_uses_udp_on_it_only(tmp_path: Path) -> None:
    """--network --interface A --peers B: one UDPv4 transport allowed on A (no shared memory, so
    every sample crosses the interface), A as metatraffic locator, B and A as initial peers,
    participants that stop announcing dropped after NETWORK_LEASE_DURATION_S."""
    settings = NetworkSettings(interface="10.1.2.3", peers=("10.1.2.4",))
    env = dds_environment(9, True, tmp_path, base={"ROS_STATIC_PEERS": "x"}, settings=settings)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"  # the profile as written
    assert "ROS_STATIC_PEERS" not in env
    path = Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"])
    assert path == (tmp_path / NETWORK_PROFILE_NAME).resolve()
    root = ET.parse(path).getroot()
    transports = _transports(root)
    assert [d.findtext("dds:type", namespaces=NS) for d in transports.values()] == ["UDPv4"]
    (udp,) = transports.values()
    assert [a.text for a in udp.iter(f"{{{NS['dds']}}}address")] == ["10.1.2.3"]
    participant = root.find(".//dds:participant", NS)
    assert participant is not None and participant.get("is_default_profile") == "true"
    used = [t.text for t in participant.iter(f"{{{NS['dds']}}}transport_id")]
    assert used == list(transports)
    assert participant.findtext("dds:rtps/dds:useBuiltinTransports", namespaces=NS) == "false"
    meta = participant.find(".//dds:metatrafficUnicastLocatorList", NS)
    assert meta is not None
    assert [a.text for a in meta.iter(f"{{{NS['dds']}}}address")] == ["10.1.2.3"]
    peers = participant.find(".//dds:initialPeersList", NS)
    assert peers is not None
    assert [a.text for a in peers.iter(f"{{{NS['dds']}}}address")] == ["10.1.2.4", "10.1.2.3"]
    lease = participant.findtext(".//dds:leaseDuration/dds:sec", namespaces=NS)
    assert lease == str(NETWORK_LEASE_DURATION_S)


def test_network_run_with_peers_only_keeps_shared_memory_and_every_interface(
    tmp_path: Path,
) -> None:
    env = dds_environment(9, True, tmp_path, settings=NetworkSettings(peers=("10.0.0.7",)))
    root = ET.parse(env["FASTRTPS_DEFAULT_PROFILES_FILE"]).getroot()
    types = sorted(d.findtext("dds:type", namespaces=NS) or "" for d in _transports(root).values())
    assert types == ["SHM", "UDPv4"]
    assert root.find(".//dds:interfaceWhiteList", NS) is None
    assert root.find(".//dds:metatrafficUnicastLocatorList", NS) is None
    peers = root.find(".//dds:initialPeersList", NS)
    assert peers is not None
    assert [a.text for a in peers.iter(f"{{{NS['dds']}}}address")] == ["10.0.0.7"]


def test_interface_and_peer_arguments_are_checked() -> None:
    assert parse_interface("127.0.0.1") == "127.0.0.1"
    with pytest.raises(ValueError, match="not an IPv4 address"):
        parse_interface("eth0")
    with pytest.raises(ValueError, match="not an address of this host"):
        parse_interface("192.0.2.1")  # TEST-NET-1: assigned to nobody
    assert parse_peers("127.0.0.1, localhost,127.0.0.1") == ("127.0.0.1",)
    with pytest.raises(ValueError, match="expected HOST"):
        parse_peers(" , ")
    with pytest.raises(ValueError, match="no IPv4 address"):
        parse_peers("no-such-host.invalid")
