"""MAVLink frames as bytes: split a byte stream into frames, check them, read the header and the routing fields.

A router forwards frames byte for byte (signed ones included), so it must not decode and re-encode them; it
needs only the header (sender, message id, sequence), the CRC check and the target fields. Wire format from
https://mavlink.io/en/guide/serialization.html:

* MAVLink 2: ``0xFD len incompat compat seq sysid compid msgid(3, LE) payload crc(2) [signature(13)]``; the
  payload may be truncated (trailing zero bytes removed), so a field beyond ``len`` reads as 0;
* MAVLink 1: ``0xFE len seq sysid compid msgid payload crc(2)``;
* the CRC (X.25 / MCRF4XX) covers everything after the magic byte plus the message's ``CRC_EXTRA``.

A message id the dialect does not know cannot have its CRC checked; such a frame is kept (``known`` False) so
that a router forwards it as a broadcast (routing guide: "forward messages you cannot parse"). A known id with a
wrong CRC, a payload longer than the message, unknown incompatibility flags or a truncated frame is bad data.
"""

from __future__ import annotations

import hashlib
import re
import struct
from dataclasses import dataclass
from typing import Any

from pymavlink.generator.mavcrc import x25crc

from vehicle_link.mavlink import dialect

__all__ = [
    "SIGNING_EPOCH_UNIX_S",
    "Frame",
    "FrameSplitter",
    "MessageLayout",
    "layout",
    "parse_frame",
    "sign_frame",
    "signature_stamp",
    "signature_valid",
]

SIGNING_EPOCH_UNIX_S = 1_420_070_400  # 2015-01-01 00:00 UTC: MAVLink 2 signing timestamps count 10 us from here

MAGIC_V2 = 0xFD
MAGIC_V1 = 0xFE
_SIGNED = 0x01
_HEADER_V2 = 10
_HEADER_V1 = 6
_SIGNATURE = 13


@dataclass(frozen=True)
class MessageLayout:
    """Where a message's fields sit in its wire payload: ``offsets[name] = (byte offset, struct format)``."""

    name: str
    crc_extra: int
    max_length: int
    offsets: dict[str, tuple[int, str]]


def _layout_of(cls: Any) -> MessageLayout:
    tokens = re.findall(r"(\d*)([a-zA-Z?])", cls.unpacker.format[1:])
    offsets: dict[str, tuple[int, str]] = {}
    position = 0
    for name, (count, code) in zip(cls.ordered_fieldnames, tokens, strict=True):
        fmt = f"<{count}{code}"
        offsets[name] = (position, fmt)
        position += struct.calcsize(fmt)
    return MessageLayout(name=cls.msgname, crc_extra=cls.crc_extra, max_length=cls.unpacker.size, offsets=offsets)


_LAYOUTS: dict[int, MessageLayout] = {msgid: _layout_of(cls) for msgid, cls in dialect.mavlink_map.items()}


def layout(msgid: int) -> MessageLayout | None:
    """The layout of a message id of the ``common`` dialect (None for an unknown id)."""
    return _LAYOUTS.get(msgid)


@dataclass(frozen=True, eq=False)
class Frame:
    """One checked frame: ``raw`` is exactly the bytes received (forward these, never a re-encoding)."""

    raw: bytes
    version: int
    msgid: int
    seq: int
    src_system: int
    src_component: int
    signed: bool
    known: bool
    header_length: int
    payload_length: int

    @property
    def payload(self) -> bytes:
        return self.raw[self.header_length : self.header_length + self.payload_length]

    def field(self, name: str) -> Any:
        """A scalar field of a known message read from the payload (0 when truncated away); KeyError if absent."""
        spec = _LAYOUTS[self.msgid].offsets[name] if self.known else None
        if spec is None:
            raise KeyError(name)
        offset, fmt = spec
        size = struct.calcsize(fmt)
        start = self.header_length + offset
        chunk = self.raw[start : min(start + size, self.header_length + self.payload_length)]
        value = struct.unpack(fmt, chunk + bytes(size - len(chunk)))
        return value[0] if len(value) == 1 else value

    def field_or(self, name: str, default: int = 0) -> Any:
        """:meth:`field`, or ``default`` when the message has no such field (or the id is unknown)."""
        if not self.known or name not in _LAYOUTS[self.msgid].offsets:
            return default
        return self.field(name)

    @property
    def target(self) -> tuple[int, int]:
        """(target_system, target_component); 0 means broadcast (or a message without target fields)."""
        return self.field_or("target_system"), self.field_or("target_component")


def _crc_ok(raw: bytes, end: int, crc_extra: int) -> bool:
    crc = x25crc(raw[1:end])
    crc.accumulate(bytes((crc_extra,)))
    return bool(crc.crc == raw[end] | (raw[end + 1] << 8))


