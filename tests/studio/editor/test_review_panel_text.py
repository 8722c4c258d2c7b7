"""The review panel's words: "Approved with N warnings" in amber, the keyframe an infeasible
motion is worst at, and "Make feasible" that never offers Accept on a retime that does not help;
and the same words from `ixi-studio review`."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from engine.motion import Interpolation, Motion
from engine.retime import retime
from engine.review import Review, review
from studio.editor.review_panel import comparison, headline, verdict
from studio.motion_file import save_motion
from studio.service import Studio
from tests.studio.patience import until
from tests.support.cli import run_cli
from tests.support.headless import HeadlessClient, State


def _motion(times: list[float], poses_mm_deg: list[list[float]], name: str = "m") -> Motion:
    poses = np.array(poses_mm_deg, dtype=float)
    poses[:, 3:] = np.radians(poses[:, 3:])
    return Motion(name, np.array(times), poses, (Interpolation.MINIMUM_JERK,) * len(times))


NOD: list[list[float]] = [
    [0, 0, 0, 0, 0, 0],
    [0, 0.5, -0.5, -8, 0, 0],
    [0, 0, 0.1, 1.5, 0, 0],
    [0, 0, 0, 0, 0, 0],
]
"""A nod: approved without a warning over 2 s."""


def _high(nod: list[list[float]] = NOD) -> list[list[float]]:
    """The nod with keyframe 1 15 mm higher: past the top stop, and it saturates."""
    poses = [list(p) for p in nod]
    poses[1][2] += 15.0
    return poses


@pytest.fixture(scope="module")
def gentle() -> Review:
    return review(_motion([0.0, 0.7, 1.4, 2.0], NOD))


@pytest.fixture(scope="module")
def hurried() -> Review:
    return review(_motion([0.0, 0.2, 0.4, 0.6], NOD))


@pytest.fixture(scope="module")
def too_high() -> Review:
    return review(_motion([0.0, 0.7, 1.4, 2.0], _high()))


def test_plain_approved_only_without_a_warning(gentle: Review) -> None:
    assert gentle.approved and gentle.warnings == ()
    assert headline(gentle).startswith("**✓ Approved**")
    assert "Approved with" not in verdict(gentle, current=True)


def test_warnings_make_it_approved_with_their_count_in_amber(hurried: Review) -> None:
    count = len(hurried.warnings)
    assert hurried.approved and count >= 1
    text = verdict(hurried, current=True)
    noun = "warning" if count == 1 else "warnings"
    assert text.startswith(f"**⚠️ Approved with {count} {noun}**")
    assert "✓" not in text
    assert all(f"- ⚠ {w}" in text for w in hurried.warnings)


def test_not_approved_names_the_keyframe_and_the_worst_overlap(too_high: Review) -> None:
    (run,) = too_high.infeasible_runs
    assert run.keyframe == 1
    text = headline(too_high)
    assert text.startswith("**✗ Not approved**: keyframe 1 (t = 0.70 s): ")
    assert "at worst; infeasible from " in text
    assert too_high.worst_reason is not None and too_high.worst_reason in text


def test_a_retime_that_does_not_help_says_why_in_the_original_clock(too_high: Review) -> None:
    motion = _motion([0.0, 0.7, 1.4, 2.0], _high())
    done = retime(motion, too_high)
    assert not done.better and done.worse
    text = comparison(too_high, done)
    assert "**Retiming does not help**: " in text
    for change in done.worse:
        assert change.text in text
    # The advice names the keyframe at its time in the motion as it is, not the retimed one.
    assert "Move keyframe 1 (t = 0.70 s) back inside the workspace: " in text
    assert "red part of the path" not in text
    assert f"{done.attempt_review.infeasible_runs[0].worst_s:.2f} s)" not in text


def test_a_retime_that_helps_shows_its_one_factor(hurried: Review) -> None:
    done = retime(_motion([0.0, 0.2, 0.4, 0.6], NOD), hurried)
    assert done.better
    text = comparison(hurried, done)
    assert "does not help" not in text
    assert f"×{done.factors[0]:.2f} throughout" in text
    assert " ✓ |" in text  # the figures that improved are ticked


def _markdown(text: str) -> Callable[[State], bool]:
    def shown(state: State) -> bool:
        return any(
            e.type == "GuiMarkdownMessage" and text in e.text for e in state.elements.values()
        )

    return shown


def _open(client: HeadlessClient, studio: Studio, name: str, motion: Motion) -> None:
    studio.save(name, motion, base_sha256="", origin="api")
    client.wait(lambda s: name in client.element("Motion").props["options"])
    client.set("Motion", name, "GuiDropdownMessage")


def test_the_tab_shows_approved_with_warnings(client: HeadlessClient, studio: Studio) -> None:
    quick = studio.store.get("nod-yes").motion.stretched(0.4)
    _open(client, studio, "quick-nod", quick)
    client.wait(_markdown("**⚠️ Approved with 1 warning**"))


def test_make_feasible_on_a_keyframe_outside_offers_no_accept(
    client: HeadlessClient, studio: Studio
) -> None:
    nod = studio.store.get("nod-yes").motion
    poses = nod.poses.copy()
    poses[2, 2] += 15.0
    high = Motion.create("high-nod", nod.times_s, poses, nod.interpolations)
    _open(client, studio, "high-nod", high)
    client.wait(_markdown("**✗ Not approved**: keyframe 2 (t = 0.86 s): "))
    client.wait(lambda s: not client.element("Make feasible").props["disabled"])
    client.click("Make feasible")
    client.wait(_markdown("**Retiming does not help**: infeasible samples "))
    state = client.wait(lambda s: any(e.label == "Close" for e in s.elements.values()))
    assert not any(e.label == "Accept" for e in state.elements.values())
    client.click("Close")
    client.wait(lambda s: not any(e.label == "Close" for e in s.elements.values()))
    until(lambda: studio.store.get("high-nod").motion.sha256() == high.sha256())


def test_the_cli_uses_the_same_words(tmp_path: Path) -> None:
    files = [
        save_motion(_motion(times, poses, name), tmp_path / f"{name}.json")
        for name, times, poses in (
            ("gentle", [0.0, 0.7, 1.4, 2.0], NOD),
            ("hurried", [0.0, 0.2, 0.4, 0.6], NOD),
            ("high", [0.0, 0.7, 1.4, 2.0], _high()),
        )
    ]
    done = run_cli("review", "--retime", tmp_path / "slower", *files)
    gentle, hurried, high = re.split(r"\n(?=\S)", done.stdout.strip())
    assert gentle.startswith(f"APPROVED  {files[0]}") and "\n" not in gentle
    assert hurried.startswith(f"APPROVED with 1 warning {files[1]}")
    assert "\n  retimed: " in hurried and (tmp_path / "slower" / "hurried.json").exists()
    assert high.startswith(f"REJECTED  {files[2]}")
    assert "\n  infeasible: keyframe 1 (t = 0.70 s): " in high
    assert "\n  not retimed: retiming does not help: infeasible samples " in high
    assert not (tmp_path / "slower" / "high.json").exists()
