"""`ixi-studio sound import` and `ixi-studio sound tempo`, run as the console script would."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.studio.api.conftest import library_copy
from tests.support.cli import run_cli
from tests.support.sound import click_track, pcm_wav


def _wav(folder: Path, tempo_bpm: float = 120.0) -> Path:
    path = folder / "beat.wav"
    path.write_bytes(pcm_wav(click_track(tempo_bpm, 0.2, duration_s=8.0, rate_hz=8000), 8000))
    return path


def test_tempo_prints_the_estimate(tmp_path: Path) -> None:
    done = run_cli("sound", "tempo", _wav(tmp_path))
    assert done.returncode == 0, done.stderr
    assert "120.00 BPM" in done.stdout and "first beat at 0.20" in done.stdout
    as_json = json.loads(run_cli("sound", "tempo", _wav(tmp_path), "--json").stdout)
    assert as_json["estimate"]["tempo_bpm"] == pytest.approx(120.0, abs=0.1)


def test_import_sets_the_soundtrack(tmp_path: Path) -> None:
    library = library_copy(tmp_path / "library")
    done = run_cli("sound", "import", "nod-yes", _wav(tmp_path, 100.0), "--library", library)
    assert done.returncode == 0, done.stderr
    assert "soundtrack nod-yes.wav" in done.stdout and "estimated" in done.stdout
    saved = json.loads((library / "nod-yes.json").read_text())
    assert saved["format"] == "ixi-motion/2"
    assert saved["soundtrack"]["tempo_bpm"] == pytest.approx(100.0, abs=0.2)
    given = run_cli("sound", "import", "nod-yes", _wav(tmp_path), "--library", library,
                    "--tempo", "96", "--offset", "0.5", "--json")  # fmt: skip
    assert json.loads(given.stdout)["soundtrack"] == {"file": "nod-yes.wav", "offset_s": 0.5,
                                                      "tempo_bpm": 96.0}  # fmt: skip


def test_an_mp3_is_one_line_naming_the_format(tmp_path: Path) -> None:
    song = tmp_path / "song.mp3"
    song.write_bytes(b"ID3\3\0\0\0\0\0\0")
    done = run_cli("sound", "tempo", song)
    assert done.returncode == 2
    assert done.stderr.startswith("ixi-studio: error: song.mp3: a sound in MP3 format: only WAV")
