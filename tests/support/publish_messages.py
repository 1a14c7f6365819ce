"""Test helper process: publish one fully populated instance of every acrv_msgs type.

Each goes to /test/<TypeName> with reliable, transient-local QoS, so a subscriber in another
process that joins later still receives it. Exits after `seconds` (argv[1]).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from acrv_gnc.topics import ACRV_MESSAGE_TYPES
from support.messages import filled_message, message_class

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def main() -> None:
    seconds = float(sys.argv[1])
    rclpy.init()
    try:
        node = rclpy.create_node("acrv_test_publisher")
        publishers = []
        for name in ACRV_MESSAGE_TYPES:
            cls = message_class(f"acrv_msgs/msg/{name}")
            publisher = node.create_publisher(cls, f"/test/{name}", LATCHED)
            publisher.publish(filled_message(cls))
            publishers.append(publisher)
        print("published", flush=True)
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
