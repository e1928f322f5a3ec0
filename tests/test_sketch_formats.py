"""Calibration in the sketches' forms (Adafruit_Sensor_Calibration, MotionCal): the same correction,
round trips, what each form reads back, and malformed imports as one line."""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys

import pytest

from gateway.cli.calibrate import run_calibrate
from gateway.calibration import store
from gateway.calibration.apply import Calibration
from gateway.calibration.errors import CalibrationError
from gateway.calibration.sketch_formats import (crc16, export_text, from_calibration, import_bytes, motioncal_packet,
                                                to_calibration)
from gateway.sample import ImuSample

from conftest import ROOT, timeout_s

SOFT = ((0.965, 0.018, 0.010), (0.018, 0.960, 0.003), (0.010, 0.003, 1.080))


def full_calibration(**kw) -> Calibration:
    args = dict(device="board-1", gyro_offset_radps=(0.0123, -0.00456, 0.0789),
                accel_offset_mps2=(0.0712, -0.1034, 0.2311), accel_scale=(1.0, 1.0, 1.0),
                mag_hard_iron_uT=(-3.3512, -0.7423, -40.7931), mag_soft_iron=SOFT, mag_field_uT=45.123)
    args.update(kw)
    return Calibration(**args)


def close(a, b, tol=1e-6):
    if isinstance(a, (int, float)):
        return math.isclose(a, b, rel_tol=tol, abs_tol=tol)
    return all(close(x, y, tol) for x, y in zip(a, b, strict=True))


def adafruit_calibrate(values: dict, sample: ImuSample) -> ImuSample:
    """Adafruit_Sensor_Calibration::calibrate() on the exported fields."""
    h, w = values["mag_hardiron"], values["mag_softiron"]
    mx, my, mz = (m - o for m, o in zip(sample.mag_uT, h))
    mag = tuple(mx * w[3 * i] + my * w[3 * i + 1] + mz * w[3 * i + 2] for i in range(3))
    gyro = tuple(g - z for g, z in zip(sample.gyro_radps, values["gyro_zerorate"]))
    accel = tuple(a - z for a, z in zip(sample.accel_mps2, values["accel_zerog"]))
    return ImuSample(sample.t_s, accel, gyro, mag)


def statements(text: str) -> dict:
    """What a C compiler would set from the exported `cal.NAME[i] = V;` lines (parsed here, not by the module)."""
    out: dict = {}
    for line in text.splitlines():
        line = line.split("//")[0].strip()
        if line.startswith("cal."):
            lhs, rhs = line[4:].rstrip(";").split("=")
            name, _, index = lhs.strip().rstrip("]").partition("[")
            if index:
                out.setdefault(name, {})[int(index)] = float(rhs)
            else:
                out[name] = float(rhs)
    return {k: [v[i] for i in sorted(v)] if isinstance(v, dict) else v for k, v in out.items()}


def test_the_exported_adafruit_fields_correct_a_sample_as_our_calibration_does():
    cal = full_calibration()
    values = statements(export_text(cal, "adafruit"))
    assert set(values) == {"mag_hardiron", "mag_softiron", "mag_field", "gyro_zerorate", "accel_zerog"}
    sample = ImuSample(1.0, (0.3, -0.2, 9.9), (0.1, 0.2, -0.3), (20.0, -5.0, -41.0))
    ours, theirs = cal.apply(sample), adafruit_calibrate(values, sample)
    for a, b in ((ours.accel_mps2, theirs.accel_mps2), (ours.gyro_radps, theirs.gyro_radps),
                 (ours.mag_uT, theirs.mag_uT)):
        assert close(a, b, 1e-6)


@pytest.mark.parametrize("fmt", ["adafruit", "motioncal"])
def test_export_then_import_gives_the_calibration_back(fmt):
    cal = full_calibration()
    back = to_calibration(import_bytes(export_text(cal, fmt).encode(), fmt), Calibration(device="board-1"))
    assert close(back.gyro_offset_radps, cal.gyro_offset_radps)
    assert close(back.mag_hard_iron_uT, cal.mag_hard_iron_uT) and close(back.mag_soft_iron, cal.mag_soft_iron)
    assert close(back.mag_field_uT, cal.mag_field_uT)
    if fmt == "adafruit":
        assert close(back.accel_offset_mps2, cal.accel_offset_mps2)
    else:  # those sketches have no accelerometer field: the export says so, the import has none
        assert "not carried over" in export_text(cal, fmt) and back.accel_offset_mps2 is None


def test_motioncal_gyro_offsets_are_added_in_those_sketches_so_they_carry_the_opposite_sign():
    text = export_text(full_calibration(), "motioncal")
    line = next(line for line in text.splitlines() if line.startswith("float gyro_zero_offsets"))
    assert "-0.0123F" in line and "0.00456F" in line
    assert "float mag_field_strength        = 45.123F;" in text


