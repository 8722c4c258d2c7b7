"""schemathesis against the API's own OpenAPI schema: no input makes a 5xx.

The schema is loaded from the app in-process (ASGI): schemathesis 4.32's lazy pytest fixture
uses a pytest attribute that pytest 9 removed, and its eager form needs the app at import.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error

from studio.api import create_app
from studio.robot.control import RobotControl
from studio.service import Studio
from studio.sites import SitePolicy
from tests.studio.api.conftest import library_copy
from tests.studio.patience import patient_robot

_LIBRARY = tempfile.TemporaryDirectory(prefix="ixi-schema-library-")
_STUDIO = Studio(library_copy(Path(_LIBRARY.name)))
# Not a lost-link test: a link starved on a loaded machine must not turn the robot routes 503.
_ROBOT = patient_robot(_STUDIO)
# schemathesis's ASGI client calls itself "testserver": a Host the studio serves only when
# told to, as `ixi-studio serve --allow-host` does.
APP = create_app(_STUDIO, robot=_ROBOT, sites=SitePolicy.for_bind("127.0.0.1", ["testserver"]))
# The event streams never end by themselves: each has its own test.
SCHEMA = (
    schemathesis.openapi.from_asgi("/openapi.json", APP)
    .exclude(path="/api/events")
    .exclude(path="/api/robot/telemetry")
)


@pytest.fixture(scope="module", autouse=True)
def robot() -> Iterator[RobotControl]:
    """The twin, connected for the whole module (the ASGI transport runs no lifespan)."""
    _ROBOT.start()
    yield _ROBOT
    _ROBOT.close()


@SCHEMA.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_input_makes_a_server_error(case: Any, table_cache: Path) -> None:
    # table_cache puts the thesis table in the user cache: without it /api/workspace answers
    # 503 (by design, while the table builds), which this test would count as a server error.
    response = case.call_and_validate(checks=[not_a_server_error])
    # A 403 would mean the site guard refused the test client, and nothing else was tested.
    assert response.status_code != 403, response.text
