"""Fixtures for the integration tests in test/: an isolated ROS graph per test."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from harness import RosGraph, print_logs  # noqa: E402


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)


@pytest.fixture
def ros_graph(request, tmp_path):
    """A RosGraph whose processes are stopped after the test; their logs print on failure."""
    graph = RosGraph(tmp_path / "logs")
    try:
        yield graph
    finally:
        failed = any(getattr(request.node, f"rep_{w}", None) is not None
                     and getattr(request.node, f"rep_{w}").failed for w in ("setup", "call"))
        graph.stop_all()
        if failed:
            print_logs(graph)
