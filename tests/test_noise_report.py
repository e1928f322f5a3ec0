"""The noise report (gateway/analysis/, `imuscope noise`): the simulator's still scenario with known
white noise, bias instability and random walk is recovered; the command reads CSV and MCAP, writes
Markdown, JSON and plots, warns when the board moved or the recording is short, and fails in one line."""

from __future__ import annotations

import json
import math
import subprocess
import urllib.request
import sys

import numpy as np
import pytest

from conftest import ROOT, timeout_s

from benchmarks.bench_noise import errors, injected
from gateway.analysis.allan import BIAS_FACTOR, overlapping_adev
from gateway.analysis.noise_report import noise_report
from gateway.cli.noise import run_noise
from gateway.sources.simulator import SensorModel, simulate


def _arrays(c):
    return {"gyro": c.gyro_radps, "accel": c.accel_mps2, "mag": c.mag_uT}


def write_csv(path, c) -> None:
    with open(path, "w") as f:
        f.write("t,ax,ay,az,gx,gy,gz,mx,my,mz\n")
        np.savetxt(f, np.column_stack([c.t_s, c.accel_mps2, c.gyro_radps, c.mag_uT]),
                   fmt=["%.6f"] + ["%.9g"] * 9, delimiter=",")


def noise(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "gateway", "noise", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout_s(timeout))


@pytest.mark.slow
def test_the_still_scenario_s_injected_noise_is_recovered():
    rate = 100.0
    report = noise_report(*(lambda c: (c.t_s, _arrays(c)))(simulate("still", 3600, rate_hz=rate, seed=1)))
    for sensor, figures in errors(report, injected(rate)).items():
        white_board, white_worst = figures["white"]
        bias_board, bias_worst = figures["bias_instability"]
        assert abs(white_board) < 0.10 and abs(white_worst) < 0.10, (sensor, figures)  # ARW, VRW
        assert abs(bias_board) < 0.25 and abs(bias_worst) < 0.25, (sensor, figures)
    gyro = report["sensors"]["gyro"]["summary"]
    # the customary units: ARW = 60 N deg/sqrt(h); the one-sided density is the simulator's 0.011
    assert gyro["arw_deg_rth"] == pytest.approx(math.degrees(injected(rate)["gyro"]["white"]) * 60, rel=0.1)
    assert gyro["density_dps_rthz"] == pytest.approx(0.011, rel=0.1)
    assert gyro["bias_instability_deg_h"] == pytest.approx(18.0, rel=0.25)
    assert gyro["datasheet"]["board_over_datasheet"] == pytest.approx(1.0, abs=0.1)
    assert report["still"]["moving_windows"] == 0
    assert gyro["enough"]["bias_instability"]


def test_allan_deviation_of_white_noise_and_of_a_random_walk_follow_their_slopes():
    rng = np.random.default_rng(3)
    rate, sigma, k = 100.0, 0.5, 0.02
    white = rng.standard_normal(200_000) * sigma
    curve = overlapping_adev(white, rate)
    expected = sigma / np.sqrt(rate * curve.tau_s)  # N / sqrt(tau), N = sigma / sqrt(rate)
    assert np.all(np.abs(curve.adev[:, 0] / expected - 1) < 4 * curve.rel_error)
    walk = np.cumsum(rng.standard_normal(200_000)) * k / np.sqrt(rate)
    curve = overlapping_adev(walk, rate)
    long = curve.tau_s > 1.0
    expected = k * np.sqrt(curve.tau_s[long] / 3.0)
    assert np.all(np.abs(curve.adev[long, 0] / expected - 1) < 4 * curve.rel_error[long] + 0.05)
    assert BIAS_FACTOR == pytest.approx(0.664, abs=5e-4)


