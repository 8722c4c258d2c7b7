"""What a tab and its actions need from the editor that hosts them: `EditorContext`.

The tab and `Actions` are typed against this protocol, not against `studio.editor.app.Editor`,
so that neither imports the editor (which imports them) and a test can host a tab on anything
that has these few members.
"""

from __future__ import annotations

from typing import Protocol

from studio.editor.derived import Derived
from studio.editor.robot_panel import RobotBackend
from studio.editor.session import Session
from studio.service import Studio


class EditorContext(Protocol):
    """The editor as its tabs see it."""

    @property
    def studio(self) -> Studio:
        """The library, the reviews, the workspace table."""
        ...

    @property
    def robot(self) -> RobotBackend | None:
        """The robot link; None when the editor runs without one."""
        ...

    @property
    def api_url(self) -> str | None:
        """The service's address (``http://127.0.0.1:8000``), for links to its pages (the
        curve editor); None when the editor runs without one."""
        ...

    @property
    def origin(self) -> str:
        """Who the editor's own library saves (new, save as, import) come from, in `Change`."""
        ...

    def open_session(self, name: str) -> Session:
        """The session of library motion ``name``, shared with every tab that shows it."""
        ...

    def connected(self, client_id: int) -> bool:
        """Whether the browser of tab ``client_id`` is still there."""
        ...

    def robot_ports(self) -> list[str]:
        """What the robot panel offers to connect to (listed once, at start)."""
        ...

    def record_latency(self, seconds: float, derived: Derived) -> None:
        """How long an edit took from arriving to its path being handed to viser."""
        ...
