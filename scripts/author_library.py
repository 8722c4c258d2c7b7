"""Author the motion library, trajectories/*.json, from the keyframes written out below.

Run from the repository root: ``.venv/bin/python scripts/author_library.py`` writes every
motion that passes (through `studio.motion_file.save_motion`, so the files are canonical);
``--check`` writes nothing and prints each motion's review (duration, least workspace margin,
worst saturation, p95 tracking errors, warnings), exiting 1 when one is not approved, has a
warning or comes closer than `MIN_MARGIN_MM` to the workspace's edge. Give motion names to do
only those. trajectories/README.md says how the motions were tuned against the review.

Poses are written in the file's units: mm and degrees. Remember the axes (docs/conventions.md):
+y is forward, +z up; roll nods (+ lifts the chin), pitch tilts sideways (+ to IXI-Play's
right), yaw turns (+ to IXI-Play's left).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from engine.motion import Interpolation, Motion
from engine.review import Review, review
from studio.motion_file import save_motion

LIBRARY = Path(__file__).resolve().parent.parent / "trajectories"
"""Where the motions go."""
MIN_MARGIN_MM = 0.3
"""Every sample of a library motion stays at least this far inside the workspace (on
`Check.margin`'s scale): the review's caution band (0.2 mm) plus some room."""

MJ, EASE, CUBIC, HOLD = (
    Interpolation.MINIMUM_JERK,
    Interpolation.EASE_IN_OUT,
    Interpolation.CUBIC,
    Interpolation.HOLD,
)


@dataclass(frozen=True)
class Key:
    """A keyframe in the file's units: time s, position mm, angles deg, and how the segment
    that starts here is interpolated."""

    t: float
    how: Interpolation
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0


def build(name: str, description: str, keys: Sequence[Key], loop: bool = False) -> Motion:
    """The motion of ``keys`` (angles converted to radians)."""
    times = [k.t for k in keys]
    poses = [
        [k.x, k.y, k.z, math.radians(k.roll), math.radians(k.pitch), math.radians(k.yaw)]
        for k in keys
    ]
    return Motion(
        name=name,
        times_s=np.array(times),
        poses=np.array(poses),
        interpolations=tuple(k.how for k in keys),
        description=description,
        loop=loop,
    )


# --- the motions ------------------------------------------------------------------------------


def nod_yes() -> Motion:
    keys = [
        Key(0.00, MJ),
        # Anticipation: the chin lifts a little before it drops.
        Key(0.30, MJ, z=0.1, roll=2.0),
        # The first nod, deep, the head dipping and reaching forward with it.
        Key(0.86, MJ, y=0.5, z=-0.5, roll=-8.0),
        Key(1.32, MJ, z=0.1, roll=1.5),
        # A second, smaller nod: the "yes, yes" echo.
        Key(1.72, MJ, y=0.3, z=-0.3, roll=-5.0),
        Key(2.12, MJ, roll=1.0),
        # Settle.
        Key(2.56, MJ),
    ]
    return build(
        "nod-yes",
        "Yes: the chin lifts a little (anticipation), then two nods, a deep one and a smaller "
        "echo, dipping and reaching forward, and the head settles at home. 2.6 s, from home to "
        "home. Use it to agree, to confirm a child's answer or to say 'I understood'.",
        keys,
    )


def shake_no() -> Motion:
    keys = [
        Key(0.00, MJ),
        # Anticipation: a small tuck of the chin.
        Key(0.30, MJ, z=-0.2, roll=-3.0),
        Key(0.72, MJ, roll=-3.0, yaw=16.0, pitch=-0.5),
        Key(1.26, MJ, roll=-3.5, yaw=-18.0, pitch=0.5),
        Key(1.72, MJ, roll=-3.0, yaw=12.0, pitch=-0.5),
        Key(2.12, MJ, roll=-2.0, yaw=-6.0, pitch=0.3),
        Key(2.48, MJ, roll=-1.0, yaw=1.5),
        Key(3.00, MJ),
    ]
    return build(
        "shake-no",
        "No: the chin tucks a little, then the head shakes left and right in decreasing, "
        "uneven swings (16°, 18°, 12°, 6° of yaw), overshoots home by a hair and settles. "
        "3.0 s, from home to home. Use it to disagree, to say 'not that one' or 'try again'.",
        keys,
    )


def look_around() -> Motion:
    keys = [
        Key(0.00, MJ),
        # To the left, the head leading with a little lift and tilt.
        Key(1.10, CUBIC, x=-1.0, roll=4.0, pitch=-3.0, yaw=28.0),
        Key(1.70, CUBIC, x=-1.2, roll=5.0, pitch=-3.5, yaw=31.0),
        Key(2.10, MJ, x=-1.0, roll=4.5, pitch=-3.0, yaw=29.0),
        # Across to the right, passing low through the middle.
        Key(3.60, CUBIC, x=1.0, roll=2.0, pitch=3.5, yaw=-27.0),
        Key(4.20, CUBIC, x=1.1, roll=3.0, pitch=4.0, yaw=-30.0),
        Key(4.60, MJ, x=1.0, roll=2.5, pitch=3.5, yaw=-28.0),
        # A glance up in the middle, then home.
        Key(5.70, MJ, y=-0.5, roll=8.0, yaw=-4.0),
        Key(6.30, MJ, y=-0.5, roll=9.0, yaw=-2.0),
        Key(7.50, MJ),
    ]
    return build(
        "look-around",
        "Looking around the room: the head turns to the left and lingers, sweeps across to "
        "the right and lingers, glances up in the middle and comes home. 7.5 s, from home to "
        "home. Use it when IXI-Play is idle and exploring, or when it searches for something.",
        keys,
    )


def curious_tilt() -> Motion:
    keys = [
        Key(0.00, MJ),
        # Anticipation: a small tilt the other way.
        Key(0.35, MJ, pitch=-2.0),
        # The tilt, leaning in with the chin a little up.
        Key(1.40, CUBIC, y=1.0, roll=3.0, pitch=11.0, yaw=3.0),
        # "Hmm?": the tilt goes a little further as it lingers.
        Key(2.00, CUBIC, y=1.2, roll=3.5, pitch=12.5, yaw=4.0),
        Key(2.50, MJ, y=1.1, roll=3.0, pitch=12.0, yaw=3.5),
        Key(3.60, MJ),
    ]
    return build(
        "curious-tilt",
        "Curious: the head tilts a little the other way, then leans in and tilts to its right "
        "with the chin up, lingers while the tilt deepens, and comes back home. 3.6 s, from "
        "home to home. Use it for 'what is that?', when something new appears or a child "
        "asks a question.",
        keys,
    )


def happy_bounce() -> Motion:
    keys = [
        Key(0.00, MJ),
        Key(0.25, CUBIC, z=-0.4, roll=1.0),
        Key(0.55, CUBIC, z=1.0, roll=4.0, pitch=2.0),
        Key(0.85, CUBIC, z=-0.3, roll=3.0, pitch=0.0),
        Key(1.15, CUBIC, z=0.9, roll=4.0, pitch=-2.0),
        Key(1.45, CUBIC, z=-0.2, roll=3.0, pitch=0.0),
        Key(1.75, CUBIC, z=0.7, roll=4.0, pitch=2.0),
        Key(2.10, CUBIC, z=0.0, roll=2.0, pitch=0.0),
        Key(2.60, MJ),
    ]
    return build(
        "happy-bounce",
        "Happy: three bouncy hops with the chin up, the head swaying to one side and the other "
        "on each hop, smaller each time, then home. 2.6 s, from home to home. Use it for joy: a "
        "right answer, a greeting, a finished game.",
        keys,
    )


def surprised() -> Motion:
    keys = [
        Key(0.00, MJ),
        # Anticipation: a tiny dip.
        Key(0.20, MJ, z=-0.2, roll=-1.5),
        # The flinch: up and back with the chin raised, in under a fifth of a second. Quick
        # moves must be small: a wheel can go about 0.1 rad this fast before its duty saturates.
        Key(0.38, CUBIC, y=-1.5, z=0.3, roll=4.0),
        # The take: still rising, slower, as it stares...
        Key(0.95, CUBIC, y=-2.4, z=0.6, roll=6.5),
        # ...then it settles a little, frozen.
        Key(1.40, MJ, y=-2.3, z=0.55, roll=6.0),
        Key(2.50, MJ),
    ]
    return build(
        "surprised",
        "Surprised: a tiny dip, then the head flinches up and back with the chin raised in "
        "under a fifth of a second, keeps rising slowly as it stares (to 6.5° and 2.4 mm "
        "back), freezes and relaxes back home. 2.5 s, from home to home. Use it for 'oh!': a "
        "sudden sound, a surprise in a story, an unexpected answer.",
        keys,
    )


def sleepy() -> Motion:
    keys = [
        Key(0.00, MJ),
        # A yawn: the chin rises slowly and the head stretches up.
        Key(1.40, CUBIC, z=0.8, roll=6.0, pitch=-1.5),
        Key(2.00, MJ, z=0.9, roll=7.0, pitch=-2.0),
        # It drops, and sinks into a droop that lolls to one side.
        Key(4.20, CUBIC, z=-1.0, roll=-8.0, pitch=3.5),
        Key(5.00, MJ, z=-1.2, roll=-9.0, pitch=4.0),
        # It catches itself...
        Key(5.45, MJ, z=-0.5, roll=-4.0, pitch=2.0),
        # ...and droops again, further.
        Key(7.20, CUBIC, z=-1.3, roll=-10.0, pitch=4.0),
        Key(8.00, EASE, z=-1.4, roll=-11.0, pitch=4.5),
        # Then it lifts, slowly, home.
        Key(9.80, MJ),
    ]
    return build(
        "sleepy",
        "Sleepy: a slow yawn with the chin up, then the head sinks and droops to one side, "
        "catches itself, droops again and slowly lifts back home. 9.8 s, from home to home. "
        "Use it at bedtime stories, when a session ends or when nobody has played for a while.",
        keys,
    )


def breathing_idle() -> Motion:
    keys = [
        # Inhale (1.6 s): the head rises a little with the chin; exhale (2.4 s), slower.
        Key(0.00, CUBIC),
        Key(0.60, CUBIC, z=0.25, roll=0.5, pitch=0.2),
        Key(1.60, CUBIC, z=0.7, roll=1.6, pitch=0.6),
        Key(2.20, CUBIC, z=0.6, roll=1.3, pitch=0.5),
        Key(3.40, CUBIC, z=0.1, roll=0.2, pitch=-0.2),
        Key(4.00, CUBIC),
    ]
    return build(
        "breathing-idle",
        "Breathing: the head rises a little (0.7 mm) and lifts its chin (1.6°) on each breath "
        "in (1.6 s) and sinks on the slower breath out (2.4 s), tilting a hair to the side. "
        "4.0 s, loops seamlessly (it ends where it starts and its spline is periodic). Play it "
        "in a loop whenever IXI-Play has nothing else to do, so that it never looks switched "
        "off.",
        keys,
        loop=True,
    )


def dance() -> Motion:
    beat = 0.6
    keys = [Key(0.00, MJ)]
    figure = [
        # sway right, bob, sway left, bob ...
        dict(x=2.5, z=-0.3, pitch=6.0, yaw=-5.0),
        dict(x=0.0, z=0.6, roll=3.0),
        dict(x=-2.5, z=-0.3, pitch=-6.0, yaw=5.0),
        dict(x=0.0, z=0.6, roll=3.0),
        dict(x=2.8, z=-0.3, pitch=6.5, yaw=-6.0),
        dict(x=0.0, z=0.6, roll=3.0),
        dict(x=-2.8, z=-0.3, pitch=-6.5, yaw=6.0),
        dict(x=0.0, z=0.6, roll=3.0),
        # a turn to the left and one to the right
        dict(yaw=20.0, roll=4.0, y=1.0),
        dict(yaw=-20.0, roll=4.0, y=1.0),
        dict(yaw=15.0, roll=2.0),
        dict(yaw=-10.0, roll=2.0),
        # flourish: chin up
        dict(z=0.8, roll=7.0),
    ]
    t = 0.8
    keys.append(Key(t, CUBIC, **figure[0]))
    for pose in figure[1:]:
        t += beat
        keys.append(Key(round(t, 3), CUBIC, **pose))
    keys[-1] = Key(keys[-1].t, MJ, **figure[-1])
    keys.append(Key(round(t + 1.0, 3), MJ))
    return build(
        "dance",
        "Dancing at 100 beats a minute: swaying from side to side with a bob on every "
        "other beat, two turns, and a chin-up flourish, then home. 9.0 s, from home to home. "
        "Use it for music, a celebration or a dance game.",
        keys,
    )


def listening() -> Motion:
    keys = [
        Key(0.00, MJ),
        # Turning towards the speaker and leaning in, head slightly tilted.
        Key(1.00, CUBIC, y=1.8, roll=3.0, pitch=-5.0, yaw=8.0),
        Key(1.60, CUBIC, y=2.0, roll=3.5, pitch=-6.0, yaw=8.5),
        # "Mm-hm": two small nods while it listens.
        Key(2.00, CUBIC, y=2.1, roll=0.5, pitch=-6.0, yaw=8.5),
        Key(2.40, CUBIC, y=2.0, roll=3.5, pitch=-6.0, yaw=8.5),
        Key(2.80, CUBIC, y=2.1, roll=1.0, pitch=-6.0, yaw=8.5),
        Key(3.20, CUBIC, y=2.0, roll=3.0, pitch=-6.5, yaw=8.0),
        Key(4.00, MJ, y=1.9, roll=3.0, pitch=-6.0, yaw=8.0),
        Key(5.20, MJ),
    ]
    return build(
        "listening",
        "Listening: the head turns a little towards the speaker, leans in with a slight tilt, "
        "gives two small 'mm-hm' nods and comes back home. 5.2 s, from home to home. Use it "
        "while a child talks to IXI-Play or answers a question.",
        keys,
    )


CIRCLE_RADIUS_MM = 7.6
"""The circle's radius: 8.0 mm is approved without warnings (the support tubes stop the ring
at 8 − R mm of margin, and the wheels do not saturate at 1 Hz until 7.9 mm, then under 0.2 %);
7.6 mm keeps `MIN_MARGIN_MM` and then some."""
CIRCLE_PERIODS = 4
"""Full periods at the full radius: the steady part the tests look at."""
CIRCLE_RAMP_S = 1.5
"""The radius's run-in and run-out, s."""
CIRCLE_KEYS_PER_PERIOD = 25
"""Keyframes a period (every 40 ms): the cubic spline through them is a sinusoid to 0.1 µm."""


