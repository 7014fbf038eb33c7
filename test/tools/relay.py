#!/usr/bin/env python3
"""Relay for interface tests: for each `pkg/msg/Type` argument, subscribe to /relay_in/<Type>
and republish every message, deserialized and re-serialized, on /relay_out/<Type>."""
import importlib
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy


def load_type(name: str):
    pkg, _, typ = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), typ)


class Relay(Node):
    def __init__(self, type_names):
        super().__init__("relay")
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE)
        self._keep = []
        for name in type_names:
            cls = load_type(name)
            short = name.split("/")[-1]
            pub = self.create_publisher(cls, f"/relay_out/{short}", qos)
            self._keep.append(self.create_subscription(
                cls, f"/relay_in/{short}", lambda msg, p=pub: p.publish(msg), qos))


def main():
    rclpy.init()
    node = Relay(sys.argv[1:])
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
