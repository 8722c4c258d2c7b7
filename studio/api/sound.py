"""A motion's soundtrack over HTTP: upload a WAV, fetch the file for <audio>, its waveform and beat.

``POST /api/motions/{name}/soundtrack`` takes the sound as the raw body with an audio Content-Type
(``audio/wav``; the studio does not depend on python-multipart, so no form upload), writes it
beside the motion and saves the motion with the reference (`studio.soundtrack.import_sound`).
``GET /api/motions/{name}/soundtrack`` answers the file (with byte ranges, so a player can seek)
and ``GET /api/motions/{name}/soundtrack/analysis`` its waveform bins, tempo and beats. Foreign
sites and oversized bodies are refused by the app's guards before a route runs.
"""

from __future__ import annotations

import email.message
from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Query, Request, Response
from fastapi.responses import FileResponse
from pydantic import BaseModel, Field
from starlette.concurrency import run_in_threadpool

from engine.soundtrack import MAX_TEMPO_BPM, MIN_TEMPO_BPM
from engine.tempo import TempoEstimate
from studio import soundtrack as sound
from studio.api.deps import StudioDep
from studio.api.motions import MotionName

router = APIRouter(prefix="/api/motions", tags=["sound"])

WAV_TYPES = frozenset(
    {"audio/wav", "audio/x-wav", "audio/wave", "audio/vnd.wave", "application/octet-stream"}
)
"""The Content-Types a sound upload may have (none a form can send without a preflight)."""
MEDIA_TYPES = {"wav": "audio/wav", "flac": "audio/flac", "ogg": "audio/ogg", "mp3": "audio/mpeg"}
"""The Content-Type a soundtrack file is served with, by extension."""


class SoundInfo(BaseModel):
    """A sound file as decoded."""

    file: str
    rate_hz: int
    channels: int = Field(description="Channels in the file (mixed to mono for the analysis).")
    encoding: str = Field(description='"PCM 16-bit", "float 32-bit", ...')
    duration_s: float


class Estimate(BaseModel):
    """The beat found in the sound."""

    tempo_bpm: float
    offset_s: float = Field(description="The first beat, s from the sound's start.")
    confidence: float = Field(description="0 to 1: the share of beats with an onset on them.")


class Imported(BaseModel):
    """The motion as saved with its new soundtrack."""

    name: str
    sha256: str
    soundtrack: dict[str, float | str]
    sound: SoundInfo
    estimate: Estimate | None = Field(description="The tempo estimated (null: one was given).")


class Waveform(BaseModel):
    times_s: list[float] = Field(description="Each bin's centre, s in the sound.")
    min: list[float]
    max: list[float]


class Analysis(BaseModel):
    """What an editor draws for a motion's sound."""

    name: str
    soundtrack: dict[str, float | str]
    sound: SoundInfo
    tempo_bpm: float
    tempo_source: str = Field(description='"soundtrack" (the motion\'s) or "estimate".')
    beat: Estimate = Field(description="The beat at tempo_bpm, in the sound's time.")
    beat_offset_s: float = Field(description="A beat's time in the motion's time (snap to it).")
    beats_s: list[float] = Field(description="The beats in the motion's time, s.")
    waveform: Waveform


TempoQuery = Annotated[
    float | None,
    Query(ge=MIN_TEMPO_BPM, le=MAX_TEMPO_BPM,
          description="The motion's tempo, beats a minute; left out: estimated."),
]  # fmt: skip
OffsetQuery = Annotated[
    float, Query(ge=-3600.0, le=3600.0, description="Where the motion starts in the sound, s.")
]


