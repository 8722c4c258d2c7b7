"""The editor's site guard: `studio.sites`' Host and Origin rules on viser's page and websocket.

viser (1.1.1) serves its page and its websocket on one port with websockets'
``websockets.asyncio.server.serve(ws_handler, host, port, process_request=viser_http_server)``,
called inside its own server thread (``WebsockServer._background_worker``), and keeps no
reference to the resulting ``Server``. ``process_request`` runs on every HTTP request and every
websocket handshake before anything is served, and a `Response` it returns refuses the request
with that status: that is where `SitePolicy.refusal` belongs, so a page of another site (or a
DNS-rebinding one) gets 403 before viser sends a single message or file.

How it gets there, and why this way:

- The check must be in place before the port listens: a viser page left open in a tab of
  another site reconnects every second or so, so a guard set on the ``Server`` after
  ``ViserServer()`` returns (found through a first connection, the garbage collector or the
  event loop's selector) would leave a window for the first connection, and would depend on
  more of websockets' and asyncio's insides.
- So `guarded_viser_server` builds the ``ViserServer`` and, for as long as that takes, replaces
  the module attribute ``websockets.asyncio.server.serve`` (which viser looks up when it calls
  it) with `_GuardedServe`, a subclass of ``serve`` that wraps ``process_request`` with the
  guard, then restores the original.
- It cannot touch another server: `_GuardedServe` adds the guard only when it is called on the
  thread of a ``ViserServer`` being built by `guarded_viser_server` (``ViserServer.
  _websock_server._server_thread``, set before that thread starts), and is plain ``serve``
  otherwise: another viser server, or anything else calling ``serve`` on another thread while
  an editor starts, is served as before. Two editors can start at once, each with its policy.
  (Code that runs ``from websockets.asyncio.server import serve`` during that window keeps
  `_GuardedServe`, which for it is plain ``serve``.)
- If a future viser stops calling ``websockets.asyncio.server.serve`` from that thread (or
  renames those attributes), the guard is not installed and `guarded_viser_server` stops the
  server and raises `SiteGuardError`: the editor fails to start rather than serve any site.
  ``tests/studio/editor/test_site_guard.py`` pins this.

A refusal's body is the reason `SitePolicy.refusal` gives; the first refusal of each reason is
logged as a warning (a page that retries would otherwise fill the log).
"""

from __future__ import annotations

import http
import logging
import threading
import weakref
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any

import viser
import websockets.asyncio.server
from websockets.asyncio.server import ServerConnection
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from studio.sites import SitePolicy

log = logging.getLogger(__name__)

ProcessRequest = Callable[[ServerConnection, Request], Awaitable[Response | None] | Response | None]
"""The type of websockets' ``process_request`` hook."""
REASONS_LOGGED = 100
"""Distinct refusal reasons a guard logs, at most (then it only answers 403)."""


class SiteGuardError(RuntimeError):
    """viser no longer opens its server where the guard can be installed."""


@dataclass
class _Pending:
    """A ``ViserServer`` being built by `guarded_viser_server`, and its policy."""

    server: viser.ViserServer
    policy: SitePolicy
    installed: int = 0
    """How many ``serve`` calls got the guard (one per port viser tried)."""


_lock = threading.Lock()
_pending: list[_Pending] = []
_original_serve: type[websockets.asyncio.server.serve] | None = None
_guarded: weakref.WeakKeyDictionary[viser.ViserServer, SitePolicy] = weakref.WeakKeyDictionary()


def policy_of(server: viser.ViserServer) -> SitePolicy | None:
    """The policy guarding ``server``, or None if it was not built by `guarded_viser_server`."""
    with _lock:
        return _guarded.get(server)


def _single(headers: Headers, name: str) -> tuple[str | None, bool]:
    """The one value of header ``name`` (None when absent), and whether it came more than once
    (a request a browser does not send: it is refused)."""
    values = headers.get_all(name)
    return (values[0] if values else None), len(values) > 1


