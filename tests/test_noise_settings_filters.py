"""A device's noise settings (`imuscope noise --apply`) reach the filters: the parameters they set are in
the library objects the stream's filters are built on, a filter switch keeps them, the dashboard's undo
puts the defaults back and sets the file aside (recoverable), and a bad or hostile file is one line:
the defaults run and the gateway goes on."""

from __future__ import annotations

import json
import math

import pytest
from websockets.asyncio.client import connect

from conftest import ROOT, timeout_s
from gateway.analysis.noise_report import noise_report
from gateway.calibration import noise_settings
from gateway.calibration.errors import CalibrationError
from gateway.filters import ComplementaryParams, VQFParams, make_filter
from gateway.filters.noise_params import APPLIED
from gateway.pipeline import Pipeline
from gateway.sample import ImuSample
from gateway.sources.simulated import SimulatorSource
from gateway.sources.simulator import simulate
from gateway_harness import running_gateway, wait_until

VALUES = {"complementary.gain_per_s": 0.7, "complementary.rest.gyro_std_radps": 0.012,
          "complementary.rest.accel_std_mps2": 0.2, "vqf.rest_th_gyro_dps": 0.6,
          "vqf.rest_th_accel_mps2": 0.15, "vqf.bias_sigma_rest_dps": 0.006}


def settings_file(directory, device="sim", parameters=None, **extra) -> dict:
    data = {"version": 1, "device": device, "created_unix_s": 1766590000.0, "recording": "still.csv",
            "duration_s": 600.0, "rate_hz": 200.0, "figures": {},
            "parameters": dict(VALUES if parameters is None else parameters),
            "defaults": {}, **extra}
    path = noise_settings.path_for(device, directory)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return data


def _feed(f, n=20):
    for i in range(n):
        f.update(i * 0.005, (0.001, 0.0, 0.0), (0.0, 0.0, 9.81), None)


def test_the_applied_values_reach_the_vqf_object_and_the_complementary_filter():
    vqf = make_filter("vqf", VALUES)
    _feed(vqf)
    lib = vqf._vqf.params  # VQF's own view of what it was built with
    assert lib["restThGyr"] == pytest.approx(0.6) and lib["restThAcc"] == pytest.approx(0.15)
    assert lib["biasSigmaRest"] == pytest.approx(0.006)
    default = make_filter("vqf")
    _feed(default)
    assert default._vqf.params["restThGyr"] == VQFParams().rest_th_gyro_dps == 2.0
    assert default._vqf.params["biasSigmaRest"] == pytest.approx(0.03)
    comp = make_filter("complementary", VALUES)
    assert comp.params.gain_per_s == 0.7 and comp.rest.params.gyro_std_radps == 0.012
    assert comp.rest.params.accel_std_mps2 == 0.2 and comp.params.startup_s == ComplementaryParams().startup_s
    assert make_filter("fusion", VALUES).params == make_filter("fusion").params  # none concerns Fusion


def test_a_filter_switch_and_a_comparison_keep_them_and_set_noise_goes_back_to_the_defaults():
    pipeline = Pipeline(make_filter("vqf", VALUES), noise=VALUES)
    pipeline.set_filter("complementary")
    pipeline.set_compare("vqf")
    assert pipeline.filter.params.gain_per_s == 0.7
    pipeline.process(ImuSample(t_s=0.0, accel_mps2=(0, 0, 9.81), gyro_radps=(0, 0, 0)), 0.0)
    pipeline.process(ImuSample(t_s=0.005, accel_mps2=(0, 0, 9.81), gyro_radps=(0, 0, 0)), 0.0)
    assert pipeline.compare_filter.params.rest_th_gyro_dps == 0.6
    pipeline.set_noise(None)
    assert pipeline.filter.params == ComplementaryParams() and pipeline.compare_filter.params == VQFParams()


def test_the_report_gives_what_the_filters_take_beside_the_current_value():
    c = simulate("still", 180, rate_hz=100, seed=3)
    report = noise_report(c.t_s, {"gyro": c.gyro_radps, "accel": c.accel_mps2, "mag": c.mag_uT})
    rows = {p["parameter"]: p for p in report["filter_parameters"]}
    assert {k for k, p in rows.items() if p["applies"]} == set(APPLIED)
    assert rows["vqf.rest_th_gyro_dps"]["current"] == 2.0 and 0 < rows["vqf.rest_th_gyro_dps"]["implied"] < 2.0
    assert rows["complementary.bias_time_constant_s"]["applies"] is False
    from gateway.analysis.noise_markdown import markdown
    text = markdown(report)
    assert "| `vqf.rest_th_gyro_dps` | 2 | " in text and "| with --apply |" in text and "| advice only |" in text
    saved = noise_settings.from_report("sim", report)
    taken = noise_settings.applied({**saved, "parameters": saved["parameters"]})
    assert set(taken) == set(APPLIED) and all(v == rows[k]["implied"] for k, v in taken.items())


def test_the_schema_names_the_settings_the_filters_take():
    schema = json.loads((ROOT / "protocol" / "v1" / "messages.schema.json").read_text())
    names = schema["$defs"]["NoiseSettingsSummary"]["properties"]["applied"]["propertyNames"]["enum"]
    assert sorted(names) == sorted(APPLIED)


