"""Each filter's health (gateway/filters/base.py FilterHealth) says what is true on the simulator:
the heading settling is not a disturbance, a disturbance is one, accelerometer spikes are rejected by
the filters that gate, rest is rest; and the magnetometer hold rule (MagHold) is one rule for all."""

import math

import numpy as np
import pytest

from gateway.filters import make_filter
from gateway.filters.base import HEADING_STATES, MagHold
from gateway.pipeline import Pipeline
from gateway.sample import ImuSample
from gateway.sources.simulator import quat_rotate_inverse, simulate

FUSING = ("vqf", "complementary", "fusion")  # the filters that use a magnetometer


def run(name, chunk, mag_uT=None, every=1, **params):
    """The filter's health flags after each sample (every `every`-th), as a list of wire dicts."""
    f = make_filter(name)
    if params:
        f = type(f)(f.Params(**params))
    mag = chunk.mag_uT if mag_uT is None else mag_uT
    out = []
    for i, (t, g, a, m) in enumerate(zip(chunk.t_s.tolist(), chunk.gyro_radps.tolist(),
                                         chunk.accel_mps2.tolist(), mag.tolist())):
        f.update(t, tuple(g), tuple(a), tuple(m))
        if i % every == 0:
            out.append(f.health_flags())
    return out


@pytest.fixture(scope="module")
def rest_100s():
    return simulate("rest", duration_s=100.0, rate_hz=100.0, seed=1)


@pytest.fixture(scope="module")
def motion_60s():
    return simulate("motion", duration_s=60.0, rate_hz=100.0, seed=1)


@pytest.fixture(scope="module")
def bumps_400hz():
    return simulate("bumps", duration_s=30.0, rate_hz=400.0, seed=1)


def test_the_wire_form_keeps_the_old_fields_and_adds_heading_and_warming_up():
    for name in ("vqf", "complementary", "fusion", "gyro"):
        h = make_filter(name).health_flags()
        assert set(h) == {"mode", "heading", "accel_rejected", "mag_disturbed", "at_rest", "warming_up"}
        assert h["heading"] in HEADING_STATES and h["mode"] in ("9D", "6D", "gyro")
    assert make_filter("gyro").health_flags() == {
        "mode": "gyro", "heading": "none", "accel_rejected": None, "mag_disturbed": False, "at_rest": None,
        "warming_up": False}


@pytest.mark.parametrize("name", FUSING)
def test_a_board_at_rest_in_a_steady_field_is_never_magnetically_disturbed(name, rest_100s):
    flags = run(name, rest_100s, every=10)
    assert not any(h["mag_disturbed"] for h in flags)
    assert all(h["heading"] != "disturbed" for h in flags)
    assert flags[-1]["mode"] == "9D"  # at 99.9 s: the magnetometer takes part


def test_vqf_at_rest_is_settling_until_it_has_turned_then_ok(rest_100s, motion_60s):
    # VQF learns its field reference only while the gyro turns faster than 20 deg/s (magNewMinGyr)
    at_rest = run("vqf", rest_100s, every=100)
    assert [h["heading"] for h in at_rest[5:]] == ["settling"] * (len(at_rest) - 5)
    moving = run("vqf", motion_60s, every=100)
    headings = [h["heading"] for h in moving]
    assert headings[4] == "settling"
    first_ok = headings.index("ok")
    assert 5 < first_ok < 40 and set(headings[first_ok:]) == {"ok"}  # a steady field stays ok


def disturbed_field(chunk, start_s, stop_s, offset_world_uT=(40.0, 0.0, 0.0)):
    """The chunk's magnetometer with a magnet nearby from start_s to stop_s: a world-fixed extra field
    (40 uT east: the heading it reads is ~58 deg off, the norm ~25 % more)."""
    mag = chunk.mag_uT.copy()
    on = (chunk.t_s >= start_s) & (chunk.t_s < stop_s)
    extra = quat_rotate_inverse(chunk.quat_true[on], np.array(offset_world_uT))
    mag[on] += extra
    return mag, on


@pytest.mark.parametrize("name", FUSING)
def test_a_magnetic_disturbance_is_reported_while_it_lasts(name, motion_60s):
    mag, on = disturbed_field(motion_60s, 40.0, 45.0)
    flags = run(name, motion_60s, mag_uT=mag)
    before = flags[3900]  # 39 s: the reference is known (VQF learned it while turning)
    assert before["heading"] == "ok" and not before["mag_disturbed"]
    during = [h["heading"] for h, d in zip(flags, on) if d]
    assert during.count("disturbed") > 0.6 * len(during)
    assert flags[int(44.9 * 100)]["mag_disturbed"] and flags[int(44.9 * 100)]["mode"] == "6D"
    assert flags[-1]["heading"] == "ok"  # 15 s after it went away


def test_accelerometer_spikes_are_rejected_by_the_filters_that_gate(bumps_400hz):
    c = bumps_400hz
    pushed = np.linalg.norm(c.lin_accel_mps2, axis=1) > 1.0
    fusion = run("fusion", c)
    rejected = np.array([h["accel_rejected"] for h in fusion])
    assert rejected.sum() > 100  # Fusion's accelerometer_ignored (10 deg from the estimated gravity)
    # each rejection belongs to a push (the estimate lags a push by a little: 0.3 s of slack)
    near_push = np.convolve(pushed, np.ones(120), mode="full")[:len(pushed)] > 0
    assert rejected[near_push].sum() > 0.95 * rejected.sum()
    gated = run("complementary", c, accel_norm_tolerance_mps2=1.0)
    assert sum(bool(h["accel_rejected"]) for h in gated) > 100


