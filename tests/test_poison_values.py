"""No input value can crash or freeze the stream (issue 9): poison values through every filter, the
pipeline, the relay and the replay reader. Each finding has a test here; the property tests
(hypothesis) drive the same code with arbitrary floats and messages."""

from __future__ import annotations

import asyncio
import json
import math
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from websockets.asyncio.server import serve

from gateway.serve import wire
from gateway.filters import FILTERS, make_filter
from gateway.pipeline import Pipeline
from gateway.outputs.csv_recording import HEADER, CsvRecorder, RecordingError, read_recording
from gateway.sample import ImuSample
from gateway.sources.base import SourceError, SourceStatus
from gateway.sources.relay import RelaySource
from gateway.sources.replay import ReplaySource

from conftest import ROOT, timeout_s
from gateway_harness import events_until

POISON = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e200, 1e-320, 0.0, 1e154, -1e30]
FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow],
                derandomize=True)  # CI runs it every time: the same examples every time


def _is_unit(q, tolerance: float = 1e-6) -> bool:
    return all(math.isfinite(v) for v in q) and abs(sum(v * v for v in q) - 1.0) < tolerance


WIRE_DIGITS = 1e-5  # the wire rounds q to 6 digits


def _angle_deg(a, b) -> float:
    dot = min(1.0, abs(sum(x * y for x, y in zip(a, b))))
    return math.degrees(2.0 * math.acos(dot))


def _strict_json(text: str):
    def refuse(name):
        raise ValueError(f"{name} in a wire message")
    return json.loads(text, parse_constant=refuse)


def _normal(i: int, rate_hz: float = 100.0, turning: bool = False) -> ImuSample:
    """A sample at rest, level (or turning about x at 1 rad/s, consistently), with a plausible field."""
    if turning:
        return _turning(i, rate_hz)
    return ImuSample(t_s=i / rate_hz, accel_mps2=(0.1, -0.05, 9.81), gyro_radps=(0.0, 0.0, 0.0),
                     mag_uT=(20.0, 0.0, -40.0), seq=i)


def _turning(i: int, rate_hz: float = 100.0, rate_radps: float = 1.0) -> ImuSample:
    """A turn about the sensor's x axis, from level at sample 0: gyro, accel and field agree."""
    from gateway.quaternion import from_axis_angle, rotate_inverse
    q = from_axis_angle((1.0, 0.0, 0.0), rate_radps * i / rate_hz)
    return ImuSample(t_s=i / rate_hz, accel_mps2=rotate_inverse(q, (0.0, 0.0, 9.81)), gyro_radps=(rate_radps, 0.0, 0.0),
                     mag_uT=rotate_inverse(q, (0.0, 20.0, -40.0)), seq=i)


def _feed(f, s: ImuSample, mag: bool = True):
    return f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT if mag else None)


def _poisoned(i: int, field: str, value: float) -> ImuSample:
    s = _normal(i)
    if field == "t_s":
        return ImuSample(value, s.accel_mps2, s.gyro_radps, s.mag_uT, None, i)
    vec = {"accel_mps2": s.accel_mps2, "gyro_radps": s.gyro_radps, "mag_uT": s.mag_uT}
    vec[field] = (value, vec[field][1], value if i % 2 else vec[field][2])
    return ImuSample(s.t_s, vec["accel_mps2"], vec["gyro_radps"], vec["mag_uT"], None, i)


# ---------------------------------------------------------------- finding 2: filters and the pipeline

@pytest.mark.parametrize("name", sorted(FILTERS))
def test_an_absurd_gyro_value_neither_crashes_nor_freezes_any_filter(name):
    f = make_filter(name)
    for i in range(100):
        f.update(i * 0.01, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81), (20.0, 0.0, -40.0))
    q = f.update(1.0, (1e200, 0.0, 0.0), (0.0, 0.0, 9.81), (20.0, 0.0, -40.0))  # crashed or froze
    assert _is_unit(q)
    before = _feed(f, _turning(101))
    for i in range(102, 200):
        q = _feed(f, _turning(i))
        assert _is_unit(q)
    assert _angle_deg(before, q) > 20.0  # it moves again: 1 rad/s for 1 s
    health = f.health()
    assert all(math.isfinite(b) for b in health.get("gyro_bias_radps", [0.0]))
    assert health["resets"] >= 0 and json.dumps(health, allow_nan=False)


