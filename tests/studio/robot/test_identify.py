"""The identification experiment over the link: `RobotLink.identify` against a twin on a real
TCP socket, each firmware (`firmware_kind`), and the host's checks of what arrives.

A test waits on state (the experiment's progress, the robot's telemetry), never on the clock.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from cobs import cobs

from engine import Geometry
from engine.errors import IdentificationError
from engine.identification.noise import noise_units
from engine.identification.record import Experiment
from studio.robot.errors import HandshakeError, IdentifyError, RobotError
from studio.robot.firmware import FirmwareConfig
from studio.robot.identify import STALL_TICKS, WATCHDOG_TEXT, Identification, identify_message
from studio.robot.link import RobotLink
from studio.robot.messages import (
    ErrorCode,
    Hello,
    IdentData,
    Info,
    MessageType,
    Nak,
    State,
    Telemetry,
)
from studio.robot.protocol import FrameDecoder, payload_of
from studio.robot.telemetry import TelemetrySample
from studio.robot.twin import FirmwareKind, Twin, TwinConfig
from tests.studio.patience import (
    HANG_S,
    PATIENT_LINK_TIMEOUT_S,
    PATIENT_WATCHDOG_TICKS,
    nodding,
    until,
)

START = (0.02, -0.031, 0.0, 0.0125, -0.2, 0.0)
"""Where the twin's wheels are at power-up: off home, so that the controller has an error to
answer on the wheels the noise does not excite."""
PATIENT = FirmwareConfig(watchdog_ticks=PATIENT_WATCHDOG_TICKS)


@pytest.fixture
def twin(firmware_kind: FirmwareKind) -> Iterator[Twin]:
    """A twin on TCP loopback with a patient watchdog (these tests are not about it)."""
    config = TwinConfig(firmware=PATIENT, firmware_kind=firmware_kind, initial_angles_rad=START)
    with Twin(config=config) as twin:
        twin.start_tcp()
        yield twin


def _link(twin: Twin) -> RobotLink:
    """A link to `twin` (connected by `with`), patient: only the robot's watchdog is tested."""
    assert twin.url is not None
    return RobotLink(twin.url, link_timeout_s=PATIENT_LINK_TIMEOUT_S)


def _units(values: np.ndarray, unit: float) -> np.ndarray:
    units: np.ndarray = np.rint(values / unit).astype(np.int64)
    return units


