"""Motion files: the pydantic schema, loading with clear errors, atomic saving, the schema file."""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path
from typing import IO, Any

import numpy as np
import pytest
from pydantic import ValidationError

from engine.motion import MAX_KEYFRAMES, Motion, MotionError
from studio.motion_file import (
    MAX_FILE_BYTES,
    KeyframeModel,
    MotionFileError,
    MotionModel,
    load_motion,
    motion_file_text,
    motion_json_schema,
    parse_motion,
    save_motion,
)
from tests.poses import box_poses

SCHEMA_FILE = Path(__file__).resolve().parents[2] / "docs" / "ixi-motion-2.schema.json"

EXAMPLE = """\
{
  "format": "ixi-motion/2",
  "name": "curious-nod",
  "description": "Looks up, tilts, comes back: für Kinder ✓",
  "loop": false,
  "keyframes": [
    {
      "t_s": 0.0,
      "x_mm": 0.0,
      "y_mm": 0.0,
      "z_mm": 0.0,
      "roll_deg": 0.0,
      "pitch_deg": 0.0,
      "yaw_deg": 0.0,
      "interpolation": "minimum-jerk"
    },
    {
      "t_s": 0.6,
      "x_mm": 0.5,
      "y_mm": 1.25,
      "z_mm": 3.0,
      "roll_deg": 12.5,
      "pitch_deg": -4.1,
      "yaw_deg": 0.333,
      "interpolation": "cubic"
    },
    {
      "t_s": 1.1,
      "x_mm": -0.75,
      "y_mm": 0.1,
      "z_mm": 2.0,
      "roll_deg": 8.0,
      "pitch_deg": 6.25,
      "yaw_deg": -10.0,
      "interpolation": "cubic"
    },
    {
      "t_s": 2.0,
      "x_mm": 0.0,
      "y_mm": 0.0,
      "z_mm": 0.0,
      "roll_deg": 0.0,
      "pitch_deg": 0.0,
      "yaw_deg": 0.0,
      "interpolation": "hold"
    }
  ]
}
"""
"""A file as `save_motion` writes it."""


def example() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(EXAMPLE)
    return data


def with_keyframe(index: int, **changes: Any) -> dict[str, Any]:
    data = example()
    data["keyframes"][index].update(changes)
    return data


def rejection(data: object) -> str:
    """The one message with which MotionModel rejects ``data``."""
    with pytest.raises(ValidationError) as info:
        MotionModel.model_validate(data)
    errors = info.value.errors()
    assert len(errors) == 1
    message: str = errors[0]["msg"]
    with pytest.raises(MotionError) as parsed:
        parse_motion(data)
    assert str(parsed.value) == message
    return message


# --- round trips ---------------------------------------------------------------------------


def test_file_to_motion_to_file_is_identical(tmp_path: Path) -> None:
    source = tmp_path / "curious-nod.json"
    source.write_text(EXAMPLE, "utf-8")
    motion = load_motion(source)
    assert motion.name == "curious-nod"
    assert motion.poses[1, 3] == math.radians(12.5)
    copy = save_motion(motion, tmp_path / "copy.json")
    assert copy.read_bytes() == EXAMPLE.encode("utf-8")
    assert motion_file_text(motion) == EXAMPLE