@pytest.mark.parametrize("name", sorted(FILTERS))
def test_a_filter_whose_state_explodes_resets_itself_and_says_so(name):
    f = make_filter(name)
    for i in range(50):
        f.update(i * 0.01, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81), None)
    for i in range(50, 60):  # values that overflow each filter's arithmetic (Fusion computes in float32)
        big = 1e300 if i % 2 else 1e25
        assert _is_unit(f.update(i * 0.01, (big, -big, big), (big, big, -big), (big, 0.0, big)))
    for i in range(60, 70):
        f.update(i * 0.01, (0.0, 0.0, 0.0), (0.0, 9.81, 0.0), None)  # lying on its side
    health = f.health()
    assert health["resets"] >= 1 and health["last_reset"]
    q = f.update(0.7, (0.0, 0.0, 0.0), (0.0, 9.81, 0.0), None)
    up = _rotate_inverse(q, (0.0, 0.0, 1.0))
    assert up[1] > 0.7  # re-initialised from the tilt of the samples after the reset


def _rotate_inverse(q, v):
    from gateway.quaternion import rotate_inverse
    return rotate_inverse(q, v)


@pytest.mark.parametrize("name", sorted(FILTERS))
def test_run_batch_never_gives_nan_rows(name):
    import numpy as np
    turn = [_turning(i, rate_radps=0.5) for i in range(300)]
    t = np.array([s.t_s for s in turn])
    gyro, accel, mag = (np.array([getattr(s, k) for s in turn]) for k in ("gyro_radps", "accel_mps2", "mag_uT"))
    gyro[150] = 1e200
    q = make_filter(name).run_batch(t, gyro, accel, mag)
    assert np.isfinite(q).all()
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert _angle_deg(q[160], q[-1]) > 20.0


def test_normalize_of_a_zero_or_non_finite_quaternion_is_a_value_error_subclass():
    from gateway.quaternion import QuaternionError, normalize
    for bad in [(0.0, 0.0, 0.0, 0.0), (math.nan, 0, 0, 0), (math.inf, 0, 0, 0), (1e-320, 0, 0, 0), (1e300,) * 4]:
        with pytest.raises(QuaternionError):
            normalize(bad)
    assert issubclass(QuaternionError, ValueError)


@pytest.mark.parametrize("quat", [(0.0, 0.0, 0.0, 0.0), (1e-320, 0.0, 0.0, 0.0), (math.nan, 0, 0, 0),
                                  (1e300, 1e300, 0.0, 0.0), (math.inf, 0.0, 0.0, 0.0)])
def test_the_pipeline_holds_the_orientation_on_an_unusable_fused_quaternion(quat):
    pipeline = Pipeline(make_filter("vqf"))
    pipeline.process(ImuSample(0.0, quat=(0.6, 0.8, 0.0, 0.0), seq=0), 1.0)
    message = pipeline.process(ImuSample(0.01, quat=quat, seq=1), 1.0)  # raised "cannot normalize"
    assert [message["q"][k] for k in "wxyz"] == pytest.approx([0.6, 0.8, 0.0, 0.0])
    _strict_json(wire.dumps(message))


def test_pipeline_messages_carry_no_nan_even_for_non_finite_sensor_values():
    pipeline = Pipeline(make_filter("complementary"))
    pipeline.set_compare("gyro")
    pipeline.process(_normal(0), 1.0)
    before = wire.counters.sanitized
    for i, field in enumerate(["accel_mps2", "gyro_radps", "mag_uT", "t_s"], start=1):
        message = pipeline.process(_poisoned(i, field, math.inf), 1.0)
        text = json.dumps(message, allow_nan=False)  # ValueError if the pipeline made a NaN / Infinity
        _strict_json(text)
    only_accel = pipeline.process(ImuSample(0.1, accel_mps2=(math.nan, 0.0, 9.8), seq=9), 1.0)
    assert _is_unit([only_accel["q"][k] for k in "wxyz"], WIRE_DIGITS)
    assert wire.counters.sanitized == before


# ---------------------------------------------------------------- finding 2: the boundary

