"""Sound for animators: a waveform to draw, the onset envelope, the tempo and beat, snapping keys.

Pure computation on mono float samples (N,) at ``rate_hz``; reading files is the studio's
(`studio.soundtrack`). The estimator (docs/sound.md):

1. The onset envelope: spectral flux of a short-time Fourier transform of the sound resampled to
   `ANALYSIS_RATE_HZ` (a 46 ms Hann window every 5 ms, log-compressed magnitudes, the positive
   frame-to-frame increase summed over frequency), less its moving average over `LOCAL_MEAN_S`.
2. The tempo: the envelope's autocorrelation summed over the first `HARMONICS` multiples of each
   candidate beat period in ``min_bpm``..``max_bpm`` (a comb), so that a period whose multiples
   are beats too wins over its multiples (no half-tempo answer for a plain beat), with a weak
   prior around `PRIOR_BPM` for the rest, and the double tempo where it scores nearly as well
   (`DOUBLE_RATIO`: accented beats make the bar's period score best); then refined to a
   fraction of a BPM by maximising the envelope's Fourier magnitude at the beat frequency and
   its harmonics over the whole sound.
3. The beat phase: the angle of the squared envelope's Fourier coefficient at the beat
   frequency, i.e. where in the period the strong onsets fall on average.
4. The beat grid fitted to the onsets (`_fit_grid`, twice): each beat's strongest onset nearby,
   to a fraction of a frame, and a weighted least-squares line through them; the confidence is
   the share of beats whose onset stands out from what lies between the beats (`beat_share`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import optimize, signal

from engine.errors import IxiError
from engine.motion_rules import MAX_DURATION_S

FloatArray = npt.NDArray[np.float64]

ANALYSIS_RATE_HZ = 11025.0
"""Sounds at twice this rate or more are decimated towards it for the onset envelope."""
WINDOW_S = 0.023
"""The STFT's window, s: long enough to resolve low notes, short enough for onsets."""
HOP_S = 0.005
"""The onset envelope's step, s (200 frames a second)."""
LOCAL_MEAN_S = 0.4
"""The moving average subtracted from the flux, s: sustained loudness is no onset."""
MIN_BPM, MAX_BPM = 60.0, 200.0
"""The tempo range searched by default, beats a minute."""
PRIOR_BPM, PRIOR_OCTAVES = 110.0, 1.5
"""A weak log-normal preference for tempi near 110 BPM (width in octaves) for ambiguous sounds."""
HARMONICS = 4
"""Multiples of a candidate period the comb sums (and Fourier harmonics the refinement uses)."""
FIT_ROUNDS = 2
"""Rounds of the beat-grid fit (step 4): the second starts from the first's grid."""
DOUBLE_RATIO = 0.6
"""The comb doubles the best tempo where that scores at least this share of the best."""
STANDS_OUT = 2.0
"""An onset on a beat counts for the confidence when it is this many times the strongest onset
between beats (`beat_share`)."""
FIT_SPAN = 0.02
"""The most the fit may change the tempo (2 %): more means it locked onto something else."""


class TempoError(IxiError):
    """Samples or beat parameters that cannot be analysed: the message names the value."""


@dataclass(frozen=True)
class Waveform:
    """A display envelope: the samples' least and greatest value in each of ``bins`` bins."""

    times_s: FloatArray
    """(B,) each bin's centre, s from the sound's start."""
    minimum: FloatArray
    maximum: FloatArray


@dataclass(frozen=True)
class OnsetEnvelope:
    """How strongly something starts at each moment: spectral flux, ≥ 0."""

    times_s: FloatArray
    """(F,) each value's time, s from the sound's start (corrected for the window's lag)."""
    strength: FloatArray
    """(F,) the onset strength, ≥ 0 (arbitrary unit)."""
    rate_hz: float
    """Values a second (1 / `HOP_S`)."""