def refusal(policy: SitePolicy, headers: Headers) -> str | None:
    """Why ``policy`` refuses a request with these headers, or None to serve it."""
    host, repeated_host = _single(headers, "Host")
    origin, repeated_origin = _single(headers, "Origin")
    site, repeated_site = _single(headers, "Sec-Fetch-Site")
    mode, repeated_mode = _single(headers, "Sec-Fetch-Mode")
    if repeated_host or repeated_origin or repeated_site or repeated_mode:
        return "a request may carry one Host, Origin, Sec-Fetch-Site and Sec-Fetch-Mode header"
    return policy.refusal(host, origin, site.lower() if site else site, mode)


def guard(policy: SitePolicy, inner: ProcessRequest | None) -> ProcessRequest:
    """A ``process_request`` that answers 403 to what ``policy`` refuses, else hands the
    request to ``inner`` (viser's page server; None: on to the websocket handshake)."""
    logged: set[str] = set()

    def process_request(
        connection: ServerConnection, request: Request
    ) -> Awaitable[Response | None] | Response | None:
        reason = refusal(policy, request.headers)
        if reason is not None:
            if reason not in logged and len(logged) < REASONS_LOGGED:
                logged.add(reason)
                log.warning("editor: refused %s: %s", request.path, reason)
            return connection.respond(http.HTTPStatus.FORBIDDEN, f"Forbidden: {reason}\n")
        return None if inner is None else inner(connection, request)

    return process_request


def _claim(thread: threading.Thread) -> _Pending | None:
    """The pending server whose websocket thread is ``thread``, if any."""
    with _lock:
        for pending in _pending:
            websock = getattr(pending.server, "_websock_server", None)
            if getattr(websock, "_server_thread", None) is thread:
                return pending
    return None


class _GuardedServe(websockets.asyncio.server.serve):
    """websockets' ``serve``, with the site guard in front of ``process_request`` when it is
    called for a server `guarded_viser_server` is building (see the module's docstring)."""

    def __init__(self, *args: Any, process_request: ProcessRequest | None = None, **kwargs: Any):
        pending = _claim(threading.current_thread())
        if pending is not None:
            process_request = guard(pending.policy, process_request)
            with _lock:
                pending.installed += 1
        super().__init__(*args, process_request=process_request, **kwargs)


def _install(pending: _Pending) -> None:
    global _original_serve
    with _lock:
        if not _pending:
            _original_serve = websockets.asyncio.server.serve
            websockets.asyncio.server.serve = _GuardedServe  # type: ignore[misc]
        _pending.append(pending)


def _uninstall(pending: _Pending) -> None:
    global _original_serve
    with _lock:
        _pending.remove(pending)
        if not _pending and _original_serve is not None:
            # Someone else's patch made after ours stays (it calls ours, which is plain serve).
            if websockets.asyncio.server.serve is _GuardedServe:
                websockets.asyncio.server.serve = _original_serve  # type: ignore[misc]
            _original_serve = None


def guarded_viser_server(policy: SitePolicy, **kwargs: Any) -> viser.ViserServer:
    """``viser.ViserServer(**kwargs)``, started, whose page and websocket answer 403 to every
    request ``policy`` refuses, from its first connection on.

    Raises `SiteGuardError` (with the server stopped) if the guard could not be installed."""
    server = viser.ViserServer.__new__(viser.ViserServer)
    pending = _Pending(server, policy)
    _install(pending)
    try:
        viser.ViserServer.__init__(server, **kwargs)
    finally:
        _uninstall(pending)
    if not pending.installed:
        server.stop()
        raise SiteGuardError(
            f"viser {viser.__version__} did not open its server through "
            "websockets.asyncio.server.serve on its server thread, so the editor's Host and "
            "Origin check could not be installed: see studio/editor/site_guard.py"
        )
    with _lock:
        _guarded[server] = policy
    return server
