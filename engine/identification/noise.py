"""The identification's injected noise: white, uniform, reproducible bit for bit on any firmware.

Both firmwares (`studio.robot.firmware` and the C core) generate it from the IDENTIFY frame's
seed and amplitude with the same integer arithmetic, and the host regenerates it here to check
what the robot reports (docs/identification.md). xorshift32 (Marsaglia 2003: shifts 13, 17, 5)
then a multiply-shift onto the integers in [−A, A] of the amplitude A in wire units (0.01 %).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from engine.errors import IdentificationError

IntArray = npt.NDArray[np.int64]

MAX_AMPLITUDE_UNITS = 5000
"""The largest amplitude: the duty limit, ±50 % in 0.01 % units."""


def noise_units(seed: int, amplitude_units: int, samples: int) -> IntArray:
    """The first `samples` noise values: integers in [−A, A], A = `amplitude_units` (0.01 %).

    Per sample: s ^= s << 13; s ^= s >> 17; s ^= s << 5 (32-bit), then
    n = ((s >> 8) · (2A + 1)) >> 24 − A, so n is uniform on [−A, A] to within 2⁻²⁴.
    """
    return noise_block(seed, amplitude_units, samples)[0]


def noise_block(seed: int, amplitude_units: int, samples: int) -> tuple[IntArray, int]:
    """`noise_units`, and the generator's state after them: the seed of the next block, for a
    firmware that generates a long experiment's noise a block at a time."""
    if not (0 < seed < 2**32):
        raise IdentificationError(f"seed = {seed}: must be in [1, 2^32)")
    if not (0 <= amplitude_units <= MAX_AMPLITUDE_UNITS):
        raise IdentificationError(
            f"amplitude_units = {amplitude_units}: must be in [0, {MAX_AMPLITUDE_UNITS}]"
        )
    if samples < 0:
        raise IdentificationError(f"samples = {samples}: must be >= 0")
    states = np.empty(samples, dtype=np.uint64)
    s = int(seed)
    mask = 0xFFFF_FFFF
    # A Python loop: xorshift is sequential by nature; 30,000 samples take about 10 ms.
    for k in range(samples):
        s ^= (s << 13) & mask
        s ^= s >> 17
        s ^= (s << 5) & mask
        states[k] = s
    span = np.uint64(2 * amplitude_units + 1)
    values = ((states >> np.uint64(8)) * span) >> np.uint64(24)
    return values.astype(np.int64) - amplitude_units, s
