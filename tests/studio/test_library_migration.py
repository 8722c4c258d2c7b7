"""The library's migration to ixi-motion/2: each motion as approved under /1 (the files kept in
tests/studio/library_v1/) is the library's /2 motion bit for bit, with the same hash (which
keys its approvals), the same samples and the same review."""

from __future__ import annotations

import hashlib
import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from engine.motion import Motion
from engine.review import Review, review
from studio.motion_file import load_motion, motion_file_text

jsonschema_rs = pytest.importorskip("jsonschema_rs")

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "trajectories"
VERSION_1 = Path(__file__).resolve().parent / "library_v1"
FILES = sorted(path.name for path in VERSION_1.glob("*.json"))


@cache
def _reviews(name: str) -> tuple[Review, Review]:
    """The reviews of the /1 file and of the library's /2 file."""
    return review(load_motion(VERSION_1 / name)), review(load_motion(LIBRARY / name))


def test_every_library_motion_has_its_format_1_version() -> None:
    assert sorted(path.name for path in LIBRARY.glob("*.json")) == FILES
    assert len(FILES) == 11


@pytest.mark.parametrize("name", FILES)
def test_the_library_file_is_the_studios_migration_of_the_format_1_file(name: str) -> None:
    old_text = (VERSION_1 / name).read_text("utf-8")
    new_text = (LIBRARY / name).read_text("utf-8")
    assert json.loads(old_text)["format"] == "ixi-motion/1"
    old, new = load_motion(VERSION_1 / name), load_motion(LIBRARY / name)
    # The studio's writer, given the /1 file's motion, writes the library file; they differ in
    # the format line only.
    assert motion_file_text(old) == new_text
    assert new_text == old_text.replace('"format": "ixi-motion/1"', '"format": "ixi-motion/2"', 1)
    _assert_same_motion(old, new)


def _assert_same_motion(old: Motion, new: Motion) -> None:
    np.testing.assert_array_equal(old.times_s, new.times_s)
    np.testing.assert_array_equal(old.poses, new.poses)
    assert old.interpolations == new.interpolations
    assert (old.name, old.description, old.loop) == (new.name, new.description, new.loop)
    assert new.handles is None and new.soundtrack is None
    for rate in (500.0, 333.0):
        t = old.sample_times(rate)
        for k in (0, 1, 2):
            np.testing.assert_array_equal(old.evaluate(t, k), new.evaluate(t, k))


@pytest.mark.parametrize("name", FILES)
def test_the_hash_that_keys_approvals_is_the_one_approved_under_format_1(name: str) -> None:
    """The /1 studio hashed the canonical JSON of the /1 object; the library's /2 motion hashes
    to the same, so every review and approval of it still holds."""
    old_object = json.loads((VERSION_1 / name).read_text("utf-8"))
    canonical = json.dumps(
        old_object, sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False
    )
    approved = hashlib.sha256(canonical.encode("utf-8")).hexdigest()
    new = load_motion(LIBRARY / name)
    assert new.sha256() == approved
    assert _reviews(name)[1].sha256 == approved


@pytest.mark.parametrize("name", FILES)
def test_the_review_is_unchanged(name: str) -> None:
    before, after = _reviews(name)
    assert before.approved and after.approved
    assert before.warnings == after.warnings == ()
    old, new = before.summary().to_json(), after.summary().to_json()
    assert set(old) == set(new)
    for key, value in old.items():
        if isinstance(value, float):
            assert new[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key
        else:
            assert new[key] == value, key
    np.testing.assert_allclose(after.check.margin, before.check.margin, rtol=0, atol=1e-12)


def test_the_format_1_files_are_valid_format_1_and_the_library_valid_format_2() -> None:
    schema_1 = json.loads((ROOT / "docs" / "ixi-motion-1.schema.json").read_text("utf-8"))
    schema_2 = json.loads((ROOT / "docs" / "ixi-motion-2.schema.json").read_text("utf-8"))
    first, second = jsonschema_rs.validator_for(schema_1), jsonschema_rs.validator_for(schema_2)
    for name in FILES:
        assert first.is_valid(json.loads((VERSION_1 / name).read_text("utf-8")))
        assert second.is_valid(json.loads((LIBRARY / name).read_text("utf-8")))
