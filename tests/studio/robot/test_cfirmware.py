"""The twin's C firmware: its library found or built, the frames it is handed, its interface.

The C core's own conformance to the Python reference is tests/firmware's; these check what the
twin adds around it (`studio.robot.cfirmware`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine import Geometry
from studio.robot.cfirmware import CFirmwareError, CoreFirmware, Library, build, library
from studio.robot.cfirmware.core import wire_frame
from studio.robot.errors import RobotError
from studio.robot.firmware import Firmware
from studio.robot.messages import Begin, EStop, Heartbeat, Hello, Setpoints, Start, Stop
from studio.robot.protocol import FrameDecoder, decode_frame, encode
from studio.robot.twin import TwinConfig

from .conftest import available_firmware

HOST_FRAMES = [
    encode(m)
    for m in (Hello(7), Begin(3, 100), Setpoints(3, 0, tuple(range(-30, 30))), Start(3),
              Heartbeat(), Stop(), EStop())
]  # fmt: skip


@pytest.fixture(scope="module")
def c_library() -> Library:
    available_firmware("c")
    return library.load_library()


def test_frames_reach_the_core_as_they_were_on_the_wire() -> None:
    for frame in HOST_FRAMES:
        assert wire_frame(decode_frame(frame[:-1])) == frame


def _answers(geometry: Geometry, lib: Library, frames: list[bytes]) -> list[bytes]:
    """What the C core answers to each of `frames` (encoded, delimited), fed as they are."""
    fw = CoreFirmware(geometry.fingerprint(), geometry.wheel_limits, np.zeros(6), library=lib)
    out = []
    for frame in frames:
        fw.core.receive(frame)
        out.append(fw.core.take())
    return out


def test_a_damaged_frame_gets_the_verdict_its_wire_bytes_get(
    geometry: Geometry, c_library: Library
) -> None:
    begin = encode(Begin(3, 100))
    reads = [
        begin[:2] + bytes([begin[2] ^ 0x40]) + begin[3:],  # a CRC error
        bytes([0x7F]) + begin[1:],  # a COBS code past the frame's end
        begin[:4] + b"\0",  # cut short
        bytes(range(1, 250)) + b"\0",  # past the 205-byte bound, in one read
        bytes(range(1, 250)),  # ... and dropped as it arrives: the splitter's stand-in
        b"\0",
    ]
    damaged = [*reads[:4], reads[4] + reads[5]]
    splitter = FrameDecoder()
    handed = [wire_frame(decode_frame(chunk)) for r in reads for chunk in splitter.split(r)]
    assert len(handed) == len(damaged)
    as_handed = _answers(geometry, c_library, handed)
    assert as_handed == _answers(geometry, c_library, damaged)
    assert all(as_handed)  # each one NAKed


def test_it_answers_and_runs_as_the_python_firmware(geometry: Geometry, c_library: Library) -> None:
    args = (geometry.fingerprint(), geometry.wheel_limits, np.full(6, 0.0123))
    python, c = Firmware(*args), CoreFirmware(*args, library=c_library)
    for frame in HOST_FRAMES[:4]:
        item = decode_frame(frame[:-1])
        assert c.receive(item) == python.receive(item)
    records = [(python.step()[0], c.step()[0]) for _ in range(30)]
    assert [p.executed_seq for p, _ in records] == [q.executed_seq for _, q in records]
    assert [p.setpoint for p, _ in records] == [q.setpoint for _, q in records]
    assert c.tick == python.tick == 30
    assert (c.state, c.error, c.run_id, c.buffer_level) == (
        python.state, python.error, python.run_id, python.buffer_level,
    )  # fmt: skip
    np.testing.assert_allclose(c.angles_rad, python.angles_rad, atol=1e-4)


def test_a_library_named_by_the_environment_must_exist(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv(library.ENVIRONMENT, str(tmp_path / "nothing.so"))
    fix = r"point it at a built library \(`make -C firmware host` builds"
    with pytest.raises(
        CFirmwareError, match=rf"^\$IXI_FIRMWARE_LIB = .*nothing.so: no such file: {fix}"
    ):
        library.library_path()


def test_a_missing_library_is_built_and_then_current(tmp_path: Path) -> None:
    available_firmware("c")
    path = build(tmp_path / "build" / "libixi_firmware.so")
    assert Library(path).instance_bytes > 0
    assert library._current(path)
    assert not library._current(tmp_path / "absent.so")
    names = sorted(p.name for p in (tmp_path / "build").iterdir())
    assert names == [".libixi_firmware.so.lock", "libixi_firmware.so"]  # nothing half-built


def test_without_gcc_the_build_says_what_to_do(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr("shutil.which", lambda name: None)
    with pytest.raises(CFirmwareError, match=r"^gcc is not installed, so the C firmware .* "
                       r"cannot be built: install gcc"):  # fmt: skip
        build(tmp_path / "libixi_firmware.so")


def test_the_twin_takes_only_a_firmware_it_knows() -> None:
    with pytest.raises(RobotError, match=r"firmware_kind = 'rust': one of \('python', 'c'\)"):
        TwinConfig(firmware_kind="rust")  # type: ignore[arg-type]