def test_sample_problem_names_what_is_wrong():
    from gateway.sample import sample_problem
    ok = _normal(1)
    assert sample_problem(ok) is None
    assert sample_problem(ImuSample(0.0, quat=(0.99, 0.0, 0.1, 0.0))) is None
    cases = {
        "gyro out of range": _poisoned(1, "gyro_radps", 1e200),
        "non-finite gyro": _poisoned(1, "gyro_radps", math.nan),
        "accel out of range": _poisoned(1, "accel_mps2", 400.0),
        "non-finite accel": _poisoned(1, "accel_mps2", -math.inf),
        "mag out of range": _poisoned(1, "mag_uT", 5000.0),
        "non-finite time": _poisoned(1, "t_s", math.inf),
        "quaternion norm 0": ImuSample(0.0, quat=(1e-320, 0.0, 0.0, 0.0)),
        "non-finite quaternion": ImuSample(0.0, quat=(math.nan, 0.0, 0.0, 0.0)),
        "seq out of range": ImuSample(0.0, quat=(1.0, 0.0, 0.0, 0.0), seq=2**53),
    }
    for reason, sample in cases.items():
        assert sample_problem(sample) == reason
    assert sample_problem(ImuSample(0.0, quat=(3.0, 0.0, 0.0, 0.0))).startswith("quaternion norm 3")


def test_sample_problem_is_cheap():
    import timeit
    from gateway.sample import sample_problem
    s = _normal(5)
    best = min(timeit.repeat(lambda: sample_problem(s), number=20_000, repeat=5)) / 20_000
    assert best < 5e-6  # measured ~0.6 us; the budget is 2 us, this bound leaves room for a slow CI


def test_first_bad_row_agrees_with_sample_problem():
    import numpy as np
    from gateway.sample import first_bad_row
    t = np.arange(10) * 0.01
    accel = np.tile([0.0, 0.0, 9.8], (10, 1))
    gyro = np.zeros((10, 3))
    mag = np.full((10, 3), np.nan)  # no magnetometer reading: fine
    assert first_bad_row(t, accel, gyro, mag) is None
    gyro[7, 0] = 1e200
    gyro[8, 1] = np.inf
    assert first_bad_row(t, accel, gyro, mag) == (7, "gyro out of range")
    t[3] = np.inf
    assert first_bad_row(t, accel, gyro, mag) == (3, "non-finite time")


# ---------------------------------------------------------------- finding 2: the property test

FLOATS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(POISON)
FIELDS = st.sampled_from(["t_s", "accel_mps2", "gyro_radps", "mag_uT", "quat"])
BAD_RUN = st.lists(st.tuples(FIELDS, FLOATS), min_size=1, max_size=12)


def _bad_sample(i: int, field: str, value: float) -> ImuSample:
    if field == "quat":
        return ImuSample(i / 100.0, quat=(value, value / 3.0 if math.isfinite(value) else 0.0, 0.0, 0.0), seq=i)
    return _poisoned(i, field, value)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FILTERS))
@FAST
@given(bad=BAD_RUN)
@example(bad=[("gyro_radps", 1e200)])  # the findings themselves, every run
@example(bad=[("accel_mps2", 1e300), ("gyro_radps", math.nan), ("mag_uT", math.inf), ("t_s", 1e300)])
def test_property_no_float_crashes_or_freezes_a_filter(name, bad):
    f = make_filter(name)
    for i in range(30):
        assert _is_unit(f.update(i / 100.0, (0.0, 0.0, 0.0), (0.1, 0.0, 9.8), (20.0, 0.0, -40.0)))
    for k, (field, value) in enumerate(bad):
        s = _bad_sample(30 + k, field, value)
        if s.has_raw:
            assert _is_unit(f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT))
    start = 30 + len(bad)
    first = _feed(f, _turning(start))
    for i in range(start + 1, start + 120):
        q = _feed(f, _turning(i))
        assert _is_unit(q)
    assert _angle_deg(first, q) > 20.0  # not frozen: ~1 rad/s for 1.2 s
    json.dumps(f.health(), allow_nan=False)


