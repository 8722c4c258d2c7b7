"""engine.tempo: tempo and beat of synthetic click tracks in noise, octaves, waveform, snapping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.motion_rules import check_times_and_poses
from engine.tempo import (
    TempoError,
    beat_times,
    estimate_tempo,
    onset_envelope,
    snap_to_beats,
    waveform,
)
from tests.support.sound import click_track

RATE = 22050


def _phase_error(found: float, true: float, tempo_bpm: float) -> float:
    period = 60.0 / tempo_bpm
    return (found - true + period / 2) % period - period / 2


@pytest.mark.parametrize("tempo_bpm", [60.0, 75.0, 90.0, 100.0, 123.0, 150.0, 180.0])
@pytest.mark.parametrize("noise", [0.05, 0.1])
def test_click_tracks_give_tempo_within_1_bpm_and_phase_within_10_ms(
    tempo_bpm: float, noise: float
) -> None:
    offset = 0.137 % (60.0 / tempo_bpm)
    found = estimate_tempo(click_track(tempo_bpm, offset, noise=noise, rate_hz=RATE), RATE)
    assert abs(found.tempo_bpm - tempo_bpm) < 1.0
    assert abs(_phase_error(found.offset_s, offset, tempo_bpm)) < 0.010
    assert 0.0 <= found.offset_s < found.period_s
    assert found.confidence > 0.5


def test_44_1_khz_is_resampled_and_gives_the_same_beat() -> None:
    found = estimate_tempo(click_track(100.0, 0.25, rate_hz=44100, duration_s=12.0), 44100)
    assert found.tempo_bpm == pytest.approx(100.0, abs=0.1)
    assert abs(_phase_error(found.offset_s, 0.25, 100.0)) < 0.010


def test_accented_downbeats_do_not_halve_the_tempo() -> None:
    track = click_track(90.0, 0.2, accents=(1.0, 0.4), rate_hz=RATE)
    assert estimate_tempo(track, RATE).tempo_bpm == pytest.approx(90.0, abs=0.5)
    # A march with a strong beat in four keeps the beat, not the bar.
    march = click_track(120.0, 0.1, accents=(1.0, 0.3, 0.5, 0.3), rate_hz=RATE)
    assert estimate_tempo(march, RATE).tempo_bpm == pytest.approx(120.0, abs=0.5)


def test_tempi_outside_the_range_fold_into_it_by_octaves() -> None:
    slow = estimate_tempo(click_track(45.0, 0.3, duration_s=30.0, rate_hz=RATE), RATE)
    assert slow.tempo_bpm == pytest.approx(90.0, abs=1.0)
    fast = estimate_tempo(click_track(240.0, 0.05, rate_hz=RATE), RATE)
    assert fast.tempo_bpm == pytest.approx(120.0, abs=1.0)
    # The range is the caller's: the fast track in 150..300 is itself.
    fast_range = estimate_tempo(click_track(240.0, 0.05, rate_hz=RATE), RATE, 150.0, 300.0)
    assert fast_range.tempo_bpm == pytest.approx(240.0, abs=1.0)


def test_noise_has_low_confidence_and_silence_has_no_tempo() -> None:
    noise = np.random.default_rng(3).standard_normal(RATE * 10) * 0.1
    assert estimate_tempo(noise, RATE).confidence < 0.3
    with pytest.raises(TempoError, match="no onsets"):
        estimate_tempo(np.zeros(RATE * 5), RATE)
    with pytest.raises(TempoError, match="lasts"):
        estimate_tempo(np.zeros(100), RATE)
    with pytest.raises(TempoError, match="mono"):
        onset_envelope(np.zeros((100, 2)), RATE)


def test_waveform_bins_hold_min_and_max() -> None:
    x = np.sin(np.linspace(0, 20 * np.pi, 10_000))
    wave = waveform(x, 1000.0, 100)
    assert len(wave.times_s) == len(wave.minimum) == len(wave.maximum) == 100
    assert wave.times_s[0] == pytest.approx(0.05) and wave.times_s[-1] == pytest.approx(9.95)
    assert (wave.minimum <= wave.maximum).all()
    assert wave.maximum.max() == pytest.approx(1.0, abs=1e-3)
    assert len(waveform(x[:10], 1000.0, 100).times_s) == 10
    with pytest.raises(TempoError, match="bins"):
        waveform(x, 1000.0, 0)


def test_beat_times_lie_on_the_grid_in_the_span() -> None:
    beats = beat_times(100.0, 0.1, 3.0)
    assert beats == pytest.approx([0.1, 0.7, 1.3, 1.9, 2.5])
    assert beat_times(60.0, -0.5, 2.0) == pytest.approx([0.5, 1.5])
    with pytest.raises(TempoError, match="tempo_bpm"):
        beat_times(0.0, 0.0, 1.0)


def test_snap_moves_near_keys_onto_beats_and_keeps_the_first_at_zero() -> None:
    snapped = snap_to_beats([0.0, 0.58, 1.0, 1.25, 1.79], 100.0, 0.0, 0.05)
    assert snapped == pytest.approx([0.0, 0.6, 1.0, 1.25, 1.8])
    # A beat grid off zero: the first key stays at 0, no key goes before it.
    assert snap_to_beats([0.0, 0.02, 0.5], 120.0, -0.01, 0.05) == pytest.approx([0.0, 0.02, 0.49])


def test_two_keys_near_one_beat_snap_the_nearer_only() -> None:
    snapped = snap_to_beats([0.0, 0.57, 0.61, 1.0], 100.0, 0.0, 0.05)
    assert snapped == pytest.approx([0.0, 0.57, 0.6, 1.0])


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(0.01, 60.0), min_size=1, max_size=30, unique=True),
    st.floats(40.0, 240.0),
    st.floats(-2.0, 2.0),
    st.floats(0.0, 1.0),
)
def test_snapping_keeps_a_motions_time_rules(
    later: list[float], tempo_bpm: float, offset_s: float, tolerance_s: float
) -> None:
    times = np.array([0.0, *sorted(later)])
    snapped = snap_to_beats(times, tempo_bpm, offset_s, tolerance_s)
    check_times_and_poses(snapped, np.zeros((len(times), 6)))  # starts at 0, strictly rising
    moved = snapped != times
    assert (np.abs(snapped - times)[moved] <= tolerance_s + 1e-9).all()
    period = 60.0 / tempo_bpm
    on_grid = (snapped[moved] - offset_s) / period
    assert np.abs(on_grid - np.round(on_grid)).max(initial=0.0) < 1e-6
    assert snap_to_beats(snapped, tempo_bpm, offset_s, tolerance_s) == pytest.approx(snapped)
