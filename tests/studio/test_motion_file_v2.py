"""ixi-motion/2 files: handles and soundtrack through the pydantic model, write → read exact,
/1 → /2 migration with the same samples, the schemas validating what is written, the docs."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine.bezier import IN, OUT
from engine.motion import MOTION_FORMAT_1, Interpolation, Motion, Soundtrack
from engine.review import review
from studio.motion_file import (
    MotionModel,
    load_motion,
    motion_file_text,
    motion_json_schema,
    parse_motion,
    save_motion,
)
from tests.poses import box_poses
from tests.studio.test_motion_file import rejection

jsonschema_rs = pytest.importorskip("jsonschema_rs")

DOCS = Path(__file__).resolve().parents[2] / "docs"
SCHEMA_2 = json.loads((DOCS / "ixi-motion-2.schema.json").read_text("utf-8"))
SCHEMA_1 = json.loads((DOCS / "ixi-motion-1.schema.json").read_text("utf-8"))
PROPERTY = settings(max_examples=50, deadline=None, suppress_health_check=list(HealthCheck))
KINDS = [kind.value for kind in Interpolation]


@st.composite
def motions(draw: st.DrawFn, format_1: bool = False) -> Motion:
    """Random motions of every kind; unless ``format_1``, with handles (some auto, some on
    non-bezier segments, angles with any digits) and maybe a soundtrack."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    count = draw(st.integers(2, 12))
    times = np.concatenate(([0.0], np.cumsum(rng.uniform(0.01, 3.0, count - 1))))
    kinds = KINDS[:5] if format_1 else KINDS
    chosen = [draw(st.sampled_from(kinds)) for _ in range(count)]
    poses = box_poses(count, seed % 1009)
    if format_1:
        return Motion.create("m", times, poses, chosen)
    handles = np.empty((count, 6, 2, 2))
    handles[:, :, IN, 0] = -rng.uniform(1e-4, 5.0, (count, 6))
    handles[:, :, OUT, 0] = rng.uniform(1e-4, 5.0, (count, 6))
    handles[..., 1] = rng.uniform(-3.0, 3.0, (count, 6, 2))
    handles[rng.random((count, 6, 2)) < draw(st.sampled_from([0.0, 0.5, 1.0]))] = np.nan
    soundtrack = draw(
        st.none()
        | st.builds(
            Soundtrack,
            file=st.from_regex(r"\A[a-z0-9_-]{1,20}\.(wav|ogg)\Z"),
            offset_s=st.floats(-3600.0, 3600.0),
            tempo_bpm=st.none() | st.floats(20.0, 400.0),
        )
    )
    return Motion.create("m", times, poses, chosen, handles=handles, soundtrack=soundtrack)


def _valid(schema: dict[str, Any], data: object) -> bool:
    return bool(jsonschema_rs.validator_for(schema).is_valid(data))


# --- round trips -----------------------------------------------------------------------------


@PROPERTY
@given(motion=motions())
def test_write_then_read_is_exact(motion: Motion, tmp_path_factory: pytest.TempPathFactory) -> None:
    folder = tmp_path_factory.mktemp("v2")
    first = save_motion(motion, folder / "first.json").read_text("utf-8")
    loaded = load_motion(folder / "first.json")
    assert motion_file_text(loaded) == first
    assert loaded.sha256() == motion.sha256()
    assert loaded.soundtrack == motion.soundtrack
    assert json.loads(first)["format"] == "ixi-motion/2"
    # Read back, everything is bit for bit: arrays, handles, samples.
    again = parse_motion(json.loads(first))
    for field in ("times_s", "poses"):
        np.testing.assert_array_equal(getattr(again, field), getattr(loaded, field))
    if loaded.handles is None:
        assert again.handles is None
    else:
        assert again.handles is not None
        np.testing.assert_array_equal(again.handles, loaded.handles)
    t = loaded.sample_times(50.0)
    for k in (0, 1, 2):
        np.testing.assert_array_equal(again.evaluate(t, k), loaded.evaluate(t, k))
    assert _valid(SCHEMA_2, json.loads(first))