@pytest.mark.parametrize("name", sorted(FILTERS))
@FAST
@given(bad=BAD_RUN, fused=st.booleans())
@example(bad=[("gyro_radps", 1e200), ("quat", 0.0), ("quat", 1e-320)], fused=True)
def test_property_every_pipeline_message_is_strict_json(name, bad, fused):
    pipeline = Pipeline(make_filter(name))
    pipeline.set_compare("complementary")
    before = wire.counters.sanitized
    samples = [_normal(i) if not fused else ImuSample(i / 100.0, quat=(1.0, 0.0, 0.0, 0.0), seq=i) for i in range(5)]
    samples += [_bad_sample(5 + k, field, value) for k, (field, value) in enumerate(bad)]
    samples += [_normal(5 + len(bad) + i, turning=True) for i in range(100)]
    qs = []
    for s in samples:
        parsed = _strict_json(wire.dumps(pipeline.process(s, 1.7e9)))
        qs.append([parsed["q"][k] for k in "wxyz"])
        assert _is_unit(qs[-1], WIRE_DIGITS)
    assert wire.counters.sanitized == before  # the pipeline itself wrote no NaN / Infinity
    assert _angle_deg(qs[-100], qs[-1]) > 20.0  # the turn at the end shows: not frozen


# ---------------------------------------------------------------- finding 1: the relay

GOOD_Q = {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0}


def _sample_msg(seq, **fields):
    return {"type": "sample", "seq": seq, "t": seq / 100.0, "q": dict(GOOD_Q), "accel_mps2": [0, 0, 9.8],
            "gyro_radps": [0, 0, 0], "mag_uT": None, **fields}


POISON_MESSAGES = [
    json.dumps(_sample_msg(1, q={"w": 0, "x": 0, "y": 0, "z": 0})),
    json.dumps(_sample_msg(2, q={"w": math.nan, "x": 0, "y": 0, "z": 0})),
    json.dumps(_sample_msg(3, q={"w": math.inf, "x": 0, "y": 0, "z": 0})),
    json.dumps(_sample_msg(4, q={"w": 1e300, "x": 1e300, "y": 0, "z": 0})),
    json.dumps(_sample_msg(5, q={"w": 3.0, "x": 0, "y": 0, "z": 0})),
    '{"type":"sample","seq":Infinity,"t":0.1,"q":{"w":1,"x":0,"y":0,"z":0}}',
    json.dumps(_sample_msg(-7)),
    json.dumps(_sample_msg(2**60)),
    json.dumps(_sample_msg(1.5)),
    json.dumps(_sample_msg(True)),
    json.dumps(_sample_msg(9, t="0.1")),
    '{"type":"sample","seq":10,"t":1e999,"q":{"w":1,"x":0,"y":0,"z":0}}',
    json.dumps(_sample_msg(11, gyro_radps=[1e200, 0, 0])),
    json.dumps(_sample_msg(12, accel_mps2=[math.nan, 0, 0])),
    json.dumps({"type": "samples", "samples": [_sample_msg(13, q={"w": 0, "x": 0, "y": 0, "z": 1e-320})]}),
    "[" * 50_000 + "]" * 50_000,
    '{"type":"sample","q":' + "[" * 50_000 + "]" * 50_000 + "}",
    "\xff\xfe not json",
    b"\x00\x01\x02binary",
]
POISON_COUNT = len(POISON_MESSAGES)  # each is dropped and counted


async def _fake_upstream(messages, hello=None, seen_paths=None):
    """A tiny upstream gateway: says hello, sends `messages`, then a good sample with seq 1000."""
    hello = hello if hello is not None else {"type": "hello", "protocol": 1, "source": {"kind": "sim", "description": "fake"},
                                             "sample_rate_hz": 100.0}

    async def handler(ws):
        if seen_paths is not None:
            seen_paths.append(ws.request.path)
        await ws.send(hello if isinstance(hello, str) else json.dumps(hello))
        for m in messages:
            await ws.send(m)
        await ws.send(json.dumps(_sample_msg(1000)))
        await ws.wait_closed()

    return await serve(handler, "127.0.0.1", 0, max_size=None, compression=None)


async def _relay_events_until_marker(relay, limit=200):
    def marker_seen(events) -> bool:
        event = events[-1]
        if isinstance(event, ImuSample) and event.seq is not None and event.t_s == 10.0:
            return True
        if isinstance(event, SourceStatus) and event.state == "lost":
            raise AssertionError(f"the relay lost its upstream: {event.detail}")
        assert len(events) < limit
        return False

    return await events_until(relay, marker_seen, timeout=10)


