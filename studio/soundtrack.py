"""Sound files beside motions: read WAV, check the limits, import into the library, analyse.

A motion's ``soundtrack`` (`engine.soundtrack.Soundtrack`) names a file beside it in the library
(`studio.store.MotionStore.sound_path`). This module reads such files (WAV only: PCM of 8, 16, 24
or 32 bits and 32- or 64-bit float, mono or stereo, mixed to mono), imports one for a motion
(written atomically, then the motion saved with its reference through `Studio.save`, so the file
becomes ixi-motion/2), and analyses it for an editor (`engine.tempo`). FLAC, Ogg and MP3 may be
named by a motion but are not decoded here: reading one says so.
"""

from __future__ import annotations

import dataclasses
import io
import math
import warnings
import wave
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy.io import wavfile

from engine import tempo
from engine.errors import IxiError
from engine.motion import Motion
from engine.soundtrack import MAX_TEMPO_BPM, MIN_TEMPO_BPM, Soundtrack
from studio.atomic import write_atomic
from studio.service import Studio
from studio.store import StoredMotion, check_name

FloatArray = npt.NDArray[np.float64]

MAX_SOUND_BYTES = 128 * 1024 * 1024
"""The largest sound file, bytes (128 MiB: ten minutes of 48 kHz 24-bit stereo fit)."""
MAX_SOUND_DURATION_S = 600.0
"""The longest sound, s: as long as the longest motion (`engine.motion_rules.MAX_DURATION_S`)."""
MIN_RATE_HZ, MAX_RATE_HZ = 4000, 192_000
"""The sample rates accepted, Hz."""
MAX_CHANNELS = 2
"""Mono or stereo; stereo is mixed to mono."""
MIN_CONFIDENCE = 0.3
"""An estimated tempo is written into the motion only at this confidence or more."""
WAVEFORM_BINS = 1000
"""Bins of an analysis's waveform by default."""
MAX_WAVEFORM_BINS = 20_000
"""The most bins an analysis gives."""

_SIGNATURES = (
    (b"fLaC", "FLAC"),
    (b"OggS", "Ogg (Vorbis or Opus)"),
    (b"ID3", "MP3"),
    (b"\xff\xfb", "MP3"),
    (b"\xff\xf3", "MP3"),
    (b"\xff\xf2", "MP3"),
    (b"FORM", "AIFF"),
)


class SoundError(IxiError):
    """A sound file that cannot be used: the message names the field, the value and the limit."""


class SoundFormatError(SoundError):
    """A sound in a format this studio does not decode (anything but WAV): named in the message."""


class SoundTooLargeError(SoundError):
    """A sound file over `MAX_SOUND_BYTES` or `MAX_SOUND_DURATION_S`."""


@dataclass(frozen=True)
class Sound:
    """A decoded sound, mixed to mono."""

    samples: FloatArray
    """(N,) in −1 to 1."""
    rate_hz: int
    channels: int
    """Channels in the file (mixed to one here)."""
    encoding: str
    """What the file holds: "PCM 16-bit", "float 32-bit", …"""

    @property
    def duration_s(self) -> float:
        return len(self.samples) / self.rate_hz


@dataclass(frozen=True)
class SoundImport:
    """A sound imported for a motion: the motion as saved with its reference, and the sound."""

    stored: StoredMotion
    soundtrack: Soundtrack
    sound: Sound
    estimate: tempo.TempoEstimate | None
    """The tempo estimated on import (None: one was given)."""


@dataclass(frozen=True)
class SoundAnalysis:
    """What an editor draws: the waveform, the tempo and the beats in the motion's time."""

    soundtrack: Soundtrack
    sound: Sound
    waveform: tempo.Waveform
    tempo_bpm: float
    tempo_source: str
    """"soundtrack" (the motion's own) or "estimate"."""
    beat: tempo.TempoEstimate
    """The beat at ``tempo_bpm``: first beat in the sound's time, s, and the confidence."""
    beats_s: FloatArray
    """(B,) the beats in the motion's time (the sound's time less the soundtrack's offset_s),
    from 0 to the end of the sound or of the motion, whichever is later."""
    beat_offset_s: float
    """A beat's time in the motion's time: what `engine.tempo.snap_to_beats` takes."""


