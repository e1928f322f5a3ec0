"""The wire protocol, v1 (the WebSocket JSON; the board speaks the serial protocol): every message
the gateway sends is built here, and JSON in and out is strict, with bounds. The contract is the JSON
Schema in protocol/v1/ (messages.schema.json: what the gateway sends; controls.schema.json: what the
operator sends); tests/test_protocol_schema.py checks every message of whole runs against it, and
the dashboard's tests parse examples generated from it.

Builders (one function a message type, keyword arguments named as on the wire): `hello`, `history`,
`samples`, `status`, `stats`, `config`, `calibration` (the fields come from live_calibration),
`ack`, `error`, `recording`, `source`, `timeline`, `replay_curves`, `device`. The `sample` message
itself is built per sample by the pipeline (its hot path), in the shape the schema gives.

- `dumps` writes compact JSON and never writes NaN or Infinity (a browser's JSON.parse refuses
  them and drops the whole message): a non-finite float becomes null, and `sanitized` counts it.
- `loads` reads a message from a network peer: at most `max_depth` levels of nesting (a deeply
  nested message would otherwise raise RecursionError, or cost a deep recursion later), the
  constants NaN / Infinity / -Infinity, which Python's json accepts but JSON does not, are refused,
  and so are numbers a float cannot hold (1e400, or a 400-digit integer, which would raise
  OverflowError wherever it meets float arithmetic).
  Every failure is a `WireError` with a short reason.
"""

from __future__ import annotations

import json
import math
import re
from itertools import accumulate
from typing import Any

from ..errors import ImuscopeError

PROTOCOL_VERSION = 1
MAX_DEPTH = 32  # our deepest message ({"samples": [{"q": {...}}]}) has 3 levels


class WireError(ImuscopeError, ValueError):
    """A message that is not strict, bounded JSON."""


class _Counter:
    sanitized = 0  # messages in which a non-finite number was replaced by null


counters = _Counter()


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def dumps(message: Any) -> str:
    """Compact strict JSON; a NaN or infinite float anywhere in `message` is written as null."""
    try:
        return json.dumps(message, separators=(",", ":"), allow_nan=False)
    except ValueError:  # a non-finite float somewhere: rare, so only then walk the message
        counters.sanitized += 1
        return json.dumps(_finite(message), separators=(",", ":"), allow_nan=False)


# -- the messages (protocol/v1/messages.schema.json) -------------------------------------------

Message = dict[str, Any]
SOURCE_STATES = ("connecting", "connected", "lost", "reconnected", "ended", "error")
ERROR_CODES = ("bad-json", "bad-message", "unknown-type", "bad-value", "forbidden", "rate-limited", "calibration",
               "recording", "device")


def hello(*, gateway: str, stream: str, streams: list[dict[str, Any]], source: dict[str, Any], state: str,
          config: dict[str, Any], filters: list[dict[str, Any]], sample_rate_hz: float | None, units: dict[str, str],
          tare_yaw_deg: float, role: str, shared: bool) -> Message:
    """The first message of every connection. `config`: what `config()` holds (filter, compare, ...)."""
    return {"type": "hello", "protocol": PROTOCOL_VERSION, "gateway": gateway, "stream": stream, "streams": streams,
            "source": source, "state": state, **config, "filters": filters, "sample_rate_hz": sample_rate_hz,
            "frame": "ENU", "quaternion": "w,x,y,z; rotates sensor-frame vectors into the world frame",
            "units": units, "tare_yaw_deg": tare_yaw_deg, "role": role, "shared": shared}


def history(samples: list[Message]) -> Message:
    return {"type": "history", "samples": samples}


def samples(batch: list[Message]) -> Message:
    """Several sample objects in one message (one alone goes as itself)."""
    return {"type": "samples", "samples": batch}


def status(state: str, detail: str, rx: float) -> Message:
    return {"type": "status", "state": state, "detail": detail, "rx": round(rx, 6)}


def stats(*, rate_hz: float, samples: int, viewers: int, link: dict[str, Any], filter_health: dict[str, Any] | None,
          compare_health: dict[str, Any] | None, calibration: dict[str, Any] | None) -> Message:
    """`filter_health` / `compare_health`: each filter's health (None: fused upstream, no comparison).
    They are how `?fields=q` viewers, whose samples carry no `health` / `health2`, get the flags."""
    return {"type": "stats", "rate_hz": round(rate_hz, 2), "samples": samples, "viewers": viewers, "link": link,
            "filter_health": filter_health, "compare_health": compare_health, "calibration": calibration}


