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
(its initial peers are the loopback ports the run listens on). With `--network` alone the
default Fast DDS transports and multicast discovery on the subnet are used, and a user's own
`FASTRTPS_DEFAULT_PROFILES_FILE` is left alone. With `--network` and `--interface ADDR` and/or
`--peers HOST,...` (processor-in-the-loop across hosts) the run writes `fastdds_network.xml`
(:func:`network_profile`):

- `--interface ADDR`: one UDPv4 transport on that address only (an interface allow-list, the
  discovery traffic on it too) and no shared memory, so every sample crosses the interface
  that was chosen, between hosts and on one host alike;
- `--peers HOST,...`: unicast discovery to those hosts (initial peers, participant ids 0..31
  on each), where multicast is blocked or absent;
- a participant that stops announcing itself (killed, link down) leaves the graph after
  NETWORK_LEASE_DURATION_S instead of Fast DDS's 20 s, so the plant can name who is gone.

With another RMW implementation than rmw_fastrtps the profiles do not apply, and its
localhost (or subnet) mode is used.
"""

from __future__ import annotations

import ipaddress
import os
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from acrv_sim.errors import UsageError

PROFILE_NAME = "fastdds_loopback.xml"
NETWORK_PROFILE_NAME = "fastdds_network.xml"
#: seconds a participant that stopped announcing itself stays in the graph (network profile)
NETWORK_LEASE_DURATION_S = 8
#: participant ids reachable through the initial peer (rmw_fastrtps's localhost mode uses 32)
MAX_PARTICIPANTS_PER_HOST = 32
FAST_DDS_RMW = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")

#: the writers of every profile: a heartbeat every 0.1 s instead of 3 s (see above)
WRITER_PROFILE = """    <data_writer profile_name="acrv_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
"""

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
{WRITER_PROFILE}  </profiles>
</dds>
"""


def _write_profile(path: Path, text: str) -> Path:
    """`path` holding `text`, written (atomically) if it differs."""
    if not path.exists() or path.read_text() != text:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(text)
        partial.replace(path)
    return path


def write_loopback_profile(directory: Path) -> Path:
    """`directory/fastdds_loopback.xml` (the loopback profile above), written if it differs."""
    return _write_profile(directory / PROFILE_NAME, LOOPBACK_PROFILE)


def _locators(addresses: tuple[str, ...], indent: str) -> str:
    return "\n".join(
        f"{indent}<locator><udpv4><address>{a}</address></udpv4></locator>" for a in addresses
    )


@dataclass(frozen=True)
class NetworkSettings:
    """Where a `--network` run's DDS traffic goes: `interface` (an IPv4 address of this host,
    or None: every interface) and `peers` (IPv4 addresses for unicast discovery)."""

    interface: str | None = None
    peers: tuple[str, ...] = ()

    @property
    def needs_profile(self) -> bool:
        return self.interface is not None or bool(self.peers)

    def describe(self) -> str:
        """One line for the logs: what the run's DDS listens on and whom it asks."""
        where = f"interface {self.interface} (UDPv4 only)" if self.interface else "every interface"
        peers = (
            f"unicast discovery to {', '.join(self.peers)}" if self.peers else "multicast discovery"
        )
        return f"{where}, {peers}"