def read_sound(data: bytes, filename: str = "sound") -> Sound:
    """The WAV file ``data`` decoded and mixed to mono; `SoundFormatError` for any other
    format (named), `SoundError` or `SoundTooLargeError` for one outside the limits."""
    if len(data) > MAX_SOUND_BYTES:
        raise SoundTooLargeError(
            f"{filename}: {len(data):,} bytes, at most {MAX_SOUND_BYTES:,} bytes (128 MiB)"
        )
    if not (data[:4] == b"RIFF" and data[8:12] == b"WAVE"):
        found = next((name for magic, name in _SIGNATURES if data.startswith(magic)), None)
        what = f"a sound in {found} format" if found else "not a WAV file (no RIFF/WAVE header)"
        raise SoundFormatError(
            f"{filename}: {what}: only WAV is supported (PCM 8/16/24/32-bit or float), since "
            "the studio has no decoder for FLAC, Ogg or MP3; convert it to WAV first"
        )
    width = _check_header(data, filename)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", wavfile.WavFileWarning)  # a truncated file
            rate, raw = wavfile.read(io.BytesIO(data))
    except Exception as exc:  # the decoder's boundary: a malformed file is the caller's
        raise SoundError(f"{filename}: the WAV file cannot be read: {exc}") from None
    channels = 1 if raw.ndim == 1 else raw.shape[1]
    _check_shape(int(rate), channels, raw.shape[0], filename)
    frames = raw.reshape(raw.shape[0], channels)
    samples, encoding = _to_float(frames, filename)
    if width is not None and frames.dtype.kind == "i":
        encoding = f"PCM {width}-bit"  # 24-bit files read as int32
    return Sound(samples.mean(axis=1), int(rate), frames.shape[1], encoding)


def _check_header(data: bytes, filename: str) -> int | None:
    """Rate, channels and duration from the header, refused before decoding; the bits a
    sample. `wave` reads PCM headers only (None: a float file's is checked after decoding)."""
    try:
        with wave.open(io.BytesIO(data)) as file:
            rate, channels, frames = file.getframerate(), file.getnchannels(), file.getnframes()
            width = int(file.getsampwidth()) * 8
    except (wave.Error, EOFError):
        return None
    _check_shape(rate, channels, frames, filename)
    return width


def _check_shape(rate: int, channels: int, frames: int, filename: str) -> None:
    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        raise SoundError(
            f"{filename}: rate_hz = {rate}: the sample rate must be {MIN_RATE_HZ:,} to "
            f"{MAX_RATE_HZ:,} Hz"
        )
    if not 1 <= channels <= MAX_CHANNELS:
        raise SoundError(
            f"{filename}: channels = {channels}: only mono or stereo is supported (at most "
            f"{MAX_CHANNELS})"
        )
    duration = frames / rate
    if duration > MAX_SOUND_DURATION_S:
        raise SoundTooLargeError(
            f"{filename}: duration_s = {duration:.1f}: a sound lasts at most "
            f"{MAX_SOUND_DURATION_S:g} s (ten minutes, the longest motion)"
        )
    if frames == 0:
        raise SoundError(f"{filename}: the sound has no samples")


def _to_float(frames: npt.NDArray[np.generic], filename: str) -> tuple[FloatArray, str]:
    """(N, C) samples as floats in −1 to 1, and the encoding's name."""
    kind, bits = frames.dtype.kind, frames.dtype.itemsize * 8
    if kind == "u" and bits == 8:
        samples, encoding = (frames.astype(np.float64) - 128.0) / 128.0, "PCM 8-bit"
    elif kind == "i" and bits in (16, 32):
        # scipy reads 24-bit PCM into int32, left-justified: the same scale as 32-bit.
        samples, encoding = frames.astype(np.float64) / 2.0 ** (bits - 1), f"PCM {bits}-bit"
    elif kind == "f":
        samples, encoding = frames.astype(np.float64), f"float {bits}-bit"
        if not np.isfinite(samples).all():
            raise SoundError(f"{filename}: the float samples hold NaN or infinity")
    else:
        raise SoundFormatError(f"{filename}: samples of type {frames.dtype} are not supported")
    return samples, encoding


def sound_file_name(name: str) -> str:
    """The library file of motion ``name``'s imported sound: ``NAME.wav``."""
    return f"{check_name(name)}.wav"


