"""Every hrc_msgs type crosses a process boundary (deserialized and re-serialized by a relay
process) and arrives with every field value intact."""
from __future__ import annotations

import array
import importlib
import random
import sys
from pathlib import Path

import pytest

from harness import reliable

HRC_TYPES = ["SceneObject", "Scene", "GoalBelief", "TaskStatus", "PlannerStatus",
             "SafetyEvent", "HumanGoal"]
RELAY = Path(__file__).resolve().parent / "tools" / "relay.py"

_SCALARS = {
    "double": lambda r: r.uniform(-1e3, 1e3), "float": lambda r: float(r.randint(-1000, 1000)) / 8,
    "boolean": lambda r: True, "string": lambda r: f"id_{r.randint(0, 10**6)}",
    "uint8": lambda r: r.randint(0, 255), "int8": lambda r: r.randint(-128, 127),
    "uint16": lambda r: r.randint(0, 65535), "int16": lambda r: r.randint(-32768, 32767),
    "uint32": lambda r: r.randint(0, 2**32 - 1), "int32": lambda r: r.randint(-2**31, 2**31 - 1),
    "uint64": lambda r: r.randint(0, 2**64 - 1), "int64": lambda r: r.randint(-2**63, 2**63 - 1),
}


def _msg_class(type_name: str):
    pkg, typ = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), typ)


def fill(msg, rng: random.Random):
    """Give every field of `msg` a random non-default value, recursively."""
    for field, ftype in msg.get_fields_and_field_types().items():
        if ftype.startswith("sequence<"):
            inner = ftype[len("sequence<"):-1]
            n = rng.randint(1, 4)
            if inner in _SCALARS:
                values = [_SCALARS[inner](rng) for _ in range(n)]
            else:
                values = [fill(_msg_class(inner)(), rng) for _ in range(n)]
            setattr(msg, field, values)
        elif ftype in _SCALARS:
            setattr(msg, field, _SCALARS[ftype](rng))
        elif ftype == "builtin_interfaces/Time":
            setattr(msg, field, _msg_class(ftype)(sec=rng.randint(0, 2**31 - 1),
                                                  nanosec=rng.randint(0, 999_999_999)))
        else:
            setattr(msg, field, fill(_msg_class(ftype)(), rng))
    return msg


def _normalise(value):
    """Compare arrays and lists alike (float64[] arrives as array.array)."""
    if isinstance(value, (array.array, tuple)):
        return list(value)
    return value


def assert_same(sent, received, path="msg"):
    for field in sent.get_fields_and_field_types():
        a, b = _normalise(getattr(sent, field)), _normalise(getattr(received, field))
        if hasattr(a, "get_fields_and_field_types"):
            assert_same(a, b, f"{path}.{field}")
        elif isinstance(a, list) and a and hasattr(a[0], "get_fields_and_field_types"):
            assert len(a) == len(b), f"{path}.{field}: length {len(b)} != {len(a)}"
            for i, (x, y) in enumerate(zip(a, b)):
                assert_same(x, y, f"{path}.{field}[{i}]")
        else:
            assert a == b, f"{path}.{field}: sent {a!r}, received {b!r}"


def test_fill_sets_every_field_to_a_non_default_value():
    """Guard for the test itself: a filled message differs from a default one in each field."""
    rng = random.Random(1)
    for name in HRC_TYPES:
        cls = _msg_class(f"hrc_msgs/{name}")
        filled, default = fill(cls(), rng), cls()
        for field in cls.get_fields_and_field_types():
            assert _normalise(getattr(filled, field)) != _normalise(getattr(default, field)), \
                f"{name}.{field} kept its default"


def test_every_hrc_msgs_type_crosses_a_process_boundary(ros_graph):
    g = ros_graph
    g.start("relay", [sys.executable, str(RELAY)] + [f"hrc_msgs/msg/{t}" for t in HRC_TYPES])
    rng = random.Random(42)
    collectors, publishers, sent = {}, {}, {}
    for name in HRC_TYPES:
        cls = _msg_class(f"hrc_msgs/{name}")
        collectors[name] = g.collect(f"/relay_out/{name}", cls, reliable())
        publishers[name] = g.publisher(f"/relay_in/{name}", cls, reliable())
        sent[name] = [fill(cls(), rng) for _ in range(3)]
    for name in HRC_TYPES:
        g.wait_for_subscriber(f"/relay_in/{name}", timeout=20.0)
        g.wait_for_topic(f"/relay_out/{name}", timeout=20.0)
        # Our subscription must be matched too before we publish, or the first message is lost.
        assert g.wait_until(lambda n=name: publishers[n].get_subscription_count() >= 1, 20.0)
    for name in HRC_TYPES:
        for msg in sent[name]:
            publishers[name].publish(msg)
    for name in HRC_TYPES:
        received = collectors[name].wait_for(count=len(sent[name]), timeout=20.0)
        assert len(received) == len(sent[name]), name
        for s, r in zip(sent[name], received):
            assert_same(s, r, name)
