"""The wheel control loop of thesis chapters 6–8: designs, margins and a step-by-step simulation.

Per wheel (SISO, thesis §6.2), at 500 Hz: feedforward F(z) of the reference and controller C(z)
of the error (measured count, or the time-stamped estimate of chapter 8) add up to a duty in
percent, saturated at ±50 %, which drives a plant model (duty % in, wheel angle rad out) whose
speed is clipped to the motor's 30 rad/s, optionally through a dead band of the drive.
docs/control.md explains the models and the choices. One concept per module:

- `design`: the constants, the plant models (`Plant`, `plant`), C(z) and F(z);
- `loop_margins`: `Margins` and `margins` of the loop C·P;
- `robot_model`: `RobotModel`, one robot's wheels around the nominal plant, and random ones;
- `options`: `LoopOptions`, the one checked set of options of `simulate` and `WheelLoop`;
- `loop`: `simulate`, `Simulation`, `WheelLoop`, `LoopStep`, and the loop's start at rest;
- `discrete`: the discretised systems that the kernel runs;
- `estimator`: the time-stamping estimator's state and `timestamp_estimate`;
- `loop_kernel`, `estimator_kernel`: the numba kernels;
- `checks`: `ControlError` and the input checks.
"""

from engine.control.checks import ControlError
from engine.control.design import (
    CONTROLLER_GAIN,
    DEFAULT_GAIN_SPREAD,
    DEFAULT_PLANT,
    DUTY_LIMIT_PCT,
    ENCODER_STEP_RAD,
    INVERSE_FIT_DEN,
    INVERSE_FIT_NUM,
    LEAD_POLE_HZ,
    LEAD_ZERO_HZ,
    LOW_PASS_HZ,
    PLANTS,
    RATE_HZ,
    ROLL_OFF_HZ,
    SPEED_LIMIT_RAD_S,
    THESIS_DEAD_BAND_PCT,
    TIMESTAMP_EVENTS,
    TIMESTAMP_ORDER,
    FeedforwardModel,
    Plant,
    continuous_controller,
    controller,
    feedforward,
    plant,
    quantize,
    resonance_rad_s,
)
from engine.control.estimator import timestamp_estimate
from engine.control.loop import LoopStep, Simulation, WheelLoop, simulate
from engine.control.loop_margins import Margins, margins
from engine.control.options import LoopOptions
from engine.control.robot_model import RobotModel, WheelModel, nominal_robot, random_robot

__all__ = [
    "CONTROLLER_GAIN",
    "DEFAULT_GAIN_SPREAD",
    "DEFAULT_PLANT",
    "DUTY_LIMIT_PCT",
    "ENCODER_STEP_RAD",
    "INVERSE_FIT_DEN",
    "INVERSE_FIT_NUM",
    "LEAD_POLE_HZ",
    "LEAD_ZERO_HZ",
    "LOW_PASS_HZ",
    "PLANTS",
    "RATE_HZ",
    "ROLL_OFF_HZ",
    "SPEED_LIMIT_RAD_S",
    "THESIS_DEAD_BAND_PCT",
    "TIMESTAMP_EVENTS",
    "TIMESTAMP_ORDER",
    "ControlError",
    "FeedforwardModel",
    "LoopOptions",
    "LoopStep",
    "Margins",
    "Plant",
    "RobotModel",
    "Simulation",
    "WheelLoop",
    "WheelModel",
    "continuous_controller",
    "controller",
    "feedforward",
    "margins",
    "nominal_robot",
    "plant",
    "quantize",
    "random_robot",
    "resonance_rad_s",
    "simulate",
    "timestamp_estimate",
]
