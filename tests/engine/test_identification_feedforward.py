"""The feedforward refit (thesis §7.3): (7.3) from the nominal plant, a perturbed wheel's exact
inverse, stability, and (7.4) by Tustin.

Tolerances: the model class's inverse is itself third order over third order, so the refit is
exact but for rounding: 1e-8 relative up to 10 Hz (measured: below 1e-13).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.control import (
    INVERSE_FIT_DEN,
    INVERSE_FIT_NUM,
    FeedforwardModel,
    LoopOptions,
    RobotModel,
    WheelModel,
    feedforward,
    plant,
    simulate,
)
from engine.control.discrete import design
from engine.errors import IdentificationError
from engine.identification import fit_inverse, refit_feedforward
from engine.identification.feedforward import response_of

BAND = np.geomspace(0.05, 10.0, 200)
TOLERANCE = 1e-8


def exact_inverse(name: str, gain: float, pole_scale: float) -> npt.NDArray[np.complex128]:
    inverse = plant(name, pole_scale=pole_scale).inverse
    s = 2j * np.pi * BAND
    result: npt.NDArray[np.complex128] = np.polyval(inverse.num, s) / np.polyval(inverse.den, s)
    return result / gain


def test_the_refit_of_the_nominal_plant_reproduces_7_3() -> None:
    model = refit_feedforward("identified", 1.0, 1.0)
    s = 2j * np.pi * BAND
    printed = np.polyval(INVERSE_FIT_NUM, s) / np.polyval(INVERSE_FIT_DEN, s)
    np.testing.assert_allclose(response_of(model, BAND), printed, rtol=TOLERANCE)
    np.testing.assert_allclose(model.num, INVERSE_FIT_NUM, rtol=1e-8)
    np.testing.assert_allclose(model.den, INVERSE_FIT_DEN, rtol=1e-8)
    # (7.4) follows by Tustin: the kernel's design of this model is the nominal one's.
    ours = design("identified", 500.0, 1.0, model).feedforward
    nominal = design("identified", 500.0).feedforward
    np.testing.assert_allclose(ours.A, nominal.A, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(ours.C, nominal.C, rtol=1e-7, atol=1e-6)
    tustin = model.transfer.to_discrete(1 / 500.0, method="bilinear")
    np.testing.assert_allclose(np.ravel(tustin.num), np.ravel(feedforward("identified").num),
                               rtol=1e-8)  # fmt: skip


@settings(max_examples=20, deadline=None)
@given(
    name=st.sampled_from(["integrating", "identified"]),
    gain=st.floats(0.6, 1.4),
    pole_scale=st.floats(0.7, 1.3),
)
def test_a_perturbed_wheels_refit_is_its_exact_inverse_and_stable(
    name: str, gain: float, pole_scale: float
) -> None:
    model = refit_feedforward(name, gain, pole_scale)
    np.testing.assert_allclose(
        response_of(model, BAND), exact_inverse(name, gain, pole_scale), rtol=TOLERANCE
    )
    assert np.all(np.roots(model.den).real < 0)
    assert (model.num[-1] == 0.0) == (name == "integrating")
    assert len(model.num) == len(model.den) == 4


def test_levy_and_sanathanan_koerner_recover_a_third_order_system_and_reflect_unstable_poles() -> (
    None
):
    f = np.geomspace(0.1, 10.0, 120)
    s = 2j * np.pi * f
    num, den = [50.0, 900.0, 4e4, 2e5], np.poly([-5.0, -12.0 + 40j, -12.0 - 40j]).real
    model = fit_inverse(f, np.polyval(num, s) / np.polyval(den, s), "identified")
    np.testing.assert_allclose(model.den, den, rtol=1e-7)
    np.testing.assert_allclose(model.num, num, rtol=1e-7)
    # An unstable target (a pole at +5): the fit reflects it, the magnitude's shape kept.
    unstable = np.poly([5.0, -12.0 + 40j, -12.0 - 40j]).real
    reflected = fit_inverse(f, np.polyval(num, s) / np.polyval(unstable, s), "identified")
    assert np.all(np.roots(reflected.den).real < 0)
    np.testing.assert_allclose(np.sort_complex(np.roots(reflected.den)),
                               np.sort_complex(np.roots(den)), rtol=1e-6)  # fmt: skip


def test_a_wheels_own_feedforward_tracks_better_than_the_nominal_one() -> None:
    robot = RobotModel(tuple(WheelModel(gain=g, pole_scale=p) for g, p in
                             zip((0.65, 1.35, 0.8, 1.2, 1.0, 0.7), (1.25, 0.75, 0.9, 1.1, 1.3, 0.7),
                                 strict=True)))  # fmt: skip
    t = np.arange(1500) / 500.0
    references = 0.1 * np.sin(2 * np.pi * 1.0 * t)[:, np.newaxis] * np.ones(6)
    nominal = simulate(references, robot.loop_options())
    own = RobotModel(tuple(WheelModel(w.gain, w.pole_scale, feedforward=refit_feedforward(
        "integrating", w.gain, w.pole_scale)) for w in robot.wheels))  # fmt: skip
    calibrated = simulate(references, own.loop_options())
    steady = slice(500, None)
    error_nominal = np.sqrt(np.mean((nominal.angles - references)[steady] ** 2, axis=0))
    error_own = np.sqrt(np.mean((calibrated.angles - references)[steady] ** 2, axis=0))
    assert np.all(error_own < error_nominal)
    assert isinstance(own.loop_options(), LoopOptions)


def test_bad_fit_inputs_name_the_problem() -> None:
    f = np.geomspace(0.1, 10.0, 20)
    with pytest.raises(IdentificationError, match="shapes"):
        fit_inverse(f, np.ones(19, complex), "integrating")
    with pytest.raises(IdentificationError, match="need at least 8"):
        fit_inverse(f[:5], np.ones(5, complex), "integrating")
    assert isinstance(refit_feedforward("integrating", 1.0, 1.0), FeedforwardModel)
