"""Hypothesis strategies for the wire: every message, and byte streams of frames, damaged
frames and noise; and `c_message`, a Python message as the C core's `ixi_message`."""

from __future__ import annotations

import itertools
import struct

from cobs import cobs
from hypothesis import strategies as st

from studio.robot.cfirmware.binding import Message as CMessage
from studio.robot.messages import (
    Ack,
    Begin,
    EStop,
    Feedforward,
    Heartbeat,
    Hello,
    IdentData,
    Identify,
    Info,
    Message,
    MessageType,
    Nak,
    Setpoints,
    Start,
    Stop,
    Telemetry,
)
from studio.robot.protocol import encode, payload_of

u8 = st.integers(0, 0xFF)
u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFF_FFFF)
i16 = st.integers(-0x8000, 0x7FFF)
i32 = st.integers(-(2**31), 2**31 - 1)
six = st.tuples(i16, i16, i16, i16, i16, i16)
thirty = st.lists(i16, min_size=30, max_size=30).map(tuple)
ascii_id = st.text(st.characters(min_codepoint=1, max_codepoint=127), max_size=16)
fingerprints = st.binary(min_size=32, max_size=32).map(bytes.hex)


def setpoints(run_ids: st.SearchStrategy[int] = u16) -> st.SearchStrategy[Setpoints]:
    return st.builds(
        lambda run, first, n, values: Setpoints(run, first, tuple(values[: 6 * n])),
        run_ids, u32, st.integers(1, 16), st.lists(i16, min_size=96, max_size=96),
    )  # fmt: skip


messages: st.SearchStrategy[Message] = st.one_of(
    st.builds(Hello, u32),
    st.builds(Info, u32, u16, u16, u16, u16, u16, ascii_id, fingerprints),
    st.builds(Begin, u16, u32),
    setpoints(),
    st.builds(Start, u16),
    st.just(Stop()),
    st.just(EStop()),
    st.just(Heartbeat()),
    st.builds(Ack, u8, u16, u32, u16),
    st.builds(Nak, u8, u8, u16, u32, u16),
    st.builds(Telemetry, u32, u16, u8, u8, u32, u32, u16, u16, u16, u8, u8, six, six, six),
    st.builds(Identify, u16, u8, u8, u16, u16, u32, u32),
    st.builds(
        lambda h, floats, ints: Feedforward(
            h[0],
            h[1],
            h[2],
            h[3],
            floats[:4],
            floats[4:],
            ints[:9],
            ints[9:12],
            ints[12:15],
            ints[15],
            ints[16:],
        ),
        st.tuples(u8, u8, u8, u8),
        st.lists(st.floats(width=32, allow_nan=False), min_size=8, max_size=8).map(tuple),
        st.lists(i32, min_size=19, max_size=19).map(tuple),
    ),
    st.builds(IdentData, u16, u32, st.tuples(i16, i16, i16, i16, i16), thirty, thirty),
)


def _damaged(frame: bytes, data: st.DataObject) -> bytes:
    """The frame with one of: a byte changed (not to 0), cut short, a byte dropped or added."""
    body = bytearray(frame[:-1])
    kind = data.draw(st.sampled_from(["change", "truncate", "drop", "insert", "version"]))
    if kind == "version":
        # A well-formed frame of another protocol version (its CRC matches).
        raw = bytearray(payload_of(data.draw(messages), version=data.draw(st.integers(2, 255))))
        return bytes(cobs.encode(bytes(raw))) + b"\x00"
    at = data.draw(st.integers(0, len(body) - 1))
    if kind == "change":
        body[at] = data.draw(st.integers(1, 255).filter(lambda v: v != body[at]))
    elif kind == "truncate":
        del body[at:]
    elif kind == "drop":
        del body[at]
    else:
        body.insert(at, data.draw(st.integers(1, 255)))
    return bytes(body) + b"\x00"


@st.composite
def frames(draw: st.DrawFn, protocol: st.SearchStrategy[Message] = messages) -> bytes:
    """One frame's bytes without the delimiter: valid, damaged, at the bound, or noise."""
    kind = draw(st.sampled_from(["frame", "damaged", "damaged", "bound", "noise"]))
    if kind == "frame":
        return encode(draw(protocol))[:-1]
    if kind == "damaged":
        return _damaged(encode(draw(protocol)), draw(st.data()))[:-1].replace(b"\0", b"\1") or b"\1"
    if kind == "bound":
        return bytes(cobs.encode(draw(st.binary(min_size=199, max_size=205))))
    return draw(st.binary(min_size=1, max_size=240)).replace(b"\0", b"\1")


