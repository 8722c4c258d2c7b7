"""The workspace table: grids, the build on any executor, lookups, slices and the archive."""

from __future__ import annotations

import io
import itertools
import multiprocessing
import re
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import numpy.typing as npt
import pytest
from scipy.spatial.transform import Rotation

from engine import Geometry, workspace
from engine.workspace import SUPPORT_TESTS, check
from engine.workspace_table import (
    FINE_GRID,
    TABLE_FORMAT,
    THESIS_GRID,
    Grid,
    WorkspaceError,
    WorkspaceTable,
)

FloatArray = npt.NDArray[np.float64]

MIXED = Grid(
    lows=tuple(0.4 * v for v in THESIS_GRID.lows),
    highs=tuple(0.4 * v for v in THESIS_GRID.highs),
    counts=(6, 5, 7, 5, 6, 4),
)
"""A small grid, a different count on each axis (to catch axis mix-ups), in a box around home
where some poses are feasible and some are not."""


@pytest.fixture(scope="module")
def table(geometry: Geometry) -> WorkspaceTable:
    return WorkspaceTable.build(geometry, MIXED)


def _jitter(grid: Grid, count: int, seed: int, fraction: float) -> tuple[FloatArray, FloatArray]:
    """Random grid vertices (count, 6) and poses within ``fraction`` of a step of each."""
    rng = np.random.default_rng(seed)
    indices = np.unravel_index(rng.integers(0, grid.size, count), grid.counts)
    vertices = np.stack([axis[i] for axis, i in zip(grid.axes(), indices, strict=True)], axis=1)
    steps = np.array(grid.steps)
    return vertices, vertices + rng.uniform(-fraction, fraction, (count, 6)) * steps


# --- Grid --------------------------------------------------------------------------------------


def test_named_grids_cover_the_thesis_box() -> None:
    assert THESIS_GRID.size == 11_390_625
    assert FINE_GRID.size == 21**6
    assert Grid.parse("thesis") is THESIS_GRID
    assert Grid.parse(" Fine ") is FINE_GRID
    for grid in (THESIS_GRID, FINE_GRID):
        np.testing.assert_allclose(grid.highs, [8, 8, 12, np.pi / 4, np.pi / 4, np.pi / 4])
        np.testing.assert_allclose(grid.lows, np.negative(grid.highs))
    assert Grid.parse("9x8x7x6x5x4") == Grid(
        THESIS_GRID.lows, THESIS_GRID.highs, (9, 8, 7, 6, 5, 4)
    )


@pytest.mark.parametrize(
    "text", ["", "coarse", "15x15", "15x15x15x15x15x15x15", "1x2x2x2x2x2", "2x2x2x2x2x-2", "ax2"]
)
def test_parse_names_the_text_and_what_is_allowed(text: str) -> None:
    message = (
        f"grid {text!r} is not allowed: use 'thesis' (15 points an axis), 'fine' (21) "
        "or six point counts ≥ 2 joined by 'x', such as '9x9x9x9x9x9'"
    )
    with pytest.raises(WorkspaceError, match=f"^{re.escape(message)}$"):
        Grid.parse(text)


def test_grid_rejects_bad_axes() -> None:
    lows, highs = THESIS_GRID.lows, THESIS_GRID.highs
    with pytest.raises(WorkspaceError, match=r"^grid axis pitch_rad: 1 points, must be an integer"):
        Grid(lows, highs, (2, 2, 2, 2, 1, 2))
    with pytest.raises(WorkspaceError, match=r"^grid axis y_mm: low 1.0 must be < high 1.0$"):
        Grid((0.0, 1.0, 0, 0, 0, 0), (1.0, 1.0, 1, 1, 1, 1), (2,) * 6)
    with pytest.raises(WorkspaceError, match=r"^a grid needs 6 lows, highs and counts"):
        Grid(lows[:5], highs[:5], (2,) * 5)
    with pytest.raises(
        WorkspaceError, match=r"^grid of 1,073,741,824 poses: at most 1,000,000,000"
    ):
        Grid.parse("32x32x32x32x32x32")


def test_poses_run_in_c_order_with_yaw_fastest() -> None:
    axes = MIXED.axes()
    every = MIXED.poses(0, MIXED.size)
    assert every.shape == (MIXED.size, 6)
    expected = np.array(list(itertools.product(*axes)))
    np.testing.assert_array_equal(every, expected)
    np.testing.assert_array_equal(MIXED.poses(1000, 1234), every[1000:1234])
    np.testing.assert_allclose(np.diff(axes[2]), MIXED.steps[2])
    with pytest.raises(WorkspaceError, match=r"^flat indices \[5, 25201\) outside \[0, 25200\)$"):
        MIXED.poses(5, MIXED.size + 1)


