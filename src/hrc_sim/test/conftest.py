"""Fixtures the hrc_sim core tests share: the default scenario and its robot model (hrc_prm,
the one source of truth), loaded once per test session."""
import pytest

from hrc_prm.robot import RobotModel
from hrc_prm.scenario import load_scenario


@pytest.fixture(scope="session")
def scenario():
    return load_scenario("default")


@pytest.fixture(scope="session")
def robot(scenario):
    return RobotModel.for_scenario(scenario)