@dataclass(frozen=True)
class TempoEstimate:
    """The sound's beat: how fast, where the first beat is, and how sure."""

    tempo_bpm: float
    """Beats a minute."""
    offset_s: float
    """The first beat's time, s from the sound's start: in [0, 60 / tempo_bpm)."""
    confidence: float
    """0 to 1: the share of beats that have an onset standing out on them (`beat_share`)."""

    @property
    def period_s(self) -> float:
        """The time between beats, s."""
        return 60.0 / self.tempo_bpm


def waveform(samples: npt.ArrayLike, rate_hz: float, bins: int) -> Waveform:
    """The min/max envelope of ``samples`` (N,) at ``rate_hz`` in ``bins`` bins of equal length
    (fewer when there are fewer samples), for a waveform view."""
    x = _samples(samples)
    rate = _rate(rate_hz)
    if isinstance(bins, bool) or not isinstance(bins, int | np.integer) or bins < 1:
        raise TempoError(f"bins = {bins!r} must be an integer ≥ 1")
    count = max(1, min(int(bins), len(x)))
    if len(x) == 0:
        empty = np.zeros(0)
        return Waveform(empty, empty, empty)
    edges = np.linspace(0, len(x), count + 1).round().astype(np.int64)
    starts = edges[:-1]
    minimum = np.minimum.reduceat(x, starts)
    maximum = np.maximum.reduceat(x, starts)
    times = (edges[:-1] + edges[1:]) / (2.0 * rate)
    return Waveform(times, minimum, maximum)


def onset_envelope(samples: npt.ArrayLike, rate_hz: float) -> OnsetEnvelope:
    """The spectral-flux onset envelope of ``samples`` (module docstring, step 1)."""
    x, rate = _analysis_signal(_samples(samples), _rate(rate_hz))
    window = max(16, round(WINDOW_S * rate))
    hop = max(1, round(HOP_S * rate))
    if len(x) < window + hop:
        raise TempoError(
            f"the sound lasts {len(x) / rate:.3g} s: at least {(window + hop) / rate:.3g} s "
            "are needed for an onset envelope"
        )
    peak = float(np.max(np.abs(x)))
    x = x / peak if peak > 0 else x
    flux = _flux(x, window, hop)
    frame_rate = rate / hop
    mean_frames = max(1, round(LOCAL_MEAN_S * frame_rate)) | 1
    local = signal.convolve(flux, np.full(mean_frames, 1.0 / mean_frames), mode="same")
    strength = np.maximum(flux - local, 0.0)
    # Value n compares the frames that start at n·hop and (n + 1)·hop: an onset's flux peaks
    # when it enters the Hann window's steepest rise, three quarters of the way into it.
    times = ((np.arange(len(flux)) + 0.5) * hop + 0.75 * window) / rate
    return OnsetEnvelope(times.astype(np.float64), strength.astype(np.float64), frame_rate)


def estimate_tempo(
    samples: npt.ArrayLike, rate_hz: float, min_bpm: float = MIN_BPM, max_bpm: float = MAX_BPM
) -> TempoEstimate:
    """The tempo in ``min_bpm``..``max_bpm``, the first beat and the confidence of ``samples``."""
    if not (math.isfinite(min_bpm) and math.isfinite(max_bpm) and 0 < min_bpm < max_bpm):
        raise TempoError(
            f"min_bpm = {min_bpm:g}, max_bpm = {max_bpm:g}: need 0 < min_bpm < max_bpm"
        )
    envelope = onset_envelope(samples, rate_hz)
    coarse = _comb_tempo(envelope, min_bpm, max_bpm)
    tempo = _refine_tempo(envelope, coarse, min_bpm, max_bpm)
    estimate = beat_of(envelope, tempo)
    for _ in range(FIT_ROUNDS):
        estimate = _fit_grid(envelope, estimate, min_bpm, max_bpm)
    return estimate


