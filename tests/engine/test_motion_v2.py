"""ixi-motion/2 in the engine: handles and soundtrack as values, their rules and messages, the
file's object in both formats, and the hash that migration keeps."""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from engine.bezier import IN, OUT, no_handles
from engine.motion import MOTION_FORMAT, MOTION_FORMAT_1, Motion, MotionError, Soundtrack
from tests.poses import box_poses

FloatArray = npt.NDArray[np.float64]
TIMES = [0.0, 0.6, 1.1, 2.0]


def handled(**given: tuple[int, int, int, float, float]) -> FloatArray:
    """Handles with the given ones: name → (keyframe, channel, side, dt_s, dvalue)."""
    handles = no_handles(len(TIMES))
    for k, j, side, dt, value in given.values():
        handles[k, j, side] = [dt, value]
    return handles


def motion(handles: Any = None, soundtrack: Soundtrack | None = None) -> Motion:
    return Motion.create(
        "wave", TIMES, box_poses(4, 1), ["bezier"] * 4, handles=handles, soundtrack=soundtrack
    )


# --- handles and soundtrack as values --------------------------------------------------------


def test_handles_are_read_only_and_all_auto_is_none() -> None:
    assert motion().handles is None
    assert motion(no_handles(4)).handles is None  # every one auto: the same motion
    assert motion(no_handles(4)).sha256() == motion().sha256()
    given = motion(handled(a=(1, 3, OUT, 0.2, 0.1)))
    assert given.handles is not None and given.handles.shape == (4, 6, 2, 2)
    with pytest.raises(ValueError, match="read-only"):
        given.handles[1, 3, OUT, 0] = 0.3
    assert given.segment_handles().shape == (3, 6, 2, 2)
    np.testing.assert_allclose(given.segment_handles()[1, 3, OUT], [0.2, 0.1])


