"""Synthetic sounds for the sound tests: click tracks at known tempi, and WAV files of any kind."""

from __future__ import annotations

import io
import wave

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def click_track(tempo_bpm: float, offset_s: float, duration_s: float = 20.0,
                rate_hz: int = 22050, noise: float = 0.05, seed: int = 0,
                accents: tuple[float, ...] = (1.0,)) -> FloatArray:  # fmt: skip
    """Clicks (10 ms bursts of 1 kHz, 2 ms decay) on every beat offset_s + k · 60 / tempo_bpm in
    white noise of RMS ``noise``; beat k has amplitude accents[k % len(accents)]."""
    rng = np.random.default_rng(seed)
    x = noise * rng.standard_normal(round(duration_s * rate_hz))
    burst = np.arange(round(0.01 * rate_hz)) / rate_hz
    shape = np.exp(-burst / 0.002) * np.sin(2 * np.pi * 1000.0 * burst)
    period, k = 60.0 / tempo_bpm, 0
    while (t := offset_s + k * period) < duration_s - 0.011:
        i = round(t * rate_hz)
        x[i : i + len(shape)] += accents[k % len(accents)] * shape
        k += 1
    return x / max(1.0, float(np.abs(x).max()))


def pcm_wav(samples: npt.ArrayLike, rate_hz: int, bytes_per_sample: int = 2,
            channels: int = 1) -> bytes:  # fmt: skip
    """``samples`` (N,) in −1..1 as a PCM WAV file written by the standard library's `wave`,
    the same samples on every channel."""
    x = np.clip(np.asarray(samples, dtype=np.float64), -1.0, 1.0)
    if bytes_per_sample == 1:
        raw = np.round(x * 127 + 128).astype(np.uint8).repeat(channels).tobytes()
    else:
        scale = 2.0 ** (8 * bytes_per_sample - 1) - 1
        ints = np.round(x * scale).astype(np.int64).repeat(channels)
        full = ints.astype("<i8").tobytes()
        raw = b"".join(full[i : i + bytes_per_sample] for i in range(0, len(full), 8))
    buffer = io.BytesIO()
    with wave.open(buffer, "wb") as file:
        file.setnchannels(channels)
        file.setsampwidth(bytes_per_sample)
        file.setframerate(rate_hz)
        file.writeframes(raw)
    return buffer.getvalue()


def float_wav(samples: npt.ArrayLike, rate_hz: int, channels: int = 1) -> bytes:
    """``samples`` as a 32-bit float WAV file (format 3), its header written by hand."""
    data = np.asarray(samples, dtype="<f4").repeat(channels).tobytes()
    block = 4 * channels
    fmt = (b"fmt " + (16).to_bytes(4, "little") + (3).to_bytes(2, "little")
           + channels.to_bytes(2, "little") + rate_hz.to_bytes(4, "little")
           + (rate_hz * block).to_bytes(4, "little") + block.to_bytes(2, "little")
           + (32).to_bytes(2, "little"))  # fmt: skip
    body = b"WAVE" + fmt + b"data" + len(data).to_bytes(4, "little") + data
    return b"RIFF" + len(body).to_bytes(4, "little") + body
