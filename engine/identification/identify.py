"""`identify`: a robot's wheels from their experiments: estimates, fits, feedforwards, the RGA.

Per experiment (noise on wheel j, thesis figure 6.3): the frequency estimate of S, PS and
G_jj (`frequency`), the time-domain fit of g, ρ and db with its quality figures (`fit`), and
the wheel's own feedforward, the thesis's §7.3 refit on the fitted model (`feedforward`). With
an experiment on each of the six wheels, also the full 6×6 G = PS·S⁻¹ and its RGA (§6.2).
`Identification.robot_model()` is the calibrated robot that the review, the editor and the twin
run (`engine.control.RobotModel`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from engine.control import DEFAULT_PLANT, FeedforwardModel, RobotModel, nominal_robot
from engine.control.design import checked_plant_name
from engine.errors import IdentificationError
from engine.geometry import N_WHEELS
from engine.identification.design import ExperimentDesign
from engine.identification.feedforward import refit_feedforward
from engine.identification.fit import COHERENCE_THRESHOLD, WheelFit, fit_wheel
from engine.identification.frequency import (
    ExperimentResponse,
    MimoResponse,
    experiment_response,
    mimo_response,
)
from engine.identification.record import Experiment
from engine.identification.simulate import simulate_experiment


@dataclass(frozen=True, eq=False)
class WheelIdentification:
    """One wheel's experiment and what it gave."""

    experiment: Experiment
    response: ExperimentResponse
    fit: WheelFit
    feedforward: FeedforwardModel
    """The wheel's own feedforward: the third-order refit of its fitted model's inverse."""

    @property
    def wheel(self) -> int:
        return self.fit.wheel


@dataclass(frozen=True, eq=False)
class Identification:
    """A robot's identified wheels (any subset), and the 6×6 estimate when all six are."""

    plant: str
    wheels: tuple[WheelIdentification, ...]
    """One per identified wheel, in wheel order."""
    mimo: MimoResponse | None
    """G = PS·S⁻¹ and its RGA; None unless every wheel has an experiment."""

    def wheel(self, index: int) -> WheelIdentification:
        for item in self.wheels:
            if item.wheel == index:
                return item
        raise IdentificationError(
            f"wheel = {index!r}: not identified (identified: {[w.wheel for w in self.wheels]})"
        )

    def robot_model(self, base: RobotModel | None = None, name: str = "identified") -> RobotModel:
        """The robot with its identified wheels (gain, resonance, dead band, feedforward) and
        the other wheels as `base` has them (default: the nominal robot on the same plant)."""
        model = nominal_robot(self.plant) if base is None else base
        if model.plant != self.plant:
            raise IdentificationError(
                f"base.plant = {model.plant!r}: must be the identification's {self.plant!r}"
            )
        wheels = list(model.wheels)
        for item in self.wheels:
            wheels[item.wheel] = item.fit.wheel_model(item.feedforward)
        return RobotModel(tuple(wheels), self.plant, name)


def identify(
    experiments: Sequence[Experiment],
    plant: str = DEFAULT_PLANT,
    *,
    coherence_threshold: float = COHERENCE_THRESHOLD,
    progress: Callable[[int, int], None] | None = None,
) -> Identification:
    """Identify the wheels of `experiments`, at most one for each wheel, on the plant model
    `plant`. ``progress(done, total)`` is called as each wheel is done."""
    name = checked_plant_name(plant)
    if not experiments:
        raise IdentificationError("experiments: none given; need one for each wheel to identify")
    wheels = [int(e.wheel) for e in experiments]
    if any(not 0 <= w < N_WHEELS for w in wheels) or len(set(wheels)) != len(wheels):
        raise IdentificationError(
            f"experiments on wheels {wheels}: each must be one of 0–{N_WHEELS - 1}, at most once"
        )
    results: list[WheelIdentification] = []
    for done, experiment in enumerate(sorted(experiments, key=lambda e: int(e.wheel)), 1):
        response = experiment_response(experiment)
        fit = fit_wheel(
            experiment, name, response=response, coherence_threshold=coherence_threshold
        )
        feedforward = refit_feedforward(name, fit.gain, fit.pole_scale)
        results.append(WheelIdentification(experiment, response, fit, feedforward))
        if progress is not None:
            progress(done, len(experiments))
    mimo = mimo_response([r.response for r in results]) if len(results) == N_WHEELS else None
    return Identification(plant=name, wheels=tuple(results), mimo=mimo)


def simulate_identification(
    robot: RobotModel, design: ExperimentDesign, wheels: Sequence[int] = tuple(range(N_WHEELS))
) -> list[Experiment]:
    """The experiments of `design` on `robot`'s `wheels`, one after another from home: wheel
    j's noise seeded `design.seed + j`, so that no two wheels see the same sequence."""
    return [
        simulate_experiment(
            robot,
            wheel,
            kp_pct_per_rad=design.kp_pct_per_rad,
            amplitude_pct=design.amplitude_pct,
            samples=design.samples,
            seed=design.seed + wheel,
        )
        for wheel in wheels
    ]