@pytest.mark.parametrize(
    ("handles", "message"),
    [
        (handled(a=(1, 3, IN, 0.2, 0.0)),
         "keyframes[1].handles.roll_deg.in.dt_s = 0.2 at t_s = 0.6 must be < 0: an in-handle "
         "points back in time, to the keyframe before"),
        (handled(a=(2, 0, OUT, -0.1, 0.0)),
         "keyframes[2].handles.x_mm.out.dt_s = -0.1 at t_s = 1.1 must be > 0: an out-handle "
         "points forward in time, to the next keyframe"),
        (handled(a=(2, 0, OUT, 0.0, 1.0)),
         "keyframes[2].handles.x_mm.out.dt_s = 0 at t_s = 1.1 must be > 0: an out-handle "
         "points forward in time, to the next keyframe"),
        (handled(a=(1, 2, OUT, 5e-5, 0.0)),
         "keyframes[1].handles.z_mm.out.dt_s = 5e-05 at t_s = 0.6: a handle lasts at least "
         "0.0001 s"),
        (handled(a=(1, 2, OUT, 700.0, 0.0)),
         "keyframes[1].handles.z_mm.out.dt_s = 700 at t_s = 0.6: a handle lasts at most 600 s"),
        (handled(a=(1, 5, OUT, 0.2, math.radians(20_000.0))),
         "keyframes[1].handles.yaw_deg.out.dvalue = 20000 at t_s = 0.6: a handle's dvalue is at "
         "most 10000 (mm or degrees) in size"),
        (handled(a=(1, 1, OUT, 0.2, math.inf)),
         "keyframes[1].handles.y_mm.out.dvalue = inf at t_s = 0.6 is not a finite number"),
        (handled(a=(1, 1, IN, -math.inf, 0.0)),
         "keyframes[1].handles.y_mm.in.dt_s = -inf at t_s = 0.6 is not a finite number"),
        (handled(a=(3, 4, IN, -0.2, math.nan)),
         "keyframes[3].handles.pitch_deg.in.dvalue = nan at t_s = 2: give both dt_s and dvalue, "
         "or neither (auto)"),
        # The first bad handle in file order is named: keyframe 1 before keyframe 2.
        (handled(a=(2, 0, OUT, -0.1, 0.0), b=(1, 5, IN, -1e-6, 0.0)),
         "keyframes[1].handles.yaw_deg.in.dt_s = -1e-06 at t_s = 0.6: a handle lasts at least "
         "0.0001 s"),
        (np.zeros((3, 6, 2, 2)),
         "handles must have shape (K, 6, 2, 2) with K = 4 keyframes, got (3, 6, 2, 2)"),
        ([["a"]], "handles must be an array of numbers"),
    ],
)  # fmt: skip
def test_bad_handles_are_named(handles: Any, message: str) -> None:
    with pytest.raises(MotionError) as info:
        motion(handles)
    assert str(info.value) == message


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"file": "../dance.wav"},
         'soundtrack.file = "../dance.wav" contains "/": a soundtrack is a file beside the motion '
         "in the library: 1 to 64 ASCII letters, digits, '-' and '_', then .wav, .flac, .ogg or "
         ".mp3"),
        ({"file": "dance"}, 'soundtrack.file = "dance" must end in .wav, .flac, .ogg, .mp3: a '
         "soundtrack is a file beside the motion in the library: 1 to 64 ASCII letters, digits, "
         "'-' and '_', then .wav, .flac, .ogg or .mp3"),
        ({"file": "Dance.WAV"}, 'soundtrack.file = "Dance.WAV" must end in .wav, .flac, .ogg, '
         ".mp3: a soundtrack is a file beside the motion in the library: 1 to 64 ASCII letters, "
         "digits, '-' and '_', then .wav, .flac, .ogg or .mp3"),
        ({"file": "my song.mp3"}, 'soundtrack.file = "my song.mp3" contains " ": a soundtrack is '
         "a file beside the motion in the library: 1 to 64 ASCII letters, digits, '-' and '_', "
         "then .wav, .flac, .ogg or .mp3"),
        ({"file": "x" * 65 + ".ogg"}, f'soundtrack.file = "{"x" * 65}.ogg" has 65 characters '
         "before the extension: a soundtrack is a file beside the motion in the library: 1 to "
         "64 ASCII letters, digits, '-' and '_', then .wav, .flac, .ogg or .mp3"),
        ({"file": "aux.wav"}, 'soundtrack.file = "aux.wav" is a device name on Windows (CON, '
         "PRN, AUX, NUL, COM0-9, LPT0-9, in any case), where it cannot be a file name"),
        ({"file": 3}, "soundtrack.file = 3 must be a string"),
        ({"file": "a.wav", "offset_s": 3600.5},
         "soundtrack.offset_s = 3600.5: the motion may start at most 3600 s into the sound or "
         "before it"),
        ({"file": "a.wav", "offset_s": math.nan}, "soundtrack.offset_s = nan is not a finite "
         "number"),
        ({"file": "a.wav", "offset_s": "0"},
         'soundtrack.offset_s = "0" must be a number, not a string'),
        ({"file": "a.wav", "tempo_bpm": 19.5},
         "soundtrack.tempo_bpm = 19.5 is outside 20 to 400 beats a minute"),
        ({"file": "a.wav", "tempo_bpm": True},
         "soundtrack.tempo_bpm = true must be a number, not a boolean"),
    ],
)  # fmt: skip
def test_bad_soundtracks_are_named(arguments: dict[str, Any], message: str) -> None:
    with pytest.raises(MotionError) as info:
        Soundtrack(**arguments)
    assert str(info.value) == message


