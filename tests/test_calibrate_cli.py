"""`python -m gateway calibrate`: from recordings synthesized with the simulator's model, and live."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gateway.cli.calibrate import run_calibrate
from gateway.calibration import store, synthetic
from gateway.calibration.mag_ellipsoid import ADVICE
from gateway.outputs.csv_recording import CsvRecorder

from conftest import timeout_s


def write_recording(path, samples):
    with CsvRecorder(path) as rec:
        for s in samples:
            rec.write(s, None)
    return path


@pytest.fixture(scope="module")
def full_recording(tmp_path_factory):
    sim, samples = synthetic.calibration_session(seed=2, accel_scale=(1.01, 0.99, 1.005), sweep_targets_n=60)
    return sim, write_recording(tmp_path_factory.mktemp("rec") / "session.csv", samples)


@pytest.fixture(autouse=True)
def config_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path / "config"))
    return tmp_path / "config" / "calibration"


@pytest.mark.slow
def test_full_calibration_from_a_recording(full_recording, config_dir, capsys):
    sim, rec = full_recording
    rc = run_calibrate(["--from-recording", str(rec), "--device", "board-1", "--mounting", "+y-x+z",
                        "--heading-offset", "10"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "\r[" in err and "100%" in err and "accelerometer: " in err and "magnetometer:" in err
    assert "gyro offset:" in out and "accel offset:" in out and "mag hard iron:" in out and ": ok" in out
    path = config_dir / "board-1.json"
    assert f"saved to {path}" in out
    data = json.loads(path.read_text())
    assert data["device"] == "board-1" and data["version"] == 1
    assert data["mounting"] == {"alignment": "+y-x+z", "heading_offset_deg": 10.0}
    assert np.abs(np.array(data["mag"]["hard_iron_uT"]) - sim.mag_hard_iron_uT).max() < 1.0
    assert np.abs(np.array(data["accel"]["offset_mps2"]) - sim.accel_offset_mps2).max() < 0.02
    assert np.abs(np.array(data["accel"]["scale"]) - (1.01, 0.99, 1.005)).max() < 0.002
    assert np.abs(np.array(data["gyro_offset_radps"]) - sim.gyro_offset_radps).max() < 1e-3


@pytest.mark.slow
def test_one_step_keeps_the_other_parts_and_a_backup(full_recording, config_dir, capsys):
    _, rec = full_recording
    assert run_calibrate(["--from-recording", str(rec), "--device", "b", "--steps", "gyro,accel,mag"]) == 0
    first = json.loads((config_dir / "b.json").read_text())
    assert run_calibrate(["--from-recording", str(rec), "--device", "b", "--steps", "gyro"]) == 0
    second = json.loads((config_dir / "b.json").read_text())
    assert second["mag"] == first["mag"] and second["accel"] == first["accel"]
    assert json.loads((config_dir / "b.json.1").read_text()) == first
    assert "previous kept as" in capsys.readouterr().out
    assert run_calibrate(["--device", "b", "--steps", "none", "--mounting", "-x-y+z"]) == 0
    third = json.loads((config_dir / "b.json").read_text())
    assert third["mounting"]["alignment"] == "-x-y+z" and third["mag"] == first["mag"]
    assert run_calibrate(["--device", "b", "--steps", "none", "--heading-offset", "-30"]) == 0
    fourth = json.loads((config_dir / "b.json").read_text())
    assert fourth["mounting"] == {"alignment": "-x-y+z", "heading_offset_deg": -30.0}


def test_full_accel_matrix_from_a_recording(tmp_path, config_dir, capsys):
    sim = synthetic.Simulator("rest", seed=9)
    rng = np.random.default_rng(9)
    targets = [sim.start_quat] + synthetic.six_position_targets(rng, 3.0) + list(synthetic.random_quaternions(4, rng))
    samples = synthetic.measure(sim, synthetic.path(targets, 100.0, 2.5, 1.5), 100.0, rng)
    rec = write_recording(tmp_path / "accel.csv", samples)
    assert run_calibrate(["--from-recording", str(rec), "--device", "f", "--steps", "accel", "--full-accel"]) == 0
    out = capsys.readouterr().out
    assert "scale: matrix" in out and "residual rms" in out
    data = json.loads((config_dir / "f.json").read_text())
    assert "matrix" in data["accel"] and data["accel"]["quality"]["poses"] >= 9


def test_show_prints_the_file(full_recording, config_dir, capsys):
    _, rec = full_recording
    out_file = config_dir.parent / "elsewhere.json"
    assert run_calibrate(["--from-recording", str(rec), "--out", str(out_file), "--steps", "gyro"]) == 0
    capsys.readouterr()
    assert run_calibrate(["--show", str(out_file)]) == 0
    assert json.loads(capsys.readouterr().out)["device"] == "elsewhere"


@pytest.mark.parametrize("argv", [
    ["--steps", "gyro,compass", "--device", "x"],
    ["--device", "x", "--mounting", "+y+x+z"],
    ["--device", "x", "--mounting", "sideways"],
    ["--device", "x", "--heading-offset", "north"],
    ["--from-recording", "a.csv", "--source", "sim", "--device", "x"],
    ["--from-recording", "a.csv"],
    ["--device", "x", "--steps", "none"],
    ["--device", "x", "--source", "nonsense:thing"],
    ["--bogus"],
])
def test_bad_arguments_exit_2_with_one_line(argv, capsys):
    with pytest.raises(SystemExit) as info:
        run_calibrate(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error:" in err and "Traceback" not in err


def test_a_recording_that_ends_too_soon_saves_nothing(tmp_path, config_dir, capsys):
    _, samples = synthetic.calibration_session(seed=4, steps=("gyro", "accel"))
    rec = write_recording(tmp_path / "short.csv", samples[: len(samples) // 2])
    assert run_calibrate(["--from-recording", str(rec), "--device", "s", "--steps", "gyro,accel"]) == 1
    err = capsys.readouterr().err
    last = err.strip().split("\n")[-1]
    assert "ended during the accel step" in last and "nothing saved" in last
    assert not (config_dir / "s.json").exists()


def test_a_poor_sweep_is_not_saved_unless_accepted(tmp_path, config_dir, capsys):
    _, samples = synthetic.calibration_session(seed=5, steps=("mag",), sweep_targets_n=6)
    rec = write_recording(tmp_path / "poor.csv", samples)
    assert run_calibrate(["--from-recording", str(rec), "--device", "p", "--steps", "mag"]) == 1
    captured = capsys.readouterr()
    assert "POOR" in captured.out and "Traceback" not in captured.err
    last = captured.err.strip().split("\n")[-1]  # one line: the problems, the dashboard's advice, nothing saved
    assert "not good enough" in last and "What to do:" in last and "nothing saved" in last
    assert any(advice in last for advice in ADVICE.values())
    assert not (config_dir / "p.json").exists()
    assert run_calibrate(["--from-recording", str(rec), "--device", "p", "--steps", "mag", "--accept-poor"]) == 0
    assert (config_dir / "p.json").exists()


def test_a_corrupt_existing_file_is_an_error_not_a_traceback(full_recording, config_dir, capsys):
    _, rec = full_recording
    config_dir.mkdir(parents=True)
    (config_dir / "c.json").write_text("{garbage")
    assert run_calibrate(["--from-recording", str(rec), "--device", "c", "--steps", "gyro"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "c.json" in err and "not valid JSON" in err
    assert (config_dir / "c.json").read_text() == "{garbage"
    assert run_calibrate(["--show", "c"]) == 1


def test_missing_recording_is_one_line(tmp_path, capsys):
    assert run_calibrate(["--from-recording", str(tmp_path / "nope.csv"), "--device", "n"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope.csv" in err


@pytest.mark.slow
def test_live_gyro_step_from_the_simulator(config_dir, capsys):
    rc = run_calibrate(["--source", "sim:rest@200", "--steps", "gyro", "--device", "live",
                        "--timeout", f"{timeout_s(20):g}"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "\r[" in err and "gyro offset:" in out
    cal = store.load(config_dir / "live.json")
    assert cal.parts == ["gyro"]


def test_live_timeout(config_dir, capsys):
    rc = run_calibrate(["--source", "sim:motion@100", "--steps", "accel", "--device", "t", "--timeout", "1"])
    assert rc == 1
    assert "timed out" in capsys.readouterr().err
    assert not (config_dir / "t.json").exists()
