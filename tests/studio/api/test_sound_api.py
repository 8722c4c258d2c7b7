"""The soundtrack routes over a real uvicorn server: upload, the file for <audio>, the analysis,
and the guards (another site, the content type, the body's size)."""

from __future__ import annotations

import numpy as np
import pytest

from studio.api.guards import body_limit
from tests.studio import http
from tests.studio.api.conftest import Served
from tests.support.sound import click_track, pcm_wav

RATE = 8000
WAV = {"content-type": "audio/wav"}
EVIL = "http://evil.example"


def _track(seconds: float = 6.0) -> bytes:
    """A 100 BPM click track, first beat at 0.25 s, as 8-bit PCM (6 s: 48 kB)."""
    return pcm_wav(click_track(100.0, 0.25, duration_s=seconds, rate_hz=RATE, noise=0.02), RATE, 1)


def test_upload_then_play_and_analyse(served: Served) -> None:
    url = f"{served.url}/api/motions/nod-yes/soundtrack"
    data = _track()
    answer = http.post(url, content=data, headers=WAV)
    assert answer.status_code == 200, answer.text
    body = answer.json()
    assert body["soundtrack"]["file"] == "nod-yes.wav"
    assert body["soundtrack"]["tempo_bpm"] == pytest.approx(100.0, abs=0.5)
    assert body["estimate"]["confidence"] > 0.5
    assert body["sound"] == {"file": "nod-yes.wav", "rate_hz": RATE, "channels": 1,
                             "encoding": "PCM 8-bit", "duration_s": 6.0}  # fmt: skip
    assert body["sha256"] == served.studio.store.get("nod-yes").sha256

    played = http.get(url)
    assert played.status_code == 200 and played.content == data
    assert played.headers["content-type"] == "audio/wav"
    part = http.get(url, headers={"range": "bytes=0-99"})
    assert part.status_code == 206 and part.content == data[:100]

    analysis = http.get(f"{url}/analysis", params={"bins": 300}).json()
    assert analysis["tempo_source"] == "soundtrack"
    assert len(analysis["waveform"]["min"]) == len(analysis["waveform"]["times_s"]) == 300
    assert analysis["beat"]["offset_s"] == pytest.approx(0.25, abs=0.01)
    assert np.diff(analysis["beats_s"]) == pytest.approx(0.6, abs=0.01)


def test_a_given_tempo_and_offset_are_written(served: Served) -> None:
    url = f"{served.url}/api/motions/shake-no/soundtrack"
    answer = http.post(url, content=_track(3.0), headers=WAV,
                       params={"tempo_bpm": 120, "offset_s": 0.5})  # fmt: skip
    assert answer.status_code == 200, answer.text
    assert answer.json()["soundtrack"] == {"file": "shake-no.wav", "offset_s": 0.5,
                                           "tempo_bpm": 120.0}  # fmt: skip
    assert answer.json()["estimate"] is None
    bad = http.post(url, content=_track(3.0), headers=WAV, params={"tempo_bpm": 1000})
    assert bad.status_code == 422


def test_another_site_cannot_upload(served: Served) -> None:
    before = served.studio.store.get("nod-yes").sha256
    for headers in ({**WAV, "origin": EVIL}, {"content-type": "text/plain", "origin": EVIL}):
        answer = http.post(f"{served.url}/api/motions/nod-yes/soundtrack", content=_track(1.0),
                           headers=headers)  # fmt: skip
        assert answer.status_code == 403
        assert EVIL in answer.json()["detail"]
    assert served.studio.store.get("nod-yes").sha256 == before
    assert not list(served.studio.store.folder.glob("*.wav"))


def test_what_is_not_a_wav_is_refused_by_name(served: Served) -> None:
    url = f"{served.url}/api/motions/nod-yes/soundtrack"
    form = http.post(url, content=b"a=1", headers={"content-type": "text/plain"})
    assert form.status_code == 415 and "audio/wav" in form.json()["detail"]
    mp3 = http.post(url, content=b"ID3\3\0\0\0\0\0\0", headers=WAV)
    assert mp3.status_code == 415 and "MP3" in mp3.json()["detail"]
    empty = http.post(url, content=b"", headers=WAV)
    assert empty.status_code == 422
    assert served.studio.store.get("nod-yes").motion.soundtrack is None


def test_a_body_over_the_limit_is_413(served: Served) -> None:
    limit = body_limit("POST", "/api/motions/nod-yes/soundtrack")
    answer = http.post(f"{served.url}/api/motions/nod-yes/soundtrack",
                       content=b"RIFF" + bytes(limit), headers=WAV)  # fmt: skip
    assert answer.status_code == 413


def test_missing_soundtracks_and_motions_are_404(served: Served) -> None:
    for path in ("nod-yes/soundtrack", "nod-yes/soundtrack/analysis", "nope/soundtrack"):
        answer = http.get(f"{served.url}/api/motions/{path}")
        assert answer.status_code == 404, path
    assert "no soundtrack" in http.get(f"{served.url}/api/motions/nod-yes/soundtrack").text


def test_a_minute_of_cd_audio_uploads(served: Served) -> None:
    data = pcm_wav(click_track(100.0, 0.25, duration_s=60.0, rate_hz=44100), 44100, 2, 2)
    answer = http.post(f"{served.url}/api/motions/nod-yes/soundtrack", content=data, headers=WAV)
    assert answer.status_code == 200, answer.text
    assert answer.json()["soundtrack"]["tempo_bpm"] == pytest.approx(100.0, abs=0.2)


def test_the_editors_player_on_another_port_plays_the_sound(served: Served) -> None:
    # Chromium loads an <audio> of another port of this machine as same-site, without Origin.
    url = f"{served.url}/api/motions/nod-yes/soundtrack"
    data = _track()
    assert http.post(url, content=data, headers=WAV).status_code == 200
    media = {"sec-fetch-site": "same-site", "sec-fetch-mode": "no-cors", "range": "bytes=0-"}
    played = http.get(url, headers=media | {"sec-fetch-dest": "audio"})
    assert played.status_code == 206 and played.content == data
    # The same load of anything else, or as anything else, is still refused.
    assert (
        http.get(f"{url}/analysis", headers=media | {"sec-fetch-dest": "audio"}).status_code == 403
    )
    assert http.get(url, headers=media | {"sec-fetch-dest": "image"}).status_code == 403