def config(fields: dict[str, Any]) -> Message:
    """`fields`: filter, compare, calibration, device (the stream's config snapshot)."""
    return {"type": "config", **fields}


def calibration(**fields: Any) -> Message:
    """A calibration session's progress; the fields are live_calibration's (see the schema)."""
    return {"type": "calibration", **fields}


def ack(request: str, **fields: Any) -> Message:
    """A control message was applied; the fields depend on `request` (the schema's Ack* shapes)."""
    return {"type": "ack", "request": request, **fields}


def error(code: str, detail: str) -> Message:
    return {"type": "error", "error": code, "detail": detail}


def recording(state: str, **figures: Any) -> Message:
    """A recording runs or stopped: the operator's with its figures, a viewer's with `state` alone."""
    return {"type": "recording", "state": state, **figures}


def source(*, source: dict[str, Any], sample_rate_hz: float | None, config: dict[str, Any]) -> Message:
    """The stream's source was swapped (a replay, back to live)."""
    return {"type": "source", "source": source, "sample_rate_hz": sample_rate_hz, **config}


def timeline(position: dict[str, Any]) -> Message:
    """A replay's position (state, t_s, start_s, end_s, speed, loop; filters_progress: the background
    pass over the recording, 0..1, null when done; load_progress: how much of the recording is read
    while it loads, 0..1, null once it is whole)."""
    return {"type": "timeline", **position}


def replay_curves(*, filter: str, compare: str | None, curves: dict[str, Any]) -> Message:
    return {"type": "replay_curves", "filter": filter, "compare": compare, **curves}


def markers(*, recording: str | None, markers: list[dict[str, Any]], note: str | None) -> Message:
    """A replay's markers (name, t_s on the timeline's clock, recording_s), or none (back to live)."""
    return {"type": "markers", "recording": recording, "markers": markers, "note": note}


def device(*, action: str, ok: bool, results: list[dict[str, Any]], detail: str,
           device: dict[str, Any] | None) -> Message:
    return {"type": "device", "action": action, "ok": ok, "results": results, "detail": detail, "device": device}


COMPACT_FIELDS = ("seq", "t", "rx", "q", "q2")  # a sample for `?fields=q`: the orientation and its time


def compact_sample(sample: dict[str, Any]) -> dict[str, Any]:
    """The orientation-only form of a sample message (same type, fewer fields, same order)."""
    out = {"type": sample["type"]}
    for key in COMPACT_FIELDS:
        if key in sample:
            out[key] = sample[key]
    return out


def _refuse_constant(name: str) -> Any:
    raise WireError(f"{name} is not JSON")


def nesting_depth(text: str | bytes) -> int:
    """The deepest nesting of [ and { in a JSON text, brackets inside strings not counted."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    if "[" not in text and "{" not in text:
        return 0
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
        elif ch in "]}":
            depth -= 1
    return deepest


_NOT_BRACKETS = re.compile(r"[^\[\]{}]+")
_STEP = {"[": 1, "{": 1, "]": -1, "}": -1}


MAX_INT = 2**63  # integers beyond it (a float cannot hold them exactly anyway) are refused


def _bounded_int(text: str) -> int:
    if len(text) > 20:
        raise WireError(f"{text[:20]}... is out of range")
    value = int(text)
    if not -MAX_INT < value < MAX_INT:
        raise WireError(f"{text} is out of range")
    return value


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise WireError(f"{text[:20]} is out of range")
    return value


def loads(text: str | bytes, max_depth: int = MAX_DEPTH) -> Any:
    """Parses a message from a peer; raises WireError when it is not strict JSON within bounds."""
    as_text = text if isinstance(text, str) else bytes(text).decode("utf-8", "replace")
    brackets = _NOT_BRACKETS.sub("", as_text)
    # a cheap screen at C speed (brackets counted as if no string held one: an upper bound); the
    # exact count, which skips strings, only when the screen says too deep
    if len(brackets) > 2 * max_depth and max(accumulate(map(_STEP.__getitem__, brackets))) > max_depth:
        if nesting_depth(as_text) > max_depth:
            raise WireError(f"nested deeper than {max_depth} levels")
    try:
        return json.loads(as_text, parse_constant=_refuse_constant, parse_float=_finite_float,
                          parse_int=_bounded_int)
    except WireError:
        raise
    except RecursionError:
        raise WireError(f"nested deeper than {max_depth} levels") from None
    except ValueError as exc:
        raise WireError(f"not valid JSON ({str(exc)[:80]})") from None
