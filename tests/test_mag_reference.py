"""The local field known beforehand (a magnetometer calibration's norm and dip, or the simulator's own
field) lets a filter trust its heading at rest; without one, VQF waits for the board to turn. And the
gateway's own reading of a push (the accelerometer norm off g), whatever the filter does."""

import pytest

from gateway.accel_norm import AccelNormWatch
from gateway.calibration.apply import Calibration
from gateway.filters import make_filter
from gateway.pipeline import Pipeline
from gateway.sources.simulated import SimulatorSource, simulator_for

RATE_HZ = 100.0


def headings(f, scenario="rest", seconds=6.0):
    out = []
    for i, s in enumerate(simulator_for(scenario, RATE_HZ).samples(seconds)):
        f.update(s.t_s, s.gyro_radps, s.accel_mps2, s.mag_uT)
        out.append(f.health_state().heading)
    return out


def test_vqf_at_rest_trusts_its_heading_at_once_with_a_reference_and_never_without():
    src = SimulatorSource("rest", RATE_HZ)
    ref = src.mag_reference()
    assert ref == (50.0, 60.0)
    plain = make_filter("vqf")
    assert set(headings(plain)[int(0.2 * RATE_HZ):]) == {"settling"}  # at rest VQF never gets a reference
    given = make_filter("vqf")
    assert given.set_mag_reference(*ref) is True
    h = headings(given)[int(1.0 * RATE_HZ):]  # (its first half second: VQF's own tilt still settles)
    assert h == ["ok"] * len(h), h[:40]
    assert given._vqf.getMagRefNorm() == pytest.approx(50.0, rel=0.01)  # (VQF refines it)


def test_a_wrong_reference_reads_as_a_disturbance_not_as_trust():
    f = make_filter("vqf")
    f.set_mag_reference(25.0, 20.0)  # another place's field
    assert headings(f)[-1] == "disturbed"


def test_the_reference_survives_a_reset_and_bad_ones_are_refused():
    f = make_filter("complementary")
    assert f.set_mag_reference(50.0, 60.0) is True
    f._recover("test")
    assert f.mag_reference == (50.0, 60.0) and f._mag_ref is not None
    assert make_filter("fusion").set_mag_reference(50.0, 60.0) is False  # Fusion has no such reference
    for bad in ((0.0, 60.0), (50.0, 91.0), (float("nan"), 0.0)):
        with pytest.raises(ValueError, match="magnetic reference"):
            f.set_mag_reference(*bad)


def test_the_calibration_scenario_and_a_calibration_without_dip_give_no_reference():
    assert SimulatorSource("calibrate", RATE_HZ).mag_reference() is None  # its readings have iron in them
    p = Pipeline(make_filter("vqf"))
    p.set_source_mag_reference((50.0, 60.0))
    assert p.filter.mag_reference == (50.0, 60.0) and p.mag_reference_origin() == "source"
    cal = Calibration(device="x", mag_hard_iron_uT=(1.0, 2.0, 3.0), mag_field_uT=48.0)
    p.set_calibration(cal)
    assert p.mag_reference() is None and p.mag_reference_origin() is None  # a calibrated field, dip unknown
    cal.mag_dip_deg = 64.0
    p.set_calibration(cal)
    assert p.mag_reference() == (48.0, 64.0) and p.mag_reference_origin() == "calibration"
    assert p.filter.mag_reference == (48.0, 64.0)
    p.set_filter("complementary")
    p.set_compare("vqf")
    assert p.filter.mag_reference == p.compare_filter.mag_reference == (48.0, 64.0)
    back = Calibration.from_json(cal.to_json())
    assert back.mag_dip_deg == 64.0


def test_pushes_are_told_by_the_norm_whatever_the_filter_and_rest_is_not():
    watch = AccelNormWatch()
    rest = [watch.update(s.t_s, s.accel_mps2) for s in simulator_for("rest", RATE_HZ).samples(10.0)]
    assert not any(rest)
    p = Pipeline(make_filter("vqf"))  # VQF never rejects a reading: the push shows all the same
    flags = [p.process(s, 0.0)["health"]["pushed"] for s in simulator_for("bumps", 400.0).samples(20.0)]
    runs = sum(1 for a, b in zip(flags, flags[1:]) if b and not a)
    assert runs >= 4, runs  # a push every 1-4 s
    assert sum(flags) / len(flags) < 0.2
    assert AccelNormWatch().update(0.0, None) is None
    assert AccelNormWatch().update(0.0, (float("nan"), 0.0, 9.8)) is None


def test_a_steady_offset_is_learned_not_reported_as_a_push():
    watch = AccelNormWatch()
    flags = [watch.update(i / RATE_HZ, (0.0, 0.0, 10.5)) for i in range(int(30 * RATE_HZ))]
    assert flags[0] is True and not any(flags[-int(10 * RATE_HZ):])
