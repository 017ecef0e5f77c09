"""msgpack encoding of messages: a map with "v", "type" and the fields, checked in full on the way in and out.

decode() is the door for everything that arrives from the network: whatever the bytes, it returns a valid
message or raises ProtocolError, nothing else.
"""

from __future__ import annotations

from reprlib import repr as show

import msgpack

from protocol.errors import ProtocolError
from protocol.messages import MAX_MESSAGE_BYTES, MESSAGE_TYPES, PROTOCOL_VERSION, Message

# Far above what a valid message needs (64 params, 32 names), far below what could hurt.
_UNPACK_LIMITS = {
    "max_str_len": MAX_MESSAGE_BYTES,
    "max_bin_len": 0,
    "max_array_len": 256,
    "max_map_len": 256,
    "max_ext_len": 0,
}


_WIRE = "_wire"  # a message's bytes, kept on the (immutable) instance: a message is packed at most once


def encode(message: Message) -> bytes:
    """The message as msgpack bytes; ProtocolError if it is not a message or exceeds MAX_MESSAGE_BYTES.

    The bytes are kept on the message, so sending it again (a reply, then its event) costs nothing.
    """
    if not isinstance(message, Message):
        raise ProtocolError(f"can only encode protocol messages, got {type(message).__name__}")
    packed = message.__dict__.get(_WIRE)
    if packed is not None:
        return packed
    data = {"v": PROTOCOL_VERSION, "type": message.TYPE, **message.to_map()}
    packed = msgpack.packb(data, use_bin_type=True)
    if len(packed) > MAX_MESSAGE_BYTES:
        raise ProtocolError(
            f"{type(message).__name__} is {len(packed)} bytes encoded; the limit is {MAX_MESSAGE_BYTES} bytes"
        )
    object.__setattr__(message, _WIRE, packed)
    return packed


def _names(types: tuple[type, ...]) -> str:
    return " or ".join(t.__name__ for t in types)


def decode(data: bytes, expected: type[Message] | tuple[type[Message], ...] | None = None) -> Message:
    """The message in data, validated in full; ProtocolError for anything else.

    expected, if given, is the message type (or types) the caller accepts here, e.g. (Candidate, Idle).
    """
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ProtocolError(f"a message must be bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) > MAX_MESSAGE_BYTES:
        raise ProtocolError(f"message is {len(data)} bytes; the limit is {MAX_MESSAGE_BYTES} bytes")
    try:
        body = msgpack.unpackb(data, raw=False, strict_map_key=True, use_list=True, **_UNPACK_LIMITS)
    except Exception as exc:  # msgpack documents that "other exceptions can be raised during unpacking"
        detail = f": {str(exc)[:200]}" if str(exc) else ""
        raise ProtocolError(
            f"message is not valid msgpack within the limits ({type(exc).__name__}{detail})"
        ) from None
    if not isinstance(body, dict):
        raise ProtocolError(f"message must be a msgpack map, got {type(body).__name__}")
    if "v" not in body:
        raise ProtocolError(
            f'message has no "v" (protocol version); this side supports version {PROTOCOL_VERSION}'
        )
    version = body.pop("v")
    if type(version) is not int or version != PROTOCOL_VERSION:
        raise ProtocolError(
            f"message has protocol version {show(version)}; this side supports version {PROTOCOL_VERSION}"
        )
    tag = body.pop("type", None)
    cls = MESSAGE_TYPES.get(tag) if isinstance(tag, str) else None
    if cls is None:
        raise ProtocolError(f"message type must be one of {', '.join(MESSAGE_TYPES)}, got {show(tag)}")
    if expected is not None:
        wanted = expected if isinstance(expected, tuple) else (expected,)
        if cls not in wanted:
            raise ProtocolError(f"expected {_names(wanted)} here, got {cls.__name__}")
    message = cls.from_map(body)
    object.__setattr__(
        message, _WIRE, data
    )  # the bytes it came in: valid, so they can be sent on as they are
    return message