def _smoothstep(s: float) -> float:
    """The minimum-jerk profile 10s³ − 15s⁴ + 6s⁵ on [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10 - 15 * s + 6 * s * s)


def xy_circle() -> Motion:
    """The thesis's 1 Hz circle (7.3, figure 7.8), with a radius ramp in and out."""
    ramp, periods, n = CIRCLE_RAMP_S, CIRCLE_PERIODS, CIRCLE_KEYS_PER_PERIOD
    duration = 2 * ramp + periods
    keys = []
    for i in range(round(duration * n) + 1):
        t = i / n
        r = CIRCLE_RADIUS_MM * _smoothstep(min(t, duration - t) / ramp)
        angle = 2 * math.pi * t
        x, y = round(r * math.cos(angle), 4) + 0.0, round(r * math.sin(angle), 4) + 0.0
        keys.append(Key(round(t, 6), CUBIC, x=x, y=y))
    return build(
        "xy-circle",
        "The thesis's tracking test (section 7.3, figure 7.8): the head's centre follows a "
        f"circle of radius {CIRCLE_RADIUS_MM:g} mm in the xy-plane at 1 Hz, counter-clockwise "
        "seen from above, without turning, so that each wheel's reference is a 1 Hz sinusoid. "
        f"The radius grows from 0 over {ramp:g} s (minimum-jerk), stays for {periods} full "
        f"periods and shrinks back over {ramp:g} s: {duration:.1f} s, from home to home. "
        "The review approves circles without warnings up to 8.0 mm, where the support tubes "
        f"stop the ring (its margin is 8 − R mm); {CIRCLE_RADIUS_MM:g} mm keeps 0.4 mm of it, "
        "above the library's 0.3 mm. At 1 Hz the motors are not the limit: peak wheel speed "
        "1.0 rad/s, no saturation. Use it to check a robot's tracking against the thesis, not "
        "in an app.",
        keys,
    )


