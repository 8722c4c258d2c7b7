"""The REST API over a real uvicorn server: library, reviews, conflicts, bad input, token."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

import pytest

from studio.motion_file import load_motion
from tests.studio import http
from tests.studio.api.conftest import LIBRARY, Served, make_app
from tests.support.servers import serve


def _doc(name: str = "nod-yes") -> dict[str, Any]:
    data: dict[str, Any] = json.loads((LIBRARY / f"{name}.json").read_text())
    return data


def test_health_and_info(served: Served) -> None:
    assert http.get(f"{served.url}/api/health").json() == {"status": "ok"}
    info = http.get(f"{served.url}/api/info").json()
    assert info["profile"]["fingerprint"] == served.studio.geometry.fingerprint()
    assert info["library"]["motions"] == 3 and info["robot"] is None
    assert info["workspace_table"]["state"] in ("absent", "building", "ready")


def test_the_library_lists_every_motion_with_its_verdict(served: Served) -> None:
    entries = http.get(f"{served.url}/api/motions").json()
    assert [e["name"] for e in entries] == ["breathing-idle", "nod-yes", "shake-no"]
    assert all(e["approved"] and e["warnings"] == 0 for e in entries)
    nod = next(e for e in entries if e["name"] == "nod-yes")
    assert nod["sha256"] == load_motion(LIBRARY / "nod-yes.json").sha256()
    assert nod["reviewed_at_s"] is not None
    assert next(e for e in entries if e["name"] == "breathing-idle")["loop"] is True


def test_get_returns_the_document_and_its_hash(served: Served) -> None:
    got = http.get(f"{served.url}/api/motions/nod-yes")
    assert got.status_code == 200
    assert got.json() == _doc()
    assert got.headers["etag"] == f'"{load_motion(LIBRARY / "nod-yes.json").sha256()}"'
    missing = http.get(f"{served.url}/api/motions/no-such")
    assert missing.status_code == 404 and "no-such" in missing.json()["detail"]


def test_saves_follow_optimistic_concurrency(served: Served) -> None:
    url = f"{served.url}/api/motions/copy"
    created = http.put(url, json=_doc())
    assert created.status_code == 201 and created.json()["created"] is True
    first = created.json()["sha256"]
    edited = _doc()
    edited["keyframes"][1]["z_mm"] = 0.5
    second = http.put(url, json=edited, headers={"If-Match": f'"{first}"'})
    assert second.status_code == 200
    edited["keyframes"][1]["z_mm"] = 0.25
    stale = http.put(url, json=edited, headers={"If-Match": f'"{first}"'})
    assert stale.status_code == 409
    assert stale.json()["current_sha256"] == second.json()["sha256"]
    assert http.put(url, json=edited, params={"base_sha256": ""}).status_code == 409
    # The file holds the winner; its name field is the path's.
    assert http.get(url).json()["keyframes"][1]["z_mm"] == 0.5
    assert http.get(url).json()["name"] == "copy"


def test_concurrent_saves_from_one_version_let_one_win(served: Served) -> None:
    url = f"{served.url}/api/motions/nod-yes"
    base = http.get(url).headers["etag"]
    codes: list[int] = []

    def save(z_mm: float) -> None:
        doc = _doc()
        doc["keyframes"][1]["z_mm"] = z_mm
        codes.append(http.put(url, json=doc, headers={"If-Match": base}).status_code)

    # Values no version had: a save equal to the base version would rightly succeed too.
    threads = [threading.Thread(target=save, args=(0.0123 * i,)) for i in range(1, 7)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(codes) == [200] + [409] * 5


def test_delete(served: Served) -> None:
    url = f"{served.url}/api/motions/shake-no"
    assert http.delete(url, headers={"If-Match": '"' + "0" * 64 + '"'}).status_code == 409
    assert http.delete(url).status_code == 204
    assert http.get(url).status_code == 404
    assert http.delete(url).status_code == 404


def test_an_invalid_body_gets_422_with_the_field_and_the_limit(served: Served) -> None:
    doc = _doc()
    doc["keyframes"][2]["t_s"] = doc["keyframes"][1]["t_s"]
    answer = http.put(f"{served.url}/api/motions/bad", json=doc)
    assert answer.status_code == 422
    text = json.dumps(answer.json())
    assert "keyframes[2].t_s" in text and "increase strictly" in text
    unknown = _doc() | {"colour": "red"}
    answer = http.put(f"{served.url}/api/motions/bad", json=unknown)
    assert answer.status_code == 422 and "colour" in json.dumps(answer.json())
    assert http.get(f"{served.url}/api/motions/bad").status_code == 404


@pytest.mark.parametrize("name", ["bad.name", "a" * 65, "sp%20ace"])
def test_names_outside_the_rule_are_refused(served: Served, name: str) -> None:
    assert http.put(f"{served.url}/api/motions/{name}", json=_doc()).status_code == 422


def test_a_body_over_5_mb_gets_413(served: Served) -> None:
    doc = _doc()
    doc["description"] = "x" * 5_100_000
    answer = http.put(f"{served.url}/api/motions/huge", json=doc)
    assert answer.status_code == 413 and "5 MB" in answer.json()["detail"]


def test_review_returns_the_cli_fields(served: Served) -> None:
    summary = http.post(f"{served.url}/api/motions/nod-yes/review").json()
    assert summary["approved"] is True and summary["reason"] is None
    assert summary["sha256"] == load_motion(LIBRARY / "nod-yes.json").sha256()
    assert set(summary) >= {"failed_counts", "pos_err_p95_mm", "saturation_fraction", "warnings"}


def test_review_of_an_infeasible_motion_says_why(served: Served) -> None:
    doc = _doc()
    doc["keyframes"][1]["x_mm"] = 12.0
    assert http.put(f"{served.url}/api/motions/far", json=doc).status_code == 201
    summary = http.post(f"{served.url}/api/motions/far/review").json()
    assert summary["approved"] is False
    assert "support tube" in summary["reason"] and summary["reason"].startswith("t = ")


def test_retime_stretches_and_applies_on_request(served: Served) -> None:
    doc = _doc()
    for keyframe in doc["keyframes"]:
        keyframe["t_s"] /= 3  # three times faster: it saturates
    http.put(f"{served.url}/api/motions/hurried", json=doc)
    warned = http.post(f"{served.url}/api/motions/hurried/review").json()
    assert any("saturates" in w for w in warned["warnings"])
    preview = http.post(f"{served.url}/api/motions/hurried/retime").json()
    assert preview["cleared"] is True and preview["added_s"] > 0 and not preview["applied"]
    assert http.get(f"{served.url}/api/motions/hurried").json() == doc | {"name": "hurried"}
    applied = http.post(f"{served.url}/api/motions/hurried/retime", params={"apply": True})
    assert applied.json()["applied"] is True
    after = http.post(f"{served.url}/api/motions/hurried/review").json()
    assert after["warnings"] == [] and after["sha256"] == applied.json()["sha256"]


def test_library_events_announce_saves(served: Served) -> None:
    heard: list[str] = []
    with http.stream("GET", f"{served.url}/api/events") as stream:
        lines = stream.iter_lines()
        assert next(lines) == ": connected"
        http.put(f"{served.url}/api/motions/echo", json=_doc())
        for line in lines:
            if line.startswith("data: "):
                heard.append(line)
                break
    assert json.loads(heard[0][6:])["name"] == "echo"


def test_a_token_guards_every_request(tmp_path: Path) -> None:
    app = make_app(tmp_path, token="s3cret")
    with serve(app) as url:
        assert http.get(f"{url}/api/health").status_code == 401
        wrong = {"Authorization": "Bearer nope"}
        assert http.get(f"{url}/api/motions", headers=wrong).status_code == 401
        right = {"Authorization": "Bearer s3cret"}
        assert http.get(f"{url}/api/motions", headers=right).status_code == 200
        assert http.get(f"{url}/api/health", params={"token": "s3cret"}).status_code == 200


def test_no_cors_unless_configured(tmp_path: Path) -> None:
    origin = {"Origin": "http://example.org", "Access-Control-Request-Method": "GET"}
    with serve(make_app(tmp_path / "a")) as url:
        plain = http.options(f"{url}/api/motions", headers=origin)
        assert "access-control-allow-origin" not in plain.headers
    with serve(make_app(tmp_path / "b", cors_origins=["http://example.org"])) as url:
        allowed = http.options(f"{url}/api/motions", headers=origin)
        assert allowed.headers["access-control-allow-origin"] == "http://example.org"