@PROPERTY
@given(motion=motions(format_1=True))
def test_a_format_1_file_migrates_to_the_same_samples(motion: Motion) -> None:
    data_2 = json.loads(motion_file_text(motion))
    data_1 = data_2 | {"format": MOTION_FORMAT_1}
    assert _valid(SCHEMA_1, data_1) and not _valid(SCHEMA_2, data_1)
    assert _valid(SCHEMA_2, data_2) and not _valid(SCHEMA_1, data_2)
    first, second = parse_motion(data_1), parse_motion(data_2)
    assert first.oldest_format == MOTION_FORMAT_1
    assert first.sha256() == second.sha256() == motion.sha256()
    assert motion_file_text(first) == motion_file_text(second)
    t = first.sample_times()
    for k in (0, 1, 2):
        np.testing.assert_array_equal(first.evaluate(t, k), second.evaluate(t, k))


def test_the_model_reads_both_formats_and_gives_back_2() -> None:
    motion = Motion.create("m", [0.0, 1.0], np.zeros((2, 6)), ["linear"] * 2)
    document = motion.to_dict() | {"format": MOTION_FORMAT_1}
    model = MotionModel.model_validate(document)
    assert model.format == MOTION_FORMAT_1
    assert MotionModel.from_motion(model.to_motion()).format == "ixi-motion/2"


# --- the schema ------------------------------------------------------------------------------


def test_the_schema_says_what_the_written_files_hold() -> None:
    schema = motion_json_schema()
    assert schema == SCHEMA_2
    assert schema["properties"]["format"]["const"] == "ixi-motion/2"
    assert list(schema["properties"]) == [
        "format", "name", "description", "loop", "soundtrack", "keyframes",
    ]  # fmt: skip
    handles = schema["$defs"]["HandlesModel"]
    assert list(handles["properties"]) == [
        "x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg",
    ]  # fmt: skip
    assert handles["additionalProperties"] is False
    assert list(schema["$defs"]["ChannelHandlesModel"]["properties"]) == ["in", "out"]
    # Optional fields are not nullable: leaving them out is how to say "none".
    text = json.dumps(schema)
    assert '"null"' not in text and '"default": null' not in text
    assert SCHEMA_1["$id"] == "urn:ixi-studio:schema:ixi-motion:1"  # the first, as it was


def test_the_schema_refuses_what_the_model_refuses_by_type() -> None:
    data = json.loads(motion_file_text(_handled()))
    assert _valid(SCHEMA_2, data)
    bad: list[Callable[[dict[str, Any]], object]] = [
        lambda d: d["keyframes"][1]["handles"]["roll_deg"].update(up={}),
        lambda d: d["keyframes"][1]["handles"].update(roll=None),
        lambda d: d["keyframes"][1].update(handles=None),
        lambda d: d["soundtrack"].update(file="../x.wav"),
        lambda d: d["soundtrack"].update(tempo_bpm=500.0),
        lambda d: d.update(soundtrack=None),
    ]
    for change in bad:
        copy = json.loads(json.dumps(data))
        change(copy)
        assert not _valid(SCHEMA_2, copy)


# --- what the model refuses --------------------------------------------------------------------


def _handled() -> Motion:
    handles = np.full((3, 6, 2, 2), np.nan)
    handles[1, 3, IN] = [-0.2, math.radians(-2.0)]
    handles[1, 3, OUT] = [0.3, math.radians(3.0)]
    return Motion.create(
        "toon",
        [0.0, 0.6, 1.1],
        np.zeros((3, 6)),
        ["bezier", "bezier", "hold"],
        handles=handles,
        soundtrack=Soundtrack("toon.wav", 0.5, 120.0),
    )


