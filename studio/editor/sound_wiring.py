"""The Sound folder wired to a tab: an uploaded sound becomes the motion's soundtrack (one undo
step), its analysis (waveform, tempo, beats) is read off the tab's inbox when the soundtrack
changes, and the tempo, its estimate and the snap to beats are edits of the motion."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager

from engine.errors import IxiError
from engine.motion import Motion
from studio import soundtrack as sound
from studio.editor import sound_panel as sp
from studio.editor.actions import Actions
from studio.editor.handles import Inbox
from studio.service import Studio


class SoundWiring:
    """One tab's Sound folder and what its buttons do. ``name()`` is the library name of the
    motion the tab shows; ``rendering()`` the tab's lock and ``atomic()``, under which the
    folder is drawn."""

    def __init__(
        self,
        panel: sp.SoundPanel | None,
        studio: Studio,
        actions: Actions,
        inbox: Inbox,
        name: Callable[[], str],
        rendering: Callable[[], AbstractContextManager[None]],
        api_url: str | None,
    ) -> None:
        self.panel, self.studio, self.actions, self.inbox = panel, studio, actions, inbox
        self._name, self._rendering, self._api_url = name, rendering, api_url
        self.analysis: sound.SoundAnalysis | None = None
        self._shown: object = ()

    def upload(self, filename: str, data: bytes) -> None:
        """The sound kept beside the motion, and the motion's soundtrack naming it."""
        name = self._name()

        def attach(motion: Motion) -> Motion:
            return sp.with_soundtrack(sp.write_sound(self.studio, name, filename, data))(motion)

        self.actions.apply(attach, "soundtrack")

    def set_tempo(self, tempo_bpm: float) -> None:
        self.actions.apply(sp.with_tempo(tempo_bpm), "tempo")

    def estimate(self) -> None:
        """The tempo estimated from the sound, as the motion's."""
        try:
            found = sp.estimate(self.studio, self._name())
        except IxiError as exc:
            self.actions.notify_error(exc)
            return
        if found is not None:
            self.set_tempo(found.tempo_bpm)

    def snap(self) -> None:
        """Every keyframe within a quarter beat of a beat moved onto it (one undo step)."""
        a = self.analysis
        if a is not None:
            self.actions.apply(
                lambda m: sp.snap_motion(m, a.tempo_bpm, a.beat_offset_s), "snap to beats"
            )

    def motion_shown(self, motion: Motion) -> None:
        """The tab shows ``motion``: where its soundtrack changed, analyse it on the inbox."""
        if self.panel is None or motion.soundtrack == self._shown:
            return
        self._shown = motion.soundtrack
        self.inbox.post(lambda: self._analyse(motion))

    def _analyse(self, motion: Motion) -> None:
        analysis, note = None, ""
        if motion.soundtrack is not None:
            try:
                analysis = sound.analyse(self.studio, self._name(), motion=motion)
            except IxiError as exc:
                note = str(exc)
        with self._rendering():
            self.analysis = analysis
            if self.panel is not None:
                self.panel.show(motion, analysis, self._api_url, self._name(), note)
