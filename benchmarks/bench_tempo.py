"""The tempo estimator's figures on synthetic click tracks (docs/sound.md).

Run from the repository root: ``python benchmarks/bench_tempo.py``. Click tracks (10 ms bursts
of 1 kHz) of 20 s at 22,050 Hz, every 5 BPM from 60 to 180 and at three first-beat times, in
white noise of RMS 0.05 and 0.1 (clicks peak near 1); the worst tempo error (BPM), the worst
beat-phase error (ms) and the least confidence, and the time an estimate takes.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from engine.tempo import estimate_tempo
from tests.support.sound import click_track

RATE = 22050


def main() -> None:
    for noise in (0.05, 0.1):
        worst_bpm = worst_ms = seconds = 0.0
        least = 1.0
        runs = 0
        for tempo in range(60, 181, 5):
            period = 60.0 / tempo
            for offset in (0.01, 0.137 % period, 0.5 * period):
                track = click_track(tempo, offset, noise=noise, rate_hz=RATE, seed=tempo)
                start = time.perf_counter()
                found = estimate_tempo(track, RATE)
                seconds += time.perf_counter() - start
                runs += 1
                phase = (found.offset_s - offset + period / 2) % period - period / 2
                worst_bpm = max(worst_bpm, abs(found.tempo_bpm - tempo))
                worst_ms = max(worst_ms, abs(phase) * 1000)
                least = min(least, found.confidence)
        print(f"noise {noise}: {runs} tracks, worst tempo error {worst_bpm:.4f} BPM, worst phase "
              f"error {worst_ms:.2f} ms, least confidence {least:.2f}, "
              f"{seconds / runs * 1000:.0f} ms an estimate")  # fmt: skip


if __name__ == "__main__":
    main()