async def test_a_relay_survives_every_poison_upstream_message():
    from gateway.sample import sample_problem
    long_status = json.dumps({"type": "status", "state": "reconnected", "detail": "x" * 100_000})
    nested_status = json.dumps({"type": "status", "state": "reconnected", "detail": {"a": [1] * 1000}})
    good = [json.dumps(_sample_msg(20)), json.dumps(_sample_msg(21, q={"w": 1.2, "x": 0, "y": 0, "z": 0}))]
    server = await _fake_upstream(POISON_MESSAGES + [long_status, nested_status] + good)
    try:
        port = server.sockets[0].getsockname()[1]
        relay = RelaySource(f"ws://127.0.0.1:{port}/ws")
        events = await _relay_events_until_marker(relay)
    finally:
        server.close()
        await server.wait_closed()
    samples = [e for e in events if isinstance(e, ImuSample)]
    assert len(samples) == 3  # the two good ones and the marker
    for s in samples:
        assert sample_problem(s) is None and _is_unit(s.quat) and isinstance(s.seq, int)
    assert relay.stats()["rejected"] == POISON_COUNT
    statuses = [e for e in events if isinstance(e, SourceStatus)]
    assert statuses[0].state == "connected" and "fake" in statuses[0].detail
    assert all(len(e.detail) <= 300 for e in statuses)


async def test_a_relay_refuses_an_oversized_or_odd_hello_and_keeps_only_what_it_needs():
    hello = {"type": "hello", "protocol": 1, "source": {"kind": "k" * 10_000, "description": "d" * 10_000,
                                                          "spec": "/home/someone/secret.csv", "extra": [1] * 10_000},
             "sample_rate_hz": 1e308, "junk": "j" * 100_000}
    server = await _fake_upstream([], hello=hello)
    try:
        relay = RelaySource(f"ws://127.0.0.1:{server.sockets[0].getsockname()[1]}/ws")
        await _relay_events_until_marker(relay)
    finally:
        server.close()
        await server.wait_closed()
    described = json.dumps(relay.describe())
    assert len(described) < 1000 and "secret" not in described and "junk" not in json.dumps(relay.upstream)
    assert relay.rate_hz is None and len(relay.description) <= 300


async def test_a_relay_with_a_nested_hello_reports_lost_instead_of_raising():
    server = await _fake_upstream([], hello="[" * 50_000 + "]" * 50_000)
    try:
        relay = RelaySource(f"ws://127.0.0.1:{server.sockets[0].getsockname()[1]}/ws")
        stream = relay.events()
        async with asyncio.timeout(timeout_s(10)):
            first = await anext(stream)
        await stream.aclose()
    finally:
        server.close()
        await server.wait_closed()
    assert first.state == "lost" and ("hello" in first.detail or "nested" in first.detail)


@pytest.mark.parametrize("how", ["env", "file"])
async def test_the_relay_token_can_come_from_the_environment_or_a_file(how, monkeypatch, tmp_path):
    token = "s3cret-token-value"
    monkeypatch.delenv("IMUSCOPE_RELAY_TOKEN", raising=False)
    monkeypatch.delenv("IMUSCOPE_RELAY_TOKEN_FILE", raising=False)
    if how == "env":
        monkeypatch.setenv("IMUSCOPE_RELAY_TOKEN", token)
    else:
        (tmp_path / "token").write_text(token + "\n")
        monkeypatch.setenv("IMUSCOPE_RELAY_TOKEN_FILE", str(tmp_path / "token"))
    paths: list[str] = []
    server = await _fake_upstream([], seen_paths=paths)
    try:
        relay = RelaySource(f"ws://127.0.0.1:{server.sockets[0].getsockname()[1]}/ws")
        events = await _relay_events_until_marker(relay)
    finally:
        server.close()
        await server.wait_closed()
    assert paths == [f"/ws?token={token}"]
    shown = json.dumps([relay.describe(), relay.stats(), relay.spec, relay.description,
                        [getattr(e, "detail", "") for e in events]])
    assert token not in shown


def test_a_missing_relay_token_file_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.delenv("IMUSCOPE_RELAY_TOKEN", raising=False)
    monkeypatch.setenv("IMUSCOPE_RELAY_TOKEN_FILE", str(tmp_path / "nope"))
    with pytest.raises(SourceError, match="IMUSCOPE_RELAY_TOKEN_FILE"):
        RelaySource("ws://127.0.0.1:9/ws")


JSONISH = st.recursive(
    st.none() | st.booleans() | st.integers() | FLOATS | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12)
