"""The editor driven as a browser would drive it, through a headless client: no chromium."""

from __future__ import annotations

import json
import threading
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import pytest

from studio.editor import Editor, RobotState, Telemetry
from studio.editor.path import PALETTE
from studio.service import Studio
from tests.studio.editor.conftest import connected
from tests.studio.patience import nodding, patient_robot, until
from tests.support.headless import HeadlessClient, State
from tests.support.servers import free_port

RED = PALETTE[2]
ROBOT_PARTS = (
    "/robot/base",
    "/robot/bottom_support",
    "/robot/tubes",
    "/robot/top_stop",
    "/robot/coverings",
    "/robot/wheels",
    "/robot/cranks",
    "/robot/rods",
    "/robot/ring",
    "/robot/ring/plate",
    "/robot/ring/head",
    "/robot/ring/joints",
)


def colors(state: State) -> npt.NDArray[np.uint8]:
    """(segments, 2, 3) the path's colours as the client has them."""
    path: npt.NDArray[np.uint8] = state.nodes["/path"].props["colors"]
    return path.reshape(-1, 2, 3)


def red_near(t_s: float) -> Callable[[State], bool]:
    """Whether the path's segments within 0.1 s of ``t_s`` hold a red sample."""

    def check(state: State) -> bool:
        c = colors(state)
        k = int(t_s * 500)
        return bool((c[max(0, k - 50) : k + 50] == RED).all(axis=-1).any())

    return check


def select(client: HeadlessClient, k: int) -> None:
    options = client.element("Keyframe", "GuiDropdownMessage").props["options"]
    client.set("Keyframe", options[k], "GuiDropdownMessage")


def drag_z(client: HeadlessClient, dzs: np.ndarray, end: bool = True) -> None:
    gizmo = client.node("/gizmo")
    position, wxyz = np.array(gizmo.position), np.array(gizmo.wxyz)
    up = np.array([0.0, 0.0, 1.0])
    client.drag("/gizmo", "start", position, wxyz)
    for dz in dzs:
        client.drag("/gizmo", "update", position + dz * up, wxyz)
    if end:
        client.drag("/gizmo", "end", position + dzs[-1] * up, wxyz)


def test_a_tab_draws_the_robot_from_the_profile_without_a_robot(client: HeadlessClient) -> None:
    state = client.wait(lambda s: all(name in s.nodes for name in ROBOT_PARTS))
    assert state.nodes["/robot/rods"].props["batched_positions"].size == 6 * 3
    assert state.nodes["/robot/wheels"].props["batched_wxyzs"].size == 6 * 4
    assert client.element("E-STOP").props["disabled"] is True
    assert any("No robot connected" in e.text for e in state.elements.values())
    assert client.element("Play on robot").props["disabled"] is True


def test_a_dragged_keyframe_turns_its_segment_red_then_green(
    editor: Editor, client: HeadlessClient, studio: Studio
) -> None:
    select(client, 1)
    client.wait(lambda s: s.nodes["/gizmo"].position[2] != 0.0)  # nod-yes keyframe 1: z 0.1
    t_1 = float(studio.store.get("nod-yes").motion.times_s[1])
    drag_z(client, np.linspace(0.0, 15.0, 8), end=False)
    client.wait(red_near(t_1))
    drag_z(client, np.linspace(15.0, 0.0, 8))
    client.wait(lambda s: not red_near(t_1)(s))
    # The red came while the drag went on: from the previews' reviews, which drew paths of
    # their own. How fast they are depends on the machine: benchmarks/bench_editor.py says.
    assert any(latency.preview for latency in editor.latencies)


def test_undo_restores_the_motion_the_path_and_the_library(
    client: HeadlessClient, studio: Studio
) -> None:
    before = studio.store.get("nod-yes")
    select(client, 1)
    client.wait(lambda s: s.nodes["/gizmo"].position[2] != 0.0)
    drag_z(client, np.linspace(0.0, 15.0, 5))
    t_1 = float(before.motion.times_s[1])
    client.wait(red_near(t_1))
    client.wait(lambda s: not client.element("Undo").props["disabled"])
    client.click("Undo")
    client.wait(lambda s: not red_near(t_1)(s))
    client.wait(lambda s: "saved in the library" in _header(s))
    assert studio.store.get("nod-yes").sha256 == before.sha256


