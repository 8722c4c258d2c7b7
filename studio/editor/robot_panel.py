"""The robot panel and the small interface it needs from the robot link (`RobotBackend`).

The link (studio/robot/) implements `RobotBackend`; the editor never imports it. With no link
the panel says so and every robot control is disabled, except that the e-stop stays visible.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt
import viser

from engine.geometry import Geometry
from engine.kinematics import forward
from studio.editor.handles import Inbox
from studio.editor.robot_scene import RobotPose, RobotScene, Style
from studio.editor.session import Snapshot

FloatArray = npt.NDArray[np.float64]
log = logging.getLogger(__name__)

MEASURED = Style("/measured", tint=(255, 140, 0), opacity=0.5)
"""The robot as its telemetry says it is while a motion plays: orange, over the commanded one."""

POLL_S = 1.0
"""The panel reads the link's state this often besides its events: a link can be lost with
no event (its telemetry just stops), and a panel must not wait for one to stop being stale."""

Connection = Literal["disconnected", "connecting", "connected", "lost"]
Activity = Literal["idle", "playing", "stopped", "estopped", "fault"]


@dataclass(frozen=True)
class RobotState:
    """The link's state, as the panel shows it."""

    connection: Connection = "disconnected"
    port: str = ""
    """What it is connected to: "twin", "/dev/ttyUSB0", "socket://127.0.0.1:7000"; "" if none."""
    activity: Activity = "idle"
    motion: str = ""
    """The motion playing (or last played), by library name."""
    message: str = ""
    """The link's last word for people: an error, why it stopped."""
    calibration: str = ""
    """Which model the previews run on: the robot's calibration, or the nominal model and how
    to identify the robot (`RobotStatus.calibration`); "" when not connected."""


@dataclass(frozen=True)
class Telemetry:
    """One measured sample while a motion plays (the link sends them at about 50 Hz)."""

    motion: str
    t_s: float
    """Time within the playing motion, s."""
    angles_rad: FloatArray
    """(6,) measured wheel angles, rad: the editor solves FK for the pose it draws."""


RobotEvent = RobotState | Telemetry


class RobotBackend(Protocol):
    """What the editor needs from the robot link. Methods may block briefly (a serial write);
    the editor calls them from viser's worker threads, never from its event loop. Failures
    raise an exception whose message says why (the panel shows it)."""

    def state(self) -> RobotState: ...

    def ports(self) -> list[str]:
        """What can be connected to: "twin" and the serial ports found."""
        ...

    def connect(self, port: str) -> None: ...

    def disconnect(self) -> None: ...

    def play(self, name: str, sha256: str) -> None:
        """Play the library motion ``name`` if its saved version is ``sha256`` and approved."""
        ...

    def stop(self) -> None: ...

    def estop(self) -> None:
        """Stop at once: must work in every state."""
        ...

    def subscribe(self, listener: Callable[[RobotEvent], None]) -> Callable[[], None]:
        """Call ``listener`` on every state change and telemetry sample (from the link's
        thread); returns the function that unsubscribes it."""
        ...


def play_blocker(
    robot: RobotState | None, saved: bool, reviewed: bool, approved: bool, reason: str | None
) -> str | None:
    """Why the motion cannot be played on the robot now, or None when it can."""
    if robot is None:
        return "no robot connected: start the studio with a robot link"
    if robot.connection != "connected":
        return "connect to a robot first"
    if not saved:
        return "saving… a motion plays as the library holds it"
    if not reviewed:
        return "reviewing…"
    if not approved:
        return f"not approved: {reason}" if reason else "not approved"
    return None


