"""The sound folder: a motion's soundtrack (upload a WAV), its tempo, waveform and beats, snapping
keys to beats, and a player; with the editor-side actions the tab's callbacks call."""

from __future__ import annotations

import dataclasses
import html
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import viser
import viser.uplot as uplot

from engine.motion import Motion
from engine.soundtrack import MAX_TEMPO_BPM, MIN_TEMPO_BPM, Soundtrack
from engine.tempo import TempoEstimate, snap_to_beats
from studio import soundtrack as sound
from studio.atomic import write_atomic
from studio.editor.handles import Inbox, set_value
from studio.service import Studio
from studio.store import StoredMotion

FloatArray = npt.NDArray[np.float64]

WAVEFORM_HEIGHT_PX = 120
"""The waveform plot's height."""
SNAP_TOLERANCE_BEATS = 0.25
"""Snap moves a key onto a beat when it is within this share of a beat of it."""
_SCALES: dict[str, uplot.Scale] = {"x": {"time": False}, "y": {"range": [-1.0, 1.0]}}
_SERIES: tuple[uplot.Series, ...] = (
    {"label": "t (s)"},
    {"label": "min", "stroke": "#7c8da6", "width": 1},
    {"label": "max", "stroke": "#7c8da6", "width": 1},
    {"label": "beat", "stroke": "#e8590c", "width": 0, "points": {"show": True, "size": 7}},
)


def import_sound(studio: Studio, name: str, filename: str, data: bytes) -> sound.SoundImport:
    """The uploaded WAV ``data`` as motion ``name``'s soundtrack, the tempo estimated."""
    return sound.import_sound(studio, name, filename, data, origin="editor")


def write_sound(studio: Studio, name: str, filename: str, data: bytes) -> Soundtrack:
    """Check the uploaded WAV ``data``, write it beside motion ``name`` as ``NAME.wav``
    (atomically) and return the soundtrack to set on the session's motion (`with_soundtrack`),
    the tempo estimated: the session's save then writes the reference, without a second
    writer racing its autosave."""
    decoded = sound.read_sound(data, filename)
    found = sound.estimate_or_none(decoded)
    tempo = None
    if found is not None and found.confidence >= sound.MIN_CONFIDENCE:
        tempo = float(np.clip(found.tempo_bpm, MIN_TEMPO_BPM, MAX_TEMPO_BPM))
    soundtrack = Soundtrack(sound.sound_file_name(name), tempo_bpm=tempo)
    write_atomic(studio.store.folder / soundtrack.file, data)
    return soundtrack


def with_soundtrack(soundtrack: Soundtrack | None) -> Callable[[Motion], Motion]:
    """The edit that sets a motion's soundtrack (for `Actions.apply`)."""
    return lambda motion: dataclasses.replace(motion, soundtrack=soundtrack)


def with_tempo(tempo_bpm: float) -> Callable[[Motion], Motion]:
    """The edit that sets a motion's soundtrack tempo (`MotionError` without a soundtrack)."""

    def edit(motion: Motion) -> Motion:
        if motion.soundtrack is None:
            raise sound.NoSoundError("the motion has no soundtrack: upload a WAV file first")
        changed = dataclasses.replace(motion.soundtrack, tempo_bpm=float(tempo_bpm))
        return dataclasses.replace(motion, soundtrack=changed)

    return edit


def set_tempo(studio: Studio, name: str, tempo_bpm: float) -> StoredMotion:
    """Motion ``name`` saved with its soundtrack's tempo set to ``tempo_bpm``."""
    stored = studio.store.get(name)
    soundtrack = stored.motion.soundtrack
    if soundtrack is None:
        raise sound.NoSoundError(f"motion {name!r} has no soundtrack: import one first")
    changed = dataclasses.replace(soundtrack, tempo_bpm=float(tempo_bpm))
    motion = dataclasses.replace(stored.motion, soundtrack=changed)
    return studio.save(name, motion, base_sha256=stored.sha256, origin="editor")


def estimate(studio: Studio, name: str) -> TempoEstimate | None:
    """The tempo of motion ``name``'s sound, estimated afresh (None: no beat found)."""
    _, path = sound.load_soundtrack(studio, name)
    return sound.estimate_or_none(sound.read_sound(path.read_bytes(), path.name))


def snap_motion(
    motion: Motion, tempo_bpm: float, offset_s: float, tolerance_s: float | None = None
) -> Motion:
    """``motion`` with its keys moved onto the beats offset_s + k · 60 / tempo_bpm (the motion's
    time: `SoundAnalysis.beat_offset_s`) where one is within ``tolerance_s`` (default a quarter
    beat); the first key stays at 0 and no two keys share a time (`engine.tempo.snap_to_beats`).
    Handles keep their lengths (a handle longer than its segment is shortened to it)."""
    tolerance = SNAP_TOLERANCE_BEATS * 60.0 / tempo_bpm if tolerance_s is None else tolerance_s
    times = snap_to_beats(motion.times_s, tempo_bpm, offset_s, tolerance)
    if np.array_equal(times, motion.times_s):
        return motion
    return dataclasses.replace(motion, times_s=times)


