"""The identification experiment as the firmware runs it (thesis figure 6.3), on a robot model."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from engine.control import RobotModel, WheelModel, random_robot
from engine.errors import IdentificationError
from engine.identification import noise_units, simulate_experiment
from studio.robot.cfirmware.plant import WheelPlant

IntArray = npt.NDArray[np.int64]


def reference_run(
    robot: RobotModel, wheel: int, kp_units: int, amplitude_units: int, samples: int, seed: int,
    start: npt.NDArray[np.float64],
) -> tuple[IntArray, IntArray, IntArray]:  # fmt: skip
    """The experiment written out in numpy on the twin's own plant step (`WheelPlant`), the way
    the brief states it: error, controller, noise, saturation in wire units."""
    plant = WheelPlant(
        robot.plant, start, robot.gains, pole_scale=robot.pole_scales,
        dead_band_pct=robot.dead_bands_pct,
    )  # fmt: skip
    noise = noise_units(seed, amplitude_units, samples)
    errors = np.zeros((samples, 6), dtype=np.int64)
    inputs = np.zeros((samples, 6), dtype=np.int64)
    for k in range(samples):
        e = -100 * plant.counts
        product = kp_units * e
        c = np.sign(product) * ((np.abs(product) + 10000) // 20000)
        n = np.zeros(6, dtype=np.int64)
        n[wheel] = noise[k]
        u = np.clip(c + n, -5000, 5000)
        errors[k], inputs[k] = e, u
        plant.advance(u / 100)
    return errors, inputs, noise


@pytest.mark.parametrize("plant", ["integrating", "identified"])
def test_the_experiment_is_the_twins_plant_under_the_firmwares_arithmetic(plant: str) -> None:
    robot = random_robot(5, plant)
    start = np.array([0.0, 0.03, -0.021, 0.0, 0.0113, -0.4])
    experiment = simulate_experiment(
        robot, 4, amplitude_pct=30.0, samples=2000, seed=11, initial_angles_rad=start
    )
    errors, inputs, noise = reference_run(robot, 4, 1500, 3000, 2000, 11, start)
    # Bit for bit: the same counts, hence the same integers, sample after sample.
    np.testing.assert_array_equal(experiment.error_rad, errors * 50e-6)
    np.testing.assert_array_equal(experiment.input_pct, inputs / 100)
    np.testing.assert_array_equal(experiment.noise_pct, noise / 100)
    assert experiment.wheel == 4 and experiment.kp_pct_per_rad == 15.0
    assert experiment.rate_hz == 500.0


def test_the_duty_is_the_saturated_sum_of_the_controller_and_the_noise_on_one_wheel() -> None:
    robot = random_robot(2)
    # A wheel far from home makes the controller's share large: the sum saturates.
    start = np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0])
    experiment = simulate_experiment(
        robot, 2, kp_pct_per_rad=30.0, amplitude_pct=40.0, samples=3000, seed=3,
        initial_angles_rad=start,
    )  # fmt: skip
    e, u, n = experiment.error_rad, experiment.input_pct, experiment.noise_pct
    controller = np.sign(e) * np.floor(np.abs(30.0 * e) * 100 + 0.5) / 100
    np.testing.assert_allclose(u[:, 2], np.clip(controller[:, 2] + n, -50, 50), atol=1e-12)
    assert np.any(np.abs(u[:, 2]) == 50.0), "the sum saturates at ±50 %"
    assert np.abs(n).max() <= 40.0 and np.abs(n).max() > 39.0
    # The other wheels get no noise, and at rest at home nothing moves them.
    others = [0, 1, 3, 4, 5]
    assert not np.any(e[:, others]) and not np.any(u[:, others])
    # e is the count: whole encoder steps.
    np.testing.assert_allclose(e / 0.005, np.round(e / 0.005), atol=1e-9)


def test_a_wheel_away_from_home_without_noise_is_pulled_back_by_the_controller() -> None:
    robot = RobotModel(tuple(WheelModel() for _ in range(6)))
    start = np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
    experiment = simulate_experiment(
        robot, 0, amplitude_pct=0.0, samples=4000, seed=1, initial_angles_rad=start
    )
    angle = -experiment.error_rad[:, 1]
    assert angle[0] == pytest.approx(0.2) and abs(angle[-1]) < 0.12
    np.testing.assert_allclose(experiment.input_pct[:, 1], 15.0 * experiment.error_rad[:, 1],
                               atol=0.005)  # fmt: skip


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"wheel": 6}, "wheel = 6: must be an integer in"),
        ({"amplitude_pct": 50.5}, "amplitude_pct = 50.5: must be a whole multiple of 0.01 in"),
        ({"amplitude_pct": 10.005}, "amplitude_pct = 10.005"),
        ({"kp_pct_per_rad": -1.0}, "kp_pct_per_rad = -1.0"),
        ({"samples": -1}, "samples = -1"),
        ({"seed": 0}, "seed = 0"),
        ({"initial_angles_rad": [0.0] * 5}, "initial_angles_rad"),
        ({"initial_angles_rad": [2.0] + [0.0] * 5}, "within ±π/2"),
    ],
)
def test_bad_experiments_name_the_field_and_the_limit(
    kwargs: dict[str, object], message: str
) -> None:
    arguments: dict[str, object] = {"wheel": 0, "amplitude_pct": 10.0, "samples": 10, "seed": 1}
    arguments.update(kwargs)
    wheel = arguments.pop("wheel")
    with pytest.raises(IdentificationError, match=message.replace("(", r"\(").replace(")", r"\)")):
        simulate_experiment(random_robot(1), wheel, **arguments)  # type: ignore[arg-type]
