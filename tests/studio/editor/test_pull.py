"""The editor's pull inside: which keyframes it moves, the motion it gives, and its words."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.geometry import Geometry
from engine.workspace import check
from studio.editor import edits
from studio.editor.edits import EditError
from studio.editor.pull import describe, part_words, plan_pull
from studio.motion_file import load_motion
from studio.wiring import build_studio

LIBRARY = Path(__file__).resolve().parents[3] / "trajectories"


@pytest.fixture(scope="module")
def geometry() -> Geometry:
    return build_studio(LIBRARY, table="none").studio.geometry


def test_a_keyframe_too_high_comes_down_to_the_margin_and_the_others_stay(
    geometry: Geometry,
) -> None:
    motion = edits.set_component(load_motion(LIBRARY / "nod-yes.json"), 3, 2, 15.0)
    plan = plan_pull(geometry, motion, None)
    assert plan.keyframes == (3,) and plan.moved_any
    after = check(geometry, plan.motion.poses)
    assert after.margin[3] >= 0.3 and plan.motion.poses[3, 2] < 15.0
    others = [k for k in range(len(motion.times_s)) if k != 3]
    np.testing.assert_array_equal(plan.motion.poses[others], motion.poses[others])
    text = describe(plan, motion)
    assert "keyframe 3" in text and "z 15.00 →" in text and "inside the limit where" in text


def test_a_keyframe_inside_already_is_refused_in_words(geometry: Geometry) -> None:
    motion = load_motion(LIBRARY / "nod-yes.json")
    with pytest.raises(EditError, match=r"keyframe 1 keeps .* mm from the workspace.s edge"):
        plan_pull(geometry, motion, 1)
    with pytest.raises(EditError, match=r"every keyframe keeps 0\.3 mm"):
        plan_pull(geometry, motion, None)


def test_part_words_read_as_a_sentence() -> None:
    assert part_words("hole0_top_mm") == "hole 0 of the ring hits the top stop"
    assert part_words("tube2_mm") == "support tube 2 leaves its hole in the ring"
    assert part_words("no_such_column") == "no_such_column"