def _frame_length(buf: bytes | bytearray, start: int) -> int | None:
    """Total length of the frame starting at ``buf[start]`` (a magic byte), None if the header is incomplete."""
    magic = buf[start]
    if magic == MAGIC_V2:
        if len(buf) - start < 3:
            return None
        signature = _SIGNATURE if buf[start + 2] & _SIGNED else 0
        return _HEADER_V2 + buf[start + 1] + 2 + signature
    if len(buf) - start < 2:
        return None
    return _HEADER_V1 + buf[start + 1] + 2


def parse_frame(raw: bytes) -> Frame | None:
    """The :class:`Frame` if ``raw`` is exactly one well-formed frame, else None (see the module docstring)."""
    if len(raw) < 8 or raw[0] not in (MAGIC_V1, MAGIC_V2):
        return None
    if _frame_length(raw, 0) != len(raw):
        return None
    length = raw[1]
    if raw[0] == MAGIC_V2:
        if raw[2] & ~_SIGNED:
            return None  # an incompatibility flag we do not understand: the spec says drop
        msgid = raw[7] | (raw[8] << 8) | (raw[9] << 16)
        seq, system, component, header, version = raw[4], raw[5], raw[6], _HEADER_V2, 2
    else:
        msgid = raw[5]
        seq, system, component, header, version = raw[2], raw[3], raw[4], _HEADER_V1, 1
    info = _LAYOUTS.get(msgid)
    if info is not None and (length > info.max_length or not _crc_ok(raw, header + length, info.crc_extra)):
        return None
    return Frame(
        raw=raw,
        version=version,
        msgid=msgid,
        seq=seq,
        src_system=system,
        src_component=component,
        signed=version == 2 and bool(raw[2] & _SIGNED),
        known=info is not None,
        header_length=header,
        payload_length=length,
    )


class FrameSplitter:
    """Cuts a byte stream (TCP, serial, or one datagram after another) into checked frames.

    Bytes before a magic byte are skipped; a candidate frame that fails :func:`parse_frame` costs one byte and
    the scan resumes after its magic byte, so a corrupt frame never hides the good frames behind it. The buffer
    holds at most one incomplete frame (at most 280 bytes). ``bad_bytes`` counts every byte skipped."""

    MAX_FRAME = _HEADER_V2 + 255 + 2 + _SIGNATURE

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.bad_bytes = 0
        self.bad_frames = 0

    def feed(self, data: bytes) -> list[Frame]:
        """The complete frames in ``data`` after what was buffered."""
        buf = self._buffer
        buf += data
        start = 0
        frames: list[Frame] = []
        while True:
            magic_v2 = buf.find(MAGIC_V2, start)
            magic_v1 = buf.find(MAGIC_V1, start)
            candidates = [i for i in (magic_v2, magic_v1) if i >= 0]
            if not candidates:
                self.bad_bytes += len(buf) - start
                start = len(buf)
                break
            found = min(candidates)
            self.bad_bytes += found - start
            start = found
            total = _frame_length(buf, start)
            if total is None or len(buf) - start < total:
                break
            frame = parse_frame(bytes(buf[start : start + total]))
            if frame is None:
                self.bad_frames += 1
                self.bad_bytes += 1
                start += 1
                continue
            start += total
            frames.append(frame)
        del buf[:start]
        return frames

    def reset(self) -> int:
        """Drop a buffered partial frame (end of a datagram); returns the bytes dropped."""
        dropped = len(self._buffer)
        self.bad_bytes += dropped
        self._buffer.clear()
        return dropped


def _signature(key: bytes, signed_part: bytes) -> bytes:
    return hashlib.sha256(key + signed_part).digest()[:6]


def signature_valid(frame: Frame, key: bytes) -> bool:
    """True when ``frame`` carries a MAVLink 2 signature made with ``key`` (https://mavlink.io/en/guide/
    message_signing.html: the first 48 bits of SHA-256 over key, header, payload, CRC, link id and timestamp)."""
    return frame.signed and _signature(key, frame.raw[:-6]) == frame.raw[-6:]


def signature_stamp(frame: Frame) -> tuple[int, int]:
    """(link id, timestamp in 10 us since 2015) of a signed frame."""
    raw = frame.raw
    return raw[-13], int.from_bytes(raw[-12:-6], "little")


def sign_frame(frame: Frame, key: bytes, link_id: int, timestamp: int) -> bytes | None:
    """The frame signed with ``key`` (an existing signature replaced); None for MAVLink 1 or an unknown message id,
    whose CRC cannot be recomputed once the signed flag is set."""
    info = _LAYOUTS.get(frame.msgid)
    if frame.version != 2 or info is None:
        return None
    end = frame.header_length + frame.payload_length
    body = bytearray(frame.raw[:end])
    body[2] |= _SIGNED
    crc = x25crc(bytes(body[1:]))
    crc.accumulate(bytes((info.crc_extra,)))
    packet = bytes(body) + struct.pack("<H", crc.crc) + bytes((link_id & 0xFF,)) + timestamp.to_bytes(6, "little")
    return packet + _signature(key, packet)