def test_a_soundtrack_is_a_value() -> None:
    track = Soundtrack("dance.wav", offset_s=-0.5, tempo_bpm=100)
    assert (track.offset_s, track.tempo_bpm) == (-0.5, 100.0)
    assert track.to_dict() == {"file": "dance.wav", "offset_s": -0.5, "tempo_bpm": 100.0}
    assert Soundtrack.from_dict({"file": "dance.wav"}).to_dict() == {
        "file": "dance.wav",
        "offset_s": 0.0,
    }
    assert Soundtrack(file="a.flac", offset_s=-0.0).offset_s.hex() == "0x0.0p+0"
    with pytest.raises(MotionError, match=r"^soundtrack = \"dance.wav\" must be a Soundtrack"):
        Motion.create("m", [0, 1], np.zeros((2, 6)), ["linear"] * 2, soundtrack="dance.wav")  # type: ignore[arg-type]


# --- the file's object -----------------------------------------------------------------------


def test_to_dict_writes_handles_and_soundtrack_in_the_documented_order() -> None:
    handles = handled(
        a=(1, 3, OUT, 0.25, math.radians(3.0)), b=(1, 3, IN, -0.2, 0.0), c=(1, 0, OUT, 0.1, -0.5)
    )
    data = motion(handles, Soundtrack("wave.wav", 0.25, 96.0)).to_dict()
    assert list(data) == ["format", "name", "description", "loop", "soundtrack", "keyframes"]
    assert data["format"] == MOTION_FORMAT == "ixi-motion/2"
    assert data["soundtrack"] == {"file": "wave.wav", "offset_s": 0.25, "tempo_bpm": 96.0}
    keyframes = data["keyframes"]
    assert [("handles" in k) for k in keyframes] == [False, True, False, False]
    assert list(keyframes[1])[-2:] == ["interpolation", "handles"]
    assert keyframes[1]["handles"] == {
        "x_mm": {"out": {"dt_s": 0.1, "dvalue": -0.5}},
        "roll_deg": {"in": {"dt_s": -0.2, "dvalue": 0.0}, "out": {"dt_s": 0.25, "dvalue": 3.0}},
    }
    again = Motion.from_dict(json.loads(json.dumps(data)))
    assert again.to_dict() == data
    assert again.soundtrack == Soundtrack("wave.wav", 0.25, 96.0)


def test_a_format_1_object_reads_as_the_same_motion() -> None:
    original = Motion.create(
        "nod", TIMES, box_poses(4, 2), ["cubic", "minimum-jerk", "ease-in-out", "hold"]
    )
    data = original.to_dict()
    second = Motion.from_dict(data)
    first = Motion.from_dict(data | {"format": MOTION_FORMAT_1})
    for field in ("times_s", "poses"):
        np.testing.assert_array_equal(getattr(first, field), getattr(second, field))
    assert first.interpolations == second.interpolations == original.interpolations
    assert first.sha256() == second.sha256() == original.sha256()
    assert first.to_dict() == data  # written back as /2: only the format changed