def beat_of(envelope: OnsetEnvelope, tempo_bpm: float) -> TempoEstimate:
    """The first beat and the confidence of ``envelope`` at a known ``tempo_bpm`` (step 3)."""
    tempo = _tempo(tempo_bpm)
    period = 60.0 / tempo
    if float(envelope.strength.sum()) <= 0.0:
        return TempoEstimate(tempo, 0.0, 0.0)
    # The phase from the squared envelope: strong onsets count, the noise floor's flux hardly.
    coefficient = _fourier(envelope, 1.0 / period, envelope.strength**2)
    offset = float((-np.angle(coefficient) / (2 * math.pi) * period) % period) % period
    return TempoEstimate(tempo, offset, beat_share(envelope, tempo, offset))


def beat_share(envelope: OnsetEnvelope, tempo_bpm: float, offset_s: float) -> float:
    """The confidence of a beat grid: the share of its beats whose strongest onset (within a
    quarter period) is at least `STANDS_OUT` times the strongest one between the beats."""
    period, times, strength = 60.0 / _tempo(tempo_bpm), envelope.times_s, envelope.strength
    phase = ((times - offset_s) / period + 0.5) % 1.0 - 0.5
    beat = np.round((times - offset_s) / period).astype(np.int64)
    near = np.abs(phase) < 0.25
    first, last = int(beat.min()), int(beat.max())
    on = np.zeros(last - first + 1)
    off = np.zeros(last - first + 1)
    np.maximum.at(on, beat[near] - first, strength[near])
    np.maximum.at(off, beat[~near] - first, strength[~near])
    counted = (on > 0) | (off > 0)
    if not counted.any():
        return 0.0
    return float(np.mean(on[counted] >= STANDS_OUT * off[counted]))


def beat_times(tempo_bpm: float, offset_s: float, duration_s: float) -> FloatArray:
    """The beats offset_s + k · 60 / tempo_bpm (k any integer) that lie in [0, duration_s]."""
    period = 60.0 / _tempo(tempo_bpm)
    offset, duration = _finite("offset_s", offset_s), _finite("duration_s", duration_s)
    if not 0.0 <= duration <= 4 * MAX_DURATION_S:
        raise TempoError(f"duration_s = {duration:g} must be in 0 to {4 * MAX_DURATION_S:g} s")
    first = math.ceil((0.0 - offset) / period - 1e-9)
    last = math.floor((duration - offset) / period + 1e-9)
    beats = offset + np.arange(first, last + 1) * period
    return np.clip(beats, 0.0, duration)


def snap_to_beats(
    times_s: npt.ArrayLike, tempo_bpm: float, offset_s: float, tolerance_s: float
) -> FloatArray:
    """Keyframe times (K,) moved onto the nearest beat (offset_s + k · 60 / tempo_bpm) where one is
    within ``tolerance_s``. A motion's rules hold after it as before (`check_times_and_poses`):
    a first key at 0 stays there, no beat before it is used, and the times still increase
    strictly: where two keys would land on one beat, the nearer one snaps and the other stays.
    The end is clipped to `MAX_DURATION_S`."""
    times = np.array(times_s, dtype=np.float64).reshape(-1)
    period = 60.0 / _tempo(tempo_bpm)
    offset, tolerance = _finite("offset_s", offset_s), _finite("tolerance_s", tolerance_s)
    if tolerance < 0:
        raise TempoError(f"tolerance_s = {tolerance:g} must be ≥ 0")
    if not np.isfinite(times).all():
        raise TempoError("times_s must be finite numbers")
    if len(times) == 0:
        return times
    targets = offset + np.round((times - offset) / period) * period
    wanted = (np.abs(targets - times) <= tolerance) & (targets <= MAX_DURATION_S)
    fixed = 0.0 if times[0] == 0.0 else -math.inf
    wanted &= targets > fixed
    if times[0] == 0.0:
        wanted[0] = False
    result = times.copy()
    for beat in np.unique(targets[wanted]):
        keys = np.flatnonzero(wanted & (targets == beat))
        nearest = keys[np.argmin(np.abs(times[keys] - beat))]
        result[nearest] = beat
    # The nearest-beat map is monotone and a beat keeps one key, so the order holds; a guard:
    kept = bool(np.all(np.diff(result) > 0)) or not bool(np.all(np.diff(times) > 0))
    return result if kept else times


