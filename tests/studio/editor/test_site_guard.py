"""The editor's page and websocket refuse other sites' pages and DNS-rebinding names with 403,
before viser sends anything; its own page, scripts and top-level navigations are served."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import viser
import websockets.asyncio.server
from websockets.exceptions import InvalidStatus
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

from studio.editor import Editor, site_guard
from studio.editor.site_guard import SiteGuardError, guarded_viser_server, policy_of
from studio.service import Studio
from studio.sites import SitePolicy
from tests.studio.editor.conftest import LIBRARY, MOTIONS
from tests.support.servers import free_port

WAIT_S = 30.0
"""Bounds a hang only: every answer here comes at once."""
PROTOCOL = Subprotocol(f"viser-v{viser.__version__}")
EVIL = "http://evil.example"


@pytest.fixture(scope="module")
def editor(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Editor]:
    folder = tmp_path_factory.mktemp("library")
    for name in MOTIONS:
        (folder / f"{name}.json").write_bytes((LIBRARY / f"{name}.json").read_bytes())
    started = Editor(Studio(Path(folder)), port=free_port(), motion="nod-yes")
    started.start()
    yield started
    started.stop()


def open_ws(port: int, origin: str | None = None, host: str | None = None) -> ClientConnection:
    """A websocket to the viser server on ``port``, from a page of ``origin`` (None: a script),
    addressed to ``host`` (None: 127.0.0.1:port) as a rebinding page's browser would."""
    uri = f"ws://{host or f'127.0.0.1:{port}'}/"
    sock = socket.create_connection(("127.0.0.1", port), timeout=WAIT_S)
    headers = {} if origin is None else {"Origin": origin}
    return connect(
        uri,
        sock=sock,
        subprotocols=[PROTOCOL],
        additional_headers=headers,
        open_timeout=WAIT_S,
        max_size=None,
    )


def refused(port: int, origin: str | None = None, host: str | None = None) -> str:
    """The body of the 403 that refuses that websocket."""
    with pytest.raises(InvalidStatus) as caught, open_ws(port, origin, host) as ws:
        pytest.fail(f"accepted; it sent {ws.recv(timeout=WAIT_S)!r}")
    response = caught.value.response
    assert response.status_code == 403
    return response.body.decode()


def served(port: int, origin: str | None = None) -> bytes:
    """The first message viser sends on that websocket (it is accepted)."""
    with open_ws(port, origin) as ws:
        message = ws.recv(timeout=WAIT_S)
    assert isinstance(message, bytes) and message
    return message


def get(port: int, **headers: str) -> httpx.Response:
    named = {name.replace("_", "-"): value for name, value in headers.items()}
    return httpx.get(f"http://127.0.0.1:{port}/", headers=named, timeout=WAIT_S)


def test_the_editor_is_guarded_by_its_policy(editor: Editor) -> None:
    # Pins what the guard rests on: a viser that no longer opens its server through
    # websockets.asyncio.server.serve on its own thread fails here (and Editor.start raises).
    assert policy_of(editor.server) == editor.sites == SitePolicy.for_bind("127.0.0.1")
    assert websockets.asyncio.server.serve is not site_guard._GuardedServe  # restored


def test_a_websocket_from_another_site_is_refused(editor: Editor) -> None:
    assert "'http://evil.example'" in refused(editor.port, origin=EVIL)
    assert "'null'" in refused(editor.port, origin="null")


def test_the_editors_own_page_and_scripts_are_served(editor: Editor) -> None:
    served(editor.port, origin=f"http://127.0.0.1:{editor.port}")
    served(editor.port)


def test_a_rebinding_name_is_refused_for_the_websocket_and_the_page(editor: Editor) -> None:
    rebind = f"rebind.evil.example:{editor.port}"
    assert "'rebind.evil.example" in refused(editor.port, host=rebind)
    page = get(editor.port, Host=rebind)
    assert page.status_code == 403 and "'rebind.evil.example" in page.text


def test_only_a_navigation_loads_the_page_from_another_site(editor: Editor) -> None:
    assert get(editor.port).status_code == 200
    sub = get(editor.port, Sec_Fetch_Site="cross-site", Sec_Fetch_Mode="no-cors")
    assert sub.status_code == 403 and "cross-site" in sub.text
    nav = get(editor.port, Sec_Fetch_Site="cross-site", Sec_Fetch_Mode="navigate")
    assert nav.status_code == 200 and "<html" in nav.text.lower()
    assert get(editor.port, Origin=EVIL).status_code == 403


def test_servers_starting_together_keep_their_own_policies() -> None:
    """Two guarded servers and a plain viser one, started at once on three threads."""
    policies = {
        "strict": SitePolicy.for_bind("127.0.0.1"),
        "lenient": SitePolicy.for_bind("127.0.0.1", origins=[EVIL]),
    }
    servers: dict[str, viser.ViserServer] = {}

    def start(name: str) -> None:
        port = free_port()
        if name == "plain":
            servers[name] = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
        else:
            servers[name] = guarded_viser_server(
                policies[name], host="127.0.0.1", port=port, verbose=False
            )

    threads = [threading.Thread(target=start, args=(n,)) for n in ("strict", "lenient", "plain")]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(WAIT_S)
    try:
        assert set(servers) == {"strict", "lenient", "plain"}
        refused(servers["strict"].get_port(), origin=EVIL)
        served(servers["lenient"].get_port(), origin=EVIL)
        served(servers["plain"].get_port(), origin=EVIL)  # not ours: untouched
        assert policy_of(servers["plain"]) is None
    finally:
        for server in servers.values():
            server.stop()


def test_a_server_the_guard_cannot_reach_is_stopped_not_served(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(site_guard, "_claim", lambda thread: None)  # as if viser had changed
    port = free_port()
    with pytest.raises(SiteGuardError, match="could not be installed"):
        guarded_viser_server(SitePolicy.for_bind("127.0.0.1"), host="127.0.0.1", port=port)
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))  # free again: nothing listens unguarded
