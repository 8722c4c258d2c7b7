"""Which sites may talk to the studio: the Host and Origin rules against DNS rebinding and CSRF.

A browser sends a request to the studio on behalf of whatever page it has open, so the studio
tells its own pages from other sites' by two headers. ``Host`` names the address the browser
thinks it is talking to: a DNS-rebinding page (``rebind.evil.example`` resolving to 127.0.0.1)
sends its own name there, so only the studio's names are served. ``Origin`` names the page
that made a request: a page on any other site gets 403, whatever the method, and so does the
editor's websocket. Browsers send ``Origin`` on every cross-site POST, fetch and websocket; on
a cross-site ``<img>`` or ``<script>`` load they send none, but ``Sec-Fetch-Site`` says where
it came from, so such loads are refused too (a page could otherwise hold the telemetry streams).
A request with neither header comes from a script or curl, not from a page, and is served; so
is a top-level navigation (a link to the landing page), and a same-site ``<audio>`` or
``<video>`` load of a motion's soundtrack: the editor's player, on another port of the same
machine (the browser sends no Origin for it, and a media load's answer is opaque to the page
that made it). See docs/service.md, "Threat model".
"""

from __future__ import annotations

import ipaddress
from collections.abc import Iterable
from dataclasses import dataclass
from urllib.parse import urlsplit

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
"""The names of this machine every studio answers to."""
FOREIGN_FETCH_SITES = frozenset({"cross-site", "same-site"})
"""``Sec-Fetch-Site`` values of a request another page made (same-site: another port of
localhost, which is another origin all the same)."""
MEDIA_DESTINATIONS = frozenset({"audio", "video"})
"""``Sec-Fetch-Dest`` values of a media element's load."""
SOUNDTRACK_SUFFIX = "/soundtrack"
"""The path's end of the one route a same-site media element may load: a motion's sound."""


def is_wildcard(host: str) -> bool:
    """Whether binding ``host`` listens on every interface (0.0.0.0, ::, or empty)."""
    return host in ("", "0.0.0.0", "::")


def host_name(host_header: str) -> str:
    """The lower-cased name of a Host header or URL authority, without its port or brackets:
    ``[::1]:8000`` is ``::1``, ``LocalHost:80`` is ``localhost``."""
    text = host_header.strip().lower()
    if text.startswith("["):
        return text[1 : text.find("]")] if "]" in text else text[1:]
    if text.count(":") == 1:
        return text.partition(":")[0]
    return text  # a bare IPv6 address, or a name without a port


@dataclass(frozen=True)
class SitePolicy:
    """The Host names and page Origins one studio serves.

    ``hosts``: names the Host header may carry (lower case, no port). Empty: any, which only a
    studio bound beyond loopback uses, where every request must carry the token anyway.
    ``origins``: pages allowed besides the studio's own (``scheme://host[:port]``, as the
    browser sends it), the ``--cors-origin`` ones.
    """

    hosts: frozenset[str]
    origins: frozenset[str] = frozenset()

    @classmethod
    def for_bind(
        cls, bind_host: str, extra_hosts: Iterable[str] = (), origins: Iterable[str] = ()
    ) -> SitePolicy:
        """The policy of a studio bound to ``bind_host``: loopback names and the bound address
        (any name when it binds every interface), plus ``extra_hosts``."""
        allowed = {origin.rstrip("/").lower() for origin in origins}
        if is_wildcard(bind_host):
            return cls(frozenset(), frozenset(allowed))
        hosts = set(LOOPBACK_NAMES) | {host_name(bind_host)} | {host_name(h) for h in extra_hosts}
        return cls(frozenset(hosts), frozenset(allowed))

    def host_allowed(self, host_header: str | None) -> bool:
        """Whether a request with this Host header is for the studio (no header: HTTP/1.0 from a
        script, allowed). A name that is a loopback address is always the studio's."""
        if not self.hosts or host_header is None:
            return True
        name = host_name(host_header)
        if name in self.hosts:
            return True
        try:
            return ipaddress.ip_address(name).is_loopback
        except ValueError:
            return False

    def origin_allowed(self, origin: str | None, host_header: str | None) -> bool:
        """Whether a page of ``origin`` may change state or open a websocket here: no Origin (a
        script), the same origin as the request's Host (the studio's own page), or a
        configured one. ``null`` (a sandboxed or file:// page) is never allowed."""
        if origin is None:
            return True
        origin = origin.strip().rstrip("/").lower()
        if origin in self.origins:
            return True
        parts = urlsplit(origin)
        if parts.scheme not in ("http", "https") or not parts.netloc or host_header is None:
            return False
        return parts.netloc == host_header.strip().lower() and self.host_allowed(parts.netloc)

    def refusal(
        self,
        host_header: str | None,
        origin: str | None,
        fetch_site: str | None = None,
        fetch_mode: str | None = None,
        fetch_dest: str | None = None,
        path: str = "",
    ) -> str | None:
        """Why a request must be refused with 403, or None to serve it. ``fetch_site``,
        ``fetch_mode`` and ``fetch_dest`` are its ``Sec-Fetch-Site``, ``-Mode`` and ``-Dest``
        headers; ``path`` its path."""
        if not self.host_allowed(host_header):
            return (
                f"Host {host_header!r} is not this studio's: it answers to "
                f"{', '.join(sorted(self.hosts))} (a DNS-rebinding page sends its own name); "
                "start it with --allow-host NAME to serve another"
            )
        if origin is not None and not self.origin_allowed(origin, host_header):
            return (
                f"a page from {origin!r} may not use this studio: only its own pages and the "
                "--cors-origin ones may"
            )
        if origin is None and fetch_site in FOREIGN_FETCH_SITES and fetch_mode != "navigate":
            if (
                fetch_site == "same-site"
                and fetch_dest in MEDIA_DESTINATIONS
                and path.endswith(SOUNDTRACK_SUFFIX)
            ):
                return None
            return (
                f"a {fetch_site} page may not load from this studio (Sec-Fetch-Site: "
                f"{fetch_site}): only its own pages and the --cors-origin ones may"
            )
        return None