MOTIONS: tuple[Callable[[], Motion], ...] = (
    nod_yes,
    shake_no,
    look_around,
    curious_tilt,
    happy_bounce,
    surprised,
    sleepy,
    breathing_idle,
    dance,
    listening,
    xy_circle,
)


# --- writing and checking -------------------------------------------------------------------


def problems(result: Review) -> list[str]:
    """Why a motion does not belong in the library: not approved, warnings, low margin."""
    found = [] if result.approved else [f"not approved: {result.reason}"]
    found += list(result.warnings)
    margin = float(result.check.margin.min())
    if margin < MIN_MARGIN_MM:
        found.append(f"least margin {margin:.2f} mm is under {MIN_MARGIN_MM} mm")
    return found


def line(motion: Motion, result: Review) -> str:
    """One table row of the review."""
    return (
        f"{motion.name:16s} {motion.duration_s:6.2f} s  margin {result.check.margin.min():5.2f} mm"
        f"  sat {100 * result.saturation_fraction.max():5.2f} %"
        f"  p95 {result.position_error_p95_mm:4.2f} mm {result.rotation_error_p95_deg:4.2f}°"
        f"  peak {result.peak_wheel_speed_rad_s:4.2f} rad/s"
    )


def saturated_spans(result: Review, gap_s: float = 0.02) -> list[str]:
    """Where each wheel saturates, spans closer than ``gap_s`` merged: "wheel 3 1.02–1.18 s"."""
    spans = []
    for wheel in range(result.simulation.saturated.shape[1]):
        times = result.t_s[result.simulation.saturated[:, wheel]]
        if times.size == 0:
            continue
        breaks = np.flatnonzero(np.diff(times) > gap_s)
        starts = np.concatenate(([times[0]], times[breaks + 1]))
        stops = np.concatenate((times[breaks], [times[-1]]))
        spans += [f"wheel {wheel} {a:.2f}–{b:.2f} s" for a, b in zip(starts, stops, strict=True)]
    return spans


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="only these motions")
    parser.add_argument("--check", action="store_true", help="review only, write nothing")
    parser.add_argument(
        "--verbose", action="store_true", help="also say where each wheel saturates"
    )
    parser.add_argument("--out", type=Path, default=LIBRARY, help="the folder to write to")
    args = parser.parse_args(argv)
    motions = [make() for make in MOTIONS]
    if args.names:
        unknown = set(args.names) - {m.name for m in motions}
        if unknown:
            parser.error(f"no such motion: {', '.join(sorted(unknown))}")
        motions = [m for m in motions if m.name in args.names]
    failed = 0
    for motion in motions:
        result = review(motion)
        print(line(motion, result))
        found = problems(result)
        for problem in found:
            print(f"    {problem}")
        if args.verbose:
            for span in saturated_spans(result):
                print(f"    saturated: {span}")
        failed += bool(found)
        if found and not args.check:
            print("    not written: the library keeps only approved motions without warnings")
        elif not args.check:
            save_motion(motion, args.out / f"{motion.name}.json")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