def test_what_a_form_cannot_hold_is_said_on_export():
    cal = full_calibration(accel_scale=(1.01, 0.99, 1.005), alignment="+y-x+z")
    text = export_text(cal, "adafruit")
    assert "not carried over" in text and "scale 1.01000 0.99000 1.00500" in text and "+y-x+z" in text
    with pytest.raises(CalibrationError, match="nothing|no gyro"):
        export_text(Calibration(device="empty"), "adafruit")


def test_the_whole_write_sketch_pasted_with_its_comments_is_read():
    pasted = b"""
  // in uTesla
  cal.mag_hardiron[0] = -3.35;
  cal.mag_hardiron[1] = -0.74;
  cal.mag_hardiron[2] = -40.79;
  // cal.mag_hardiron[2] = 99.0;   an old value, commented out
  /* cal.gyro_zerorate[0] = 5.0; */
  cal.mag_softiron[0] = 0.965; cal.mag_softiron[1] = 0.018; cal.mag_softiron[2] = 0.010;
  cal.mag_softiron[3] = 0.018; cal.mag_softiron[4] = 0.960; cal.mag_softiron[5] = 0.003;
  cal.mag_softiron[6] = 0.010; cal.mag_softiron[7] = 0.003; cal.mag_softiron[8] = 1.080;
  cal.mag_field = 45.00F; // approximate value for locations along the equator
  cal.gyro_zerorate[0] = 0.05;
  cal.gyro_zerorate[1] = -0.01;
  cal.gyro_zerorate[2] = -0.01;
  if (! cal.saveCalibration()) {
"""
    sc = import_bytes(pasted, "adafruit")
    assert sc.mag_hardiron_uT == (-3.35, -0.74, -40.79) and sc.mag_softiron == SOFT and sc.mag_field_uT == 45.0
    assert sc.gyro_zerorate_radps == (0.05, -0.01, -0.01) and sc.accel_zerog_mps2 is None


def test_the_cal_lines_the_calibration_sketch_prints_are_read():
    printed = (b"Raw:-23,-412,8170,1,-3,7,213,-32,-402\r\n"
               b"Cal1:0.071,-0.103,0.231,0.012,-0.005,0.079,-3.351,-0.742,-40.793,45.123\r\n"
               b"Cal2:0.9650,0.0180,0.0100,0.0180,0.9600,0.0030,0.0100,0.0030,1.0800\r\n")
    sc = import_bytes(printed, "adafruit")
    assert sc.accel_zerog_mps2 == (0.071, -0.103, 0.231) and sc.gyro_zerorate_radps == (0.012, -0.005, 0.079)
    assert sc.mag_hardiron_uT == (-3.351, -0.742, -40.793) and sc.mag_field_uT == 45.123 and sc.mag_softiron == SOFT
    # the sketch's defaults (nothing calibrated yet) are no calibration
    with pytest.raises(CalibrationError, match="defaults"):
        import_bytes(b"Cal1:0.000,0.000,0.000,0.000,0.000,0.000,0.000,0.000,0.000,0.000\r\n"
                     b"Cal2:1.0000,0.0000,0.0000,0.0000,1.0000,0.0000,0.0000,0.0000,1.0000\r\n", "adafruit")


def test_motioncal_console_print_and_its_packet_are_read():
    printed = (b"OnSendCal\nMagnetic Calibration:   (3.2% fit error)\n"
               b"     -3.35    0.965  0.018  0.010\n"
               b"     -0.74    0.018  0.960  0.003\n"
               b"    -40.79    0.010  0.003  1.080\n")
    sc = import_bytes(printed, "motioncal")
    assert sc.mag_hardiron_uT == (-3.35, -0.74, -40.79) and sc.mag_softiron == SOFT and sc.gyro_zerorate_radps is None
    packet = motioncal_packet(from_calibration(full_calibration()))
    assert len(packet) == 68 and packet[:2] == b"uT" and crc16(packet) == 0
    back = import_bytes(packet, "motioncal")
    assert close(back.mag_softiron, SOFT) and close(back.gyro_zerorate_radps, (0.0123, -0.00456, 0.0789))
    assert close(back.accel_zerog_mps2, (0.0712, -0.1034, 0.2311)) and close(back.mag_field_uT, 45.123, 1e-6)
    damaged = packet[:20] + bytes([packet[20] ^ 0x10]) + packet[21:]
    with pytest.raises(CalibrationError, match="CRC"):
        import_bytes(damaged, "motioncal")


