"""The API against hostile bodies and headers, over a real uvicorn server: 4xx that say what is
wrong, bounded answers, and a library nothing refused can change."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

import httpx
import pytest

from studio.store import LOCK_STRIPES, MotionNotFoundError
from tests.studio import http
from tests.studio.api.conftest import LIBRARY, Served
from tests.studio.patience import HANG_S

JSON = {"content-type": "application/json"}


def _doc(name: str = "nod-yes") -> dict[str, Any]:
    data: dict[str, Any] = json.loads((LIBRARY / f"{name}.json").read_text())
    return data


def _put_text(served: Served, name: str, text: str | bytes, **headers: str) -> httpx.Response:
    return http.put(f"{served.url}/api/motions/{name}", content=text, headers=JSON | headers)


def _library(served: Served) -> dict[str, str]:
    store = served.studio.store
    return {name: store.get(name).sha256 for name in store.names()}


def _strict(answer: httpx.Response) -> dict[str, Any]:
    """The answer's JSON, read as strictly as the studio reads (no NaN)."""

    def refuse(constant: str) -> None:
        raise AssertionError(f"the answer holds {constant}")

    value: dict[str, Any] = json.loads(answer.content, parse_constant=refuse)
    return value


@pytest.mark.parametrize("number", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers_get_422_naming_the_field(served: Served, number: str) -> None:
    text = json.dumps(_doc()).replace('"x_mm": 0.0', f'"x_mm": {number}', 1)
    assert number in text
    answer = _put_text(served, "nan", text)
    assert answer.status_code == 422
    assert "x_mm" in _strict(answer)["detail"] and "finite" in _strict(answer)["detail"]
    play = http.post(f"{served.url}/api/robot/play", content=f'{{"name":{number},"sha256":"x"}}',
                     headers=JSON)  # fmt: skip
    assert play.status_code == 422
    assert _strict(play)["detail"].startswith("name:")
    assert "nan" not in _library(served)


def test_a_large_invalid_body_is_refused_with_a_bounded_answer(served: Served) -> None:
    doc = _doc() | {"keyframes": [0] * 1_000_000}
    text = json.dumps(doc)
    assert len(text) > 2_000_000
    answer = _put_text(served, "huge", text)
    assert answer.status_code == 422
    assert len(answer.content) < 4096
    assert "1,000,000" in _strict(answer)["detail"]
    # Many problems: the first ones listed, the rest counted, nothing echoed.
    doc = _doc() | {"keyframes": [[1] * 20] * 9_000}
    answer = _put_text(served, "many", json.dumps(doc))
    body = _strict(answer)
    assert answer.status_code == 422 and len(answer.content) < 8192
    assert body["detail"].startswith("keyframes[0] must be a JSON object, not a list")
    assert "8999 more" in body["detail"]


def test_other_requests_are_served_while_large_bodies_are_read(served: Served) -> None:
    text = json.dumps(_doc() | {"keyframes": [0] * 1_000_000})
    answers: list[int] = []
    threads = [
        threading.Thread(target=lambda: answers.append(_put_text(served, "x", text).status_code))
        for _ in range(4)
    ]
    for thread in threads:
        thread.start()
    health = [http.get(f"{served.url}/api/health").status_code for _ in range(20)]
    for thread in threads:
        thread.join()
    assert health == [200] * 20 and answers == [422] * 4


def test_small_routes_take_small_bodies(served: Served) -> None:
    padded = json.dumps({"name": "nod-yes", "sha256": "0" * 64, "pad": "x" * 70_000})
    answer = http.post(f"{served.url}/api/robot/play", content=padded, headers=JSON)
    assert answer.status_code == 413 and "65,536" in answer.json()["detail"]


def test_a_key_given_twice_is_refused_as_in_files(served: Served) -> None:
    twice = '"format": "ixi-motion/1", "format": "ixi-motion/2"'
    text = json.dumps(_doc()).replace('"format": "ixi-motion/2"', twice)
    assert text.count('"format"') == 2
    answer = _put_text(served, "twice", text)
    assert answer.status_code == 422 and "appears twice" in answer.json()["detail"]
    assert '"format"' in answer.json()["detail"]
    assert "twice" not in _library(served)


@pytest.mark.parametrize(
    ("body", "problem"),
    [
        (b'{"name": "a"', "not valid JSON"),
        (b"\xff\xfe", "not UTF-8"),
        (b"[" * 100_000, "nested too deeply"),
        (b"1" * 5000, "digits"),
        (b'{"description": "\\ud800"}', "surrogate"),
    ],
)
def test_unreadable_bodies_get_422_saying_why(served: Served, body: bytes, problem: str) -> None:
    answer = _put_text(served, "unreadable", body)
    assert answer.status_code == 422 and problem in answer.json()["detail"]


def test_a_body_that_is_not_declared_json_gets_415(served: Served) -> None:
    text = json.dumps(_doc())
    for content_type in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data"):
        answer = _put_text(served, "plain", text, **{"content-type": content_type})
        assert answer.status_code == 415
        assert "application/json" in answer.json()["detail"]
        assert content_type in answer.json()["detail"]
    typed = {"content-type": "application/json; charset=utf-8"}
    assert _put_text(served, "typed", text, **typed).status_code == 201
    assert "plain" not in _library(served)


def test_a_malformed_if_match_says_so(served: Served) -> None:
    url = f"{served.url}/api/motions/fresh"
    answer = http.put(url, json=_doc(), headers={"If-Match": "garbage"})
    assert answer.status_code == 422 and "If-Match" in answer.json()["detail"]
    named = http.put(url, json=_doc(), headers={"If-Match": '"' + "a" * 64 + '"'})
    assert named.status_code == 409 and "does not exist" in named.json()["detail"]
    assert http.put(url, json=_doc(), headers={"If-Match": "*"}).status_code == 409
    assert http.put(url, json=_doc()).status_code == 201
    assert http.put(url, json=_doc(), headers={"If-Match": "*"}).status_code == 200
    created = http.put(url, json=_doc(), params={"base_sha256": ""})
    assert created.status_code == 409 and "already exists" in created.json()["detail"]


def test_refused_deletes_leave_nothing_behind(served: Served) -> None:
    with httpx.Client(base_url=served.url, timeout=HANG_S) as client:
        for i in range(200):
            assert client.delete(f"/api/motions/ghost-{i}").status_code == 404
        for i in range(5):
            assert client.put(f"/api/motions/real-{i}", json=_doc()).status_code == 201
            assert client.delete(f"/api/motions/real-{i}").status_code == 204
    store = served.studio.store
    for i in range(2000):
        with pytest.raises(MotionNotFoundError):
            store.delete(f"phantom-{i}")
        with store._locked(f"writer-{i}"):  # what every save of a new name takes
            pass
    locks = Path(store.folder) / ".locks"
    assert 0 < len(list(locks.iterdir())) <= LOCK_STRIPES


@pytest.mark.parametrize("name", ["CON", "con", "Nul", "COM1", "lpt9", "AUX", "PRN"])
def test_windows_device_names_are_refused(served: Served, name: str) -> None:
    answer = http.put(f"{served.url}/api/motions/{name}", json=_doc())
    assert answer.status_code == 422 and "device name" in answer.json()["detail"]


def test_names_that_differ_only_in_case_collide(served: Served) -> None:
    assert http.put(f"{served.url}/api/motions/Wave", json=_doc()).status_code == 201
    answer = http.put(f"{served.url}/api/motions/wave", json=_doc())
    assert answer.status_code == 409 and "'Wave'" in answer.json()["detail"]
    assert http.put(f"{served.url}/api/motions/Wave", json=_doc()).status_code == 200
    assert "wave" not in _library(served)