def _header(state: State) -> str:
    for element in state.elements.values():
        if element.text.startswith("**nod-yes**"):
            return element.text
    return ""


def test_a_second_tab_sees_an_edit_made_in_the_first(
    editor: Editor, client: HeadlessClient
) -> None:
    with connected(editor) as second:
        # No waiting between the two inputs: a tab takes them in the order they were made.
        select(client, 2)
        client.set("z: up (mm)", 3.5, "GuiNumberMessage")
        second.wait(
            lambda s: np.isclose(
                s.nodes["/keyframes"].props["batched_positions"].reshape(-1, 3)[2, 2], 3.5
            )
        )
        client.click("Undo")
        second.wait(
            lambda s: (
                not np.isclose(
                    s.nodes["/keyframes"].props["batched_positions"].reshape(-1, 3)[2, 2], 3.5
                )
            )
        )


def _number(state: State, label: str) -> float | None:
    for element in state.elements.values():
        if element.label == label and element.type == "GuiNumberMessage":
            return float(element.value)
    return None


def test_play_moves_the_robot_in_real_time(client: HeadlessClient, editor: Editor) -> None:
    (tab,) = editor.tabs()
    client.wait(lambda s: "/robot/ring" in s.nodes)
    start = client.node("/robot/ring").position
    play = client.element("Play", "GuiButtonMessage")
    # Looping, playback never reaches the end (nod-yes ends where it starts) before a lagging
    # client has seen the ring move...
    client.set("Loop", True, "GuiCheckboxMessage")
    until(lambda: tab.loop)
    client.click("Play")
    client.wait(lambda s: play.props["label"] == "Pause")
    client.wait(lambda s: s.nodes["/robot/ring"].position != start)
    # ...and without the loop it stops by itself at its end.
    client.set("Loop", False, "GuiCheckboxMessage")
    client.wait(lambda s: play.props["label"] == "Play")
    assert (
        not tab.playing and tab.playhead_s == editor.studio.store.get("nod-yes").motion.duration_s
    )


def test_add_at_the_playhead_and_delete(client: HeadlessClient, studio: Studio) -> None:
    count = len(studio.store.get("nod-yes").motion.times_s)
    client.set("Time (s)", 1.0, "GuiSliderMessage")
    client.click("Add at playhead")
    client.wait(
        lambda s: (
            len(client.element("Keyframe", "GuiDropdownMessage").props["options"]) == count + 1
        )
    )
    client.click("Delete")
    client.wait(
        lambda s: len(client.element("Keyframe", "GuiDropdownMessage").props["options"]) == count
    )


def test_a_change_through_the_api_reaches_the_tab(client: HeadlessClient, studio: Studio) -> None:
    motion = studio.store.get("nod-yes").motion
    poses = motion.poses.copy()
    poses[2, 2] = 4.25
    changed = type(motion).create(
        motion.name, motion.times_s, poses, motion.interpolations, motion.description
    )
    studio.save("nod-yes", changed, origin="api")
    client.wait(
        lambda s: np.isclose(
            s.nodes["/keyframes"].props["batched_positions"].reshape(-1, 3)[2, 2], 4.25
        )
    )
    client.wait(
        lambda s: any("changed in the library (api)" in body for _, body in s.notifications)
    )


def test_make_feasible_retimes_a_motion_that_saturates(
    client: HeadlessClient, studio: Studio
) -> None:
    fast = studio.store.get("shake-no").motion.stretched(0.35)
    studio.save("quick-no", fast, base_sha256="", origin="api")
    client.wait(lambda s: "quick-no" in client.element("Motion").props["options"])
    client.set("Motion", "quick-no", "GuiDropdownMessage")
    client.wait(lambda s: not client.element("Make feasible").props["disabled"])
    client.click("Make feasible")
    client.wait(lambda s: any(e.label == "Accept" for e in s.elements.values()))
    client.click("Accept")
    until(lambda: studio.store.get("quick-no").motion.duration_s > fast.duration_s)