def _with(change: Any) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(motion_file_text(_handled()))
    change(data)
    return data


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["keyframes"][1]["handles"]["roll_deg"]["out"].update(dt_s="0.3"),
         'keyframes[1].handles.roll_deg.out.dt_s = "0.3" at t_s = 0.6 must be a number, not a '
         "string"),
        (lambda d: d["keyframes"][1]["handles"]["roll_deg"]["out"].update(dvalue=math.nan),
         "keyframes[1].handles.roll_deg.out.dvalue = nan at t_s = 0.6 is not a finite number"),
        (lambda d: d["keyframes"][1]["handles"]["roll_deg"]["out"].update(dt_s=-0.3),
         "keyframes[1].handles.roll_deg.out.dt_s = -0.3 at t_s = 0.6 must be > 0: an out-handle "
         "points forward in time, to the next keyframe"),
        (lambda d: d["keyframes"][1]["handles"]["roll_deg"]["in"].update(dvalue=12_000.0),
         "keyframes[1].handles.roll_deg.in.dvalue = 12000 at t_s = 0.6: a handle's dvalue is at "
         "most 10000 (mm or degrees) in size"),
        (lambda d: d["keyframes"][1]["handles"]["roll_deg"]["in"].update(slope=1.0),
         "keyframes[1].handles.roll_deg.in.slope at t_s = 0.6: unknown field; a handle has only "
         "dt_s, dvalue"),
        (lambda d: d["keyframes"][1]["handles"]["roll_deg"].update(both={}),
         "keyframes[1].handles.roll_deg.both at t_s = 0.6: unknown field; a channel's handle "
         "pair has only in, out"),
        (lambda d: d["keyframes"][1]["handles"].update(roll={}),
         "keyframes[1].handles.roll at t_s = 0.6: unknown field; a handles object has only x_mm, "
         "y_mm, z_mm, roll_deg, pitch_deg, yaw_deg"),
        (lambda d: d["keyframes"][1]["handles"].update(z_mm=[0.1, 0.0]),
         "keyframes[1].handles.z_mm must be a JSON object, not a list"),
        (lambda d: d["keyframes"][1].update(handles=None),
         "keyframes[1].handles at t_s = 0.6 must be an object, not null"),
        (lambda d: d["soundtrack"].update(file="music/toon.wav"),
         'soundtrack.file = "music/toon.wav" contains "/": a soundtrack is a file beside the '
         "motion in the library: 1 to 64 ASCII letters, digits, '-' and '_', then .wav, .flac, "
         ".ogg or .mp3"),
        (lambda d: d["soundtrack"].update(tempo_bpm="fast"),
         'soundtrack.tempo_bpm = "fast" must be a number, not a string'),
        (lambda d: d["soundtrack"].update(tempo_bpm=None),
         "soundtrack.tempo_bpm = null must be a number: leave it out instead"),
        (lambda d: d["soundtrack"].update(offset_s=-4000.0),
         "soundtrack.offset_s = -4000: the motion may start at most 3600 s into the sound or "
         "before it"),
        (lambda d: d["soundtrack"].update(loud=True),
         "soundtrack.loud: unknown field; a soundtrack has only file, offset_s, tempo_bpm"),
        (lambda d: d["soundtrack"].pop("file"), "soundtrack.file is missing"),
        (lambda d: d.update(soundtrack="toon.wav"),
         "soundtrack must be a JSON object, not a string"),
        (lambda d: d.update(format="ixi-motion/1"),
         "soundtrack: not a field of ixi-motion/1 (it came with ixi-motion/2); write the file "
         "as ixi-motion/2"),
    ],
)  # fmt: skip
def test_bad_handles_and_soundtracks_get_one_clear_message(change: Any, message: str) -> None:
    assert rejection(_with(change)) == message


# --- the documentation -------------------------------------------------------------------------


def _json_blocks() -> list[str]:
    text = (DOCS / "file-format.md").read_text("utf-8")
    return re.findall(r"```json\n(.*?)```", text, flags=re.DOTALL)


def test_every_documented_file_is_what_save_writes_and_the_schema_admits() -> None:
    blocks = _json_blocks()
    assert len(blocks) == 2
    for block in blocks:
        motion = parse_motion(json.loads(block))
        assert motion_file_text(motion) == block
        assert _valid(SCHEMA_2, json.loads(block))
    beat = parse_motion(json.loads(blocks[1]))
    assert beat.soundtrack == Soundtrack("beat-bob.wav", 0.25, 100.0)
    assert beat.handles is not None
    result = review(beat)
    assert result.approved and not result.warnings
    assert float(result.check.margin.min()) == pytest.approx(6.6, abs=0.05)
    # z's absent in-handle at keyframe 1 is aligned with its flat out-handle: continuous, at rest.
    before, after = beat.evaluate([np.nextafter(0.6, 0.0), 0.6], 1)[:, 2]
    assert abs(before) < 1e-9 and after == 0.0
