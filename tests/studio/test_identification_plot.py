"""The identification's figures: a Bode plot per wheel, all wheels in one, the RGA's diagonal."""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.control import random_robot
from engine.identification import design_experiment, identify, simulate_identification
from studio.identification_plot import plot_identification

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("wheels", [(0, 1, 2, 3, 4, 5), (4,)])
def test_the_figures_are_written_one_per_wheel_all_in_one_and_the_rga(
    tmp_path: Path, wheels: tuple[int, ...]
) -> None:
    # Short experiments (2 averages, 1,540 samples): the figures, not the fits, are tested.
    robot = random_robot(3)
    identification = identify(simulate_identification(robot, design_experiment(2), wheels))
    paths = plot_identification(identification, tmp_path / "figures")
    names = [p.name for p in paths]
    expected = [f"wheel_{w}.png" for w in sorted(wheels)] + ["wheels.png"]
    assert names == expected + (["rga.png"] if len(wheels) == 6 else [])
    for path in paths:
        data = path.read_bytes()
        assert data.startswith(PNG) and len(data) > 20_000