def test_the_hash_is_the_format_1_hash_where_format_1_holds_the_motion() -> None:
    """A motion /1 can hold hashes its /1 canonical JSON, so migrating a file keeps its version,
    its reviews and its approvals; one that needs /2 hashes its /2 JSON."""
    plain = Motion.create("nod", TIMES, box_poses(4, 3), ["cubic"] * 4)
    data_1 = plain.to_dict() | {"format": MOTION_FORMAT_1}
    text_1 = json.dumps(data_1, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    assert plain.oldest_format == MOTION_FORMAT_1
    assert plain.sha256() == hashlib.sha256(text_1.encode()).hexdigest()
    for needs_2 in (
        Motion.create("nod", TIMES, plain.poses, ["cubic", "cartoon", "cubic", "cubic"]),
        Motion.create("nod", TIMES, plain.poses, ["cubic", "cubic", "cubic", "bezier"]),
        Motion.create(
            "nod", TIMES, plain.poses, ["cubic"] * 4, handles=handled(a=(0, 0, OUT, 1, 0))
        ),
        Motion.create("nod", TIMES, plain.poses, ["cubic"] * 4, soundtrack=Soundtrack("n.wav")),
    ):
        assert needs_2.oldest_format == MOTION_FORMAT
        assert f'"format":"{MOTION_FORMAT}"' in needs_2.canonical_json()
        assert needs_2.sha256() != plain.sha256()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"soundtrack": {"file": "a.wav"}},
         "soundtrack: not a field of ixi-motion/1 (it came with ixi-motion/2); write the file as "
         "ixi-motion/2"),
        ({"keyframes": [{"interpolation": "cartoon"}]},
         'keyframes[0].interpolation = "cartoon" at t_s = 0 is not in ixi-motion/1, which has '
         "linear, cubic, minimum-jerk, ease-in-out, hold: write the file as ixi-motion/2"),
        ({"keyframes": [{"handles": {}}]},
         "keyframes[0].handles: not a field of ixi-motion/1 (it came with ixi-motion/2); write "
         "the file as ixi-motion/2"),
    ],
)  # fmt: skip
def test_a_format_1_object_is_only_format_1(change: dict[str, Any], message: str) -> None:
    data = Motion.create("m", [0.0, 1.0], np.zeros((2, 6)), ["linear"] * 2).to_dict()
    data["format"] = MOTION_FORMAT_1
    if "keyframes" in change:
        data["keyframes"][0].update(change.pop("keyframes")[0])
    with pytest.raises(MotionError) as info:
        Motion.from_dict(data | change)
    assert str(info.value) == message


@pytest.mark.parametrize(
    ("handles", "message"),
    [
        (None, "keyframes[1].handles at t_s = 0.6 must be an object, not null"),
        ({"roll": {}}, "keyframes[1].handles.roll: unknown field; a handles object has only "
         "x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg"),
        ({"roll_deg": []}, "keyframes[1].handles.roll_deg at t_s = 0.6 must be an object, not a "
         "list"),
        ({"roll_deg": {"up": {}}}, "keyframes[1].handles.roll_deg.up: unknown field; a channel's "
         "handle pair has only in, out"),
        ({"roll_deg": {"in": None}}, "keyframes[1].handles.roll_deg.in at t_s = 0.6 must be an "
         "object, not null"),
        ({"roll_deg": {"in": {"dt_s": -0.1}}}, "keyframes[1].handles.roll_deg.in.dvalue is "
         "missing"),
        ({"roll_deg": {"in": {"dt_s": "-0.1", "dvalue": 0}}}, 'keyframes[1].handles.roll_deg.in.'
         'dt_s = "-0.1" at t_s = 0.6 must be a number, not a string'),
        ({"roll_deg": {"out": {"dt_s": -0.1, "dvalue": 0}}}, "keyframes[1].handles.roll_deg.out."
         "dt_s = -0.1 at t_s = 0.6 must be > 0: an out-handle points forward in time, to the next "
         "keyframe"),
    ],
)  # fmt: skip
def test_from_dict_checks_the_handles(handles: object, message: str) -> None:
    data = motion().to_dict()
    data["keyframes"][1]["handles"] = handles
    with pytest.raises(MotionError) as info:
        Motion.from_dict(data)
    assert str(info.value) == message


def test_soundtrack_null_and_structure_are_refused() -> None:
    data = motion().to_dict()
    for soundtrack, message in (
        (None, "soundtrack must be an object, not null"),
        ({"file": "a.wav", "volume": 1}, "soundtrack.volume: unknown field; a soundtrack has "
         "only file, offset_s, tempo_bpm"),
        ({"offset_s": 1.0}, "soundtrack.file is missing"),
        ({"file": "a.wav", "tempo_bpm": None}, "soundtrack.tempo_bpm = null must be a number: "
         "leave it out instead"),
    ):  # fmt: skip
        with pytest.raises(MotionError) as info:
            Motion.from_dict(data | {"soundtrack": soundtrack})
        assert str(info.value) == message
