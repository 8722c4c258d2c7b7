"""The stop ramp (docs/protocol.md, "The stop ramp"): from the reference's speed to rest on a count.

The Python reference firmware's (`studio.robot.firmware`); the C core's is in
firmware/core/tick.c, the same profile in its integers and floats.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from engine.control import quantize
from studio.robot.firmware_config import STOP_TICKS
from studio.robot.protocol import CONTROL_RATE_HZ

FloatArray = npt.NDArray[np.float64]


def stop_ramp(
    reference: FloatArray, previous: FloatArray, limits_rad: tuple[float, float]
) -> FloatArray:
    """(`STOP_TICKS`, 6) references that decelerate from `reference`, whose speed its step
    from `previous` gives, to rest in `STOP_TICKS` samples.

    The speed v0 falls along a smoothstep, so the reference's acceleration starts and ends at
    0; it travels v0·T/2 more, blended onto the nearest encoder count, where the loop has an
    exact equilibrium (docs/control.md), and stays within the wheels' range.
    """
    dt_s = 1.0 / CONTROL_RATE_HZ
    duration_s = STOP_TICKS * dt_s
    r0 = reference
    v0 = (r0 - previous) / dt_s
    end = r0 + v0 * duration_s / 2
    target = np.clip(quantize(end), *limits_rad)
    tau = np.arange(1, STOP_TICKS + 1)[:, None] / STOP_TICKS
    travel = v0 * duration_s * (tau - tau**3 + tau**4 / 2)
    blend = (target - end) * (3 * tau**2 - 2 * tau**3)
    ramp: FloatArray = np.clip(r0 + travel + blend, *limits_rad)
    return ramp