def _fit_grid(
    envelope: OnsetEnvelope, estimate: TempoEstimate, low: float, high: float
) -> TempoEstimate:
    """The beat grid fitted to the onsets: the strongest envelope peak within a quarter period of
    each beat (to a fraction of a frame, by a parabola), then t_k = offset + k · period by
    least squares weighted by the peaks' strength (step 4). The estimate as it was where too few
    beats have a peak."""
    period, times, strength = estimate.period_s, envelope.times_s, envelope.strength
    step = 1.0 / envelope.rate_hz
    beats = np.arange(math.ceil((times[0] - estimate.offset_s) / period),
                      math.floor((times[-1] - estimate.offset_s) / period) + 1)  # fmt: skip
    found_k, found_t, found_w = [], [], []
    for k in beats:
        centre = estimate.offset_s + k * period
        lo, hi = np.searchsorted(times, (centre - period / 4, centre + period / 4))
        if hi - lo < 3:
            continue
        i = lo + int(np.argmax(strength[lo:hi]))
        if strength[i] <= 0 or i in (0, len(times) - 1):
            continue
        a, b, c = strength[i - 1], strength[i], strength[i + 1]
        bend = a - 2 * b + c
        shift = 0.5 * (a - c) / bend if bend < 0 else 0.0
        found_k.append(float(k))
        found_t.append(times[i] + float(np.clip(shift, -0.5, 0.5)) * step)
        found_w.append(b)
    if len(found_k) < 4:
        return estimate
    k_, t_, w_ = np.array(found_k), np.array(found_t), np.array(found_w) ** 2
    slope, intercept = np.polyfit(k_, t_, 1, w=np.sqrt(w_))
    tempo = 60.0 / slope if slope > 0 else estimate.tempo_bpm
    # The fit may step just past the searched range (a 60 BPM sound searched from 60 up).
    if abs(tempo / estimate.tempo_bpm - 1) > FIT_SPAN or not low / 1.02 <= tempo <= high * 1.02:
        return estimate
    offset = float(intercept % slope)
    return TempoEstimate(float(tempo), offset, beat_share(envelope, float(tempo), offset))


def _comb_tempo(envelope: OnsetEnvelope, min_bpm: float, max_bpm: float) -> float:
    """The coarse tempo: the comb over the autocorrelation, with the prior (step 2)."""
    x = envelope.strength - envelope.strength.mean()
    rate = envelope.rate_hz
    max_lag = min(len(x) - 1, math.ceil(HARMONICS * 60.0 / min_bpm * rate) + 2)
    spectrum = np.fft.rfft(x, 2 * len(x))
    acf = np.fft.irfft(np.abs(spectrum) ** 2)[: max_lag + 1]
    if acf[0] <= 0:
        raise TempoError("the sound has no onsets: it is silent or steady, so it has no beat")
    acf = acf / acf[0]
    step = 0.1
    candidates = np.arange(min_bpm, max_bpm + step / 2, step)
    periods = 60.0 / candidates * rate
    lags = np.arange(len(acf), dtype=np.float64)
    score = np.zeros(len(candidates))
    for h in range(1, HARMONICS + 1):
        at = periods * h
        score += np.where(at <= max_lag, np.interp(at, lags, acf), 0.0) / h
    prior = np.exp(-0.5 * (np.log2(candidates / PRIOR_BPM) / PRIOR_OCTAVES) ** 2)
    score = score * (0.9 + 0.1 * prior)
    best = float(candidates[int(np.argmax(score))])
    # The beat, not the bar: an accented beat (a march's strong one in four) makes the bar's
    # period score highest; take the double tempo while it scores nearly as well.
    while 2 * best <= max_bpm:
        double = float(np.interp(2 * best, candidates, score))
        if double < DOUBLE_RATIO * float(np.interp(best, candidates, score)):
            break
        best *= 2
    return best


