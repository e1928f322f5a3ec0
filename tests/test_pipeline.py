"""Pipeline (gateway/pipeline.py): sample -> calibration -> filter -> tare -> wire message, and what it records."""

from __future__ import annotations

import json
import math

import pytest

from gateway import quaternion as Q
from gateway.calibration.apply import Calibration
from gateway.filters import make_filter
from gateway.pipeline import Pipeline
from gateway.sample import ImuSample

TURNED = Q.from_euler_deg(10.0, -20.0, 30.0)


class FixedFilter:
    """A filter that answers `q` and remembers what it was given."""

    def __init__(self, q=TURNED, mode="9D") -> None:
        self.q, self.mode, self.seen = q, mode, []

    def update(self, t_s, gyro_radps, accel_mps2, mag_uT=None):
        self.seen.append((t_s, gyro_radps, accel_mps2, mag_uT))
        return self.q

    def health_flags(self):
        return {"mode": self.mode}


class ListRecorder:
    def __init__(self) -> None:
        self.rows = []

    def write(self, sample, q, message=None):
        self.rows.append((sample, q))


def raw(t=0.0, accel=(0.0, 0.0, 9.81), gyro=(0.01, 0.02, 0.03), mag=(20.0, 0.0, -40.0), seq=None):
    return ImuSample(t_s=t, accel_mps2=accel, gyro_radps=gyro, mag_uT=mag, seq=seq)


def wire_q(m, key="q"):
    return (m[key]["w"], m[key]["x"], m[key]["y"], m[key]["z"])


def test_a_raw_sample_runs_the_filter_and_becomes_one_message():
    f = FixedFilter()
    p = Pipeline(f)
    m = p.process(raw(t=0.25), rx=1700000000.5)
    assert f.seen == [(0.25, (0.01, 0.02, 0.03), (0.0, 0.0, 9.81), (20.0, 0.0, -40.0))]
    assert m["type"] == "sample" and m["seq"] == 0 and m["t"] == 0.25 and m["rx"] == 1700000000.5
    assert wire_q(m) == pytest.approx(TURNED, abs=1e-6)
    assert (m["euler_deg"]["roll"], m["euler_deg"]["pitch"], m["euler_deg"]["yaw"]) == pytest.approx((10, -20, 30), abs=1e-3)
    assert m["accel_mps2"] == [0.0, 0.0, 9.81] and m["gyro_radps"] == [0.01, 0.02, 0.03] and m["mag_uT"] == [20, 0, -40]
    assert m["health"] == {"mode": "9D", "pushed": False} and "q2" not in m
    assert p.process(raw(t=0.26), rx=0.0)["seq"] == 1 and p.samples == 2 and p.q == TURNED
    json.dumps(m, allow_nan=False)


def test_the_source_seq_is_kept_and_counting_goes_on_from_it():
    p = Pipeline(FixedFilter())
    assert p.process(raw(seq=41), 0.0)["seq"] == 41
    assert p.process(raw(), 0.0)["seq"] == 42  # a sample without one continues
    assert p.next_seq == 43


def test_no_nan_ever_reaches_the_message():
    p = Pipeline(FixedFilter())
    p.process(raw(t=1.5), 0.0)
    m = p.process(raw(t=math.nan, mag=(math.inf, 0.0, 0.0), gyro=(math.nan, 0.0, 0.0)), 0.0)
    assert m["t"] == 1.5  # the last finite time
    assert m["mag_uT"] is None and m["gyro_radps"] is None
    json.dumps(m, allow_nan=False)
    assert p.process(raw(mag=None), 0.0)["mag_uT"] is None


def test_fused_quaternions_pass_through_without_a_filter():
    f = FixedFilter()
    p = Pipeline(f)
    m = p.process(ImuSample(t_s=0.0, quat=tuple(2.0 * v for v in TURNED)), 0.0)  # normalized on the way
    assert f.seen == []  # no filter ran
    assert wire_q(m) == pytest.approx(TURNED, abs=1e-6)
    assert m["accel_mps2"] is None and m["health"] is None
    m = p.process(ImuSample(t_s=0.01, quat=(0.0, 0.0, 0.0, 0.0)), 0.0)  # unusable: the last one holds
    assert wire_q(m) == pytest.approx(TURNED, abs=1e-6)


