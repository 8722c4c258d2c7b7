"""A ctypes binding of the C firmware's host build (firmware/host/ixi_host.h), checked on load."""

from __future__ import annotations

import ctypes
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import SupportsInt

from studio.robot.errors import RobotError

WHEELS = 6
ABI_VERSION = 1
FIRMWARE_ID_BYTES = 16
FINGERPRINT_BYTES = 32
MAX_BATCH = 16
IDENT_BATCH = 5
PLANTS = ("integrating", "identified")
"""`ixi_config.plant`: the index of the plant model whose feedforward the firmware runs."""


class CFirmwareError(RobotError):
    """The C firmware's library is missing, cannot be built or loaded, or is another ABI's."""


_Six16 = ctypes.c_int16 * WHEELS
_Six32 = ctypes.c_int32 * WHEELS
_SixU32 = ctypes.c_uint32 * WHEELS
_SixF = ctypes.c_float * WHEELS


class Config(ctypes.Structure):
    """`ixi_config` (firmware/core/firmware.h)."""

    _fields_ = [
        ("capacity", ctypes.c_uint32),
        ("watchdog_ticks", ctypes.c_uint32),
        ("timer_ticks_per_sample", ctypes.c_uint32),
        ("wheel_min_nrad", ctypes.c_int32),
        ("wheel_max_nrad", ctypes.c_int32),
        ("timestamping", ctypes.c_uint8),
        ("feedforward", ctypes.c_uint8),
        ("plant", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8),
        ("firmware_id", ctypes.c_uint8 * FIRMWARE_ID_BYTES),
        ("fingerprint", ctypes.c_uint8 * FINGERPRINT_BYTES),
    ]


class Encoders(ctypes.Structure):
    """`ixi_encoders` (firmware/core/hal.h): counts and capture times at one sample."""

    _fields_ = [
        ("count", _Six32),
        ("first_edge", _SixU32),
        ("last_edge", _SixU32),
        ("now", ctypes.c_uint32),
    ]


class Status(ctypes.Structure):
    """`ixi_host_status` (firmware/host/ixi_host.h)."""

    _fields_ = [
        ("duty_pct", _SixF),
        ("measured_steps", _SixF),
        ("reference_q15", _Six32),
        ("tick", ctypes.c_uint32),
        ("next_seq", ctypes.c_uint32),
        ("executed_seq", ctypes.c_uint32),
        ("total", ctypes.c_uint32),
        ("buffer_level", ctypes.c_uint32),
        ("capacity", ctypes.c_uint32),
        ("drive_offs", ctypes.c_uint32),
        ("tx_dropped", ctypes.c_uint32),
        ("tx_pending", ctypes.c_uint32),
        ("last_tick", ctypes.c_uint32),
        ("last_executed_seq", ctypes.c_uint32),
        ("last_setpoint", _Six16),
        ("run_id", ctypes.c_uint16),
        ("underruns", ctypes.c_uint16),
        ("crc_errors", ctypes.c_uint16),
        ("state", ctypes.c_uint8),
        ("error", ctypes.c_uint8),
        ("saturated", ctypes.c_uint8),
        ("drive_enabled", ctypes.c_uint8),
        ("last_state", ctypes.c_uint8),
        ("last_executed", ctypes.c_uint8),
    ]


class _Info(ctypes.Structure):
    _fields_ = [
        ("nonce", ctypes.c_uint32),
        ("protocol_version", ctypes.c_uint16),
        ("capacity_setpoints", ctypes.c_uint16),
        ("rate_hz", ctypes.c_uint16),
        ("telemetry_divider", ctypes.c_uint16),
        ("setpoint_unit_urad", ctypes.c_uint16),
        ("firmware_id", ctypes.c_uint8 * FIRMWARE_ID_BYTES),
        ("fingerprint", ctypes.c_uint8 * FINGERPRINT_BYTES),
    ]


class _Begin(ctypes.Structure):
    _fields_ = [("run_id", ctypes.c_uint16), ("total_setpoints", ctypes.c_uint32)]


