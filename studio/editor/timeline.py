"""The timeline: the playhead slider with the keyframe times on it, play/pause and loop, and the
one thread that advances every playing tab in real time."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import viser

from studio.editor.handles import Inbox, set_value

FloatArray = npt.NDArray[np.float64]
log = logging.getLogger(__name__)

FRAME_RATE_HZ = 30.0
"""How often playing tabs redraw the robot: smooth to the eye, and within what software WebGL
in a headless browser can render (VISER_NOTES.md: 16–26 fps at half resolution)."""
MAX_MARKS = 40
"""More keyframes than this (a sampled circle has 176) get no marks: they would be a smear."""
TICK_STEPS_S = (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 60.0)
"""The labelled ticks' spacing, the smallest that keeps at most `MAX_TICKS` of them."""
MAX_TICKS = 8


def time_ticks(duration_s: float) -> tuple[tuple[float, str], ...]:
    """The slider's labelled marks: seconds at a round spacing, "0 s" to the end."""
    step = next((s for s in TICK_STEPS_S if duration_s / s <= MAX_TICKS), TICK_STEPS_S[-1])
    count = math.floor(duration_s / step + 1e-9)
    return tuple((round(i * step, 3), f"{i * step:g} s") for i in range(count + 1))


def slider_marks(
    duration_s: float, keyframe_times_s: FloatArray
) -> tuple[float | tuple[float, str], ...]:
    """Labelled ticks in seconds (the slider is labelled "Time (s)"), and an unlabelled mark at
    every keyframe while there are at most `MAX_MARKS` of them."""
    keys: tuple[float, ...] = ()
    if len(keyframe_times_s) <= MAX_MARKS:
        keys = tuple(round(float(t), 3) for t in keyframe_times_s)
    ticks = time_ticks(duration_s)
    at = {value for value, _ in ticks}
    return (*ticks, *(t for t in keys if t not in at))


STEP_S = 0.01
"""The slider's step: 5 samples at 500 Hz."""


class TimelinePanel:
    """The timeline folder of one tab."""

    def __init__(
        self,
        gui: viser.GuiApi,
        inbox: Inbox,
        on_seek: Callable[[float], None],
        on_play: Callable[[], None],
        on_loop: Callable[[bool], None],
    ) -> None:
        self._gui, self._inbox, self._on_seek = gui, inbox, on_seek
        self._folder = gui.add_folder("Timeline")
        with self._folder:
            self.slider = self._slider(1.0, None)
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.loop = gui.add_checkbox("Loop", False, hint="Play again from the start at the end")
            self.readout = gui.add_markdown("")
        self._duration_s = 1.0
        self._marks: tuple[float | tuple[float, str], ...] | None = None
        inbox.on_click(self.play, on_play)
        inbox.on_value(self.loop, lambda value: on_loop(bool(value)))

    def _slider(
        self,
        end_s: float,
        marks: tuple[float | tuple[float, str], ...] | None,
        order: float | None = None,
    ) -> viser.GuiSliderHandle[float]:
        slider = self._gui.add_slider(
            "Time (s)",
            min=0.0,
            max=end_s,
            step=STEP_S,
            initial_value=0.0,
            marks=marks,
            order=order,
        )
        self._inbox.on_value(slider, lambda value: self._on_seek(float(value)))
        return slider

    def show_motion(self, duration_s: float, keyframe_times_s: FloatArray, loop: bool) -> None:
        """The slider's range and the keyframes' marks; a looping motion ticks Loop."""
        self._duration_s = duration_s
        end = max(STEP_S, round(duration_s / STEP_S) * STEP_S)
        marks = slider_marks(duration_s, keyframe_times_s)
        if marks != self._marks:
            # viser sets a slider's marks only when it is made: a new slider takes its place.
            value, order = float(self.slider.value), self.slider.order
            self.slider.remove()
            with self._folder:
                self.slider = self._slider(end, marks, order)
            set_value(self.slider, min(value, end))
            self._marks = marks
        self.slider.max = end
        if loop:
            set_value(self.loop, True)

    def show_time(self, t_s: float, playing: bool) -> None:
        """The playhead, on the slider and in words."""
        set_value(self.slider, min(round(t_s / STEP_S) * STEP_S, self.slider.max))
        self.play.label = "Pause" if playing else "Play"
        self.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY
        self.readout.content = f"t = {t_s:.2f} s of {self._duration_s:.2f} s"


class Animator:
    """Calls ``tick`` at `FRAME_RATE_HZ` from one thread until `stop`."""

    def __init__(self, tick: Callable[[float], None], rate_hz: float = FRAME_RATE_HZ) -> None:
        self._tick, self._period_s = tick, 1.0 / rate_hz
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="editor-animator", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)

    def _run(self) -> None:
        next_s = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            try:
                self._tick(now)
            except Exception:  # a failing frame must not stop playback in the other tabs
                log.exception("editor frame failed")
            # Fixed-rate schedule without drift; after a slow frame, skip rather than catch up.
            next_s = max(next_s + self._period_s, time.monotonic())
            self._stop.wait(max(0.0, next_s - time.monotonic()))


def advance(t_s: float, dt_s: float, duration_s: float, loop: bool) -> tuple[float, bool]:
    """The playhead after ``dt_s`` of real time, and whether it is still playing: a loop wraps,
    anything else stops at the end."""
    t = t_s + dt_s
    if t < duration_s:
        return t, True
    if loop and duration_s > 0:
        return t % duration_s, True
    return duration_s, False
