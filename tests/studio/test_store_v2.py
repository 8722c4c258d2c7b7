"""The library and ixi-motion/2: /1 files read and saved as /2 with the same version, the /1
version kept in the history, soundtracks that stay beside their motions."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from engine.bezier import OUT
from engine.motion import Motion, Soundtrack
from studio.motion_file import load_motion
from studio.store import MotionStore, StoreConflictError

VERSION_1 = Path(__file__).resolve().parent / "library_v1"


def test_a_format_1_file_is_read_and_saved_as_2_with_its_version(tmp_path: Path) -> None:
    shutil.copy(VERSION_1 / "nod-yes.json", tmp_path / "nod-yes.json")
    store = MotionStore(tmp_path)
    stored = store.get("nod-yes")
    old_text = (tmp_path / "nod-yes.json").read_text("utf-8")
    assert json.loads(old_text)["format"] == "ixi-motion/1"  # read, not rewritten
    # A save that names the version read from the /1 file goes through: same hash.
    saved = store.put("nod-yes", stored.motion, base_sha256=stored.sha256)
    assert saved.sha256 == stored.sha256
    new_text = (tmp_path / "nod-yes.json").read_text("utf-8")
    assert json.loads(new_text)["format"] == "ixi-motion/2"
    assert new_text == old_text.replace("ixi-motion/1", "ixi-motion/2", 1)
    (kept,) = store.history("nod-yes")
    assert kept.read_text("utf-8") == old_text
    with pytest.raises(StoreConflictError):
        store.put("nod-yes", stored.motion.stretched(2.0), base_sha256="0" * 64)


def test_handles_and_soundtrack_survive_the_store(tmp_path: Path) -> None:
    handles = np.full((3, 6, 2, 2), np.nan)
    handles[1, 2, OUT] = [0.25, 0.5]
    motion = Motion.create(
        "bob",
        [0.0, 0.5, 1.0],
        np.zeros((3, 6)),
        ["bezier", "bezier", "hold"],
        handles=handles,
        soundtrack=Soundtrack("bob.wav", 0.125, 90.0),
    )
    store = MotionStore(tmp_path)
    saved = store.put("bob", motion)
    got = store.get("bob")
    assert got.sha256 == saved.sha256 == motion.sha256()
    assert got.motion.soundtrack == motion.soundtrack
    assert got.motion.handles is not None
    np.testing.assert_array_equal(got.motion.handles, handles)
    assert load_motion(tmp_path / "bob.json").sha256() == motion.sha256()


def test_a_soundtrack_is_beside_its_motion(tmp_path: Path) -> None:
    store = MotionStore(tmp_path)
    plain = Motion.create("quiet", [0.0, 1.0], np.zeros((2, 6)), ["linear"] * 2)
    store.put("quiet", plain)
    assert store.sound_path("quiet") is None
    store.put("dance", Motion.create("dance", [0.0, 1.0], np.zeros((2, 6)), ["linear"] * 2,
                                     soundtrack=Soundtrack("dance.ogg")))  # fmt: skip
    path = store.sound_path("dance")
    assert path == tmp_path / "dance.ogg" and path.parent == store.folder
    assert not path.exists()  # a reference: the sound may come later
    # Sounds are not motions: the library lists only motion files.
    path.write_bytes(b"OggS")
    assert store.names() == ["dance", "quiet"]
