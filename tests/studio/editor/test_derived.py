"""What the editor draws from a review: sample classes, path segments, chart data."""

from __future__ import annotations

import numpy as np

from engine.geometry import Geometry
from engine.motion import Motion
from engine.review import review
from studio.editor import derived, plots
from studio.editor.derived import CAUTION, FEASIBLE, INFEASIBLE
from studio.editor.path import MAX_SEGMENTS, PALETTE, segment_colors, segments, vertices


def _too_high() -> Motion:
    poses = np.zeros((3, 6))
    poses[1, 2] = 20.0  # 20 mm up: far past the top stop
    return Motion.create("up", [0.0, 1.0, 2.0], poses, ["linear"] * 3)


def test_the_classes_are_the_reviews_red_and_amber(geometry: Geometry) -> None:
    motion = _too_high()
    r = review(motion, geometry)
    full = derived.full(motion, 2, r, 0.0)
    assert np.array_equal(full.classes == INFEASIBLE, ~r.feasible)
    assert np.array_equal(full.classes == CAUTION, r.caution & r.feasible)
    assert full.classes[500] == INFEASIBLE
    assert set(np.unique(full.classes)) <= {FEASIBLE, CAUTION, INFEASIBLE}
    assert full.at(1.0) == 500 and full.at(99.0) == len(full.t_s) - 1
    assert not full.preview and derived.full(motion, 3, r, 0.0, preview=True).preview


def test_segments_join_consecutive_samples_in_their_colours() -> None:
    poses = np.zeros((4, 6))
    poses[:, 0] = [0.0, 1.0, 2.0, 3.0]
    lines = segments(poses)
    assert lines.shape == (3, 2, 3) and lines.dtype == np.float32
    assert np.array_equal(lines[1, :, 0], [1.0, 2.0])
    colors = segment_colors(np.array([0, 0, 2, 2], dtype=np.uint8))
    assert np.array_equal(colors[1, 1], PALETTE[INFEASIBLE])
    assert np.array_equal(colors[0, 0], PALETTE[FEASIBLE])


def test_the_envelope_keeps_every_peak_and_the_playhead_is_a_vertical_line() -> None:
    t = np.arange(15_001) / 500.0
    values = np.zeros((t.size, 1))
    values[7_777, 0] = 50.0  # a one-sample spike, as a saturating duty has
    x, y = plots.envelope(t, values)
    assert len(x) == 2 * plots.BINS and np.all(np.diff(x) >= 0)
    assert y.max() == 50.0
    columns = plots.with_playhead(x, y, 10.0, -60.0, 60.0)
    assert len(columns) == 3 and len(columns[0]) == len(x) + 2
    line = columns[-1]
    assert np.count_nonzero(np.isfinite(line)) == 2
    j = int(np.flatnonzero(np.isfinite(line))[0])
    assert columns[0][j] == columns[0][j + 1] == 10.0
    assert (line[j], line[j + 1]) == (-60.0, 60.0)
    short_x, _ = plots.envelope(t[:100], values[:100])
    assert np.array_equal(short_x, t[:100])


def test_a_long_path_is_drawn_in_few_segments_that_keep_every_red_sample() -> None:
    samples = 15_001  # a 30 s motion at 500 Hz
    poses = np.zeros((samples, 6))
    poses[:, 0] = np.arange(samples)
    classes = np.zeros(samples, dtype=np.uint8)
    classes[7_777] = INFEASIBLE  # one red sample
    classes[100:200] = CAUTION
    lines, colors = segments(poses), segment_colors(classes)
    assert lines.shape[0] == colors.shape[0] <= MAX_SEGMENTS
    # Through every k-th sample, end to end, each segment starting where the last ended.
    assert lines[0, 0, 0] == 0.0 and lines[-1, 1, 0] == samples - 1
    assert np.array_equal(lines[1:, 0], lines[:-1, 1])
    red = np.flatnonzero((colors[:, 0] == PALETTE[INFEASIBLE]).all(axis=1))
    assert len(red) == 1 and lines[red[0], 0, 0] <= 7_777 <= lines[red[0], 1, 0]
    amber = (colors[:, 0] == PALETTE[CAUTION]).all(axis=1)
    spans = lines[amber][:, :, 0]
    assert spans.min() <= 100 and spans.max() >= 199 and np.array_equal(colors[:, 0], colors[:, 1])
    assert vertices(10).tolist() == list(range(10))