def test_an_experiment_records_what_the_integers_say(twin: Twin) -> None:
    samples, seed, wheel = 1000, 20_240_617, 4
    states: list[TelemetrySample] = []
    progress: list[tuple[int, int]] = []
    with _link(twin) as link:
        unsubscribe = link.subscribe(states.append)
        experiment = link.identify(
            wheel, amplitude_pct=12.5, samples=samples, seed=seed,
            progress=lambda got, total: progress.append((got, total)),
        )  # fmt: skip
        unsubscribe()
        assert link.telemetry() is not None and link.telemetry().state == State.IDLE  # type: ignore[union-attr]
    assert isinstance(experiment, Experiment)
    assert (experiment.wheel, experiment.kp_pct_per_rad, experiment.rate_hz) == (wheel, 15.0, 500)
    noise = _units(experiment.noise_pct, 0.01)
    error = _units(experiment.error_rad, 50e-6)
    duty = _units(experiment.input_pct, 0.01)
    assert np.array_equal(noise, noise_units(seed, 1250, samples))
    assert np.array_equal(experiment.noise_pct, noise_units(seed, 1250, samples) / 100)
    assert np.all(error % 100 == 0)  # whole encoder counts
    command = np.sign(error) * ((np.abs(1500 * error) + 10_000) // 20_000)
    command[:, wheel] += noise  # the other wheels get n = 0
    assert np.array_equal(duty, np.clip(command, -5000, 5000))
    assert error[0].tolist() == (-100 * np.floor(np.array(START) / 0.005 + 0.5)).tolist()
    assert np.any(duty[:, 0] != 0) and np.any(duty[:, wheel] != duty[0, wheel])
    assert progress[-1] == (samples, samples)
    assert [p[0] for p in progress] == sorted(p[0] for p in progress)
    identifying = [s for s in states if s.state == State.IDENTIFYING]
    assert identifying and all(not s.reference_rad.any() for s in identifying)


def _in_thread(link: RobotLink, **kwargs: Any) -> tuple[threading.Thread, dict[str, Any]]:
    """`link.identify` of a long experiment in a thread; its result or error in the dict,
    `started` set once the first samples arrived."""
    out: dict[str, Any] = {"started": threading.Event()}

    def progress(got: int, _total: int) -> None:
        if got >= 50:
            out["started"].set()

    def run() -> None:
        try:
            out["result"] = link.identify(2, amplitude_pct=5.0, seed=7, progress=progress,
                                          **{"samples": 50_000, **kwargs})  # fmt: skip
        except Exception as error:
            out["error"] = error
        out["started"].set()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread, out


@pytest.mark.parametrize("how", ["stop", "estop"])
def test_stop_and_estop_from_another_thread_end_it(twin: Twin, how: str) -> None:
    with _link(twin) as link:
        thread, out = _in_thread(link)
        assert out["started"].wait(HANG_S) and "error" not in out, out.get("error")
        with pytest.raises(RobotError, match="an identification experiment is running"):
            link.play(nodding())
        getattr(link, how)()
        thread.join(HANG_S)
        error = out.get("error")
        assert isinstance(error, IdentifyError), out
        done = "e-stopped (RobotLink.estop)" if how == "estop" else "stopped (RobotLink.stop)"
        assert f"the identification was {done} after " in str(error)
        final = State.ESTOPPED if how == "estop" else State.IDLE
        until(lambda: (link.telemetry() or _never()).state == final)


def _never() -> Any:
    raise AssertionError("no telemetry")


def test_the_robot_refuses_it_while_a_motion_plays(twin: Twin) -> None:
    with _link(twin) as link:
        playback = link.play(nodding())
        with pytest.raises(RobotError, match="a motion is playing"):
            link.identify(0, amplitude_pct=1.0, samples=100, seed=1)
        playback.stop()
        playback.wait(HANG_S)


def test_the_watchdog_trips_when_the_host_goes_silent(firmware_kind: FirmwareKind) -> None:
    """The twin's link freezes a second after the host's first frame, for 300 ms: the robot's
    own 100 ms watchdog ends the experiment, holding, and the host says so."""
    config = TwinConfig(stall_ms=300, firmware_kind=firmware_kind)
    with Twin(config=config) as twin:
        twin.start_tcp()
        with _link(twin) as link, pytest.raises(IdentifyError) as raised:
            try:
                link.identify(1, amplitude_pct=5.0, samples=5000, seed=3)
            finally:
                sample = link.telemetry()
    assert WATCHDOG_TEXT in str(raised.value)
    assert sample is not None and sample.state == State.HOLDING
    assert sample.error == ErrorCode.WATCHDOG


def test_a_parameter_out_of_range_is_refused_before_anything_is_sent() -> None:
    link = RobotLink("loop://")  # never connected: the parameters are checked first
    cases: list[tuple[dict[str, Any], str]] = [
        ({"wheel": 6}, r"wheel = 6: must be 0 to 5"),
        ({"kp_pct_per_rad": 0.0}, r"kp_pct_per_rad = 0.0: must be 0.01 to 655.35"),
        ({"amplitude_pct": 50.01}, r"amplitude_pct = 50.01: must be 0 to 50 %"),
        ({"samples": 12}, r"samples = 12: must be a multiple of 5 in \[5, 2\^24\]"),
        ({"samples": 1 << 24}, r"samples = 16777216"),
        ({"seed": 0}, r"seed = 0: must be in \[1, 2\^32\)"),
    ]
    for change, match in cases:
        kwargs: dict[str, Any] = {"wheel": 0, "amplitude_pct": 1.0, "samples": 10, "seed": 1}
        with pytest.raises(IdentificationError, match=match):
            link.identify(**{**kwargs, **change})


def test_a_version_1_robot_is_refused_saying_what_to_update(geometry: Geometry) -> None:
    """A robot of the first protocol answers HELLO in its own version (HELLO and INFO never
    change): the studio refuses it, naming both versions."""
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def robot() -> None:
        connection, _ = server.accept()
        with connection:
            decoder = FrameDecoder()
            while data := connection.recv(4096):
                for item in decoder.feed(data):
                    if isinstance(item.message, Hello):
                        info = Info(item.message.nonce, 1, 512, 500, 5, 50, "ixi-mbed/1",
                                    geometry.fingerprint())  # fmt: skip
                        connection.sendall(cobs.encode(payload_of(info, version=1)) + b"\0")

    thread = threading.Thread(target=robot, daemon=True)
    thread.start()
    try:
        with pytest.raises(HandshakeError) as raised:
            RobotLink(f"socket://127.0.0.1:{port}").connect()
    finally:
        server.close()
    assert str(raised.value).endswith(
        "the robot speaks protocol version 1, this studio speaks 2: the robot's firmware "
        "(ixi-mbed/1) must be updated to version 2"
    )


# --- the host's checks, frame by frame --------------------------------------------------------


def _identification(samples: int = 10) -> Identification:
    return Identification(identify_message(3, 1, 15.0, 2.0, samples, 99))


def _data(first: int, noise: tuple[int, ...]) -> IdentData:
    return IdentData(3, first, noise, (0,) * 30, (0,) * 30)


def _telemetry(state: State, tick: int, error: int = 0, run_id: int = 3) -> Telemetry:
    zeros = (0,) * 6
    return Telemetry(tick, run_id, int(state), error, 0, 0, 0, 0, 0, 0, 0, zeros, zeros, zeros)


def test_a_lost_ident_data_frame_ends_it() -> None:
    x = _identification(samples=20)
    noise = tuple(int(v) for v in noise_units(99, 200, 20))
    x.on_data(_data(0, noise[:5]))
    x.on_data(_data(10, noise[10:15]))
    assert isinstance(x.failure, IdentifyError)
    assert "an IDENT_DATA frame was lost: samples 10–14 arrived after 5 of 20" in str(x.failure)


def test_it_completes_when_the_robot_idles_and_checks_the_noise() -> None:
    x = _identification()
    noise = tuple(int(v) for v in noise_units(99, 200, 10))
    x.on_telemetry(_telemetry(State.IDENTIFYING, 100))
    x.on_data(_data(0, noise[:5]))
    x.on_data(_data(5, noise[5:]))
    assert not x.done
    x.on_telemetry(_telemetry(State.IDLE, 105))
    assert x.done and x.failure is None
    assert np.array_equal(x.experiment().noise_pct, np.array(noise) / 100)
    wrong = _identification()
    wrong.on_data(_data(0, noise[:5]))
    wrong.on_data(_data(5, (*noise[5:9], noise[9] + 1)))
    wrong.on_telemetry(_telemetry(State.IDLE, 105))
    with pytest.raises(IdentifyError, match=r"the robot's noise is not the seed's: sample 9"):
        wrong.experiment()


def test_the_robots_reasons_end_it() -> None:
    cases = [
        (_telemetry(State.IDLE, 10), "the robot ended the experiment"),
        (_telemetry(State.ESTOPPED, 10, ErrorCode.ESTOP), "the robot e-stopped, after 0 of 10"),
        (_telemetry(State.HOLDING, 10, ErrorCode.WATCHDOG), WATCHDOG_TEXT),
        (_telemetry(State.RUNNING, 10, run_id=4), "the robot no longer has this experiment"),
    ]
    for frame, text in cases:
        x = _identification()
        x.acknowledged()
        x.on_telemetry(frame)
        assert isinstance(x.failure, IdentifyError) and text in str(x.failure), frame
    stalled = _identification()
    stalled.on_telemetry(_telemetry(State.IDENTIFYING, 10))
    stalled.on_telemetry(_telemetry(State.IDENTIFYING, 10 + STALL_TICKS + 5))
    assert "the robot sent no IDENT_DATA for 50 samples" in str(stalled.failure)
    refused = _identification()
    refused.on_nak(Nak(int(MessageType.IDENTIFY), int(ErrorCode.PARAMETER), 0, 0, 0))
    assert "the robot refused IDENTIFY: PARAMETER (a parameter is out of its range)" in str(
        refused.failure
    )
