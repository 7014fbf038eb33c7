"""/diagnostics helpers shared by the nodes."""
from __future__ import annotations

from typing import Any, Mapping


def key_values(pairs: Mapping[str, Any]):
    """diagnostic_msgs/KeyValue list of `pairs` (values as strings)."""
    from diagnostic_msgs.msg import KeyValue
    return [KeyValue(key=str(k), value=str(v)) for k, v in pairs.items()]