class FakeRobot:
    """A `RobotBackend` that records what it is asked and says what it is told to."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, ...]] = []
        self._state = RobotState()
        self._listeners: list[Callable[[RobotState | Telemetry], None]] = []
        self.lock = threading.Lock()

    def state(self) -> RobotState:
        return self._state

    def ports(self) -> list[str]:
        return ["twin", "/dev/ttyUSB0"]

    def emit(self, event: RobotState | Telemetry) -> None:
        if isinstance(event, RobotState):
            self._state = event
        for listener in list(self._listeners):
            listener(event)

    def connect(self, port: str) -> None:
        self.calls.append(("connect", port))
        self.emit(RobotState("connected", port))

    def disconnect(self) -> None:
        self.calls.append(("disconnect",))
        self.emit(RobotState())

    def play(self, name: str, sha256: str) -> None:
        self.calls.append(("play", name, sha256))
        self.emit(RobotState("connected", "twin", "playing", name, sha256))

    def stop(self) -> None:
        self.calls.append(("stop",))

    def estop(self) -> None:
        self.calls.append(("estop",))
        self.emit(RobotState("connected", "twin", "estopped", message="e-stop"))

    def subscribe(self, listener: Callable[[RobotState | Telemetry], None]) -> Callable[[], None]:
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener)


def test_the_robot_panel_plays_only_what_is_approved_and_saved(studio: Studio) -> None:
    robot = FakeRobot()
    editor = Editor(studio, port=free_port(), robot=robot, motion="nod-yes")
    editor.start()
    try:
        with connected(editor) as client:
            assert client.element("Play on robot").props["disabled"] is True
            client.set("Port", "twin", "GuiDropdownMessage")
            client.click("Connect")
            client.wait(lambda s: not client.element("Play on robot").props["disabled"])
            client.click("Play on robot")
            until(lambda: any(c[0] == "play" for c in robot.calls))
            sha = studio.store.get("nod-yes").sha256
            assert ("play", "nod-yes", sha) in robot.calls
            robot.emit(Telemetry("nod-yes", 0.5, np.full(6, 0.05)))
            client.wait(lambda s: s.nodes["/measured"].visible)
            client.click("E-STOP")
            until(lambda: ("estop",) in robot.calls)
    finally:
        editor.stop()


def test_export_sends_the_motion_file(client: HeadlessClient, studio: Studio) -> None:
    client.click("Export")
    state = client.wait(lambda s: len(s.downloads.get("nod-yes.json", b"")) > 0)
    assert (
        json.loads(state.downloads["nod-yes.json"]) == studio.store.get("nod-yes").motion.to_dict()
    )


@pytest.mark.parametrize("name", ["nod-yes"])
def test_the_library_names_are_listed(client: HeadlessClient, name: str) -> None:
    options = client.element("Motion", "GuiDropdownMessage").props["options"]
    assert name in options and "xy-circle" in options


def test_a_motion_played_on_the_twin_shows_it_playing(studio: Studio) -> None:
    from studio.editor_robot import EditorRobot

    # Neither a lost-link nor a watchdog test: patient ones survive a loaded machine.
    robot = patient_robot(studio)
    robot.start()
    # 15 s of nods: still playing, and moving, when a lagging client gets round to its checks.
    studio.save("nodding", nodding(10), origin="test")
    editor = Editor(studio, port=free_port(), robot=EditorRobot(robot), motion="nodding")
    editor.start()
    try:
        with connected(editor) as client:
            play = client.element("Play on robot")
            client.wait(lambda s: not play.props["disabled"])
            client.click("Play on robot")
            client.wait(lambda s: any("playing `nodding`" in e.text for e in s.elements.values()))
            client.wait(lambda s: s.nodes["/measured"].visible)
            # The measured robot moves as the twin plays the nods.
            start = client.node("/measured/ring").position
            client.wait(lambda s: s.nodes["/measured/ring"].position != start)
    finally:
        editor.stop()
        robot.close()


def test_time_stamping_previews_the_loops_on_the_estimate(
    client: HeadlessClient, editor: Editor
) -> None:
    (tab,) = editor.tabs()

    def reviewed(stamped: bool) -> Callable[[State], bool]:
        def check(state: State) -> bool:
            d = tab.session.snapshot().derived
            return d is not None and d.review is not None and d.review.timestamping == stamped

        return check

    client.wait(reviewed(False))
    client.set("Time stamping", True, "GuiCheckboxMessage")
    client.wait(reviewed(True))
    assert tab.session.timestamping
    client.set("Time stamping", False, "GuiCheckboxMessage")
    client.wait(reviewed(False))
