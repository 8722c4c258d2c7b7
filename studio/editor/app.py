"""The editor: a viser server in the studio's process, one `Tab` per browser tab, one `Session`
per motion being edited, all going through the studio's `Studio`.

The editor is what its tabs know as their `EditorContext`; they never import it.
"""

from __future__ import annotations

import logging
import threading
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import viser

from engine.errors import IxiError
from studio.editor import edits
from studio.editor.derived import Derived
from studio.editor.robot_panel import RobotBackend, RobotEvent
from studio.editor.session import Session
from studio.editor.site_guard import guarded_viser_server
from studio.editor.tab import Tab
from studio.editor.timeline import Animator
from studio.service import Change, Studio
from studio.sites import SitePolicy
from studio.store import check_name

log = logging.getLogger(__name__)

LATENCIES_KEPT = 1000
"""Edit-to-path latencies kept for `Editor.latencies` (the benchmark reads them)."""
CAMERA_POSITION_MM = (18.0, 190.0, 95.0)
CAMERA_LOOK_AT_MM = (22.0, 0.0, 0.0)
CAMERA_FOV_RAD = 0.75
"""The first view: framed on the head and its magnified path, from in front of the robot and
a little above, the ghost beside it."""


@dataclass(frozen=True)
class Latency:
    """How long one edit took from arriving to its path being handed to viser."""

    seconds: float
    preview: bool
    """True for a drag's preview, False for a committed version (both reviewed in full)."""


