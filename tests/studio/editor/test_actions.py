"""The actions without a tab: a session, a context that is not the editor, a fake browser."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, cast

import pytest
import viser

from studio.editor.actions import Actions
from studio.editor.derived import Derived
from studio.editor.handles import Inbox
from studio.editor.robot_panel import RobotBackend
from studio.editor.session import Session
from studio.service import Studio


@dataclass
class Context:
    """An `EditorContext` with no editor behind it."""

    studio: Studio
    robot: RobotBackend | None = None
    api_url: str | None = None
    origin: str = "editor-test"
    sessions: dict[str, Session] = field(default_factory=dict)

    def open_session(self, name: str) -> Session:
        if name not in self.sessions:
            self.sessions[name] = Session(self.studio, name, f"{self.origin}:{name}")
        return self.sessions[name]

    def connected(self, client_id: int) -> bool:
        return True

    def robot_ports(self) -> list[str]:
        return ["twin"]

    def record_latency(self, seconds: float, derived: Derived) -> None:
        pass


class Browser:
    """The part of a viser client that actions use: notifications and downloads."""

    def __init__(self) -> None:
        self.notes: list[tuple[str, str]] = []
        self.downloads: dict[str, bytes] = {}

    def add_notification(self, title: str, body: str, **_: Any) -> None:
        self.notes.append((title, body))

    def send_file_download(
        self, filename: str, content: bytes, save_immediately: bool = False
    ) -> None:
        # Saved at once, or the page shows a notification whose link must be clicked too.
        assert save_immediately
        self.downloads[filename] = content


@pytest.fixture
def context(studio: Studio) -> Iterator[Context]:
    made = Context(studio)
    yield made
    for session in made.sessions.values():
        session.close()


@pytest.fixture
def browser() -> Browser:
    return Browser()


@pytest.fixture
def actions(context: Context, browser: Browser) -> Iterator[Actions]:
    inbox = Inbox("editor-test-actions")
    client = cast(viser.ClientHandle, browser)
    yield Actions(context, context.open_session("nod-yes"), client, inbox)
    inbox.close()


def test_an_added_keyframe_is_returned_for_the_tab_to_select(actions: Actions) -> None:
    count = len(actions.session.snapshot().motion.times_s)
    k = actions.add_keyframe(0.5)
    assert k is not None and len(actions.session.snapshot().motion.times_s) == count + 1
    assert actions.delete_keyframe(k) == k - 1
    assert len(actions.session.snapshot().motion.times_s) == count


def test_a_refused_edit_says_why_and_changes_nothing(actions: Actions, browser: Browser) -> None:
    before = actions.session.snapshot().motion
    assert not actions.set_time(1, -5.0)
    assert actions.session.snapshot().motion is before
    assert browser.notes and browser.notes[-1][0] == "Not possible"
    assert not actions.set_time(None, 1.0)  # no keyframe selected: nothing to edit


def test_library_actions_return_the_session_to_show(actions: Actions, browser: Browser) -> None:
    assert actions.open("nod-yes") is None  # shown already
    created = actions.new("nod-yes")
    assert created is not None and created.name == "nod-yes-2"
    assert actions.new("") is None
    assert browser.notes[-1] == (
        "Not possible",
        "give the new motion a name first (letters, digits, - and _)",
    )
    assert actions.save_as("shake-no") is None
    assert "a motion named 'shake-no' exists already" in browser.notes[-1][1]
    copy = actions.save_as("nod-copy")
    assert copy is not None and copy.snapshot().motion.poses.tolist() == (
        actions.session.snapshot().motion.poses.tolist()
    )
    assert actions.import_file("notes.txt", b"{") is None
    assert browser.notes[-1][1].startswith("notes.txt: not a JSON motion file")


def test_export_downloads_the_motion_file(actions: Actions, browser: Browser) -> None:
    actions.export()
    assert b'"ixi-motion/2"' in browser.downloads["nod-yes.json"]


class FailingRobot:
    """A link that refuses everything but the e-stop, with its own exception type."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def connect(self, port: str) -> None:
        raise ConnectionError(f"no robot on {port}")

    def estop(self) -> None:
        self.calls.append("estop")


def test_robot_buttons_call_the_link_and_show_its_errors(
    actions: Actions, context: Context, browser: Browser
) -> None:
    actions.connect("twin")  # no link: nothing happens
    assert browser.notes == []
    robot = FailingRobot()
    context.robot = cast(RobotBackend, robot)
    actions.connect("/dev/ttyUSB9")
    assert browser.notes[-1] == ("Not possible", "no robot on /dev/ttyUSB9")
    actions.estop()
    assert robot.calls == ["estop"]
    actions.play_on_robot(lambda snapshot: "connect to a robot first")
    assert browser.notes[-1] == ("Cannot play", "connect to a robot first")