def _refine_tempo(envelope: OnsetEnvelope, coarse_bpm: float, low: float, high: float) -> float:
    """The tempo near ``coarse_bpm`` where the envelope's beat harmonics are strongest."""

    def negative_strength(bpm: float) -> float:
        frequency = bpm / 60.0
        return -sum(abs(_fourier(envelope, h * frequency)) for h in range(1, HARMONICS + 1))

    span = envelope.times_s[-1] - envelope.times_s[0]
    width = max(0.5, 60.0 * 0.5 / max(span, 1.0) * 60.0 / coarse_bpm * 4)
    lower, upper = max(low, coarse_bpm - width), min(high, coarse_bpm + width)
    grid = np.linspace(lower, upper, 41)
    values = [negative_strength(float(bpm)) for bpm in grid]
    best = int(np.argmin(values))
    a, b = grid[max(0, best - 1)], grid[min(len(grid) - 1, best + 1)]
    if b <= a:
        return float(grid[best])
    found = optimize.minimize_scalar(negative_strength, bounds=(a, b), method="bounded",
                                     options={"xatol": 1e-4})  # fmt: skip
    return float(found.x)


def _fourier(
    envelope: OnsetEnvelope, frequency_hz: float, weights: FloatArray | None = None
) -> complex:
    """Σ weights · exp(−2πi f t) over the envelope (weights: its strength)."""
    phase = np.exp(-2j * math.pi * frequency_hz * envelope.times_s)
    return complex(np.dot(envelope.strength if weights is None else weights, phase))


def _flux(x: FloatArray, window: int, hop: int) -> FloatArray:
    """Spectral flux between consecutive Hann-windowed frames, chunked to bound memory."""
    hann = signal.get_window("hann", window).astype(np.float32)
    frames = 1 + (len(x) - window) // hop
    flux = np.zeros(frames - 1)
    previous: npt.NDArray[np.float32] | None = None
    chunk = 4096
    for start in range(0, frames, chunk):
        stop = min(frames, start + chunk)
        index = (np.arange(start, stop) * hop)[:, None] + np.arange(window)[None, :]
        spectra = np.abs(np.fft.rfft(x[index].astype(np.float32) * hann, axis=1))
        compressed = np.log1p(100.0 * spectra).astype(np.float32)
        if previous is not None:
            compressed = np.vstack([previous, compressed])
        rise = np.maximum(np.diff(compressed, axis=0), 0.0).sum(axis=1)
        offset = start - 1 if previous is not None else start
        flux[offset : offset + len(rise)] = rise
        previous = compressed[-1:]
    return flux


def _analysis_signal(x: FloatArray, rate: float) -> tuple[FloatArray, float]:
    """``x`` at a whole fraction of its rate, `ANALYSIS_RATE_HZ` up to twice that."""
    factor = int(rate // ANALYSIS_RATE_HZ)
    if factor < 2:
        return x, rate
    return np.asarray(signal.resample_poly(x, 1, factor)), rate / factor


def _samples(samples: npt.ArrayLike) -> FloatArray:
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim != 1:
        raise TempoError(f"samples must be mono, shape (N,), got shape {x.shape}")
    if not np.isfinite(x).all():
        raise TempoError("samples must be finite numbers (a NaN or infinity was found)")
    return x


def _rate(rate_hz: float) -> float:
    rate = _finite("rate_hz", rate_hz)
    if not 100.0 <= rate <= 1_000_000.0:
        raise TempoError(f"rate_hz = {rate:g} must be in 100 to 1,000,000 Hz")
    return rate


def _tempo(tempo_bpm: float) -> float:
    tempo = _finite("tempo_bpm", tempo_bpm)
    if not 1.0 <= tempo <= 1000.0:
        raise TempoError(f"tempo_bpm = {tempo:g} must be in 1 to 1,000 beats a minute")
    return tempo


def _finite(field: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise TempoError(f"{field} = {value!r} must be a number")
    result = float(value)
    if not math.isfinite(result):
        raise TempoError(f"{field} = {result} is not a finite number")
    return result