Q_DICT = st.fixed_dictionaries({k: JSONISH for k in "wxyz"}) | JSONISH
SAMPLE_DICT = st.fixed_dictionaries({"type": st.just("sample"), "seq": JSONISH | st.integers(), "t": JSONISH,
                                     "q": Q_DICT, "accel_mps2": st.lists(FLOATS, max_size=4) | JSONISH,
                                     "gyro_radps": st.lists(FLOATS, max_size=4) | JSONISH,
                                     "mag_uT": st.lists(FLOATS, max_size=4) | JSONISH})
MESSAGES = (SAMPLE_DICT | st.fixed_dictionaries({"type": st.just("samples"), "samples": st.lists(SAMPLE_DICT | JSONISH, max_size=4)})
            | st.fixed_dictionaries({"type": st.just("status"), "state": st.sampled_from(["lost", "ended", "x"]),
                                     "detail": JSONISH}) | JSONISH)


@pytest.mark.slow
@FAST
@given(message=MESSAGES, as_bytes=st.booleans())
def test_property_the_relay_parses_any_message_without_raising(message, as_bytes):
    from gateway.sample import sample_problem
    relay = RelaySource("ws://127.0.0.1:9/ws?token=t")
    text = json.dumps(message)  # NaN / Infinity tokens included: the relay must refuse them
    for event in relay._events_of(text.encode() if as_bytes else text):
        if isinstance(event, ImuSample):
            assert sample_problem(event) is None and _is_unit(event.quat)
            assert isinstance(event.seq, int) and 0 <= event.seq < 2**53
        else:
            assert isinstance(event.detail, str) and len(event.detail) <= 300


# ---------------------------------------------------------------- finding 3: replay files

def _replay_all(path, speed=1e6):
    """Every event of a replay (fast), and its stats."""
    source = ReplaySource(str(path), speed=speed)

    async def drain():
        async with asyncio.timeout(timeout_s(20)):
            return [e async for e in source.events()]
    return asyncio.run(drain()), source.stats()


ROW = "{t},0,0,9.8,0,0,0,,,,,,,\n"


@pytest.mark.parametrize("quat", ["0,0,0,0", "1e-320,0,0,0", "1e300,1e300,0,0"])
def test_a_replay_skips_an_unusable_quaternion_row_and_counts_it(tmp_path, quat):
    path = tmp_path / "q.csv"
    path.write_text(HEADER + "\n0,,,,,,,,,,1,0,0,0\n0.01,,,,,,,,,," + quat + "\n0.02,,,,,,,,,,1,0,0,0\n")
    events, stats = _replay_all(path)
    samples = [e for e in events if isinstance(e, ImuSample)]
    assert [s.t_s for s in samples] == [0.0, 0.02]
    assert stats["rejected"] == 1 and events[-1].state == "ended"


def test_a_replay_skips_bad_rows_and_goes_on(tmp_path):
    path = tmp_path / "bad_rows.csv"
    path.write_text(HEADER + "\n" + ROW.format(t=0) + "0.01,0,0,9.8,1e200,0,0,,,,,,,\n" + "0.02,x,0,9.8,0,0,0,,,,,,,\n"
                    + "0.03,1,2\n" + "nan,0,0,9.8,0,0,0,,,,,,,\n" + "0.001,0,0,9.8,0,0,0,,,,,,,\n"
                    + "0.04,\xe9,0,9.8,0,0,0,,,,,,,\n" + ROW.format(t=0.05))
    events, stats = _replay_all(path)
    assert [e.t_s for e in events if isinstance(e, ImuSample)] == [0.0, 0.05]
    assert stats["rejected"] == 6
    assert str(tmp_path) not in json.dumps(stats) and events[-1].state == "ended"


def test_a_replay_whose_time_jumps_to_1e300_does_not_stall(tmp_path):
    path = tmp_path / "jump.csv"
    path.write_text(HEADER + "\n" + ROW.format(t=0) + ROW.format(t=0.01) + ROW.format(t=1e300) + ROW.format(t=1e300))
    events, _ = _replay_all(path, speed=10.0)  # stalled in `connected` forever
    assert len([e for e in events if isinstance(e, ImuSample)]) == 4 and events[-1].state == "ended"


def test_a_replay_compresses_a_long_pause_to_the_bound():
    from gateway.sources.replay import MAX_REPLAY_GAP_S, PauseCompressor
    paced = PauseCompressor()
    times = [0.0, 0.01, 0.01 + 3600.0, 0.02 + 3600.0]
    assert [paced(t) for t in times] == pytest.approx([0.0, 0.01, 0.01 + MAX_REPLAY_GAP_S, 0.02 + MAX_REPLAY_GAP_S])