def _textbook_oadev(x, m):
    """The overlapping Allan deviation by its definition, in plain Python: half the mean square of the
    difference of the averages of every two adjacent windows of m samples (every start)."""
    starts = range(len(x) - 2 * m + 1)
    diffs = [sum(x[k + m:k + 2 * m]) / m - sum(x[k:k + m]) / m for k in starts]
    return math.sqrt(0.5 * sum(d * d for d in diffs) / len(diffs))


def test_the_allan_deviation_is_its_definition():
    """An oracle with no code in common (allantools would pull Sphinx in and docutils down: see the README)."""
    rng = np.random.default_rng(11)
    x = rng.standard_normal((700, 2)) * [0.3, 2.0] + np.linspace(0, 1, 700)[:, None] + 5.0  # a drift and an offset
    curve = overlapping_adev(x, 50.0)
    assert len(curve.tau_s) >= 8
    for i, tau in enumerate(curve.tau_s):
        m = int(round(tau * 50.0))
        for j in range(2):
            assert curve.adev[i, j] == pytest.approx(_textbook_oadev(x[:, j].tolist(), m), rel=1e-9)


@pytest.mark.slow
def test_the_command_reads_csv_and_mcap_alike_and_writes_md_json_and_plots(tmp_path):
    c = simulate("still", 300, rate_hz=50, seed=2)
    csv, mcap = tmp_path / "still.csv", tmp_path / "still.mcap"
    write_csv(csv, c)
    assert subprocess.run([sys.executable, "-m", "gateway", "export", str(csv), "-o", str(mcap)], cwd=ROOT,
                          capture_output=True, timeout=timeout_s(60)).returncode == 0
    md = noise(csv)
    assert md.returncode == 0, md.stderr
    assert "# Noise report: still.csv" in md.stdout and "angle random walk" in md.stdout
    assert "L3GD20H" in md.stdout and "Filter parameters the noise implies" in md.stdout
    out_csv, out_mcap = tmp_path / "a.json", tmp_path / "b.json"
    png, svg = tmp_path / "r.png", tmp_path / "r.svg"
    assert noise(csv, "--format", "json", "-o", out_csv, "--plot", png, "--plot", svg).returncode == 0
    assert noise(mcap, "--format", "json", "-o", out_mcap).returncode == 0
    a, b = json.loads(out_csv.read_text()), json.loads(out_mcap.read_text())
    assert a["samples"] == b["samples"] == 15000
    for sensor in ("gyro", "accel", "mag"):
        assert b["sensors"][sensor]["summary"]["white"] == pytest.approx(a["sensors"][sensor]["summary"]["white"],
                                                                          rel=1e-3)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and b"<svg" in svg.read_bytes()[:400]
    # five minutes: the bias instability and the random walk are flagged as not reached
    assert any("random walk needs" in w for w in a["warnings"])
    assert noise(csv, "-o", out_csv).returncode == 2  # no overwriting without --force


def test_a_board_that_moved_or_a_short_recording_is_warned_about(tmp_path):
    moved = tmp_path / "moved.csv"
    write_csv(moved, simulate("motion", 90, rate_hz=50, seed=1))
    result = noise(moved)
    assert result.returncode == 0
    assert "warning: the board moved" in result.stderr and "too short" in result.stderr
    assert "## Warnings" in result.stdout


@pytest.mark.parametrize("content, status, words", [
    ("t,ax,ay,az,gx,gy,gz,mx,my,mz\n0,0,0,9.8,0,0,0,1,1,1\n", 2, "a noise report needs a still recording"),
    ("not a recording\n", 1, "not.csv"),
])
def test_unusable_input_is_one_line(tmp_path, content, status, words):
    path = tmp_path / "not.csv"
    path.write_text(content)
    result = noise(path)
    assert result.returncode == status and words in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    missing = noise(tmp_path / "missing.csv")
    assert missing.returncode == 2 and "no such file" in missing.stderr