class _Setpoints(ctypes.Structure):
    _fields_ = [
        ("run_id", ctypes.c_uint16),
        ("first_seq", ctypes.c_uint32),
        ("count", ctypes.c_uint8),
        ("values", _Six16 * MAX_BATCH),
    ]


class _Answer(ctypes.Structure):
    _fields_ = [
        ("type", ctypes.c_uint8),
        ("code", ctypes.c_uint8),
        ("run_id", ctypes.c_uint16),
        ("next_seq", ctypes.c_uint32),
        ("buffer_level", ctypes.c_uint16),
    ]


class _Telemetry(ctypes.Structure):
    _fields_ = [
        ("tick", ctypes.c_uint32),
        ("run_id", ctypes.c_uint16),
        ("state", ctypes.c_uint8),
        ("error", ctypes.c_uint8),
        ("executed_seq", ctypes.c_uint32),
        ("next_seq", ctypes.c_uint32),
        ("buffer_level", ctypes.c_uint16),
        ("underruns", ctypes.c_uint16),
        ("crc_errors", ctypes.c_uint16),
        ("saturated", ctypes.c_uint8),
        ("flags", ctypes.c_uint8),
        ("measured", _Six16),
        ("reference", _Six16),
        ("duty", _Six16),
    ]


class _Identify(ctypes.Structure):
    _fields_ = [
        ("run_id", ctypes.c_uint16),
        ("wheel", ctypes.c_uint8),
        ("flags", ctypes.c_uint8),
        ("kp_units", ctypes.c_uint16),
        ("amplitude_units", ctypes.c_uint16),
        ("samples", ctypes.c_uint32),
        ("seed", ctypes.c_uint32),
    ]


class _IdentData(ctypes.Structure):
    _fields_ = [
        ("run_id", ctypes.c_uint16),
        ("first_sample", ctypes.c_uint32),
        ("noise", ctypes.c_int16 * IDENT_BATCH),
        ("error", _Six16 * IDENT_BATCH),
        ("duty", _Six16 * IDENT_BATCH),
    ]


class _Feedforward(ctypes.Structure):
    _fields_ = [
        ("wheel", ctypes.c_uint8),
        ("flags", ctypes.c_uint8),
        ("steady_shift", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8),
        ("num", ctypes.c_uint32 * 4),
        ("den", ctypes.c_uint32 * 4),
        ("a", ctypes.c_int32 * 9),
        ("b", ctypes.c_int32 * 3),
        ("c", ctypes.c_int32 * 3),
        ("d", ctypes.c_int32),
        ("steady", ctypes.c_int32 * 3),
    ]


class _Body(ctypes.Union):
    _fields_ = [
        ("nonce", ctypes.c_uint32),
        ("info", _Info),
        ("begin", _Begin),
        ("setpoints", _Setpoints),
        ("run_id", ctypes.c_uint16),
        ("answer", _Answer),
        ("telemetry", _Telemetry),
        ("identify", _Identify),
        ("ident_data", _IdentData),
        ("feedforward", _Feedforward),
    ]


class Message(ctypes.Structure):
    """`ixi_message` (firmware/core/protocol.h): `type` says which member of `body` holds it."""

    _fields_ = [("type", ctypes.c_uint8), ("version", ctypes.c_uint8), ("body", _Body)]


