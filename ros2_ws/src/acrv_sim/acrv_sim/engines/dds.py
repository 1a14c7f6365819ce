"""Where a run's DDS participants may listen and talk: loopback only, unless --network.

rmw_fastrtps's own localhost mode (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`) keeps discovery on
this host but adds a UDP transport on every interface: each process still binds sockets on
0.0.0.0 and on the external address. So a run that is not `--network` gives its processes a
Fast DDS participant profile of its own (written next to the run's files):

- transports: shared memory, and UDPv4 on 127.0.0.1 only (an interface allow-list); the
  participant's data locators are left to the transports (no `defaultUnicastLocatorList`), so
  each process announces a shared-memory locator and samples between processes on this host
  go through shared memory (a UDP-only locator list sent every sample through the loopback
  sockets);
- discovery: no multicast; metatraffic on 127.0.0.1 at the standard ports; 127.0.0.1 as
  initial peer over the ports of participant ids 0..31 (what rmw_fastrtps's localhost mode
  does), so up to 32 participants of the domain on this host find each other; participants
  announce themselves every 0.5 s instead of 3 s (seven processes starting at once sometimes
  miss one another's first announcements and then wait for the next);
- writers: a heartbeat every 0.1 s instead of 3 s, so a node that ends learns within 0.1 s that
  its readers have acknowledged its last samples (`lockstep.wait_until_delivered`);
- `ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`, with which rmw_fastrtps applies the profile
  as it is (with LOCALHOST it would add its own all-interface transport).

A `ros2` CLI on the same machine sees the graph with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`
(its initial peers are the loopback ports the run listens on). With `--network` the default
Fast DDS transports and multicast discovery on the subnet are used, and a user's own
`FASTRTPS_DEFAULT_PROFILES_FILE` is left alone. With another RMW implementation than
rmw_fastrtps the profile does not apply, and its localhost mode is used.
"""

from __future__ import annotations

import os
from pathlib import Path

PROFILE_NAME = "fastdds_loopback.xml"
#: participant ids reachable through the initial peer (rmw_fastrtps's localhost mode uses 32)
MAX_PARTICIPANTS_PER_HOST = 32
FAST_DDS_RMW = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")

LOOPBACK_PROFILE = f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- The Fast DDS participant profile of a loopback-only ACRV run (acrv_sim.engines.dds). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>acrv_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>acrv_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>{MAX_PARTICIPANTS_PER_HOST}</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="acrv_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>acrv_shm</transport_id>
          <transport_id>acrv_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="acrv_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
"""


def write_loopback_profile(directory: Path) -> Path:
    """`directory/fastdds_loopback.xml` (the loopback profile above), written if it differs."""
    path = directory / PROFILE_NAME
    if not path.exists() or path.read_text() != LOOPBACK_PROFILE:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(LOOPBACK_PROFILE)
        partial.replace(path)
    return path


def dds_environment(
    domain_id: int, network: bool, profile_dir: Path, base: dict[str, str] | None = None
) -> dict[str, str]:
    """The environment of a process on the run's domain: `base` (default os.environ) with
    ROS_DOMAIN_ID, RMW_IMPLEMENTATION (default rmw_fastrtps_cpp) and the discovery settings
    above (the loopback profile written to `profile_dir` unless `network`)."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if network:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    elif env["RMW_IMPLEMENTATION"] in FAST_DDS_RMW:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(write_loopback_profile(profile_dir).resolve())
        env.pop("ROS_STATIC_PEERS", None)  # ignored with SYSTEM_DEFAULT; the profile has the peer
    else:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env