def import_sound(
    studio: Studio,
    name: str,
    filename: str,
    data: bytes,
    tempo_bpm: float | None = None,
    offset_s: float = 0.0,
    base_sha256: str | None = None,
    origin: str = "",
) -> SoundImport:
    """Check ``data`` (a WAV file, uploaded as ``filename``), write it beside motion ``name``
    as ``NAME.wav`` (atomically) and save the motion with that soundtrack (`Studio.save`: the
    motion is then an ixi-motion/2 file). Without ``tempo_bpm`` the tempo is estimated, and
    written where its confidence is at least `MIN_CONFIDENCE`. When the save fails (a conflict
    with ``base_sha256``, a bad offset) the sound file that was there is put back."""
    stored = studio.store.get(name)
    sound = read_sound(data, filename)
    estimate = None
    if tempo_bpm is None:
        estimate = estimate_or_none(sound)
        if estimate is not None and estimate.confidence >= MIN_CONFIDENCE:
            tempo_bpm = float(np.clip(estimate.tempo_bpm, MIN_TEMPO_BPM, MAX_TEMPO_BPM))
    soundtrack = Soundtrack(sound_file_name(name), offset_s=offset_s, tempo_bpm=tempo_bpm)
    path = studio.store.folder / soundtrack.file
    before = path.read_bytes() if path.exists() else None
    write_atomic(path, data)
    motion = dataclasses.replace(stored.motion, soundtrack=soundtrack)
    try:
        saved = studio.save(name, motion, base_sha256=base_sha256 or stored.sha256, origin=origin)
    except BaseException:
        if before is None:
            path.unlink(missing_ok=True)
        else:
            write_atomic(path, before)
        raise
    return SoundImport(saved, soundtrack, sound, estimate)


def estimate_or_none(sound: Sound) -> tempo.TempoEstimate | None:
    """The tempo of ``sound``, or None where it has none to find (silent, steady, too short)."""
    try:
        return tempo.estimate_tempo(sound.samples, sound.rate_hz)
    except tempo.TempoError:
        return None


def load_soundtrack(
    studio: Studio, name: str, motion: Motion | None = None
) -> tuple[Soundtrack, Path]:
    """Motion ``name``'s soundtrack (``motion``'s where given) and its file's path;
    `NoSoundError` when it has none or the file is not in the library."""
    soundtrack = (motion or studio.store.get(name).motion).soundtrack
    if soundtrack is None:
        raise NoSoundError(f"motion {name!r} has no soundtrack: import one first")
    path = studio.store.folder / soundtrack.file  # a checked name: it cannot leave the folder
    if not path.is_file():
        raise NoSoundError(
            f"motion {name!r} names soundtrack.file = {soundtrack.file!r}, which is not in the "
            "library"
        )
    return soundtrack, path


class NoSoundError(SoundError):
    """A motion without a soundtrack, or whose sound file is missing."""


def analyse(
    studio: Studio, name: str, bins: int = WAVEFORM_BINS, motion: Motion | None = None
) -> SoundAnalysis:
    """Motion ``name``'s sound as an editor draws it: waveform, tempo (the soundtrack's, else
    estimated), the beat's phase at that tempo, and the beats in the motion's time. ``motion``:
    an editor's motion not saved yet (default: the library's)."""
    if not 1 <= bins <= MAX_WAVEFORM_BINS:
        raise SoundError(f"bins = {bins}: give 1 to {MAX_WAVEFORM_BINS:,}")
    motion = motion or studio.store.get(name).motion
    soundtrack, path = load_soundtrack(studio, name, motion)
    sound = read_sound(path.read_bytes(), soundtrack.file)
    envelope = tempo.onset_envelope(sound.samples, sound.rate_hz)
    if soundtrack.tempo_bpm is not None:
        beat, source = tempo.beat_of(envelope, soundtrack.tempo_bpm), "soundtrack"
    else:
        try:
            beat, source = tempo.estimate_tempo(sound.samples, sound.rate_hz), "estimate"
        except tempo.TempoError as exc:
            raise SoundError(f"{soundtrack.file}: no tempo can be estimated: {exc}") from None
    period = beat.period_s
    beat_offset = (beat.offset_s - soundtrack.offset_s) % period
    span = max(motion.duration_s, sound.duration_s - soundtrack.offset_s, 0.0)
    beats = tempo.beat_times(beat.tempo_bpm, beat_offset, min(span, MAX_SOUND_DURATION_S * 2))
    return SoundAnalysis(
        soundtrack=soundtrack,
        sound=sound,
        waveform=tempo.waveform(sound.samples, sound.rate_hz, bins),
        tempo_bpm=beat.tempo_bpm,
        tempo_source=source,
        beat=beat,
        beats_s=beats,
        beat_offset_s=beat_offset if math.isfinite(beat_offset) else 0.0,
    )