def test_a_replay_of_a_file_with_a_bom_is_read(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + (HEADER + "\n" + ROW.format(t=0) + ROW.format(t=0.01)).encode())
    events, stats = _replay_all(path)
    assert len([e for e in events if isinstance(e, ImuSample)]) == 2 and stats["rejected"] == 0


@pytest.mark.parametrize("content", [b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", b"\x00" * 10_000,
                                     (HEADER + "\n").encode() + b"\xff\x00\x01\n" * 100])
def test_a_replay_of_binary_bytes_is_a_one_line_error(tmp_path, content):
    path = tmp_path / "binary.csv"
    path.write_bytes(content)
    with pytest.raises(SourceError) as info:
        ReplaySource(str(path))
    assert "\n" not in str(info.value) and "binary.csv" in str(info.value)


def _sparse(path, header: bytes = b"", size: int = 10 * 2**30):
    with open(path, "wb") as f:
        f.write(header)
        f.truncate(size)  # a 10 GiB file without a newline (sparse: takes no disk)


@pytest.mark.parametrize("header", [b"", (HEADER + "\n").encode()])
def test_a_10_gib_line_without_newline_is_refused_at_once(tmp_path, header):
    path = tmp_path / "huge.csv"
    _sparse(path, header)
    with pytest.raises(SourceError, match=r"huge.csv:[12]: .*longer than 4096 bytes"):
        ReplaySource(str(path))  # grew to 3.9 GB and ended in MemoryError
    with pytest.raises(RecordingError, match=r"longer than 4096 bytes"):
        list(read_recording(path))


def test_a_file_with_no_usable_row_is_a_clear_error(tmp_path):
    path = tmp_path / "useless.csv"
    path.write_text(HEADER + "\n" + "0,,,,,,,,,,0,0,0,0\n" * 5)
    with pytest.raises(SourceError, match="no usable sample"):
        ReplaySource(str(path))


HOSTILE_LINES = st.lists(st.one_of(
    st.binary(max_size=40),
    st.lists(st.one_of(st.sampled_from(["", "0", "1e300", "nan", "-inf", "1e-320", "9.8", "x", "\ufeff"]),
                       st.floats().map(repr)), max_size=15).map(lambda cells: ",".join(cells).encode("utf-8"))),
    max_size=20)


@FAST
@given(lines=HOSTILE_LINES, bom=st.booleans())
def test_property_a_replay_of_hostile_contents_never_raises_unexpectedly(tmp_path_factory, lines, bom):
    from gateway.sample import sample_problem
    path = tmp_path_factory.mktemp("hostile") / "h.csv"
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + (HEADER + "\n").encode() + b"\n".join(lines) + b"\n"
                     + ROW.format(t=1e9).encode())
    try:
        list(read_recording(path))
    except RecordingError as exc:
        assert "\n" not in str(exc)
    events, stats = _replay_all(path)
    samples = [e for e in events if isinstance(e, ImuSample)]
    assert samples and all(sample_problem(s) is None for s in samples)
    assert events[-1].state == "ended" and stats["rejected"] >= 0


