"""/acrv/foxglove_bridge: the run's topics, live, to Foxglove over its WebSocket protocol.

Subscribes to every acrv topic (the sensor topics too, whether the run publishes them or not:
`acrv_gnc.topics.ALL_TOPIC_TYPES`) and /clock (best effort, so a slow viewer drops samples instead
of holding back the lockstep's reliable writers) and forwards each sample's CDR bytes unchanged on
a `foxglove-sdk` WebSocket server (protocol foxglove.websocket.v1), one channel per topic with
the ros2msg schema of its type: Foxglove's plot, raw-message and state panels decode them as
they decode a ROS 2 bag. Each message's log time is its header stamp (sim time). Besides, the
derived pictures of `acrv_sim.recording.viz` (the Map panel's position, the 3-D panel's frames
and capsule), 10 times a simulated second. The server
listens on `host`:`port` (127.0.0.1:8765 by default; `./acrv run --foxglove [--foxglove-port N]`
starts this node beside the graph, not in the lockstep: nothing waits for it).
"""

from __future__ import annotations

import functools
import math
import struct
import sys
from typing import Any, ClassVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from acrv_gnc.cdr import codec_for
from acrv_gnc.message_types import message_class_for
from acrv_gnc.nodes.lockstep import declare_parameter_table, make_executor, usage_requested
from acrv_gnc.params import ParamValue
from acrv_gnc.topics import (
    ALL_TOPIC_TYPES,
    ATTITUDE_REFERENCE,
    PLANT_STATE,
    TOPIC_TYPES,
    USE_SIM_TIME,
)
from acrv_sim.recording.viz import VIZ_TOPICS, VizChannels

#: best effort, a short queue: a viewer is never a reason for the lockstep to wait
VIEWER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
#: sim-time rate of the derived pictures (a plant state decoded and drawn)
VIZ_RATE_HZ = 10.0
#: every forwarded message (std_msgs/Header first, or rosgraph_msgs/Clock) starts, after the CDR
#: encapsulation header, with a builtin_interfaces/Time: int32 sec, uint32 nanosec
_STAMP = struct.Struct("<iI")


def ros2msg_schemas() -> dict[str, str]:
    """message type -> its ros2msg schema text (the definition with its dependencies, as the
    rosbag2 MCAP storage embeds it)."""
    from acrv_sim.recording.bag import make_typestore

    store = make_typestore()
    return {
        msgtype: store.generate_msgdef(msgtype, ros_version=2)[0]
        for msgtype in sorted(set(ALL_TOPIC_TYPES.values()))
    }


class FoxgloveBridgeNode(Node):
    """Forwards every acrv topic and /clock to a Foxglove WebSocket server."""

    PARAMETERS: ClassVar[dict[str, ParamValue]] = {
        "host": "127.0.0.1",  # the address the WebSocket server listens on
        "port": 8765,  # its TCP port (0: any free one, printed at start)
    }

    @classmethod
    def parameter_defaults(cls) -> dict[str, ParamValue]:
        """What --help lists: rclpy's use_sim_time (never read here) and the node's own."""
        return {"use_sim_time": USE_SIM_TIME, **cls.PARAMETERS}

    def __init__(self) -> None:
        import foxglove

        super().__init__("foxglove_bridge", namespace="/acrv")
        values = declare_parameter_table(self, self.PARAMETERS)
        schemas = ros2msg_schemas()
        # Every channel exists before the server starts, so a client's first advertisement lists
        # them all (a channel created after a client connected raced its subscription).
        self.channels: dict[str, Any] = {}
        for topic, msgtype in ALL_TOPIC_TYPES.items():
            schema = foxglove.Schema(
                name=msgtype, encoding="ros2msg", data=schemas[msgtype].encode()
            )
            self.channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="cdr")
        # the derived pictures (acrv_sim.recording.viz), at most VIZ_RATE_HZ of sim time
        self.viz = VizChannels()
        self._state_codec = codec_for(message_class_for(TOPIC_TYPES[PLANT_STATE]))
        self._reference_codec = codec_for(message_class_for(TOPIC_TYPES[ATTITUDE_REFERENCE]))
        self._reference_orientation: Any = None
        self._next_viz_time_s = -math.inf
        self.server = foxglove.start_server(
            name="acrv", host=str(values["host"]), port=int(values["port"])
        )
        for topic, msgtype in ALL_TOPIC_TYPES.items():
            self.create_subscription(
                message_class_for(msgtype),
                topic,
                functools.partial(self._forward, topic, self.channels[topic]),
                VIEWER_QOS,
                raw=True,
            )
        print(
            f"foxglove bridge: ws://{values['host']}:{self.server.port} "
            f"({len(self.channels)} channels and {len(VIZ_TOPICS)} derived)",
            flush=True,
        )

    def _forward(self, topic: str, channel: Any, raw: bytes) -> None:
        sec, nanosec = _STAMP.unpack_from(raw, 4)
        channel.log(raw, log_time=sec * 1_000_000_000 + nanosec)
        if topic == ATTITUDE_REFERENCE:
            self._reference_orientation = self._reference_codec.decode(raw)["orientation"]
        elif topic == PLANT_STATE and sec + nanosec * 1e-9 >= self._next_viz_time_s:
            state = self._state_codec.decode(raw)
            self._next_viz_time_s = float(state["time_s"]) + 1.0 / VIZ_RATE_HZ - 1e-9
            self.viz.log(state, self._reference_orientation)

    def close(self) -> None:
        self.server.stop()


def main(argv: list[str] | None = None) -> int:
    args = list(argv) if argv is not None else sys.argv
    if usage_requested(args, __doc__, FoxgloveBridgeNode.parameter_defaults()):
        return 0
    rclpy.init(args=args)
    node: FoxgloveBridgeNode | None = None
    try:
        node = FoxgloveBridgeNode()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
