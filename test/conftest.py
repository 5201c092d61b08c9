"""Shared fixtures: the packaged paper scenario and a short closed-loop runner."""

from __future__ import annotations

import pytest

from auv_ftc_ros.offline import OfflineRun, configure, run_offline
from auv_ftc_ros.scenario import Scenario


@pytest.fixture(scope="session")
def paper() -> Scenario:
    return Scenario.load("paper")


def run_scenario(scenario: Scenario, *sets: str, **kw: object) -> OfflineRun:
    """Run ``scenario`` offline with CLI-style choices."""
    return run_offline(configure(scenario, overrides=sets, **kw))  # type: ignore[arg-type]