def network_profile(settings: NetworkSettings) -> str:
    """The Fast DDS participant profile of a `--network` run with --interface / --peers."""
    peers = settings.peers + (
        (settings.interface,) if settings.interface and settings.peers else ()
    )
    transports = []
    if settings.interface is None:
        transports.append("acrv_shm")
        shm = """      <transport_descriptor>
        <transport_id>acrv_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
"""
    else:
        shm = ""
    allow = (
        f"""        <interfaceWhiteList>
          <address>{settings.interface}</address>
        </interfaceWhiteList>
"""
        if settings.interface
        else ""
    )
    transports.append("acrv_udp")
    metatraffic = (
        f"""          <metatrafficUnicastLocatorList>
{_locators((settings.interface,), "            ")}
          </metatrafficUnicastLocatorList>
"""
        if settings.interface
        else ""
    )
    initial = (
        f"""          <initialPeersList>
{_locators(peers, "            ")}
          </initialPeersList>
"""
        if peers
        else ""
    )
    user = "\n".join(f"          <transport_id>{t}</transport_id>" for t in transports)
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- The Fast DDS participant profile of a networked ACRV run (acrv_sim.engines.dds):
     {settings.describe()}. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
{shm}      <transport_descriptor>
        <transport_id>acrv_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>{MAX_PARTICIPANTS_PER_HOST}</maxInitialPeersRange>
{allow}      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="acrv_network" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>{NETWORK_LEASE_DURATION_S}</sec>
              <nanosec>0</nanosec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
{metatraffic}{initial}        </builtin>
        <userTransports>
{user}
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
{WRITER_PROFILE}  </profiles>
</dds>
"""


def dds_environment(
    domain_id: int,
    network: bool,
    profile_dir: Path,
    base: dict[str, str] | None = None,
    settings: NetworkSettings = NetworkSettings(),
) -> dict[str, str]:
    """The environment of a process on the run's domain: `base` (default os.environ) with
    ROS_DOMAIN_ID, RMW_IMPLEMENTATION (default rmw_fastrtps_cpp) and the discovery settings
    above (the loopback profile written to `profile_dir` unless `network`; the network profile
    there if `network` with an interface or peers)."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    fast_dds = env["RMW_IMPLEMENTATION"] in FAST_DDS_RMW
    if network and settings.needs_profile and fast_dds:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
        path = _write_profile(profile_dir / NETWORK_PROFILE_NAME, network_profile(settings))
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path.resolve())
        env.pop("ROS_STATIC_PEERS", None)
    elif network:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
        if settings.peers:
            env["ROS_STATIC_PEERS"] = ";".join(settings.peers)
    elif fast_dds:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(write_loopback_profile(profile_dir).resolve())
        env.pop("ROS_STATIC_PEERS", None)  # ignored with SYSTEM_DEFAULT; the profile has the peer
    else:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def parse_interface(text: str) -> str:
    """--interface: an IPv4 address assigned to this host (ValueError: why not)."""
    try:
        address = str(ipaddress.IPv4Address(text.strip()))
    except ValueError:
        raise ValueError("not an IPv4 address; expected one of this host's (ip -4 addr)") from None
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind((address, 0))
        except OSError:
            raise ValueError(
                "not an address of this host; expected one of its interfaces' (ip -4 addr)"
            ) from None
    return address


def parse_peers(text: str) -> tuple[str, ...]:
    """--peers: comma-separated host names or IPv4 addresses, resolved to addresses."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise ValueError("empty; expected HOST[,HOST...] (names or IPv4 addresses)")
    out = []
    for name in names:
        try:
            out.append(str(ipaddress.IPv4Address(name)))
            continue
        except ValueError:
            pass
        try:
            out.append(socket.gethostbyname(name))
        except OSError:
            where = f"{name}: " if len(names) > 1 else ""
            raise ValueError(f"{where}no IPv4 address for this host name") from None
    return tuple(dict.fromkeys(out))


# -- the command-line options (./acrv run and ./acrv node) ------------------------------------


def add_network_arguments(parser: Any) -> None:
    """--network, --interface and --peers (./acrv run and ./acrv node)."""
    parser.add_argument(
        "--network", action="store_true", help="allow DDS discovery beyond localhost"
    )
    parser.add_argument(
        "--interface",
        metavar="ADDR",
        help=(
            "with --network: the IPv4 address of the interface DDS uses (UDPv4 on it only, no "
            "shared memory), written into the run's Fast DDS profile"
        ),
    )
    parser.add_argument(
        "--peers",
        metavar="HOST,...",
        help="with --network: hosts for unicast discovery (where multicast is blocked)",
    )


def validate_network_args(args: Any) -> NetworkSettings:
    """--interface and --peers, which need --network; their settings (UsageError if bad)."""
    for option in ("interface", "peers"):
        value = getattr(args, option, None)
        if value is not None and not args.network:
            msg = f"--{option}: {value}: needs --network (without it DDS stays on loopback)"
            raise UsageError(msg)
    interface = peers = None
    try:
        if args.interface is not None:
            interface = parse_interface(args.interface)
    except ValueError as error:
        raise UsageError(f"--interface: {args.interface}: {error}") from None
    try:
        if args.peers is not None:
            peers = parse_peers(args.peers)
    except ValueError as error:
        raise UsageError(f"--peers: {args.peers}: {error}") from None
    return NetworkSettings(interface=interface, peers=peers or ())
