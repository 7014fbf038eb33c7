"""Helpers for the recording / replay integration tests (test/test_record_*.py, test_replay_*.py)."""
from __future__ import annotations

import time
from pathlib import Path

import yaml


def metadata_counts(bag_dir: Path) -> dict[str, int]:
    """Per-topic message counts of a bag's metadata.yaml ({} while it is missing or partial)."""
    try:
        info = yaml.safe_load((Path(bag_dir) / "metadata.yaml").read_text())
        return {t["topic_metadata"]["name"]: int(t["message_count"])
                for t in info["rosbag2_bagfile_information"]["topics_with_message_count"]}
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return {}


def wait_for_counts(graph, bag_dir: Path, expected: dict[str, int], timeout: float = 20.0) -> dict:
    """Wait (deadline) until the recorder's periodic metadata.yaml shows the expected counts."""
    ok = graph.wait_until(
        lambda: all(metadata_counts(bag_dir).get(t, 0) >= n for t, n in expected.items()),
        timeout, period=0.05)
    got = metadata_counts(bag_dir)
    if not ok:
        raise TimeoutError(f"recorder counts {got} did not reach {expected} within {timeout} s"
                           f"{graph.describe_processes()}")
    return got


def wait_for_recording(graph, topics, timeout: float = 20.0, publishers=()) -> None:
    """Wait until the recorder has subscribed to every topic and, for each of `publishers`,
    the subscription has matched it (seeing the subscriber in the graph comes first: a
    volatile message published in between is lost)."""
    for t in topics:
        graph.wait_for_subscriber(t, timeout=timeout)
    for pub in publishers:
        if not graph.wait_until(lambda: pub.get_subscription_count() >= 1, timeout):
            raise TimeoutError(f"{pub.topic_name}: no matched subscription within {timeout} s"
                               f"{graph.describe_processes()}")


def paced(n: int, period: float):
    """Yield 0..n-1 at about `period` s apart (publishing pace, not a wait for a condition)."""
    t0 = time.monotonic()
    for i in range(n):
        delay = t0 + i * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        yield i