def _gateway(*args):
    return subprocess.run([sys.executable, "-m", "gateway", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout_s(60))


@pytest.mark.slow
def test_gateway_filter_refuses_an_absurd_row_naming_the_line(tmp_path):
    src = tmp_path / "in.csv"
    src.write_text(HEADER + "\n" + "".join(ROW.format(t=i / 100) for i in range(5))
                   + "0.05,0,0,9.8,1e200,0,0,,,,,,,\n" + ROW.format(t=0.06))
    out = tmp_path / "out.csv"
    for name in ("vqf", "fusion", "complementary", "gyro"):
        result = _gateway("filter", str(src), "-o", str(out), "--filter", name, "--force")
        assert result.returncode == 2, (name, result.stderr)  # exited 0 writing nan rows
        assert "in.csv:7: gyro out of range" in result.stderr and "Traceback" not in result.stderr
        assert not out.exists()


@pytest.mark.parametrize("content, message", [
    (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "not an imuscope recording"),
    ((HEADER + "\n0,0,0,9.8,0,0,0,,,,,,,\n").encode() + b"0.01,\xff\xfe,0,9.8,0,0,0,,,,,,,\n", "in.csv:3: not ASCII"),
])
def test_gateway_filter_on_binary_bytes_is_one_line(tmp_path, content, message):
    src = tmp_path / "in.csv"
    src.write_bytes(content)
    result = _gateway("filter", str(src), "-o", str(tmp_path / "out.csv"))
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_gateway_filter_reads_a_bom_and_refuses_a_huge_line(tmp_path):
    src = tmp_path / "bom.csv"
    src.write_bytes(b"\xef\xbb\xbf" + (HEADER + "\n" + ROW.format(t=0) + ROW.format(t=0.01)).encode())
    result = _gateway("filter", str(src), "-o", str(tmp_path / "out.csv"))
    assert result.returncode == 0, result.stderr
    assert len((tmp_path / "out.csv").read_text().splitlines()) == 3
    huge = tmp_path / "huge.csv"
    _sparse(huge, (HEADER + "\n" + ROW.format(t=0)).encode())
    result = _gateway("filter", str(huge), "-o", str(tmp_path / "out2.csv"))
    assert result.returncode == 2 and "huge.csv:3: line longer than 4096 bytes" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_recording_that_cannot_write_its_header_is_a_recording_error():
    with pytest.raises(RecordingError, match="/dev/full: cannot write"):
        CsvRecorder("/dev/full", overwrite=True)


# ---------------------------------------------------------------- finding 4: calibration files

def _cal_file(tmp_path, **fields):
    from gateway.calibration import store
    path = tmp_path / "cal.json"
    path.write_text(json.dumps({"version": 1, "device": "x", **fields}))
    return lambda: store.load(path)


def test_a_deeply_nested_calibration_file_is_a_one_line_error(tmp_path):
    from gateway.calibration import CalibrationError, store
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(CalibrationError) as info:
        store.load(path)
    assert "deep.json" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("fields, field", [
    ({"gyro_offset_radps": [1e200, 0, 0]}, "gyro_offset_radps"),
    ({"gyro_offset_radps": [40.0, 0, 0]}, "gyro_offset_radps"),
    ({"accel": {"offset_mps2": [200.0, 0, 0], "scale": [1, 1, 1]}}, "accel.offset_mps2"),
    ({"accel": {"offset_mps2": [0, 0, 0], "scale": [1e-5, 1, 1]}}, "accel.scale"),
    ({"accel": {"offset_mps2": [0, 0, 0], "scale": [1e200, 1, 1]}}, "accel.scale"),
    ({"accel": {"offset_mps2": [0, 0, 0], "matrix": [[1e6, 0, 0], [0, 1e-6, 0], [0, 0, 1]]}}, "accel.matrix"),
    ({"mag": {"hard_iron_uT": [1e200, 0, 0], "soft_iron": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}}, "mag.hard_iron_uT"),
    ({"mag": {"hard_iron_uT": [0, 0, 0], "soft_iron": [[1e3, 0, 0], [0, 1e-3, 0], [0, 0, 1]]}}, "mag.soft_iron"),
    ({"mag": {"hard_iron_uT": [0, 0, 0], "soft_iron": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "field_uT": -5}},
     "mag.field_uT"),
])
def test_an_implausible_calibration_value_is_refused_naming_the_field(tmp_path, fields, field):
    from gateway.calibration import CalibrationError
    with pytest.raises(CalibrationError, match=field) as info:
        _cal_file(tmp_path, **fields)()
    assert "\n" not in str(info.value)


def test_a_calibration_file_with_nan_is_refused(tmp_path):
    from gateway.calibration import CalibrationError, store
    path = tmp_path / "nan.json"
    path.write_text('{"version": 1, "device": "x", "gyro_offset_radps": [NaN, 0, 0]}')
    with pytest.raises(CalibrationError, match="nan.json"):
        store.load(path)


def test_a_plausible_calibration_still_loads(tmp_path):
    cal = _cal_file(tmp_path, gyro_offset_radps=[0.05, -0.02, 0.01],
                    accel={"offset_mps2": [0.2, -0.1, 0.3], "scale": [1.01, 0.99, 1.02]},
                    mag={"hard_iron_uT": [30.0, -12.0, 40.0], "soft_iron": [[1.05, 0.02, 0], [0.02, 0.97, 0],
                                                                             [0, 0, 0.98]], "field_uT": 48.0})()
    assert cal.parts == ["gyro", "accel", "mag"]
