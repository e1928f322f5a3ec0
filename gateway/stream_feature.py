"""What a feature of a stream declares: the one way recordings, replay control, device control,
calibration, MQTT, Foxglove (and any new output) plug into a `Stream` (gateway/stream.py).

A feature is made for one stream (it keeps the stream it was made with) and added to it with
`stream.add_feature(feature)`. From then on the stream asks it, and nothing else is set on the
stream from outside:

- `controls()`: the control messages it answers, type -> handler(request) -> ack | error (or an
  awaitable of one); read once, when the feature is added. Two features may not claim one type.
- `source_replaced(source)`: told first when the stream's source is swapped (a recording picked
  for replay, back to live), before the old source is closed.
- `hello()`: fields it adds to every viewer's hello; `greeting()`: messages a viewer gets once,
  right after its hello and history (what was broadcast once and is still true: a replay's curves).
- `health()`: fields it adds to the operator's /healthz; `link_stats()`: to the `link` counters
  of stats and /healthz.
- `open()`: once the port is bound, inside the running event loop (a file to create, a server or
  a broker connection to open). It may raise one of the package's errors (`gateway/errors.py`):
  the gateway then stops with that one line. `close()`: when the stream stops (only after an
  `open()` that returned); it must not raise.

Every method has a default that adds or does nothing, so a feature declares only what it uses.
"""

from __future__ import annotations

from typing import Any, Callable

Handler = Callable[[dict[str, Any]], Any]


class StreamFeature:
    name: str = ""  # one per stream: `stream.feature(name)` finds it

    def controls(self) -> dict[str, Handler]:
        return {}

    def source_replaced(self, source) -> None:
        pass

    def hello(self) -> dict[str, Any]:
        return {}

    def greeting(self) -> list[dict[str, Any]]:
        return []

    def health(self) -> dict[str, Any]:
        return {}

    def link_stats(self) -> dict[str, Any]:
        return {}

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass


__all__ = ["Handler", "StreamFeature"]