class Editor:
    """The 3D motion editor on ``host``:``port`` (the next free port if it is taken).

    ``ixi-studio serve`` constructs it in its lifespan with the service's `Studio` (and the
    robot link, when there is one), calls `start`, and `stop` on shutdown. ``sites``: which
    Host names and page Origins its page and websocket serve (others get 403, see
    `studio.editor.site_guard`); None: `SitePolicy.for_bind` of ``host``.
    """

    def __init__(
        self,
        studio: Studio,
        host: str = "127.0.0.1",
        port: int = 8080,
        robot: RobotBackend | None = None,
        motion: str | None = None,
        sites: SitePolicy | None = None,
        api_url: str | None = None,
    ) -> None:
        self.studio, self.host, self.robot = studio, host, robot
        self.api_url = api_url
        self.sites = SitePolicy.for_bind(host) if sites is None else sites
        self._requested_port = port
        self._first_motion = motion
        self._server: viser.ViserServer | None = None
        self._sessions: dict[str, Session] = {}
        self._tabs: dict[int, Tab] = {}
        self._lock = threading.RLock()
        self._last_opened: str | None = motion
        self._unsubscribe: list[Callable[[], None]] = []
        self._animator = Animator(self._tick)
        self._latencies: deque[Latency] = deque(maxlen=LATENCIES_KEPT)
        self._ports: list[str] = []
        self.origin = f"editor-{uuid.uuid4().hex[:8]}"

    # --- lifecycle -----------------------------------------------------------------------

    def start(self) -> None:
        """Open the server (it runs in its own threads) and start listening to the studio."""
        server = guarded_viser_server(
            self.sites,
            host=self.host,
            port=self._requested_port,
            label="IXI Motion Studio",
            verbose=False,
        )
        self._server = server
        server.gui.configure_theme(
            control_width="large", show_share_button=False, brand_color=(30, 110, 255)
        )
        server.scene.set_up_direction("+z")
        server.scene.world_axes.visible = False
        camera = server.initial_camera
        camera.position, camera.look_at = CAMERA_POSITION_MM, CAMERA_LOOK_AT_MM
        camera.up = (0.0, 0.0, 1.0)
        camera.near, camera.far, camera.fov = 1.0, 5000.0, CAMERA_FOV_RAD
        self._add_floor(server)
        self.studio.ensure_table(build=False)
        self._unsubscribe.append(self.studio.subscribe(self._library_changed))
        if self.robot is not None:
            self._unsubscribe.append(self.robot.subscribe(self._robot_event))
            self._refresh_ports()
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        self._animator.start()

    def stop(self) -> None:
        """Save what is unsaved, close the sessions and the server."""
        for unsubscribe in self._unsubscribe:
            unsubscribe()
        self._unsubscribe.clear()
        self._animator.stop()
        with self._lock:
            sessions, self._sessions = list(self._sessions.values()), {}
            tabs, self._tabs = list(self._tabs.values()), {}
        for tab in tabs:
            tab.close()
        for session in sessions:
            session.close()
        if self._server is not None:
            self._server.stop()
            self._server = None

    @property
    def server(self) -> viser.ViserServer:
        if self._server is None:
            raise RuntimeError("the editor is not started: call start() first")
        return self._server

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        """Where browsers open the editor."""
        return f"http://{self.host}:{self.port}"

    def _add_floor(self, server: viser.ViserServer) -> None:
        """A grid under the robot and a marker of its front: what a newcomer needs to read it."""
        floor_z = float(self.studio.geometry.wheel_centers[:, 2].min()) - 15.5
        server.scene.add_grid(
            "/floor",
            width=240.0,
            height=160.0,
            cell_size=10.0,
            section_size=50.0,
            position=(40.0, 0.0, floor_z),
        )
        server.scene.add_label(
            "/front", "front (+y): where IXI-Play looks", position=(0.0, 45.0, floor_z + 2.0)
        )

    # --- tabs ----------------------------------------------------------------------------

    def _connect(self, client: viser.ClientHandle) -> None:
        try:
            session = self.open_session(self._default_motion())
        except IxiError as exc:
            client.add_notification("Cannot open a motion", str(exc), color="red")
            return
        tab = Tab(self, client, session)
        with self._lock:
            self._tabs[client.client_id] = tab

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            tab = self._tabs.pop(client.client_id, None)
        if tab is not None:
            # The session stays open after its last tab, with its undo history: a reloaded
            # page finds it again. Its edits are saved already (autosave); `stop` closes it.
            tab.close()

    def connected(self, client_id: int) -> bool:
        """Whether the browser of tab ``client_id`` is still there (it may have gone before
        viser runs the disconnect callback)."""
        server = self._server
        return server is not None and client_id in server.get_clients()

    def tabs(self) -> list[Tab]:
        with self._lock:
            return list(self._tabs.values())

    def _tick(self, now_s: float) -> None:
        for tab in self.tabs():
            tab.tick(now_s)

    # --- sessions ------------------------------------------------------------------------

    def _default_motion(self) -> str:
        """What a new tab opens: the motion opened last (so a second tab joins the first), the
        one asked for, or the library's first; a new one in an empty library."""
        names = self.library_names()
        for name in (self._last_opened, self._first_motion):
            if name is not None and name in names:
                return name
        if names:
            return names[0]
        untitled = self.studio.create("untitled", edits.blank("untitled"), origin=self.origin)
        return untitled.motion.name

    def library_names(self) -> list[str]:
        return self.studio.store.names()

    def open_session(self, name: str) -> Session:
        """The session of library motion ``name``, shared with every tab that shows it."""
        check_name(name)
        with self._lock:
            session = self._sessions.get(name)
            if session is None:
                session = Session(self.studio, name, f"{self.origin}:{name}")
                self._sessions[name] = session
            self._last_opened = name
            return session

    def _library_changed(self, change: Change) -> None:
        with self._lock:
            session = self._sessions.get(change.name)
        if session is not None:
            session.library_changed(change)
        for tab in self.tabs():
            tab.library_changed()

    # --- the robot, measurements ---------------------------------------------------------

    def _robot_event(self, event: RobotEvent) -> None:
        for tab in self.tabs():
            tab.on_robot(event)

    def _refresh_ports(self) -> None:
        if self.robot is None:
            return
        try:
            self._ports = self.robot.ports()
        except Exception as exc:  # a link that cannot list ports still plays on "twin"
            log.warning("cannot list robot ports: %s", exc)
            self._ports = ["twin"]

    def robot_ports(self) -> list[str]:
        return list(self._ports)

    def record_latency(self, seconds: float, derived: Derived) -> None:
        self._latencies.append(Latency(seconds, derived.preview))

    @property
    def latencies(self) -> list[Latency]:
        """The last edits' times from arriving to their path being assigned, oldest first."""
        return list(self._latencies)