_P = ctypes.c_void_p
_SIZE = ctypes.c_size_t
_SIGNATURES: dict[str, tuple[list[type], type | None]] = {
    "ixi_host_sizes": ([ctypes.POINTER(ctypes.c_uint32)], None),
    "ixi_host_abi_version": ([], ctypes.c_uint32),
    "ixi_host_size": ([], _SIZE),
    "ixi_host_init": ([_P, ctypes.POINTER(Config), ctypes.POINTER(ctypes.c_int32)], ctypes.c_int),
    "ixi_host_receive": ([_P, ctypes.c_char_p, _SIZE], None),
    "ixi_host_tick": ([_P, ctypes.POINTER(Encoders)], None),
    "ixi_host_take": ([_P, _P, _SIZE], _SIZE),
    "ixi_host_status_of": ([_P, ctypes.POINTER(Status)], None),
    "ixi_host_service": ([_P, ctypes.c_char_p, _SIZE, ctypes.POINTER(Encoders), _P, _SIZE], _SIZE),
    "ixi_host_crc16": ([ctypes.c_char_p, _SIZE], ctypes.c_uint16),
    "ixi_host_cobs_encode": ([ctypes.c_char_p, _SIZE, _P], _SIZE),
    "ixi_host_cobs_decode": ([ctypes.c_char_p, _SIZE, _P], ctypes.c_int),
    "ixi_host_encode": ([ctypes.POINTER(Message), _P, _SIZE], _SIZE),
    "ixi_host_decode": ([ctypes.c_char_p, _SIZE, ctypes.POINTER(Message)], ctypes.c_uint32),
    "ixi_host_estimator_size": ([], _SIZE),
    "ixi_host_estimator_reset": ([_P], None),
    "ixi_host_estimator_events": (
        [_P, ctypes.c_int32, ctypes.c_int32, ctypes.c_uint64, ctypes.c_uint64],
        None,
    ),
    "ixi_host_estimator_offset": ([_P, ctypes.c_uint64, ctypes.c_uint32], ctypes.c_int32),
    "ixi_host_fx_quotient": ([ctypes.c_int64, ctypes.c_int64, ctypes.c_int], ctypes.c_int64),
    "ixi_host_fx_sqrt": ([ctypes.c_uint64], ctypes.c_uint32),
    "ixi_host_fx_div64_32": ([ctypes.c_uint64, ctypes.c_uint32], ctypes.c_uint32),
    "ixi_host_fx_mul_shift": ([ctypes.c_int64, ctypes.c_int32, ctypes.c_int], ctypes.c_int64),
}


class Library:
    """`libixi_firmware.so` loaded, its functions typed, its ABI version and struct sizes
    checked against the layouts declared here."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self.dll = ctypes.CDLL(str(path))
        except OSError as error:
            raise CFirmwareError(f"{path}: cannot load the C firmware: {error}") from None
        for name, (argtypes, restype) in _SIGNATURES.items():
            function = getattr(self.dll, name)
            function.argtypes = argtypes
            function.restype = restype
        version = int(self.dll.ixi_host_abi_version())
        if version != ABI_VERSION:
            raise CFirmwareError(f"{path}: ABI version {version}, this binding knows {ABI_VERSION}")
        sizes = (ctypes.c_uint32 * 5)()
        self.dll.ixi_host_sizes(sizes)
        ours = (
            int(self.dll.ixi_host_size()),
            ctypes.sizeof(Config),
            ctypes.sizeof(Encoders),
            ctypes.sizeof(Status),
            ctypes.sizeof(Message),
        )
        if tuple(sizes)[1:] != ours[1:]:
            raise CFirmwareError(f"{path}: struct sizes {tuple(sizes)}, the binding's {ours}")
        self.instance_bytes = ours[0]

    def crc16(self, data: bytes) -> int:
        return int(self.dll.ixi_host_crc16(data, len(data)))

    def cobs_encode(self, data: bytes) -> bytes:
        out = ctypes.create_string_buffer(len(data) + len(data) // 254 + 2)
        n = int(self.dll.ixi_host_cobs_encode(data, len(data), out))
        return out.raw[:n]

    def cobs_decode(self, data: bytes) -> bytes | None:
        out = ctypes.create_string_buffer(max(len(data), 1))
        n = int(self.dll.ixi_host_cobs_decode(data, len(data), out))
        return None if n < 0 else out.raw[:n]

    def encode(self, message: Message) -> bytes:
        out = ctypes.create_string_buffer(256)
        n = int(self.dll.ixi_host_encode(ctypes.byref(message), out, len(out)))
        return out.raw[:n]

    def decode(self, encoded: bytes) -> tuple[int, int, Message]:
        """(error, refused_type, message) of one encoded frame without its delimiter."""
        message = Message()
        packed = int(self.dll.ixi_host_decode(encoded, len(encoded), ctypes.byref(message)))
        return packed & 0xFF, packed >> 8, message


@dataclass(frozen=True)
class FirmwareSettings:
    """What `Config` carries, in the Python reference's terms (`FirmwareConfig`)."""

    fingerprint: str
    """64 hex digits."""
    wheel_limits_rad: tuple[float, float]
    capacity: int = 512
    watchdog_ticks: int = 50
    timestamping: bool = False
    feedforward: bool = True
    plant: str = "integrating"
    firmware_id: str = "ixi-twin/1"
    timer_ticks_per_sample: int = 48_000
    """The capture timer's ticks in 2 ms: 48,000 is the LPC1768's 24 MHz peripheral clock."""

    def config(self) -> Config:
        config = Config()
        config.capacity = self.capacity
        config.watchdog_ticks = self.watchdog_ticks
        config.timer_ticks_per_sample = self.timer_ticks_per_sample
        low, high = self.wheel_limits_rad
        config.wheel_min_nrad = round(low * 1e9)
        config.wheel_max_nrad = round(high * 1e9)
        config.timestamping = int(self.timestamping)
        config.feedforward = int(self.feedforward)
        config.plant = PLANTS.index(self.plant)
        ident = self.firmware_id.encode("ascii")[:FIRMWARE_ID_BYTES]
        config.firmware_id[: len(ident)] = list(ident)
        config.fingerprint[:] = list(bytes.fromhex(self.fingerprint))
        return config


