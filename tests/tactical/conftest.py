"""Fixtures of the tactical tests: the paper's network and a straight route."""

from __future__ import annotations

import pytest

from deconflict.airspace import Network, load_scenario
from tests.factories import xy_network


@pytest.fixture(scope="session")
def paper_net() -> Network:
    """icm-paper-v1: U and D merge at N_1, the merged flow crosses C at N_2."""
    return load_scenario("icm-paper-v1")


@pytest.fixture(scope="session")
def straight_net() -> Network:
    """One straight 20 km route R, west to east."""
    return xy_network({"A": (0.0, 0.0), "B": (20_000.0, 0.0)}, {"R": ["A", "B"]})