def test_accelerometer_alone_gives_the_tilt_and_nothing_usable_holds_the_last():
    p = Pipeline(FixedFilter())
    tilt = Q.from_euler_deg(0.0, 30.0, 0.0)
    up_in_sensor = Q.rotate_inverse(tilt, (0.0, 0.0, 9.81))
    m = p.process(ImuSample(t_s=0.0, accel_mps2=up_in_sensor), 0.0)  # no gyro (not found)
    assert m["euler_deg"]["pitch"] == pytest.approx(30.0, abs=1e-3) and m["euler_deg"]["yaw"] == 0.0
    m = p.process(ImuSample(t_s=0.01, accel_mps2=(0.0, 0.0, 0.0)), 0.0)
    assert m["euler_deg"]["pitch"] == pytest.approx(30.0, abs=1e-3)


def test_tare_zeroes_the_heading_from_the_next_sample_and_untare_undoes_it():
    p = Pipeline(FixedFilter())
    p.process(raw(), 0.0)
    assert p.tare() == pytest.approx(30.0, abs=1e-9) and p.tare_yaw_deg == pytest.approx(30.0)
    m = p.process(raw(), 0.0)
    assert m["euler_deg"]["yaw"] == pytest.approx(0.0, abs=1e-3)
    assert (m["euler_deg"]["roll"], m["euler_deg"]["pitch"]) == pytest.approx((10.0, -20.0), abs=1e-3)  # tilt kept
    assert p.q == TURNED  # the untared orientation is what tare measures from
    p.untare()
    assert p.process(raw(), 0.0)["euler_deg"]["yaw"] == pytest.approx(30.0, abs=1e-3)


def test_a_compare_filter_runs_on_the_same_samples():
    p = Pipeline(FixedFilter())
    p.compare_filter = FixedFilter(q=Q.multiply(Q.yaw_rotation(math.radians(12.0)), TURNED), mode="6D")
    m = p.process(raw(), 0.0)
    assert m["angle_deg"] == pytest.approx(12.0, abs=1e-3) and m["health2"] == {"mode": "6D", "pushed": False}
    assert p.compare_filter.seen == p.filter.seen
    p.set_compare(None)
    assert "q2" not in p.process(raw(), 0.0)
    p.set_compare("gyro")
    assert "q2" in p.process(raw(), 0.0)
    p.set_filter("complementary")
    assert p.filter.name == "complementary"


def test_calibration_comes_first_and_the_recording_keeps_the_raw_sample():
    f = FixedFilter()
    rec = ListRecorder()
    cal = Calibration(device="t", gyro_offset_radps=(0.01, 0.02, 0.03), heading_offset_deg=-30.0)
    observed = []
    p = Pipeline(f, recorder=rec, calibration=cal)
    p.observers.append(observed.append)
    sample = raw()
    m = p.process(sample, 0.0)
    assert f.seen[0][1] == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)  # the filter got the corrected gyro
    assert m["gyro_radps"] == [0.0, 0.0, 0.0]
    assert m["euler_deg"]["yaw"] == pytest.approx(0.0, abs=1e-3)  # the heading offset, after the filter
    assert observed == [sample]
    assert rec.rows[0][0] is sample and rec.rows[0][1] == pytest.approx(Q.multiply(Q.yaw_rotation(math.radians(-30)), TURNED))


def test_with_a_real_filter_the_board_at_rest_stays_level():
    p = Pipeline(make_filter("complementary"))
    for i in range(200):
        m = p.process(raw(t=i / 100, gyro=(0.0, 0.0, 0.0), mag=None), 0.0)
    assert abs(m["euler_deg"]["roll"]) < 0.1 and abs(m["euler_deg"]["pitch"]) < 0.1
    assert m["health"]["mode"] == "6D"
