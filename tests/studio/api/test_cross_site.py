"""Another site's page cannot drive the studio: foreign Origin and Host get 403 over a real
uvicorn server, before the route runs, and the robot and the library stay as they were."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator, MutableMapping
from pathlib import Path
from typing import Any

import pytest

from studio.api import create_app
from studio.api.guards import SiteGuard
from studio.service import Studio
from studio.sites import SitePolicy
from tests.studio import http
from tests.studio.api.conftest import Served, library_copy
from tests.support.servers import serve

EVIL = "http://evil.example"


def _library(served: Served) -> dict[str, str]:
    store = served.studio.store
    return {name: store.get(name).sha256 for name in store.names()}


def test_a_cross_site_form_cannot_estop_or_retime(served: Served) -> None:
    before = _library(served)
    form = {"content-type": "application/x-www-form-urlencoded", "origin": EVIL}
    for path in ("/api/robot/estop", "/api/robot/stop", "/api/motions/nod-yes/retime?apply=true"):
        answer = http.post(f"{served.url}{path}", content=b"a=1", headers=form)
        assert answer.status_code == 403, path
        assert EVIL in answer.json()["detail"]
    answer = http.delete(f"{served.url}/api/motions/nod-yes", headers={"origin": EVIL})
    assert answer.status_code == 403
    assert _library(served) == before


def test_a_page_of_another_site_reads_nothing(served: Served) -> None:
    assert http.get(f"{served.url}/api/motions", headers={"origin": EVIL}).status_code == 403
    sneaky = {"sec-fetch-site": "cross-site", "sec-fetch-mode": "no-cors"}
    assert http.get(f"{served.url}/api/motions", headers=sneaky).status_code == 403
    link = {"sec-fetch-site": "cross-site", "sec-fetch-mode": "navigate"}
    assert http.get(f"{served.url}/", headers=link).status_code == 200


def test_a_dns_rebinding_host_is_refused_everywhere(served: Served) -> None:
    rebound = {"host": "rebind.evil.example"}
    for path in ("/api/motions", "/api/health", "/", "/docs"):
        answer = http.get(f"{served.url}{path}", headers=rebound)
        assert answer.status_code == 403, path
        assert "rebind.evil.example" in answer.json()["detail"]
    retime = http.post(f"{served.url}/api/motions/nod-yes/retime?apply=true", headers=rebound)
    assert retime.status_code == 403


def test_the_studios_own_page_and_scripts_are_served(served: Served) -> None:
    port = served.url.rsplit(":", 1)[1]
    for origin in (f"http://127.0.0.1:{port}", None):
        headers = {"origin": origin} if origin else {}
        answer = http.post(f"{served.url}/api/motions/nod-yes/review", headers=headers)
        assert answer.status_code == 200
    local = http.get(
        f"http://localhost:{port}/api/health", headers={"origin": f"http://localhost:{port}"}
    )
    assert local.status_code == 200


@pytest.fixture
def served_with_cors(tmp_path: Path) -> Iterator[Served]:
    studio = Studio(library_copy(tmp_path / "library"))
    app = create_app(studio, cors_origins=["http://localhost:5173"])
    with serve(app) as url:
        yield Served(url, studio, app)


def test_a_configured_origin_may_call_and_gets_cors_headers(served_with_cors: Served) -> None:
    url = served_with_cors.url
    allowed = http.post(f"{url}/api/motions/nod-yes/review",
                        headers={"origin": "http://localhost:5173"})  # fmt: skip
    assert allowed.status_code == 200
    assert allowed.headers["access-control-allow-origin"] == "http://localhost:5173"
    other = http.post(
        f"{url}/api/motions/nod-yes/review", headers={"origin": "http://localhost:5174"}
    )
    assert other.status_code == 403


def test_an_allowed_host_is_served(tmp_path: Path) -> None:
    studio = Studio(library_copy(tmp_path / "library"))
    sites = SitePolicy.for_bind("127.0.0.1", extra_hosts=["studio.lan"])
    with serve(create_app(studio, sites=sites)) as url:
        assert http.get(f"{url}/api/health", headers={"host": "studio.lan:1"}).status_code == 200
        assert http.get(f"{url}/api/health", headers={"host": "other.lan"}).status_code == 403


def test_a_websocket_from_another_site_is_closed_before_it_opens() -> None:
    """The API has no websocket route today; the guard closes a foreign one all the same."""
    reached: list[str] = []

    async def app(scope: Any, receive: Any, send: Any) -> None:
        reached.append(scope["type"])

    sent: list[MutableMapping[str, Any]] = []

    async def send(message: MutableMapping[str, Any]) -> None:
        sent.append(message)

    async def receive() -> dict[str, Any]:
        return {"type": "websocket.connect"}

    guard = SiteGuard(app, SitePolicy.for_bind("127.0.0.1"))
    for origin, expected in ((EVIL.encode(), []), (b"http://127.0.0.1:8000", ["websocket"])):
        sent.clear()
        headers = [(b"host", b"127.0.0.1:8000"), (b"origin", origin)]
        asyncio.run(guard({"type": "websocket", "headers": headers}, receive, send))
        assert reached == expected
        assert [m["code"] for m in sent] == ([1008] if not expected else [])
        reached.clear()