def test_without_matplotlib_a_plot_is_one_line(tmp_path, monkeypatch, capsys):
    path = tmp_path / "s.csv"
    write_csv(path, simulate("still", 60, rate_hz=50, seed=1))
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(SystemExit) as exit_info:
        run_noise([str(path), "--plot", str(tmp_path / "p.png")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--plot needs matplotlib" in err[0]


def test_the_still_scenario_without_drift_is_the_rest_scenario_s_white_noise():
    plain = dict(sensors=SensorModel())
    a, b = simulate("still", 20, seed=4, **plain), simulate("rest", 20, seed=4, **plain)
    assert np.array_equal(a.gyro_radps, b.gyro_radps) and np.array_equal(a.accel_mps2, b.accel_mps2)
    drifting = simulate("still", 20, seed=4)
    assert not np.array_equal(drifting.gyro_radps, a.gyro_radps)


def test_apply_saves_beside_the_calibration_the_gateway_shows_it_and_undo_takes_it_back(
        tmp_path, monkeypatch, gateway_process):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path / "config"))
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    write_csv(first, simulate("still", 120, rate_hz=50, seed=1))
    write_csv(second, simulate("still", 120, rate_hz=50, seed=2))
    settings = tmp_path / "config" / "calibration" / "sim.noise.json"
    assert noise(first, "--apply").returncode == 2  # which device?
    for path in (first, second):
        result = noise(path, "--apply", "--device", "sim")
        assert result.returncode == 0 and "saved the noise settings of device 'sim'" in result.stderr
    saved = json.loads(settings.read_text())
    assert saved["recording"] == "b.csv" and saved["device"] == "sim"
    assert saved["parameters"]["complementary.rest.gyro_std_radps"] > 0 and "arw_deg_rth" in saved["figures"]["gyro"]
    g = gateway_process("--source", "sim", "--device", "sim")
    assert any("noise settings of device 'sim'" in line and "b.csv" in line for line in g.lines)
    with urllib.request.urlopen(g.http_url + "/healthz", timeout=timeout_s(5)) as r:
        assert json.loads(r.read())["noise_settings"]["recording"] == "b.csv"
    g.stop()
    undo = noise("--undo", "--device", "sim")
    assert undo.returncode == 0 and "restored" in undo.stderr
    assert json.loads(settings.read_text())["recording"] == "a.csv"
    assert "removed" in noise("--undo", "--device", "sim").stderr and not settings.exists()
    nothing = noise("--undo", "--device", "sim")
    assert nothing.returncode == 1 and "no noise settings to undo" in nothing.stderr
    assert len(nothing.stderr.strip().splitlines()) == 1


def test_the_command_and_the_dashboard_read_csv_and_mcap_through_recording_columns(tmp_path, monkeypatch):
    from pathlib import Path

    from gateway.analysis.noise_input import read_sensors
    from gateway.cli.export import run_export
    from gateway.outputs import recording_columns, recordings_noise
    c = simulate("still", 20, rate_hz=50, seed=4)
    csv, mcap = tmp_path / "still.csv", tmp_path / "still.mcap"
    write_csv(csv, c)
    assert run_export([str(csv), "-o", str(mcap)]) == 0
    calls = []
    real = recording_columns.read_columns
    monkeypatch.setattr(recording_columns, "read_columns",
                        lambda path, topic=None, **kw: calls.append(Path(path).suffix) or real(path, topic, **kw))
    (t_csv, from_csv), (t_mcap, from_mcap) = read_sensors(csv), read_sensors(mcap)
    assert calls == [".csv", ".mcap"] and len(t_csv) == 1000
    assert np.array_equal(t_csv, t_mcap)
    for sensor in ("gyro", "accel", "mag"):  # the export's exact floats, read back
        assert np.array_equal(from_csv[sensor], from_mcap[sensor])
    # an output does not reach into a command (the data flow): its reader comes from analysis/
    source = Path(recordings_noise.__file__).read_text()
    assert "..cli" not in source and "from ..analysis.noise_input import read_sensors" in source