@pytest.mark.parametrize("parameters, says", [
    ({"vqf.rest_th_gyro_dps": "0.5"}, "is not a number"),
    ({"vqf.rest_th_gyro_dps": True}, "is not a number"),
    ({"complementary.gain_per_s": -1}, "outside"),
    ({"complementary.gain_per_s": 1e300}, "outside"),
    ({"vqf.bias_sigma_rest_dps": [1] * 1000}, "is not a number"),
    ("rm -rf /", "not the noise settings"),
])
def test_a_bad_value_is_one_line(tmp_path, parameters, says):
    settings_file(tmp_path, parameters={})
    path = noise_settings.path_for("sim", tmp_path)
    data = json.loads(path.read_text())
    data["parameters"] = parameters
    path.write_text(json.dumps(data))
    with pytest.raises(CalibrationError) as info:
        noise_settings.load("sim", tmp_path)
    text = str(info.value)
    assert says in text and "\n" not in text and len(text) < 300


def test_hostile_files_are_one_line(tmp_path):
    path = noise_settings.path_for("sim", tmp_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for content in (b"\xff\xfe\x00garbage", b"{" * 100000, b'{"version": 1, "device": "sim", "parameters": NaN}',
                    b"[]", json.dumps({"version": 1, "device": "other", "parameters": {}}).encode()):
        path.write_bytes(content)
        with pytest.raises(CalibrationError) as info:
            noise_settings.load("sim", tmp_path)
        assert "\n" not in str(info.value)


def test_the_gateway_runs_with_a_bad_file_on_the_defaults_in_one_line(tmp_path, monkeypatch, gateway_process):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    settings_file(tmp_path / "calibration", parameters={"vqf.rest_th_gyro_dps": 1e9})
    g = gateway_process("--source", "sim", "--device", "sim", "--filter", "vqf")
    warnings = [line for line in g.lines if "noise settings" in line]
    assert len(warnings) == 1 and "warning" in warnings[0] and "defaults" in warnings[0], g.lines
    assert "Traceback" not in "\n".join(g.lines)
    import urllib.request
    with urllib.request.urlopen(g.http_url + "/healthz", timeout=timeout_s(5)) as r:
        health = json.loads(r.read())
    assert health["noise_settings"] is None and health["samples"] >= 0


def test_the_gateway_takes_them_and_no_noise_settings_leaves_them(tmp_path, monkeypatch, gateway_process):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    settings_file(tmp_path / "calibration")
    g = gateway_process("--source", "sim", "--device", "sim", "--filter", "vqf")
    assert any("noise settings of device 'sim'" in line and "vqf.rest_th_gyro_dps 0.6" in line for line in g.lines)
    g.stop()
    plain = gateway_process("--source", "sim", "--device", "sim", "--filter", "vqf", "--no-noise-settings")
    assert not any("noise settings" in line for line in plain.lines)
    import urllib.request
    with urllib.request.urlopen(plain.http_url + "/healthz", timeout=timeout_s(5)) as r:
        assert json.loads(r.read())["noise_settings"] is None


async def _messages_until(ws, predicate, what, seen=None):
    async def read():
        while True:
            m = json.loads(await ws.recv())
            if seen is not None:
                seen.append(m)
            if predicate(m):
                return m
    import asyncio
    try:
        return await asyncio.wait_for(read(), timeout_s(10))
    except asyncio.TimeoutError:
        raise AssertionError(f"timed out waiting for {what}") from None


async def test_the_stream_runs_them_shows_them_and_the_undo_restores_the_defaults(tmp_path, monkeypatch):
    monkeypatch.setenv("IMUSCOPE_CONFIG_DIR", str(tmp_path))
    written = settings_file(tmp_path / "calibration")
    loaded = noise_settings.load("sim")
    async with running_gateway(SimulatorSource("rest", 100.0), filter_name="vqf", noise_settings=loaded) as gw:
        assert gw.pipeline.filter.params.rest_th_gyro_dps == 0.6
        async with connect(gw.url, open_timeout=timeout_s(5)) as ws:
            hello = json.loads(await ws.recv())
            shown = hello["noise_settings"]
            assert shown == {"device": "sim", "created_unix_s": written["created_unix_s"], "recording": "still.csv",
                             "applied": VALUES}
            await ws.send(json.dumps({"type": "set_filter", "name": "complementary"}))
            await _messages_until(ws, lambda m: m["type"] == "ack", "the switch")
            assert gw.pipeline.filter.params.gain_per_s == 0.7 and gw.pipeline.filter.rest.params.accel_std_mps2 == 0.2
            await ws.send(json.dumps({"type": "noise_settings", "action": "undo"}))
            seen = []
            ack = await _messages_until(ws, lambda m: m["type"] in ("ack", "error"), "the undo's answer", seen)
            assert ack["request"] == "noise_settings" and ack["kept_as"] == "sim.noise.json.undone", ack
            config = [m for m in seen if m["type"] == "config"][-1]  # (broadcast before the ack)
            assert config["noise_settings"] is None and config["filter"]["params"]["gain_per_s"] == 0.5
            assert gw.pipeline.filter.params == ComplementaryParams() and gw.pipeline.noise == {}
            await ws.send(json.dumps({"type": "noise_settings", "action": "undo"}))
            again = await _messages_until(ws, lambda m: m["type"] in ("ack", "error"), "the second undo's answer")
            assert again["type"] == "error" and "nothing to undo" in again["detail"]
    path = noise_settings.path_for("sim")
    assert not path.exists() and json.loads((path.parent / "sim.noise.json.undone").read_text()) == written
    assert noise_settings.load("sim") is None