class RobotPanel:
    """The robot folder of one tab, and the robot as measured in its scene.

    Link events arrive on the link's thread (`on_event`); the tab's frames draw them
    (`show`, `show_telemetry`), under the tab's lock. Buttons go to the tab's callbacks.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        scene: viser.SceneApi,
        geometry: Geometry,
        inbox: Inbox,
        robot: RobotBackend | None,
        on_connect: Callable[[str], None],
        on_disconnect: Callable[[], None],
        on_play: Callable[[], None],
        on_stop: Callable[[], None],
    ) -> None:
        self.enabled, self.geometry = robot is not None, geometry
        self._robot = robot
        self._polled_s = float("-inf")
        self.state: RobotState | None = None
        self.dirty = True
        self._telemetry: Telemetry | None = None
        self.measured: RobotScene | None = None
        if robot is not None:
            try:
                self.state = robot.state()
            except Exception as exc:  # the link's own errors: the panel shows no state yet
                log.warning("cannot read the robot's state: %s", exc)
            self.measured = RobotScene(scene, geometry, MEASURED)
            self.measured.visible = False
        enabled = self.enabled
        with gui.add_folder("Robot", expand_by_default=True):
            self.status = gui.add_markdown(
                "**No robot connected.** This editor was started without a robot link: "
                "motions are checked and previewed here, and played from `ixi-studio serve`."
                if not enabled
                else "…"
            )
            self.port = gui.add_dropdown("Port", ("twin",), disabled=not enabled)
            self.connect = gui.add_button("Connect", disabled=not enabled, icon=viser.Icon.PLUG)
            self.play = gui.add_button("Play on robot", disabled=True, icon=viser.Icon.PLAYER_PLAY)
            self.stop = gui.add_button(
                "Stop robot", disabled=not enabled, icon=viser.Icon.PLAYER_STOP
            )
            self.reason = gui.add_markdown("")

        def connect() -> None:
            if self.connect.label == "Disconnect":
                on_disconnect()
            else:
                on_connect(self.port.value)

        inbox.on_click(self.connect, connect)
        inbox.on_click(self.play, on_play)
        inbox.on_click(self.stop, on_stop)

    def on_event(self, event: RobotEvent) -> bool:
        """Keep a link event for the next frame; True when it says a motion starts playing."""
        if isinstance(event, Telemetry):
            self._telemetry = event
            return False
        started = event.activity == "playing" and (
            self.state is None or self.state.activity != "playing"
        )
        self.state, self.dirty = event, True
        return started

    def poll(self, now_s: float) -> None:
        """Read the link's state if `POLL_S` has passed: a change makes the panel dirty."""
        if self._robot is None or now_s - self._polled_s < POLL_S:
            return
        self._polled_s = now_s
        try:
            state = self._robot.state()
        except Exception as exc:  # the link's own errors: keep what the panel shows
            log.warning("cannot read the robot's state: %s", exc)
            return
        if state != self.state:
            self.state, self.dirty = state, True

    def blocker_of(self, snapshot: Snapshot) -> str | None:
        """Why the motion of ``snapshot`` cannot be played now (`play_blocker`), or None."""
        d = snapshot.derived
        review = d.review if d is not None else None
        return play_blocker(
            self.state if self.enabled else None,
            snapshot.saved,
            snapshot.review_current,
            review is not None and review.approved,
            review.reason if review is not None else None,
        )

    def show(self, ports: list[str], blocker: str | None) -> None:
        """The link's state and whether play is allowed; call inside ``atomic()``."""
        self.dirty = False
        state = self.state
        if self.measured is not None:
            # Only while a motion plays: after it, the last measured pose would sit over the
            # editor's robot, which shows the playhead's pose.
            live = state is not None and state.connection == "connected"
            self.measured.visible = live and state is not None and state.activity == "playing"
        if not self.enabled or state is None:
            self.play.disabled = True
            self.reason.content = ""
            return
        if ports:
            self.port.options = ports
        connected = state.connection == "connected"
        self.connect.label = "Disconnect" if connected else "Connect"
        where = f" to `{state.port}`" if state.port else ""
        doing = f"playing `{state.motion}`" if state.activity == "playing" else state.activity
        lines = [f"**{state.connection.capitalize()}**{where} · {doing}"]
        if state.message:
            lines.append(state.message)
        if connected and state.calibration:
            lines.append(f"*{state.calibration[0].upper()}{state.calibration[1:]}*")
        self.status.content = "\n\n".join(lines)
        self.play.disabled = blocker is not None
        self.stop.disabled = not connected
        self.reason.content = f"*{blocker}*" if blocker else ""

    def take_telemetry(self) -> Telemetry | None:
        """The latest sample since the last call, drawn as the measured robot; or None."""
        sample, self._telemetry = self._telemetry, None
        if sample is None or self.measured is None:
            return None
        angles = np.asarray(sample.angles_rad, dtype=np.float64)
        pose = forward(self.geometry, angles[None]).poses[0]
        self.measured.show(RobotPose(pose, angles))
        return sample
