"""Random poses in the thesis grid's box, for property tests."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from engine import THESIS_GRID, Geometry, inverse

BOX_HALF = np.array(THESIS_GRID.highs)
"""Half-widths of the thesis grid's box: x, y ±8 mm, z ±12 mm, roll/pitch/yaw ±π/4."""


def box_poses(count: int, seed: int) -> npt.NDArray[np.float64]:
    """``count`` poses drawn uniformly in the thesis grid's box."""
    return np.random.default_rng(seed).uniform(-BOX_HALF, BOX_HALF, size=(count, 6))


def reachable_box_poses(geometry: Geometry, count: int, seed: int) -> npt.NDArray[np.float64]:
    """``count`` uniform box poses that the exact IK reaches with every wheel in range."""
    rng = np.random.default_rng(seed)
    found: list[npt.NDArray[np.float64]] = []
    total = 0
    while total < count:
        batch = rng.uniform(-BOX_HALF, BOX_HALF, size=(500_000, 6))
        batch = batch[inverse(geometry, batch).reachable.all(axis=1)]
        found.append(batch)
        total += len(batch)
    return np.concatenate(found)[:count]
