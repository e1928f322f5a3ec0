"""What the serial protocol's decoders raise on purpose (the tree is in the package's docstring)."""

from __future__ import annotations

from ...errors import ImuscopeError


class ProtocolError(ImuscopeError):
    """Base of everything this module raises on purpose (besides ValueError for bad arguments)."""


class FrameError(ProtocolError):
    """A delimited block that is not a valid frame. `reason` is the counter it is counted in."""

    reason = "frame_error"


class CobsError(FrameError):
    reason = "cobs_errors"


class CrcError(FrameError):
    reason = "crc_errors"


class LengthError(FrameError):
    reason = "too_short"


class BadLengthError(FrameError):
    reason = "bad_length"


class UnknownTypeError(FrameError):
    reason = "unknown_type"


class NoInfoError(ProtocolError):
    """A SAMPLE cannot be converted to SI units before an INFO frame gave the scales."""