def test_random_motions_round_trip_through_files(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    for seed in range(10):
        count = int(rng.integers(2, 30))
        times = np.concatenate(([0.0], np.cumsum(rng.uniform(0.01, 2.0, count - 1))))
        kinds = rng.choice(["linear", "cubic", "minimum-jerk", "ease-in-out", "hold"], count)
        motion = Motion.create(f"m{seed}", times, box_poses(count, seed), list(kinds))
        first = save_motion(motion, tmp_path / "first.json").read_bytes()
        loaded = load_motion(tmp_path / "first.json")
        second = save_motion(loaded, tmp_path / "second.json").read_bytes()
        assert first == second
        assert loaded.sha256() == motion.sha256()


def test_the_documented_example_is_what_save_writes() -> None:
    text = (SCHEMA_FILE.parent / "file-format.md").read_text("utf-8")
    block = text.split("```json\n", 1)[1].split("```", 1)[0]
    motion = parse_motion(json.loads(block))
    assert motion_file_text(motion) == block
    assert motion.sample(500.0)[0].shape == (1876,)
    assert motion.segment_interpolations[-1] == "minimum-jerk"


def test_key_order_and_whitespace_do_not_change_the_hash(tmp_path: Path) -> None:
    data = example()
    reordered = {key: data[key] for key in reversed(list(data))}
    reordered["keyframes"] = [
        {key: k[key] for key in sorted(k, reverse=True)} for k in data["keyframes"]
    ]
    (tmp_path / "a.json").write_text(EXAMPLE, "utf-8")
    (tmp_path / "b.json").write_text(json.dumps(reordered, ensure_ascii=False), "utf-8")
    (tmp_path / "c.json").write_text("\n\t " + json.dumps(data, indent=7) + "\n\n", "utf-8")
    hashes = {load_motion(tmp_path / name).sha256() for name in ("a.json", "b.json", "c.json")}
    assert len(hashes) == 1
    changed = with_keyframe(2, z_mm=2.0000001)
    (tmp_path / "d.json").write_text(json.dumps(changed), "utf-8")
    assert load_motion(tmp_path / "d.json").sha256() not in hashes


def test_models_convert_both_ways() -> None:
    model = MotionModel.model_validate(example())
    motion = model.to_motion()
    assert MotionModel.from_motion(motion) == model
    assert model.keyframes[1].interpolation == "cubic"
    assert MotionModel.model_validate_json(EXAMPLE).to_motion().sha256() == motion.sha256()
    with pytest.raises(ValidationError, match="extra_forbidden"):
        KeyframeModel.model_validate({**example()["keyframes"][0], "speed": 1.0})


# --- the schema ------------------------------------------------------------------------------


def test_the_schema_file_matches_the_model() -> None:
    """Fails after a change to MotionModel until scripts/write_motion_schema.py is run."""
    schema = motion_json_schema()
    assert SCHEMA_FILE.read_text("utf-8") == json.dumps(schema, indent=2, ensure_ascii=False) + "\n"
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["$id"] == "urn:ixi-studio:schema:ixi-motion:2"
    assert schema["title"] == "ixi-motion/2"
    assert schema["additionalProperties"] is False
    keyframe = schema["$defs"]["KeyframeModel"]
    assert keyframe["additionalProperties"] is False
    assert list(keyframe["properties"]) == [*example()["keyframes"][0], "handles"]
    assert schema["properties"]["keyframes"]["maxItems"] == MAX_KEYFRAMES


# --- what the model rejects ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({**example(), "speed": 2.0},
         "speed: unknown field; a motion has only format, name, description, loop, soundtrack, "
         "keyframes"),
        (with_keyframe(1, speed=2.0),
         "keyframes[1].speed at t_s = 0.6: unknown field; a keyframe has only t_s, x_mm, y_mm, "
         "z_mm, roll_deg, pitch_deg, yaw_deg, interpolation, handles"),
        (with_keyframe(1, x_mm="0.5"),
         'keyframes[1].x_mm = "0.5" at t_s = 0.6 must be a number, not a string'),
        (with_keyframe(2, roll_deg=True),
         "keyframes[2].roll_deg = true at t_s = 1.1 must be a number, not a boolean"),
        (with_keyframe(2, t_s="1.1"), 'keyframes[2].t_s = "1.1" must be a number, not a string'),
        (with_keyframe(1, yaw_deg=math.nan),
         "keyframes[1].yaw_deg = nan at t_s = 0.6 is not a finite number"),
        (with_keyframe(1, z_mm=-math.inf),
         "keyframes[1].z_mm = -inf at t_s = 0.6 is not a finite number"),
        (with_keyframe(3, t_s=math.inf), "keyframes[3].t_s = inf is not a finite number"),
        (with_keyframe(3, t_s=600.25),
         "keyframes[3].t_s = 600.25: the motion would last 600.25 s, at most 600 s are allowed"),
        (with_keyframe(2, t_s=0.5),
         "keyframes[2].t_s = 0.5 is not after keyframes[1].t_s = 0.6: "
         "times must increase strictly"),
        (with_keyframe(0, t_s=0.25),
         "keyframes[0].t_s = 0.25: the first keyframe must be at t_s = 0"),
        (with_keyframe(1, interpolation="spline"),
         'keyframes[1].interpolation = "spline" at t_s = 0.6 must be one of linear, cubic, '
         "minimum-jerk, ease-in-out, hold, bezier, cartoon"),
        ({**example(), "keyframes": example()["keyframes"][:1]},
         "keyframes: 1 given, at least 2 are needed: a motion is made of the segments between "
         "keyframes, and a single keyframe makes no segment"),
        ({**example(), "name": "curious nod"},
         'name = "curious nod" contains " ": use only ASCII letters, digits, \'-\' and \'_\' '
         "(names become file names in the library)"),
        ({**example(), "name": 5}, "name = 5 must be a string, not a number"),
        ({**example(), "loop": 1}, "loop = 1 must be true or false, not a number"),
        ({**example(), "loop": True, "keyframes": example()["keyframes"][:3]},
         "loop is true, but keyframes[2].x_mm = -0.75 differs from keyframes[0].x_mm = 0: a "
         "looping motion must end where it starts (within 1e-09 mm or rad) so that playback "
         "wraps without a jump"),
        ({**example(), "format": "ixi-motion/3"},
         'format = "ixi-motion/3" is not supported: it must be "ixi-motion/2" or "ixi-motion/1"'),
        ({k: v for k, v in example().items() if k != "keyframes"}, "keyframes is missing"),
        ({**example(), "keyframes": "none"}, "keyframes must be a list, not a string"),
        ({**example(), "keyframes": [1, 2]}, "keyframes[0] must be a JSON object, not a number "
         "(and 1 more problem)"),
        ([1, 2], "the motion must be a JSON object, not a list"),
    ],
)  # fmt: skip
def test_the_model_rejects_bad_content_with_one_clear_message(data: object, message: str) -> None:
    assert rejection(data) == message