@pytest.mark.parametrize("fmt, text, problem", [
    ("adafruit", b"cal.mag_hardiron[0] = 1.0;\ncal.mag_hardiron[2] = 2.0;\n", "[1] is missing"),
    ("adafruit", b"cal.mag_hardiron[0] = 1; cal.mag_hardiron[1] = 1; cal.mag_hardiron[2] = 9000;", "full scale"),
    ("adafruit", b"cal.gyro_zerorate[0] = 1e999; cal.gyro_zerorate[1] = 0; cal.gyro_zerorate[2] = 0;", "finite"),
    ("adafruit", b"cal.mag_hardirn[0] = 1.0;", "not a field"),
    ("adafruit", b"hello", "no `cal.NAME"),
    ("adafruit", b"\xff\xfe\x00", "not text"),
    ("motioncal", b"float mag_offsets[3] = { 1.0F, 2.0F };", "needs 3 numbers"),
    ("motioncal", b"float mag_offsets[3] = {1,2,3};\nfloat mag_softiron_matrix[3][3] = "
                  b"{{0,0,0},{0,0,0},{0,0,0}};", "singular"),
    ("motioncal", b"Magnetic Calibration: (1% fit error)\n 1 2 3\n", "three rows"),
])
def test_a_malformed_import_is_one_calibration_error(fmt, text, problem):
    with pytest.raises(CalibrationError) as info:
        to_calibration(import_bytes(text, fmt), Calibration(device="x"))
    assert problem in str(info.value) and "\n" not in str(info.value)


@pytest.fixture
def config_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path / "config"))
    return tmp_path / "config" / "calibration"


def test_import_keeps_the_parts_the_form_does_not_carry_and_export_prints_it(config_dir, tmp_path, capsys):
    base = full_calibration(accel_scale=(1.01, 0.99, 1.005), alignment="+y-x+z", heading_offset_deg=10.0)
    store.save(base, directory=config_dir)
    pasted = tmp_path / "motioncal.txt"
    pasted.write_text("float mag_offsets[3] = { 8.56F, -15.10F, 33.42F };\n"
                      "float mag_softiron_matrix[3][3] = { {  0.962,  0.009,  0.001 },\n"
                      "                                    {  0.009,  0.993, -0.035 },\n"
                      "                                    {  0.001, -0.035,  1.049 } };\n"
                      "float mag_field_strength        = 46.75F;\n")
    assert run_calibrate(["--import", "motioncal", str(pasted), "--device", "board-1", "--export", "adafruit"]) == 0
    out, err = capsys.readouterr()
    assert "imported from" in out and "cal.mag_hardiron[0] = 8.56;" in out and err == ""
    saved = store.load(config_dir / "board-1.json")
    assert saved.mag_hard_iron_uT == (8.56, -15.10, 33.42) and saved.mag_field_uT == 46.75
    assert saved.accel_scale == (1.01, 0.99, 1.005) and saved.gyro_offset_radps == base.gyro_offset_radps
    assert saved.alignment == "+y-x+z" and saved.heading_offset_deg == 10.0
    assert (config_dir / "board-1.json.1").exists()
    assert run_calibrate(["--show", "board-1", "--export", "motioncal"]) == 0
    assert "float mag_offsets[3]            = { 8.56F, -15.1F, 33.42F };" in capsys.readouterr().out


def test_import_from_stdin_and_a_malformed_one_is_one_line_with_nothing_saved(config_dir, monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(
        b"Cal1:0.071,-0.103,0.231,0.012,-0.005,0.079,-3.351,-0.742,-40.793,45.123\r\n"
        b"Cal2:0.9650,0.0180,0.0100,0.0180,0.9600,0.0030,0.0100,0.0030,1.0800\r\n")))
    assert run_calibrate(["--import", "adafruit", "-", "--device", "from-stdin"]) == 0
    assert json.loads((config_dir / "from-stdin.json").read_text())["mag"]["field_uT"] == 45.123
    capsys.readouterr()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"cal.mag_hardiron[0] = 1.0;")))
    assert run_calibrate(["--import", "adafruit", "-", "--device", "bad"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[1] is missing" in err and "nothing saved" in err
    assert not (config_dir / "bad.json").exists()


@pytest.mark.parametrize("argv, message", [
    (["--import", "csv", "x.txt", "--device", "d"], "unknown format 'csv'"),
    (["--show", "d", "--export", "json"], "invalid choice"),
    (["--import", "adafruit"], "expected 2 arguments"),
])
def test_bad_import_and_export_arguments_exit_2_with_one_line(argv, message, config_dir):
    proc = subprocess.run([sys.executable, "-m", "gateway", "calibrate", *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout_s(60))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and message in proc.stderr, proc.stderr


def test_an_import_that_never_ends_is_refused_without_reading_it_all(config_dir, capsys):
    # /dev/zero (or a 10 GB file given by mistake): read up to the bound, one line, nothing saved
    assert run_calibrate(["--import", "adafruit", "/dev/zero", "--device", "endless"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "larger than 4 MiB" in err and "nothing saved" in err
    assert not (config_dir / "endless.json").exists()