def test_key_is_stable_and_tells_grids_apart() -> None:
    assert THESIS_GRID.key() == Grid.parse("15x15x15x15x15x15").key()
    assert THESIS_GRID.key().startswith("15x15x15x15x15x15-")
    ints = Grid((-8, -8, -12, -1, -1, -1), (8, 8, 12, 1, 1, 1), (3,) * 6)
    floats = Grid((-8.0, -8.0, -12.0, -1.0, -1.0, -1.0), (8.0, 8.0, 12.0, 1.0, 1.0, 1.0), (3,) * 6)
    assert ints == floats and ints.key() == floats.key()
    keys = {THESIS_GRID.key(), FINE_GRID.key(), MIXED.key(), ints.key()}
    assert len(keys) == 4
    assert re.fullmatch(r"[0-9x]+-[0-9a-f]{12}", MIXED.key())


# --- build -------------------------------------------------------------------------------------


def test_build_is_check_on_every_grid_pose(geometry: Geometry, table: WorkspaceTable) -> None:
    expected = check(geometry, MIXED.poses(0, MIXED.size))
    np.testing.assert_array_equal(table.failed, expected.failed)
    np.testing.assert_array_equal(table.feasible, expected.feasible)
    assert table.fingerprint == geometry.fingerprint()
    assert table.grid == MIXED
    assert 0 < table.feasible_count < MIXED.size  # the box is a meaningful test
    with pytest.raises(ValueError, match="read-only"):
        table.failed[0] = 1
    with pytest.raises(ValueError, match="read-only"):
        table.feasible[0] = True


def test_build_is_the_same_on_any_executor(geometry: Geometry, table: WorkspaceTable) -> None:
    spawn = multiprocessing.get_context("spawn")
    with ThreadPoolExecutor(3) as threads, ProcessPoolExecutor(2, mp_context=spawn) as processes:
        for executor in (None, threads, processes):
            built = WorkspaceTable.build(geometry, MIXED, executor=executor, chunk=1777)
            np.testing.assert_array_equal(built.failed, table.failed)
            assert built.fingerprint == table.fingerprint


