"""Fixtures shared by the package tests: the default scenario and its robot model (hrc_prm,
the one source of truth for both), loaded once per test run."""
import pytest


@pytest.fixture(scope="session")
def scenario():
    from hrc_prm.scenario import load_scenario
    return load_scenario("default")


@pytest.fixture(scope="session")
def robot(scenario):
    from hrc_prm.robot import RobotModel
    return RobotModel.for_scenario(scenario)