class CFirmware:
    """One C firmware instance: bytes in, samples, bytes out, its status."""

    def __init__(
        self, library: Library, settings: FirmwareSettings, counts: Iterable[SupportsInt]
    ) -> None:
        self.library = library
        self._memory = ctypes.create_string_buffer(library.instance_bytes)
        self._handle = ctypes.cast(self._memory, ctypes.c_void_p)
        self._out = ctypes.create_string_buffer(1 << 16)
        self._status = Status()
        self.reset(settings, counts)

    def reset(self, settings: FirmwareSettings, counts: Iterable[SupportsInt]) -> None:
        """Power-up with the wheels at `counts` (encoder steps)."""
        code = self.init(settings.config(), counts)
        if code != 0:
            raise ValueError(f"ixi_host_init refused the configuration: {code}")

    def init(self, config: Config, counts: Iterable[SupportsInt]) -> int:
        """`ixi_host_init` itself: 0, or the code of what it refused (then nothing changed)."""
        return int(
            self.library.dll.ixi_host_init(self._handle, config, _Six32(*(int(c) for c in counts)))
        )

    def receive(self, data: bytes) -> None:
        self.library.dll.ixi_host_receive(self._handle, data, len(data))

    def take(self) -> bytes:
        """Everything waiting to be sent."""
        n = int(self.library.dll.ixi_host_take(self._handle, self._out, len(self._out)))
        return self._out.raw[:n]

    def tick(self, encoders: Encoders) -> None:
        self.library.dll.ixi_host_tick(self._handle, ctypes.byref(encoders))

    def service(self, received: bytes, encoders: Encoders) -> bytes:
        """One sample through the board's path (hal.h): returns what it sent."""
        n = int(
            self.library.dll.ixi_host_service(
                self._handle, received, len(received), ctypes.byref(encoders),
                self._out, len(self._out),
            )
        )  # fmt: skip
        return self._out.raw[:n]

    def status(self) -> Status:
        self.library.dll.ixi_host_status_of(self._handle, ctypes.byref(self._status))
        return self._status


def encoders(
    counts: Iterable[SupportsInt],
    first: Iterable[SupportsInt],
    last: Iterable[SupportsInt],
    now: int,
) -> Encoders:
    """An `Encoders` of six counts and capture times (taken modulo 2³²)."""
    e = Encoders()
    e.count[:] = [int(c) for c in counts]
    e.first_edge[:] = [int(t) & 0xFFFF_FFFF for t in first]
    e.last_edge[:] = [int(t) & 0xFFFF_FFFF for t in last]
    e.now = int(now) & 0xFFFF_FFFF
    return e