def test_filters_that_never_gate_the_accelerometer_say_so_instead_of_false(bumps_400hz):
    head = simulate("bumps", duration_s=2.0, rate_hz=400.0, seed=1)
    # VQF low-pass filters the accelerometer (it has no rejection); the complementary filter's gating
    # is off by default: "not rejected" would be a claim neither can make
    for name in ("vqf", "complementary"):
        assert {h["accel_rejected"] for h in run(name, head)} == {None}


@pytest.mark.parametrize("name", ("vqf", "complementary"))
def test_rest_is_reported_at_rest_and_only_when_still(name, rest_100s, bumps_400hz):
    flags = run(name, rest_100s, every=10)
    assert all(h["at_rest"] for h in flags[30:])  # from 3 s on
    c = bumps_400hz
    at_rest = np.array([h["at_rest"] for h in run(name, c)])
    assert at_rest.any()
    # the rest flag is raised only after the board has really been still (truth) for a while, and
    # drops within 0.25 s (100 samples; measured: VQF 0.07 s, the complementary filter 0.17 s) of the next push or move
    still_for = np.zeros(len(c.t_s))
    for i in range(1, len(still_for)):
        still_for[i] = still_for[i - 1] + 1 / 400 if c.at_rest[i] else 0.0
    onsets = np.flatnonzero(at_rest[1:] & ~at_rest[:-1]) + 1
    assert len(onsets) and (still_for[onsets] > 0.5).all()
    recently_still = np.array([still_for[max(0, i - 100):i + 1].max() for i in range(len(still_for))])
    assert (recently_still[at_rest] > 0.5).all()


def test_fusion_has_no_rest_detector_and_says_so(rest_100s):
    assert {h["at_rest"] for h in run("fusion", rest_100s, every=100)} == {None}


@pytest.mark.parametrize("name, startup_s", [("vqf", 3.0), ("complementary", 1.0), ("fusion", 3.0)])
def test_warming_up_is_the_start_up_phase(name, startup_s, motion_60s):
    flags = run(name, motion_60s)
    warming = [h["warming_up"] for h in flags]
    n = int(round(startup_s * 100))
    assert all(warming[1:n - 1]) and not any(warming[n + 1:])


def test_the_gyro_filter_never_warms_up_and_reports_no_flags(rest_100s):
    assert {tuple(sorted(h.items())) for h in run("gyro", rest_100s, every=500)} == {
        tuple(sorted({"mode": "gyro", "heading": "none", "accel_rejected": None, "mag_disturbed": False,
                      "at_rest": None, "warming_up": False}.items()))}


# --------------------------------------------------------------------------- the magnetometer hold


def test_mag_hold_keeps_a_reading_for_hold_s_and_refuses_non_readings():
    h = MagHold(0.5)
    assert h.held(0.0) is None and not h.recent(0.0)
    assert h.offer(1.0, (20.0, 0.0, -40.0))
    assert h.held(1.0) == (20.0, 0.0, -40.0) and h.held(1.5) == (20.0, 0.0, -40.0)
    assert h.held(1.51) is None and h.held(0.9) is None  # too old; from the future (the clock went back)
    for bad in (None, (0.0, 0.0, 0.0), (math.nan, 1.0, 1.0), (math.inf, 1.0, 1.0), (1e31, 1.0, 1.0)):
        assert not h.offer(2.0, bad)
    assert h.t_s == 1.0  # the last good one stays


@pytest.mark.parametrize("name", FUSING)
def test_every_filter_holds_the_magnetometer_the_same_way(name, motion_60s):
    c = motion_60s
    f = make_filter(name)

    def feed(lo, hi, mag):
        for i in range(lo, hi):
            f.update(float(c.t_s[i]), tuple(c.gyro_radps[i]), tuple(c.accel_mps2[i]),
                     tuple(c.mag_uT[i]) if mag else None)
        return f.health_flags()["heading"]

    assert feed(0, 3000, True) == "ok" or name == "vqf"
    assert feed(3000, 3049, False) != "none"  # 0.49 s without a new reading: held
    assert feed(3049, 3060, False) == "none"  # > 0.5 s: 6D
    assert feed(3060, 3100, True) != "none"


def test_vqf_batch_and_per_sample_agree_on_the_status(motion_60s):
    c = motion_60s
    per_sample = make_filter("vqf")
    for i in range(len(c.t_s)):
        per_sample.update(float(c.t_s[i]), tuple(c.gyro_radps[i]), tuple(c.accel_mps2[i]), tuple(c.mag_uT[i]))
    batch = make_filter("vqf")
    batch.run_batch(c.t_s, c.gyro_radps, c.accel_mps2, c.mag_uT)
    assert batch.health_flags() == per_sample.health_flags()


# --------------------------------------------------------------------------- in the message


def test_a_sample_message_carries_both_filters_flags_while_comparing(rest_100s):
    p = Pipeline(make_filter("vqf"))
    p.set_compare("gyro")
    c = rest_100s
    msg = None
    for i in range(300):
        msg = p.process(ImuSample(t_s=float(c.t_s[i]), accel_mps2=tuple(c.accel_mps2[i]),
                                  gyro_radps=tuple(c.gyro_radps[i]), mag_uT=tuple(c.mag_uT[i]), seq=i), rx=0.0)
    assert msg["health"]["heading"] == "settling" and msg["health"]["at_rest"] is True
    assert msg["health2"]["mode"] == "gyro"
    p.set_compare(None)
    msg = p.process(ImuSample(t_s=3.0, accel_mps2=(0.0, 0.0, 9.8), gyro_radps=(0.0, 0.0, 0.0), seq=300), rx=0.0)
    assert "health2" not in msg
