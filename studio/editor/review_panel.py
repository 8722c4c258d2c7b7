"""The review folder: the verdict and its reasons, the figures, the warnings, and "Make
feasible", which shows the retime's before and after and applies it on accept."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import viser

from engine.duty_noise import NOISE_WARNING_PCT
from engine.retime import Retime
from engine.review import Review
from engine.review_runs import InfeasibleRun
from studio.editor.handles import Inbox

AMBER = "⚠️"
"""The mark of "Approved with N warnings": viser's markdown has no text colour, and the
warning sign (with the emoji variation selector) is amber where the browser has a colour emoji
font, like the path's caution, and still the plain sign where it has none."""
RUNS_ADVISED = 3
"""The retime dialog advises on this many infeasible runs, the worst first."""


def headline(review: Review) -> str:
    """The verdict in bold: "✓ Approved" only without a warning; "⚠️ Approved with N
    warnings" (`AMBER`) with some; "✗ Not approved" and where."""
    if not review.approved:
        return f"**✗ Not approved**: {review.worst_reason}."
    count = len(review.warnings)
    if not count:
        return "**✓ Approved**: every sample is inside the workspace."
    return (
        f"**{AMBER} Approved with {count} warning{'s' if count > 1 else ''}**: every sample is "
        "inside the workspace, but the robot will show what the warnings below say."
    )


def verdict(review: Review | None, current: bool) -> str:
    """The review in a few lines of markdown."""
    if review is None or not current:
        return "*Reviewing…*"
    lines = [
        headline(review),
        f"{review.duration_s:.2f} s, {review.samples:,} samples · predicted error p95 "
        f"{_number(review.position_error_p95_mm)} mm / {_number(review.rotation_error_p95_deg)}° "
        f"· saturation {100 * float(review.saturation_fraction.max()):.1f} % · duty noise "
        f"{review.noise_peak_pct:.1f} % RMS (limit {NOISE_WARNING_PCT:.0f} %) · peak wheel "
        f"speed {review.peak_wheel_speed_rad_s:.2f} rad/s",
        f"Preview: the {review.plant} plant, loops fed back "
        + ("the time-stamped estimate" if review.timestamping else "the raw encoder count"),
    ]
    lines += [f"- ⚠ {w}" for w in review.warnings]
    return "\n\n".join(lines)


def _number(value: float) -> str:
    return f"{value:.2f}" if np.isfinite(value) else "—"


def advice(run: InfeasibleRun) -> str:
    """What to move, in the original motion's clock and the editor's keyframe numbers."""
    what = f"{run.text} at worst; infeasible {run.span}"
    if run.keyframe is not None:
        return f"Move {run.place} back inside the workspace: {what}."
    k = run.segment
    assert k is not None
    return (
        f"Move keyframe {run.nearest_keyframe}, the nearer, or change keyframe {k}'s "
        f"interpolation: {run.place}, {what}."
    )


def stretches(after: Retime) -> str:
    """How the attempt slowed the motion, in keyframe numbers: each run of segments that
    share a factor (a phrase) with that factor."""
    factors = after.attempt_factors
    parts, start = [], 0
    for i in range(1, len(factors) + 1):
        if i < len(factors) and np.isclose(factors[i], factors[start]):
            continue
        if not np.isclose(factors[start], 1.0):
            parts.append(
                f"×{factors[start]:.2f} throughout"
                if start == 0 and i == len(factors)
                else f"keyframes {start} to {i}: ×{factors[start]:.2f}"
            )
        start = i
    if not parts:
        return "Nothing to slow down: no phrase saturates a wheel or is too fast."
    return "Slower where the motors cannot keep up, one factor a phrase (the rhythm kept): " + (
        "; ".join(parts)
    )


