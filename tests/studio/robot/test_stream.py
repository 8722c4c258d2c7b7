"""The host's flow control, host clock passed in: the queue target, go-back-N, one rewind a loss."""

from __future__ import annotations

import numpy as np

from engine import Geometry
from engine.review import review
from studio.robot.messages import ErrorCode, Nak, Telemetry
from studio.robot.plan import plan_play
from studio.robot.stream import (
    QUEUE_TARGET,
    RETRANSMIT_TIMEOUT_S,
    START_FILL,
    Outcome,
    Phase,
    Stream,
)

from .conftest import gentle


def _stream(geometry: Geometry, capacity: int = 512) -> Stream:
    motion = gentle()
    plan = plan_play(motion, review(motion, geometry), geometry, np.zeros(6))
    stream = Stream(plan, run_id=7, capacity=capacity, now_s=0.0)
    stream.begin_acked(0.0)
    return stream


def _telemetry(state: int, executed: int, next_seq: int, level: int) -> Telemetry:
    zeros = (0, 0, 0, 0, 0, 0)
    return Telemetry(0, 7, state, 0, executed - 1, next_seq, level, 0, 0, 0, 0, zeros, zeros, zeros)


def test_it_fills_to_300_ms_and_starts_at_200_ms_acknowledged(geometry: Geometry) -> None:
    stream = _stream(geometry)
    frames = stream.due_setpoints(0.0)
    assert sum(f.count for f in frames) == QUEUE_TARGET
    assert [f.first_seq for f in frames] == list(range(0, QUEUE_TARGET, 10))
    assert not stream.start_due()
    stream.on_report(7, START_FILL, START_FILL, 0.001)
    assert stream.start_due()
    assert stream.due_setpoints(0.002) == []  # nothing new while 300 ms are on their way


def test_it_never_overflows_a_small_robot_buffer(geometry: Geometry) -> None:
    stream = _stream(geometry, capacity=120)
    assert sum(f.count for f in stream.due_setpoints(0.0)) == 110


def test_a_storm_of_naks_for_one_loss_rewinds_once(geometry: Geometry) -> None:
    stream = _stream(geometry)
    stream.due_setpoints(0.0)
    stream.on_report(7, 20, 20, 0.001)
    for at in (0.002, 0.003, 0.004):  # frames 30, 40, 50 each NAK the lost frame 20
        stream.on_nak(Nak(0x03, ErrorCode.GAP, 7, 20, 20), at)
    assert stream.next_to_send == 20
    resent = stream.due_setpoints(0.005)
    assert resent[0].first_seq == 20 and stream.retransmits == len(resent)


def test_unacknowledged_setpoints_are_resent_after_the_timeout(geometry: Geometry) -> None:
    stream = _stream(geometry)
    stream.due_setpoints(0.0)
    stream.on_report(7, 50, 50, 0.01)
    assert stream.due_setpoints(0.01 + RETRANSMIT_TIMEOUT_S / 2) == []
    resent = stream.due_setpoints(0.02 + RETRANSMIT_TIMEOUT_S)
    # One frame, not the whole window, until the robot acknowledges again.
    assert [f.first_seq for f in resent] == [50] and stream.retransmits == 1
    stream.on_report(7, 60, 60, 0.1)
    assert [f.first_seq for f in stream.due_setpoints(0.1)] == list(range(60, QUEUE_TARGET, 10))


def test_the_outcome_follows_the_robot_telemetry(geometry: Geometry) -> None:
    stream = _stream(geometry)
    stream.start_acked(0.0)
    stream.on_telemetry(_telemetry(2, 300, 400, 100), 1.0)
    assert stream.phase == Phase.RUNNING and stream.executed == 300
    stream.on_telemetry(_telemetry(4, 320, 400, 0), 1.1)
    assert stream.outcome == Outcome.FAULT
    assert stream.error == ("the robot stopped and holds: NONE")


def test_a_watchdog_hold_reads_as_such(geometry: Geometry) -> None:
    stream = _stream(geometry)
    stream.start_acked(0.0)
    frame = _telemetry(4, 320, 400, 0)
    stream.on_telemetry(Telemetry(**{**vars(frame), "error": int(ErrorCode.WATCHDOG)}), 1.0)
    assert stream.error is not None and stream.error.startswith("the robot stopped itself")
    assert "watchdog" in stream.error
