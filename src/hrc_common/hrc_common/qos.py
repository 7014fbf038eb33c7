"""The QoS profiles of hrc's topics (rclpy imported when a profile is made)."""
from __future__ import annotations


def reliable(depth: int = 10, latched: bool = False):
    """Reliable, keep last `depth`; `latched`: transient local (late joiners get the last)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def sensor_data(depth: int = 10):
    """Best effort, volatile: for subscriptions to high-rate inputs (joint states, hand
    points), so that a best-effort source (a robot driver, most bag players) connects too; a
    reliable publisher matches it as well."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