def test_missing_keyframe_fields_are_named() -> None:
    data = example()
    del data["keyframes"][2]["pitch_deg"]
    assert rejection(data) == "keyframes[2].pitch_deg at t_s = 1.1 is missing"


def test_the_model_refuses_too_many_keyframes_before_parsing_them() -> None:
    keyframe = example()["keyframes"][0]
    data = {**example(), "keyframes": [keyframe] * (MAX_KEYFRAMES + 1)}
    assert rejection(data) == "keyframes: 10,001 given, at most 10,000 are allowed"
    # 10,000 are fine.
    times = np.arange(MAX_KEYFRAMES) * 0.05
    motion = Motion.create("many", times, np.zeros((MAX_KEYFRAMES, 6)), ["linear"] * MAX_KEYFRAMES)
    assert MotionModel.from_motion(motion).to_motion().duration_s == times[-1]


def test_json_nan_and_infinity_are_rejected(tmp_path: Path) -> None:
    path = tmp_path / "nan.json"
    path.write_text(EXAMPLE.replace('"yaw_deg": 0.333', '"yaw_deg": NaN'), "utf-8")
    with pytest.raises(MotionFileError) as info:
        load_motion(path)
    assert (
        str(info.value) == f"{path}: keyframes[1].yaw_deg = nan at t_s = 0.6 is not a finite number"
    )
    with pytest.raises(ValidationError, match="is not a finite number"):
        MotionModel.model_validate_json(EXAMPLE.replace('"t_s": 2.0', '"t_s": Infinity'))


# --- loading -------------------------------------------------------------------------------


def test_files_over_5_mb_are_refused_before_parsing(tmp_path: Path) -> None:
    path = tmp_path / "big.json"
    # Valid JSON, padded: were it parsed, it would load.
    path.write_text(EXAMPLE + " " * (MAX_FILE_BYTES - len(EXAMPLE.encode()) + 1), "utf-8")
    size = path.stat().st_size
    assert size == MAX_FILE_BYTES + 1
    with pytest.raises(MotionFileError) as info:
        load_motion(path)
    assert str(info.value) == (
        f"{path}: the file has 5,000,001 bytes: a motion file may have at most 5,000,000 bytes "
        "(5 MB)"
    )
    path.write_text(EXAMPLE + " " * (MAX_FILE_BYTES - len(EXAMPLE.encode())), "utf-8")
    assert load_motion(path).name == "curious-nod"


def test_json_syntax_errors_give_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text(EXAMPLE.replace('"loop": false,', '"loop": false,,'), "utf-8")
    with pytest.raises(MotionFileError) as info:
        load_motion(path)
    assert str(info.value) == (
        f"{path}: not valid JSON: Expecting property name enclosed in double quotes "
        "at line 5, column 17"
    )


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b'{"name": "\xff"}', "byte 10 is not UTF-8: invalid start byte"),
        (b'{"name": "a", "name": "b"}', 'the key "name" appears twice in one JSON object'),
        (b"[]", "the motion must be a JSON object, not a list"),
    ],
)
def test_other_file_problems_name_the_file(tmp_path: Path, content: bytes, message: str) -> None:
    path = tmp_path / "bad.json"
    path.write_bytes(content)
    with pytest.raises(MotionFileError) as info:
        load_motion(path)
    assert str(info.value) == f"{path}: {message}"