def audio_html(api_url: str | None, name: str, soundtrack: Soundtrack | None) -> str:
    """An <audio controls> element playing motion ``name``'s sound from the API, or a line
    saying why there is none."""
    if soundtrack is None:
        return "<p style='opacity:0.7'>No soundtrack: upload a WAV file.</p>"
    if api_url is None:
        return f"<p style='opacity:0.7'>{html.escape(soundtrack.file)} (no player: the editor "
        "runs without the service)</p>"
    src = f"{api_url.rstrip('/')}/api/motions/{name}/soundtrack"
    return (f"<audio controls preload='metadata' style='width:100%' "
            f"src='{html.escape(src, quote=True)}'></audio>")  # fmt: skip


def waveform_data(analysis: sound.SoundAnalysis) -> tuple[FloatArray, ...]:
    """The plot's columns in the motion's time: x, min, max (NaN at the beats' x) and the beat
    ticks (0 at the beats, NaN elsewhere)."""
    shift = analysis.soundtrack.offset_s
    t = analysis.waveform.times_s - shift
    beats = analysis.beats_s
    x = np.concatenate([t, beats])
    order = np.argsort(x, kind="stable")
    nan_beats = np.full(len(beats), np.nan)
    low = np.concatenate([analysis.waveform.minimum, nan_beats])[order]
    high = np.concatenate([analysis.waveform.maximum, nan_beats])[order]
    ticks = np.concatenate([np.full(len(t), np.nan), np.zeros(len(beats))])[order]
    return x[order], low, high, ticks


class SoundPanel:
    """The folder's handles; actions go to the tab's callbacks: ``on_upload(file name, bytes)``,
    ``on_tempo(bpm)`` when the tempo is typed, ``on_estimate()`` and ``on_snap()``."""

    def __init__(
        self,
        gui: viser.GuiApi,
        inbox: Inbox,
        on_upload: Callable[[str, bytes], None],
        on_tempo: Callable[[float], None],
        on_estimate: Callable[[], None],
        on_snap: Callable[[], None],
    ) -> None:
        with gui.add_folder("Sound", expand_by_default=False):
            self.upload = gui.add_upload_button(
                "Upload WAV", icon=viser.Icon.MUSIC, mime_type="audio/wav",
                hint="The motion's soundtrack: a WAV file (PCM or float, mono or stereo)",
            )  # fmt: skip
            self.tempo = gui.add_number("Tempo (BPM)", 100.0, min=MIN_TEMPO_BPM,
                                        max=MAX_TEMPO_BPM, step=0.1, disabled=True)  # fmt: skip
            self.estimate = gui.add_button("Estimate", icon=viser.Icon.WAVE_SINE, disabled=True)
            self.status = gui.add_markdown("")
            empty = np.zeros(0)
            self.plot = gui.add_uplot((empty, empty, empty, empty), _SERIES, scales=_SCALES,
                                      legend={"show": False}, height=WAVEFORM_HEIGHT_PX,
                                      visible=False)  # fmt: skip
            self.snap = gui.add_button("Snap keys to beats", icon=viser.Icon.MAGNET, disabled=True)
            self.player = gui.add_html(audio_html(None, "", None))
        self._src = ""
        inbox.on_upload(self.upload, on_upload)
        inbox.on_value(self.tempo, lambda value: on_tempo(float(value)))
        inbox.on_click(self.estimate, on_estimate)
        inbox.on_click(self.snap, on_snap)

    def show(
        self,
        motion: Motion,
        analysis: sound.SoundAnalysis | None,
        api_url: str | None = None,
        name: str | None = None,
        note: str = "",
    ) -> None:
        """The soundtrack of ``motion`` (library name ``name``, default its own), its analysis
        (None: none, or the sound cannot be read: ``note`` says why) and the player."""
        soundtrack = motion.soundtrack
        has_sound = soundtrack is not None
        self.estimate.disabled = not has_sound
        self.tempo.disabled = not has_sound
        self.snap.disabled = analysis is None
        if analysis is not None:
            set_value(self.tempo, round(analysis.tempo_bpm, 2))
            self.plot.data = waveform_data(analysis)
            source = "from the motion" if analysis.tempo_source == "soundtrack" else "estimated"
            self.status.content = (
                f"{analysis.sound.duration_s:.1f} s, {analysis.tempo_bpm:.1f} BPM ({source}, "
                f"confidence {analysis.beat.confidence:.2f}) {note}"
            )
        else:
            self.status.content = note
        self.plot.visible = analysis is not None
        src = audio_html(api_url, name or motion.name, soundtrack)
        if src != self._src:  # a new <audio> element restarts playback: only on a change
            self.player.content, self._src = src, src
