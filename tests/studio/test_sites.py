"""The Host and Origin rules: the studio's own pages pass, every other site is refused."""

from __future__ import annotations

import pytest

from studio.sites import SitePolicy, host_name

LOOPBACK = SitePolicy.for_bind("127.0.0.1")


@pytest.mark.parametrize(
    ("header", "name"),
    [("127.0.0.1:8000", "127.0.0.1"), ("[::1]:8000", "::1"), ("LocalHost", "localhost"),
     ("::1", "::1"), ("Rebind.Evil.Example:80", "rebind.evil.example")],
)  # fmt: skip
def test_host_names_lose_their_port_and_case(header: str, name: str) -> None:
    assert host_name(header) == name


@pytest.mark.parametrize("host", ["127.0.0.1:8000", "localhost:8000", "[::1]:8000", "127.0.0.2"])
def test_loopback_names_are_the_studios(host: str) -> None:
    assert LOOPBACK.host_allowed(host)
    assert LOOPBACK.refusal(host, None) is None


@pytest.mark.parametrize("host", ["rebind.evil.example", "rebind.evil.example:8000", "10.0.0.5"])
def test_other_hosts_are_refused(host: str) -> None:
    why = LOOPBACK.refusal(host, None)
    assert why is not None and host in why and "--allow-host" in why


def test_an_allowed_extra_host_is_served() -> None:
    policy = SitePolicy.for_bind("127.0.0.1", extra_hosts=["studio.local"])
    assert policy.refusal("studio.local:8000", "http://studio.local:8000") is None


@pytest.mark.parametrize(
    "origin",
    ["http://evil.example", "null", "http://127.0.0.1:9999", "file://", "http://localhost"],
)
def test_pages_of_other_origins_are_refused(origin: str) -> None:
    why = LOOPBACK.refusal("127.0.0.1:8000", origin)
    assert why is not None and origin in why


def test_the_studios_own_page_and_scripts_are_served() -> None:
    assert LOOPBACK.refusal("127.0.0.1:8000", "http://127.0.0.1:8000") is None
    assert LOOPBACK.refusal("localhost:8000", "http://LOCALHOST:8000/") is None
    assert LOOPBACK.refusal("127.0.0.1:8000", None) is None  # curl, a script


def test_a_configured_origin_is_served() -> None:
    policy = SitePolicy.for_bind("127.0.0.1", origins=["http://localhost:5173/"])
    assert policy.refusal("127.0.0.1:8000", "http://localhost:5173") is None
    assert policy.refusal("127.0.0.1:8000", "http://localhost:5174") is not None


def test_cross_site_loads_without_origin_are_refused_but_navigations_are_not() -> None:
    assert LOOPBACK.refusal("127.0.0.1:8000", None, "cross-site", "no-cors") is not None
    assert LOOPBACK.refusal("127.0.0.1:8000", None, "same-site", "no-cors") is not None
    assert LOOPBACK.refusal("127.0.0.1:8000", None, "cross-site", "navigate") is None
    assert LOOPBACK.refusal("127.0.0.1:8000", None, "same-origin", "cors") is None
    assert LOOPBACK.refusal("127.0.0.1:8000", None, "none", "navigate") is None


def test_only_the_soundtrack_plays_in_a_same_site_media_element() -> None:
    # The editor's <audio> player is on another port of this machine: same-site, no Origin.
    sound = "/api/motions/dance/soundtrack"
    assert LOOPBACK.refusal("127.0.0.1:8000", None, "same-site", "no-cors", "audio", sound) is None
    assert LOOPBACK.refusal("127.0.0.1:8000", None, "same-site", "no-cors", "video", sound) is None
    # Not another route (a telemetry stream held open by an <audio>), not another kind of
    # load, not another site.
    for fetch_site, dest, path in [
        ("same-site", "audio", "/api/robot/telemetry"),
        ("same-site", "image", sound),
        ("same-site", "script", sound),
        ("cross-site", "audio", sound),
    ]:
        assert LOOPBACK.refusal("127.0.0.1:8000", None, fetch_site, "no-cors", dest, path)


def test_a_studio_bound_to_every_interface_serves_any_host_but_checks_origins() -> None:
    policy = SitePolicy.for_bind("0.0.0.0")
    assert policy.refusal("192.168.1.20:8000", None) is None
    assert policy.refusal("192.168.1.20:8000", "http://192.168.1.20:8000") is None
    assert policy.refusal("192.168.1.20:8000", "http://evil.example") is not None