def test_a_missing_file_is_a_motion_file_error(tmp_path: Path) -> None:
    path = tmp_path / "absent.json"
    with pytest.raises(MotionFileError) as info:
        load_motion(path)
    assert str(info.value) == f"{path}: cannot read the motion file: No such file or directory"


# --- saving --------------------------------------------------------------------------------


def test_save_writes_utf8_json_with_indent_2_and_a_newline(tmp_path: Path) -> None:
    motion = parse_motion(example())
    path = save_motion(motion, tmp_path / "nod.json")
    raw = path.read_bytes()
    assert raw.endswith(b"}\n") and not raw.endswith(b"\n\n")
    assert "für Kinder ✓".encode() in raw
    assert raw.startswith(b'{\n  "format": "ixi-motion/2",\n  "name"')
    assert os.listdir(tmp_path) == ["nod.json"]
    if os.name == "posix":
        # Not mkstemp's private 0600: an ordinary file, or the mode of the file it replaces.
        assert stat.S_IMODE(path.stat().st_mode) == 0o644
        path.chmod(0o640)
        save_motion(motion, path)
        assert stat.S_IMODE(path.stat().st_mode) == 0o640


def _old_file(tmp_path: Path) -> tuple[Path, bytes]:
    path = tmp_path / "nod.json"
    old = b'{"old": "content that must survive"}\n'
    path.write_bytes(old)
    return path, old


def test_a_failed_write_leaves_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path, old = _old_file(tmp_path)
    real_fdopen = os.fdopen

    class HalfWriter:
        """Writes half of the data, then the disk is full."""

        def __init__(self, file: IO[bytes]) -> None:
            self.file = file

        def __enter__(self) -> HalfWriter:
            return self

        def __exit__(self, *exc: object) -> None:
            self.file.close()

        def write(self, data: bytes) -> int:
            self.file.write(data[: len(data) // 2])
            self.file.flush()
            raise OSError(28, "No space left on device")

    def half_fdopen(fd: int, mode: str) -> HalfWriter:
        return HalfWriter(real_fdopen(fd, mode))

    monkeypatch.setattr(os, "fdopen", half_fdopen)
    with pytest.raises(MotionFileError) as info:
        save_motion(parse_motion(example()), path)
    assert str(info.value) == f"{path}: cannot write the motion file: No space left on device"
    assert path.read_bytes() == old
    assert os.listdir(tmp_path) == ["nod.json"]


def test_a_failed_fsync_or_serialization_leaves_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path, old = _old_file(tmp_path)
    motion = parse_motion(example())

    def broken_fsync(fd: int) -> None:
        raise OSError(5, "Input/output error")

    with monkeypatch.context() as patch:
        patch.setattr(os, "fsync", broken_fsync)
        with pytest.raises(MotionFileError, match="Input/output error"):
            save_motion(motion, path)
    assert path.read_bytes() == old
    assert os.listdir(tmp_path) == ["nod.json"]

    def broken_to_dict(self: Motion) -> dict[str, Any]:
        raise RuntimeError("serialization failed")

    with monkeypatch.context() as patch:
        patch.setattr(Motion, "to_dict", broken_to_dict)
        with pytest.raises(RuntimeError, match="serialization failed"):
            save_motion(motion, path)
    assert path.read_bytes() == old
    assert os.listdir(tmp_path) == ["nod.json"]
    save_motion(motion, path)
    assert load_motion(path).sha256() == motion.sha256()


def test_save_refuses_what_load_would_refuse(tmp_path: Path) -> None:
    data = example()
    data["description"] = "x" * MAX_FILE_BYTES
    motion = parse_motion(data)
    path = tmp_path / "huge.json"
    with pytest.raises(MotionFileError, match=r"the motion takes 5,00\d,\d{3} bytes: a motion"):
        save_motion(motion, path)
    assert not path.exists()


def test_save_into_a_missing_directory_is_a_motion_file_error(tmp_path: Path) -> None:
    path = tmp_path / "no" / "such" / "nod.json"
    with pytest.raises(MotionFileError) as info:
        save_motion(parse_motion(example()), path)
    assert str(info.value) == f"{path}: cannot write the motion file: No such file or directory"
