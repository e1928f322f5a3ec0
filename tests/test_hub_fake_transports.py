"""Hub (gateway/serve/hub.py) on fake transports, no network: the send cap, the cut of a stalled viewer,
batching, subscriptions, roles, the pending limit and the taps; time is the test's own clock."""

from __future__ import annotations

import json
import math

import pytest
from websockets.protocol import State

from gateway.serve import hub as hub_module
from gateway.serve.hub import PENDING_LIMIT, Decimator, Hub, Subscription


class Transport:
    def __init__(self) -> None:
        self.written: list[bytes] = []
        self.buffered = 0  # what the fake kernel has not sent yet
        self.closing = self.aborted = False

    def is_closing(self) -> bool:
        return self.closing

    def get_write_buffer_size(self) -> int:
        return self.buffered

    def write(self, data: bytes) -> None:
        self.written.append(data)

    def abort(self) -> None:
        self.aborted = self.closing = True


class Connection:
    def __init__(self) -> None:
        self.transport = Transport()
        self.protocol = type("Protocol", (), {"state": State.OPEN})()

    def messages(self) -> list[dict]:
        return [json.loads(payload(frame)) for frame in self.transport.written]


def payload(frame: bytes) -> bytes:
    """The payload of an unmasked server text frame."""
    assert frame[0] == 0x81
    n = frame[1] & 0x7F
    return frame[2:] if n < 126 else frame[4:] if n == 126 else frame[10:]


def sample(seq: int, t: float | None = None) -> dict:
    return {"type": "sample", "seq": seq, "t": seq / 100 if t is None else t, "rx": 0.0,
            "q": {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0}, "euler_deg": {"roll": 0.0, "pitch": 0.0, "yaw": 0.0},
            "accel_mps2": [0.0, 0.0, 9.81], "gyro_radps": [0.0, 0.0, 0.0], "mag_uT": None, "health": None}


@pytest.fixture
def clock(monkeypatch):
    now = [1000.0]
    monkeypatch.setattr(hub_module.time, "monotonic", lambda: now[0])
    return now


def test_one_sample_is_a_sample_message_and_several_are_one_batch():
    hub, viewer = Hub(), Connection()
    hub.add(viewer)
    hub.publish_sample(sample(0))
    hub._flush()
    for i in (1, 2, 3):
        hub.publish_sample(sample(i))
    hub._flush()
    hub._flush()  # nothing pending: nothing sent
    first, batch = viewer.messages()
    assert first["type"] == "sample" and first["seq"] == 0
    assert batch["type"] == "samples" and [s["seq"] for s in batch["samples"]] == [1, 2, 3]
    assert hub.stats.messages_sent == 2


def test_a_status_goes_out_after_the_samples_before_it():
    hub, viewer = Hub(), Connection()
    hub.add(viewer)
    hub.publish_sample(sample(7))
    hub.publish({"type": "status", "state": "lost", "detail": "", "rx": 0.0})
    assert [m["type"] for m in viewer.messages()] == ["sample", "status"]


def test_over_the_cap_messages_are_skipped_and_a_viewer_that_stays_over_is_cut(clock):
    hub = Hub(buffer_cap_bytes=1000, stall_timeout_s=2.0)
    slow, fast = Connection(), Connection()
    hub.add(slow)
    hub.add(fast)
    slow.transport.buffered = 1001
    for i in range(3):
        hub.publish_sample(sample(i))
        hub._flush()
        clock[0] += 0.5
    assert len(fast.messages()) == 3 and slow.messages() == []
    assert hub.stats.messages_skipped == 3 and hub.viewers[slow].skipped_messages == 3 and not slow.transport.aborted
    slow.transport.buffered = 1000  # drained to the cap: it gets the newest again, and its stall clock restarts
    hub.publish_sample(sample(3))
    hub._flush()
    assert [m["seq"] for m in slow.messages()] == [3]
    slow.transport.buffered = 5000
    for i in range(4, 9):  # over the cap for 2.0 s: not yet
        hub.publish_sample(sample(i))
        hub._flush()
        clock[0] += 0.5
    assert not slow.transport.aborted and slow in hub.viewers
    hub.publish_sample(sample(9))  # 2.5 s: cut
    hub._flush()
    assert slow.transport.aborted and slow not in hub.viewers and hub.stats.viewers_cut == 1
    assert [m["seq"] for m in fast.messages()] == list(range(10))  # the other viewer saw everything


def test_closed_connections_are_passed_over():
    hub, gone, closing = Hub(), Connection(), Connection()
    gone.protocol.state = State.CLOSED
    closing.transport.closing = True
    hub.add(gone)
    hub.add(closing)
    hub.publish({"type": "status", "state": "connected", "detail": "", "rx": 0.0})
    assert gone.transport.written == [] and closing.transport.written == [] and hub.stats.messages_sent == 0