def comparison(before: Review, after: Retime) -> str:
    """The retime's before and after as a markdown table, whether it helps, and what a retime
    cannot fix, in the original clock's times and keyframes."""
    r = after.attempt_review
    rows = [
        "| | before | after |",
        "|---|---|---|",
        f"| duration | {before.duration_s:.2f} s | {r.duration_s:.2f} s "
        f"(+{r.duration_s - before.duration_s:.2f} s) |",
        f"| approved | {'yes' if before.approved else 'no'} | {'yes' if r.approved else 'no'} |",
        f"| warnings | {len(before.warnings)} | {len(r.warnings)} |",
    ]
    for c in after.changes:
        mark = " ⚠ worse" if c.worse else " ✓" if c.better else ""
        shown = c.figure.shown
        rows.append(f"| {c.figure.name} | {shown(c.before)} | {shown(c.after)}{mark} |")
    if after.better:
        notes = [stretches(after)]
    elif after.worse:
        worse = ", ".join(c.text for c in after.worse)
        notes = [f"**Retiming does not help**: {worse}. The motion is left as it is."]
    else:
        notes = ["**Retiming does not help**: no slower timing improves a figure."]
    if not before.approved:
        notes.append("A retime cannot move poses.")
        notes += [advice(run) for run in before.infeasible_runs[:RUNS_ADVISED]]
    elif after.better and not after.cleared:
        notes.append("Some warnings remain (times of the retimed motion): " + "; ".join(r.warnings))
    return "\n".join(rows) + "\n\n" + "\n\n".join(notes)


class ReviewPanel:
    """The folder's handles; "Make feasible" calls ``on_make_feasible``, "Pull inside"
    ``on_pull_inside``."""

    def __init__(
        self,
        gui: viser.GuiApi,
        inbox: Inbox,
        on_make_feasible: Callable[[], None],
        on_pull_inside: Callable[[], None],
        on_timestamping: Callable[[bool], None],
        timestamping: bool,
    ) -> None:
        with gui.add_folder("Review"):
            self.text = gui.add_markdown("*Reviewing…*")
            self.timestamping = gui.add_checkbox(
                "Time stamping",
                timestamping,
                hint="Preview the loops fed back the chapter-8 time-stamped encoder estimate "
                "(the firmware option) instead of the raw count",
            )
            self.make_feasible = gui.add_button(
                "Make feasible",
                icon=viser.Icon.WAND,
                hint="Slow down the phrases that saturate the motors or track badly, keeping "
                "the rhythm; offered only when it helps",
            )
            self.pull_inside = gui.add_button(
                "Pull inside",
                icon=viser.Icon.ARROWS_MINIMIZE,
                hint="Move every keyframe outside the workspace, or within 0.3 mm of its edge, "
                "to the nearest pose that keeps 0.3 mm: previewed before it is applied",
            )
        inbox.on_click(self.make_feasible, on_make_feasible)
        inbox.on_click(self.pull_inside, on_pull_inside)
        inbox.on_value(self.timestamping, lambda value: on_timestamping(bool(value)))

    def show(self, review: Review | None, current: bool) -> None:
        self.text.content = verdict(review, current)
        self.make_feasible.disabled = not current or review is None or not review.warnings
        self.pull_inside.disabled = not current or review is None or review.approved


def confirm_retime(
    gui: viser.GuiApi,
    inbox: Inbox,
    before: Review,
    after: Retime,
    on_accept: Callable[[], None] | None,
    on_close: Callable[[], None],
) -> None:
    """A modal with the retime's before and after. Accept applies it, Cancel does not; where
    ``on_accept`` is None (the retime does not help) there is no Accept, only Close."""
    with gui.add_modal("Make feasible: retime") as modal:
        gui.add_markdown(comparison(before, after))
        accept = gui.add_button("Accept", color="green") if on_accept is not None else None
        cancel = gui.add_button("Cancel" if accept is not None else "Close")

    def close(accepted: bool) -> None:
        if accepted and on_accept is not None:
            on_accept()
        modal.close()
        on_close()

    if accept is not None:
        inbox.on_click(accept, lambda: close(True))
    inbox.on_click(cancel, lambda: close(False))
