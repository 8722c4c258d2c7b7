"""System identification of the wheels (thesis chapter 6, section 7.3): experiment, estimates, fits.

docs/identification.md explains the method. One concept per module:

- `noise`: the injected noise, bit for bit what the firmwares generate;
- `record`: `Experiment`, one experiment's signals as the robot recorded them;
- `design`: `ExperimentDesign` and `design_experiment`: amplitude, length, spectrum, why;
- `simulate`: `simulate_experiment`, the experiment on a `RobotModel` with the firmware's
  arithmetic;
- `frequency`: the thesis's estimates S, PS, G = PS·S⁻¹, coherence and RGA;
- `model`: the wheel model the fit uses, g·P_ρ behind a dead band, as the kernel samples it;
- `fit`: `WheelFit` and `fit_wheel`: gain, resonance and dead band, with quality figures;
- `feedforward`: the §7.3 refit of a wheel's inverse, third order to 10 Hz;
- `identify`: `identify` and `Identification`, tying them together, and the calibrated robot.
"""

from engine.identification.design import ExperimentDesign, design_experiment
from engine.identification.feedforward import fit_inverse, refit_feedforward
from engine.identification.fit import WheelFit, fit_wheel
from engine.identification.frequency import (
    ExperimentResponse,
    MimoResponse,
    experiment_response,
    mimo_response,
    relative_gain_array,
)
from engine.identification.identify import (
    Identification,
    WheelIdentification,
    identify,
    simulate_identification,
)
from engine.identification.noise import noise_units
from engine.identification.record import Experiment
from engine.identification.simulate import simulate_experiment

__all__ = [
    "Experiment",
    "ExperimentDesign",
    "ExperimentResponse",
    "Identification",
    "MimoResponse",
    "WheelFit",
    "WheelIdentification",
    "design_experiment",
    "experiment_response",
    "fit_inverse",
    "fit_wheel",
    "identify",
    "mimo_response",
    "noise_units",
    "refit_feedforward",
    "relative_gain_array",
    "simulate_experiment",
    "simulate_identification",
]