def test_each_subscription_gets_its_shape_and_rate():
    hub, full, compact, slow = Hub(), Connection(), Connection(), Connection()
    hub.add(full)
    hub.add(compact, Subscription(fields="q"))
    hub.add(slow, Subscription(rate_hz=10.0))
    for i in range(100):  # 1 s at 100 Hz
        hub.publish_sample(sample(i))
    hub._flush()
    (batch_full,), (batch_q,), (batch_slow,) = full.messages(), compact.messages(), slow.messages()
    assert len(batch_full["samples"]) == 100 and "accel_mps2" in batch_full["samples"][0]
    assert len(batch_q["samples"]) == 100 and set(batch_q["samples"][0]) <= {"type", "seq", "t", "rx", "q", "q2"}
    t = [s["t"] for s in batch_slow["samples"]]
    assert len(t) == 10 and all(abs(b - a - 0.1) < 1e-9 for a, b in zip(t, t[1:]))  # 10 Hz, on schedule


@pytest.mark.parametrize("rate_hz, source_hz", [(10.0, 100.0), (20.0, 200.0), (50.0, 1000.0), (25.0, 100.0)])
def test_the_decimator_keeps_its_schedule_without_slipping(rate_hz, source_hz):
    """Ticks from a count, not a running sum: over 100 s every gap is 1/HZ (a sum of periods
    slipped at 10 Hz of 100 Hz: t = 0.31 passed instead of 0.30, a gap of 0.09 s)."""
    for times in ([k / source_hz for k in range(int(100 * source_hz))],
                  [sum([1 / source_hz] * k) for k in range(2000)]):  # times that are themselves sums
        decimator = Decimator(rate_hz)
        passed = [t for t in times if decimator.due(t)]
        gaps = [b - a for a, b in zip(passed, passed[1:])]
        assert min(gaps) > 1 / rate_hz - 1e-6 and max(gaps) < 1 / rate_hz + 1e-6
        assert len(passed) == math.floor(times[-1] * rate_hz + 1e-6) + 1


def test_the_decimator_passes_the_first_sample_after_a_gap_and_restarts_when_time_goes_back():
    decimator = Decimator(10.0)
    passed = [t for t in (0.0, 0.05, 0.1, 0.72, 0.75, 0.8, 0.82, 0.9, 0.92, 0.0, 0.05, 0.1) if decimator.due(t)]
    assert passed == [0.0, 0.1, 0.72, 0.82, 0.92, 0.0, 0.1]  # after the gap the ticks start from 0.72


def test_operators_and_viewers_can_get_different_versions():
    hub, operator, viewer = Hub(), Connection(), Connection()
    hub.add(operator, role="operator")
    hub.add(viewer, role="viewer")
    tapped = []
    hub.taps.append(tapped.append)
    hub.publish({"type": "status", "detail": "/dev/serial/by-id/usb-x"}, for_viewers={"type": "status", "detail": "usb-x"})
    assert operator.messages() == [{"type": "status", "detail": "/dev/serial/by-id/usb-x"}]
    assert viewer.messages() == [{"type": "status", "detail": "usb-x"}]
    assert tapped == [{"type": "status", "detail": "usb-x"}]  # the taps reach the public: the viewers' version


def test_a_failing_tap_is_counted_and_the_others_go_on():
    hub = Hub()
    got = []

    def broken(message):
        raise RuntimeError("broker gone")

    hub.taps += [broken, got.append]
    hub.publish_sample(sample(0))
    assert hub.tap_errors == 1 and got == [sample(0)]


def test_a_starved_flusher_keeps_the_newest_samples():
    hub, viewer = Hub(), Connection()
    hub.add(viewer)
    for i in range(PENDING_LIMIT + 5):
        hub.publish_sample(sample(i))
    assert hub.stats.pending_dropped == 5 and hub.pending_from_seq() == 5
    hub._flush()
    seqs = [s["seq"] for batch in viewer.messages() for s in batch["samples"]]
    assert seqs == list(range(5, PENDING_LIMIT + 5))


def test_a_backlog_goes_out_in_messages_a_client_accepts():
    """websockets clients (and the relay source) refuse messages over 1 MiB by default: a starved flusher's
    backlog is several messages of at most MAX_SAMPLES_PER_MESSAGE samples, in order."""
    hub, viewer = Hub(), Connection()
    hub.add(viewer)
    for i in range(PENDING_LIMIT):
        hub.publish_sample(sample(i))
    hub._flush()
    messages = viewer.messages()
    assert len(messages) == -(-PENDING_LIMIT // hub_module.MAX_SAMPLES_PER_MESSAGE) > 1
    assert all(len(payload(frame)) < 256 * 1024 for frame in viewer.transport.written)
    assert [s["seq"] for m in messages for s in m["samples"]] == list(range(PENDING_LIMIT))


def test_removing_a_viewer_forgets_its_subscription():
    hub, a, b = Hub(), Connection(), Connection()
    hub.add(a, Subscription(rate_hz=10.0))
    hub.add(b, Subscription(rate_hz=10.0))
    hub.publish_sample(sample(0))
    hub._flush()
    hub.remove(a)
    assert Subscription(rate_hz=10.0) in hub._subscriptions
    hub.remove(b)
    hub.remove(b)  # twice: harmless
    assert hub._subscriptions == {} and hub._decimators == {}
