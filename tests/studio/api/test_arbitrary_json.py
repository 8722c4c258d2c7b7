"""Arbitrary JSON, and arbitrary bytes, at every route that takes a body: never a 5xx, and the
library is left exactly as it was (a real uvicorn server, with the embedded twin connected)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from studio.api import create_app
from studio.service import Studio
from tests.studio.api.conftest import library_copy
from tests.studio.patience import HANG_S, patient_robot
from tests.support.servers import serve

ROUTES = (
    ("PUT", "/api/motions/nod-yes"),
    ("PUT", "/api/motions/brand-new"),
    ("POST", "/api/motions/nod-yes/review"),
    ("POST", "/api/motions/shake-no/retime"),
    ("POST", "/api/robot/play"),
    ("POST", "/api/robot/stop"),
    ("POST", "/api/robot/estop"),
    ("DELETE", "/api/motions/no-such-motion"),
)
"""Every route that reads a body or changes state, with names that exist where the route needs
one (`/api/robot/connect` and `/disconnect` are left out: a body that names a URL would take the
twin away from the routes after it)."""

_KEYS = st.sampled_from(
    ["format", "name", "sha256", "keyframes", "t_s", "x_mm", "loop", "url", "description"]
)
_SCALARS = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
    | st.sampled_from(["ixi-motion/1", "nod-yes", "0" * 64, "cubic", "twin"])
)
JSON_VALUES = st.recursive(
    _SCALARS,
    lambda inner: (
        st.lists(inner, max_size=6)
        | st.dictionaries(_KEYS | st.text(max_size=8), inner, max_size=6)
    ),
    max_leaves=30,
)
"""JSON values, with the keys and values the routes know mixed in so that some bodies get
past the first check."""


@pytest.fixture(scope="module")
def served_robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Studio]]:
    library = library_copy(tmp_path_factory.mktemp("arbitrary") / "library")
    studio = Studio(library)
    robot = patient_robot(studio)
    with serve(create_app(studio, robot=robot)) as url:
        yield url, studio


def _library(studio: Studio) -> dict[str, str]:
    return {name: studio.store.get(name).sha256 for name in studio.store.names()}


def _send_everywhere(url: str, body: bytes) -> list[tuple[str, str, int]]:
    answers = []
    with httpx.Client(base_url=url, timeout=HANG_S) as client:
        for method, path in ROUTES:
            answer = client.request(
                method, path, content=body, headers={"content-type": "application/json"}
            )
            answers.append((method, path, answer.status_code))
    return answers


def _text(value: Any) -> bytes:
    """JSON text as a sender might write it: NaN and Infinity included."""
    return json.dumps(value, allow_nan=True).encode()


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(value=JSON_VALUES)
# The bodies that made the service answer 500 before: always among those sent.
@example(value={"name": float("nan"), "sha256": "x"})
@example(value={"format": "ixi-motion/1", "name": "x", "keyframes": [{"x_mm": float("inf")}]})
@example(value={"name": 1e308 * 10, "sha256": [float("-inf")]})
def test_arbitrary_json_makes_no_server_error(served_robot: tuple[str, Studio], value: Any) -> None:
    url, studio = served_robot
    before = _library(studio)
    answers = _send_everywhere(url, _text(value))
    assert [a for a in answers if a[2] >= 500] == []
    assert _library(studio) == before


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(body=st.binary(max_size=64) | JSON_VALUES.map(_text).map(lambda b: b[: len(b) // 2]))
def test_arbitrary_bytes_make_no_server_error(
    served_robot: tuple[str, Studio], body: bytes
) -> None:
    url, studio = served_robot
    before = _library(studio)
    answers = _send_everywhere(url, body)
    assert [a for a in answers if a[2] >= 500] == []
    assert _library(studio) == before