@pytest.mark.parametrize("threads", [0, 3])
def test_progress_rises_to_the_total(geometry: Geometry, threads: int) -> None:
    calls: list[tuple[int, int]] = []
    grid = Grid.parse("4x4x4x4x4x4")
    with ThreadPoolExecutor(max(threads, 1)) as pool:
        executor = pool if threads else None
        WorkspaceTable.build(geometry, grid, executor, lambda d, t: calls.append((d, t)), chunk=500)
    done = [d for d, _ in calls]
    assert len(calls) == -(-grid.size // 500)
    assert all(t == grid.size for _, t in calls)
    assert all(b > a for a, b in itertools.pairwise(done)) and done[0] > 0
    assert done[-1] == grid.size


def test_build_rejects_an_empty_chunk(geometry: Geometry) -> None:
    with pytest.raises(WorkspaceError, match=r"^chunk = 0: must be ≥ 1 pose$"):
        WorkspaceTable.build(geometry, MIXED, chunk=0)


def test_a_failing_task_fails_the_build(geometry: Geometry) -> None:
    class Broken(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):  # type: ignore[no-untyped-def]
            return super().submit(lambda: 1 / 0)

    with Broken(2) as broken, pytest.raises(ZeroDivisionError):
        WorkspaceTable.build(geometry, MIXED, executor=broken, chunk=5000)


def test_table_checks_its_bitmask() -> None:
    with pytest.raises(WorkspaceError, match=r"^failed must be uint8 of shape \(25200,\), got"):
        WorkspaceTable(MIXED, "f", np.zeros(25199, np.uint8))
    with pytest.raises(WorkspaceError, match=r"^failed must be uint8"):
        WorkspaceTable(MIXED, "f", np.zeros(25200, np.int64))


def test_counts_agree_with_the_bitmask(table: WorkspaceTable) -> None:
    failed = table.failed
    assert table.feasible_count == int(np.sum(failed == 0))
    counts = table.counts_per_test()
    assert list(counts) == [t.name for t in workspace.Test]
    for test in workspace.Test:
        assert counts[str(test.name)] == int(np.sum((failed & test) != 0))
    others = (failed != 0) & ((failed & SUPPORT_TESTS) == 0)
    assert table.infeasible_without_support_failure() == int(others.sum())


# --- lookup and contains -----------------------------------------------------------------------


def test_lookup_at_vertices_is_the_check(geometry: Geometry, table: WorkspaceTable) -> None:
    every = MIXED.poses(0, MIXED.size)
    np.testing.assert_array_equal(table.lookup(every), check(geometry, every).feasible)


def test_lookup_answers_for_the_nearest_vertex(geometry: Geometry, table: WorkspaceTable) -> None:
    vertices, poses = _jitter(MIXED, 20_000, seed=1, fraction=0.499)
    np.testing.assert_array_equal(table.lookup(poses), check(geometry, vertices).feasible)


def test_lookup_is_false_outside_the_box(table: WorkspaceTable) -> None:
    home = np.zeros((1, 6))
    assert table.lookup(home)[0]  # the feasible vertex next to home
    steps, lows, highs = np.array(MIXED.steps), np.array(MIXED.lows), np.array(MIXED.highs)
    for axis in range(6):
        for edge, sign in ((lows, -1.0), (highs, 1.0)):
            poses = np.zeros((2, 6))
            poses[:, axis] = edge[axis] + sign * np.array([0.49, 0.51]) * steps[axis]
            found = table.lookup(poses)
            assert not found[1], (axis, sign)
            # Within half a step the answer is the boundary vertex's.
            vertex = np.zeros((1, 6))
            vertex[0, axis] = edge[axis]
            assert found[0] == table.lookup(vertex)[0]
    nan = np.zeros((1, 6))
    nan[0, 4] = np.nan
    assert not table.lookup(nan)[0] and not table.contains(nan)[0]
    assert table.lookup(np.zeros((0, 6))).shape == (0,)
    with pytest.raises(WorkspaceError, match=r"^poses must have shape \(N, 6\), got \(6,\)$"):
        table.lookup(np.zeros(6))


def _cell_corners(grid: Grid, poses: FloatArray) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """The 64 corners (n, 64, 6) of the cell around each pose, and whether it is in the box."""
    lows, steps = np.array(grid.lows), np.array(grid.steps)
    counts = np.array(grid.counts)
    u = (poses - lows) / steps
    inside = np.all((u >= -1e-9) & (u <= counts - 1 + 1e-9), axis=1)
    cell = np.clip(np.floor(u), 0, counts - 2).astype(int)
    offsets = np.array(list(itertools.product((0, 1), repeat=6)))  # (64, 6)
    corner_index = cell[:, None, :] + offsets[None, :, :]
    axes = grid.axes()
    corners = np.stack([axes[a][corner_index[..., a]] for a in range(6)], axis=-1)
    return corners, inside


def test_contains_means_every_corner_is_feasible(geometry: Geometry, table: WorkspaceTable) -> None:
    rng = np.random.default_rng(2)
    lows, highs = np.array(MIXED.lows), np.array(MIXED.highs)
    poses = rng.uniform(lows, highs, (5000, 6))
    inside = table.contains(poses)
    assert inside.any() and not inside.all()  # the box is a meaningful test
    corners, _ = _cell_corners(MIXED, poses)
    # The conservative answer: a pose is inside exactly when all 64 corners are feasible.
    corner_ok = table.lookup(corners.reshape(-1, 6)).reshape(-1, 64).all(axis=1)
    np.testing.assert_array_equal(inside, corner_ok)
    # And those corners pass the check itself, not just the table.
    sure = corners[inside][:300].reshape(-1, 6)
    assert check(geometry, sure).feasible.all()
    # The nearest vertex is a corner: contains implies lookup.
    assert np.all(table.lookup(poses)[inside])


def test_contains_on_and_beyond_the_faces(table: WorkspaceTable) -> None:
    lows, highs, steps = np.array(MIXED.lows), np.array(MIXED.highs), np.array(MIXED.steps)
    rng = np.random.default_rng(3)
    poses = rng.uniform(lows, highs, (4000, 6))
    face = rng.integers(0, 6, len(poses))
    rows = np.arange(len(poses))
    top, bottom = poses.copy(), poses.copy()
    top[rows, face] = highs[face]
    bottom[rows, face] = lows[face]
    for on_face in (top, bottom):
        corners, inside = _cell_corners(MIXED, on_face)
        assert inside.all()
        expected = table.lookup(corners.reshape(-1, 6)).reshape(-1, 64).all(axis=1)
        np.testing.assert_array_equal(table.contains(on_face), expected)
    beyond = top.copy()
    beyond[rows, face] += 1e-3 * steps[face]
    assert not table.contains(beyond).any()
    beyond = bottom.copy()
    beyond[rows, face] -= 1e-3 * steps[face]
    assert not table.contains(beyond).any()


# --- slices ------------------------------------------------------------------------------------


def test_slice_positions_is_the_feasible_slab(table: WorkspaceTable) -> None:
    every = MIXED.poses(0, MIXED.size)
    axes = MIXED.axes()
    rng = np.random.default_rng(4)
    for _ in range(5):
        index = [int(rng.integers(0, MIXED.counts[a])) for a in range(3, 6)]
        rotation = np.array([axes[3 + i][k] for i, k in enumerate(index)])
        off_grid = rotation + rng.uniform(-0.45, 0.45, 3) * np.array(MIXED.steps[3:])
        at = np.all(every[:, 3:] == rotation, axis=1) & table.feasible
        np.testing.assert_array_equal(table.slice_positions(off_grid), every[at, :3])


def test_slice_rotations_is_the_feasible_ring_normals(table: WorkspaceTable) -> None:
    every = MIXED.poses(0, MIXED.size)
    home = table.slice_rotations(np.array([0.1, -0.2, 0.3]))  # nearest vertex: (0, 0, 0)
    nearest = MIXED.poses(0, MIXED.size)[np.argmin(np.abs(every[:, :3]).sum(axis=1))]
    at = np.all(every[:, :3] == nearest[:3], axis=1) & table.feasible
    np.testing.assert_array_equal(home.rpy, every[at, 3:])
    assert len(home.rpy) > 0
    # R = Rz(yaw) Ry(pitch) Rx(roll): scipy's intrinsic "ZYX" with (yaw, pitch, roll).
    expected = Rotation.from_euler("ZYX", home.rpy[:, ::-1]).apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(home.normals, expected, atol=1e-15)


def test_slices_outside_the_grid_are_errors(table: WorkspaceTable) -> None:
    message = (
        r"^rotation_rpy\[1\] \(pitch_rad\) = 0.5 is outside the grid's \[-0.314159, 0.314159\]$"
    )
    with pytest.raises(WorkspaceError, match=message):
        table.slice_positions(np.array([0.0, 0.5, 0.0]))
    with pytest.raises(WorkspaceError, match=r"^position_xyz must have shape \(3,\), got \(6,\)$"):
        table.slice_rotations(np.zeros(6))


# --- archive -----------------------------------------------------------------------------------


def test_archive_round_trip(table: WorkspaceTable) -> None:
    back = WorkspaceTable.from_bytes(table.to_bytes())
    assert back.grid == table.grid and back.grid.key() == table.grid.key()
    assert back.fingerprint == table.fingerprint
    np.testing.assert_array_equal(back.failed, table.failed)
    assert not back.failed.flags.writeable


def _archive(**arrays: object) -> bytes:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


def test_bad_archives_say_what_is_wrong(table: WorkspaceTable) -> None:
    with pytest.raises(WorkspaceError, match=r"^not a workspace table archive \(.*\): rebuild it$"):
        WorkspaceTable.from_bytes(b"not an archive")
    old = _archive(format=np.array("ixi-workspace/0"), failed=table.failed)
    message = (
        f"workspace table format 'ixi-workspace/0' is not supported, expected {TABLE_FORMAT!r}: "
        "rebuild it"
    )
    with pytest.raises(WorkspaceError, match=f"^{re.escape(message)}$"):
        WorkspaceTable.from_bytes(old)
    with pytest.raises(WorkspaceError, match=r"^workspace table format None is not supported"):
        WorkspaceTable.from_bytes(_archive(failed=table.failed))
    partial = _archive(format=np.array(TABLE_FORMAT), failed=table.failed)
    message = "workspace table archive lacks ['counts', 'fingerprint', 'highs', 'lows']: rebuild it"
    with pytest.raises(WorkspaceError, match=f"^{re.escape(message)}$"):
        WorkspaceTable.from_bytes(partial)


def test_damaged_archives_raise_only_the_domain_error(table: WorkspaceTable) -> None:
    data = table.to_bytes()
    rng = np.random.default_rng(5)
    for cut in rng.integers(0, len(data), 20):
        with pytest.raises(WorkspaceError):
            WorkspaceTable.from_bytes(data[:cut])
    for where in rng.integers(0, len(data), 40):
        flipped = bytearray(data)
        flipped[where] ^= 0xFF
        try:
            back = WorkspaceTable.from_bytes(bytes(flipped))
        except WorkspaceError:
            continue
        # A flip in a part that the zip format does not check may load; never as other data.
        np.testing.assert_array_equal(back.failed, table.failed)