@router.post(
    "/{name}/soundtrack",
    responses={404: {}, 409: {}, 413: {}, 415: {}},
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                media: {"schema": {"type": "string", "format": "binary"}}
                for media in ("audio/wav", "application/octet-stream")
            },
        }
    },
)
async def upload_soundtrack(
    name: MotionName,
    request: Request,
    studio: StudioDep,
    tempo_bpm: TempoQuery = None,
    offset_s: OffsetQuery = 0.0,
    if_match: Annotated[str | None, Header(description="Import only onto this version.")] = None,
) -> Imported:
    """Store the body (a WAV file) as the motion's soundtrack ``NAME.wav`` and save the motion
    with it; the tempo is estimated when none is given."""
    _require_wav(request.headers.get("content-type"))
    data = await _body(request)
    base = None if if_match in (None, "*") else if_match.strip('"').removeprefix("W/").strip('"')
    try:
        done = await run_in_threadpool(sound.import_sound, studio, name, f"{name} upload", data,
                                       tempo_bpm, offset_s, base, "api")  # fmt: skip
    except sound.SoundFormatError as exc:
        raise HTTPException(415, str(exc)) from None
    except sound.SoundTooLargeError as exc:
        raise HTTPException(413, str(exc)) from None
    estimate = None if done.estimate is None else _estimate(done.estimate)
    return Imported(name=name, sha256=done.stored.sha256, soundtrack=done.soundtrack.to_dict(),
                    sound=_info(done.soundtrack.file, done.sound), estimate=estimate)  # fmt: skip


@router.get(
    "/{name}/soundtrack",
    response_class=FileResponse,
    responses={200: {"content": {"audio/wav": {}}}, 404: {}},
)
def get_soundtrack(name: MotionName, studio: StudioDep) -> Response:
    """The motion's sound file, for an <audio> element."""
    try:
        soundtrack, path = sound.load_soundtrack(studio, name)
    except sound.NoSoundError as exc:
        raise HTTPException(404, str(exc)) from None
    media = MEDIA_TYPES[soundtrack.file.rsplit(".", 1)[1]]
    return FileResponse(path, media_type=media, headers={"cache-control": "no-cache"})


@router.get("/{name}/soundtrack/analysis", responses={404: {}, 415: {}})
def soundtrack_analysis(
    name: MotionName,
    studio: StudioDep,
    bins: Annotated[int, Query(ge=1, le=sound.MAX_WAVEFORM_BINS)] = sound.WAVEFORM_BINS,
) -> Analysis:
    """The waveform (min/max per bin), the tempo and the beats of the motion's sound."""
    try:
        found = sound.analyse(studio, name, bins)
    except sound.NoSoundError as exc:
        raise HTTPException(404, str(exc)) from None
    except sound.SoundFormatError as exc:
        raise HTTPException(415, str(exc)) from None
    wave = found.waveform
    return Analysis(
        name=name,
        soundtrack=found.soundtrack.to_dict(),
        sound=_info(found.soundtrack.file, found.sound),
        tempo_bpm=found.tempo_bpm,
        tempo_source=found.tempo_source,
        beat=_estimate(found.beat),
        beat_offset_s=found.beat_offset_s,
        beats_s=[round(float(t), 6) for t in found.beats_s],
        waveform=Waveform(
            times_s=[round(float(t), 6) for t in wave.times_s],
            min=[round(float(v), 5) for v in wave.minimum],
            max=[round(float(v), 5) for v in wave.maximum],
        ),
    )


def _require_wav(content_type: str | None) -> None:
    """415 unless the body is declared a WAV file."""
    message = email.message.Message()
    message["content-type"] = content_type or ""
    if content_type and message.get_content_type() in WAV_TYPES:
        return
    got = f"Content-Type {content_type!r}" if content_type else "no Content-Type"
    raise HTTPException(
        415, f"send the sound as the body with Content-Type: audio/wav ({got}); only WAV files "
        "are supported (no decoder for FLAC, Ogg or MP3)",
    )  # fmt: skip


async def _body(request: Request) -> bytes:
    """The body, refused with 413 past `MAX_SOUND_BYTES` while it streams in."""
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > sound.MAX_SOUND_BYTES:
            raise HTTPException(413, f"the sound is larger than {sound.MAX_SOUND_BYTES:,} bytes")
        chunks.append(chunk)
    if size == 0:
        raise HTTPException(422, "the body is empty: send the WAV file as the body")
    return b"".join(chunks)


def _info(file: str, decoded: sound.Sound) -> SoundInfo:
    return SoundInfo(file=file, rate_hz=decoded.rate_hz, channels=decoded.channels,
                     encoding=decoded.encoding, duration_s=decoded.duration_s)  # fmt: skip


def _estimate(beat: TempoEstimate) -> Estimate:
    return Estimate(tempo_bpm=beat.tempo_bpm, offset_s=beat.offset_s, confidence=beat.confidence)
