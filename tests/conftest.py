"""Shared fixtures: the reference geometry."""

from __future__ import annotations

import pytest

from engine import Geometry


@pytest.fixture(scope="session")
def geometry() -> Geometry:
    return Geometry.default()