@st.composite
def streams(draw: st.DrawFn, protocol: st.SearchStrategy[Message] = messages) -> list[bytes]:
    """Pieces of a byte stream (as reads would hand them over): valid frames, damaged ones,
    noise, lone delimiters and runs past the 205-byte bound, cut at random places."""
    data = draw(st.data())
    parts: list[bytes] = []
    for _ in range(draw(st.integers(1, 12))):
        kind = draw(
            st.sampled_from(
                ["frame", "frame", "frame", "damaged", "noise", "long", "bound", "zero"]
            )
        )
        if kind == "frame":
            parts.append(encode(draw(protocol)))
        elif kind == "damaged":
            parts.append(_damaged(encode(draw(protocol)), data))
        elif kind == "noise":
            parts.append(draw(st.binary(min_size=1, max_size=40)))
        elif kind == "bound":
            # Valid COBS of 200 to 206 bytes: frames at the decoder's bound, either side of it.
            payload = draw(st.binary(min_size=199, max_size=205))
            parts.append(bytes(cobs.encode(payload)) + b"\x00")
        elif kind == "long":
            parts.append(
                draw(st.binary(min_size=200, max_size=420).map(lambda b: b.replace(b"\0", b"\1")))
            )
        else:
            parts.append(b"\x00")
    stream = b"".join(parts)
    cuts = sorted(draw(st.lists(st.integers(0, len(stream)), max_size=6)))
    edges = [0, *cuts, len(stream)]
    return [stream[a:b] for a, b in itertools.pairwise(edges)]


def c_message(message: Message) -> CMessage:
    """The C core's `ixi_message` of a Python message."""
    m = CMessage()
    m.type = int(message.TYPE)
    m.version = 1
    body = m.body
    match message:
        case Hello(nonce=nonce):
            body.nonce = nonce
        case Info():
            info = body.info
            info.nonce, info.protocol_version = message.nonce, message.protocol_version
            info.capacity_setpoints, info.rate_hz = message.capacity_setpoints, message.rate_hz
            info.telemetry_divider = message.telemetry_divider
            info.setpoint_unit_urad = message.setpoint_unit_urad
            ident = message.firmware_id.encode("ascii")
            info.firmware_id[: len(ident)] = list(ident)
            info.fingerprint[:] = list(bytes.fromhex(message.fingerprint))
        case Begin(run_id=run_id, total_setpoints=total):
            body.begin.run_id, body.begin.total_setpoints = run_id, total
        case Setpoints(run_id=run_id, first_seq=first, values=values):
            s = body.setpoints
            s.run_id, s.first_seq, s.count = run_id, first, len(values) // 6
            for i in range(len(values) // 6):
                s.values[i][:] = list(values[6 * i : 6 * i + 6])
        case Start(run_id=run_id):
            body.run_id = run_id
        case Ack() | Nak():
            a = body.answer
            a.type = message.acked_type if isinstance(message, Ack) else message.refused_type
            a.code = message.error if isinstance(message, Nak) else 0
            a.run_id, a.next_seq, a.buffer_level = (
                message.run_id,
                message.next_seq,
                message.buffer_level,
            )
        case Telemetry():
            _telemetry(m, message)
        case Identify():
            i = body.identify
            for name in ("run_id", "wheel", "flags", "kp_units", "amplitude_units", "samples",
                         "seed"):  # fmt: skip
                setattr(i, name, getattr(message, name))
        case Feedforward():
            _feedforward(m, message)
        case IdentData():
            d = body.ident_data
            d.run_id, d.first_sample = message.run_id, message.first_sample
            d.noise[:] = list(message.noise)
            for k in range(5):
                d.error[k][:] = list(message.error[6 * k : 6 * k + 6])
                d.duty[k][:] = list(message.duty[6 * k : 6 * k + 6])
    return m


def _feedforward(m: CMessage, f: Feedforward) -> None:
    c = m.body.feedforward
    c.wheel, c.flags, c.steady_shift, c.reserved = f.wheel, f.flags, f.steady_shift, f.reserved
    c.num[:] = list(struct.unpack("<4I", struct.pack("<4f", *f.num)))
    c.den[:] = list(struct.unpack("<4I", struct.pack("<4f", *f.den)))
    c.a[:], c.b[:], c.c[:], c.d, c.steady[:] = list(f.a), list(f.b), list(f.c), f.d, list(f.steady)


def _telemetry(m: CMessage, t: Telemetry) -> None:
    c = m.body.telemetry
    for name in ("tick", "run_id", "state", "error", "executed_seq", "next_seq", "buffer_level",
                 "underruns", "crc_errors", "saturated", "flags"):  # fmt: skip
        setattr(c, name, getattr(t, name))
    c.measured[:], c.reference[:], c.duty[:] = list(t.measured), list(t.reference), list(t.duty)


TYPES = [int(t) for t in MessageType]
