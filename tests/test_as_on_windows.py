"""The gateway's main paths as on Windows (tests/as_on_windows.py): no `resource`, `fcntl`, `termios`,
`pty` for the gateway's code, and an event loop without signal handlers. Each runs in its own
subprocess; Ctrl-C (SIGINT, the one signal Windows' console sends) must still stop it cleanly."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import urllib.request

import pytest
from mcap.reader import make_reader

from conftest import ROOT, GatewayProcess, timeout_s
from gateway_harness import collect_samples

AS_ON_WINDOWS = [sys.executable, str(ROOT / "tests" / "as_on_windows.py")]
GATEWAY = [*AS_ON_WINDOWS, "-m", "gateway"]

pytestmark = pytest.mark.slow


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([*GATEWAY, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout_s(timeout))


def ctrl_c(g: GatewayProcess) -> str:
    """SIGINT, as Ctrl-C; the gateway must stop by itself, status 0, no traceback."""
    g.proc.send_signal(signal.SIGINT)
    g.proc.wait(timeout_s(20))
    output = g.stop()
    assert g.proc.returncode == 0 and "Traceback" not in output, output
    assert "stopped after" in output, output
    return output


def test_the_harness_takes_away_what_windows_lacks():
    code = ("import types, sys\n"
            "m = types.ModuleType('gateway.probe'); sys.modules['gateway.probe'] = m\n"
            "for name in ('resource', 'fcntl', 'termios', 'pty'):\n"
            "    try:\n"
            "        exec(f'import {name}', {'__name__': 'gateway.probe'})\n"
            "    except ModuleNotFoundError:\n"
            "        print(name, 'missing')\n"
            "import asyncio\n"
            "async def main():\n"
            "    try:\n"
            "        asyncio.get_running_loop().add_signal_handler(2, print)\n"
            "    except NotImplementedError:\n"
            "        print('no add_signal_handler')\n"
            "asyncio.run(main())\n")
    script = ROOT / "tests" / "as_on_windows.py"
    result = subprocess.run([sys.executable, "-c", f"import runpy, sys; ns = runpy.run_path({str(script)!r}); "
                             f"ns['as_on_windows'](); exec({code!r})"], capture_output=True, text=True,
                            timeout=timeout_s(30))
    assert result.stdout.split("\n")[:5] == ["resource missing", "fcntl missing", "termios missing", "pty missing",
                                             "no add_signal_handler"], result.stderr


def test_every_module_of_the_gateway_imports():
    result = subprocess.run([*AS_ON_WINDOWS, "--import-all", "gateway"], cwd=ROOT, capture_output=True, text=True,
                            timeout=timeout_s(120))
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.strip().endswith("imported gateway and its modules: 0 failed")


def test_the_simulator_records_csv_and_mcap_and_ctrl_c_finishes_the_mcap(tmp_path):
    csv_path, mcap_path = tmp_path / "rec.csv", tmp_path / "rec.mcap"
    recorded = []
    for path in (csv_path, mcap_path):
        with GatewayProcess("--source", "sim:motion@100", "--record", str(path), command=GATEWAY) as g:
            hello, samples, _ = asyncio.run(collect_samples(g.ws_url, 50))
            assert hello["type"] == "hello" and len(samples) >= 50
            recorded.append(ctrl_c(g))
    assert csv_path.read_text().startswith("t,ax,ay,az,gx,gy,gz,mx,my,mz,qw,qx,qy,qz\n")
    with mcap_path.open("rb") as f:
        summary = make_reader(f).get_summary()  # written on the way out: the stop was clean
    assert summary is not None and summary.statistics.message_count > 50

    # replay the CSV just made, and export both ways
    with GatewayProcess("--source", f"replay:{csv_path}@4", command=GATEWAY) as g:
        _, samples, _ = asyncio.run(collect_samples(g.ws_url, 20))
        assert len(samples) >= 20 and samples[0]["t"] >= 0
        ctrl_c(g)
    exported = run("export", str(mcap_path), "-o", str(tmp_path / "back.csv"))
    assert exported.returncode == 0, exported.stderr
    assert (tmp_path / "back.csv").read_text().startswith("t,ax,ay,az")
    exported = run("export", str(csv_path), "-o", str(tmp_path / "again.mcap"))
    assert exported.returncode == 0 and (tmp_path / "again.mcap").stat().st_size > 0, exported.stderr


def test_a_pyserial_url_source(tmp_path):
    """socket://: a board behind a TCP port (pyserial's own URL handler, the same code on every OS)."""
    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def board() -> None:
        conn, _ = server.accept()
        with conn:
            while not stop.wait(0.01):
                try:
                    conn.sendall(b"0.94 0.17 -0.26 -0.15\r\n")
                except OSError:
                    return

    thread = threading.Thread(target=board, daemon=True)
    thread.start()
    try:
        port = server.getsockname()[1]
        with GatewayProcess("--source", f"serial:socket://127.0.0.1:{port}@115200", command=GATEWAY) as g:
            _, samples, _ = asyncio.run(collect_samples(g.ws_url, 10))
            assert abs(samples[-1]["q"]["w"] - 0.94) < 0.01 if "q" in samples[-1] else samples[-1]
            ctrl_c(g)
    finally:
        stop.set()
        server.close()
        thread.join(timeout_s(5))


def test_calibration_is_saved_and_loaded(tmp_path):
    env = {**os.environ, "IMUSCOPE_CONFIG_DIR": str(tmp_path / "config")}
    saved = subprocess.run([*GATEWAY, "calibrate", "--source", "sim:rest@200", "--steps", "gyro", "--device", "win",
                            "--timeout", f"{timeout_s(30):g}"], cwd=ROOT, capture_output=True, text=True,
                           timeout=timeout_s(60), env=env)
    assert saved.returncode == 0, saved.stderr
    path = tmp_path / "config" / "calibration" / "win.json"
    assert json.loads(path.read_text())["device"] == "win"
    with GatewayProcess("--source", "sim:rest@100", "--calibration", str(path), command=GATEWAY, env=env) as g:
        # (a calibration given by path applies to this run's device, sim-rest, and says when it was saved)
        assert any("calibration of device 'sim-rest'" in line and line.endswith("): gyro")
                   for line in g.lines), g.lines
        ctrl_c(g)


def test_share_gives_links_and_serves_the_dashboard():
    with GatewayProcess("--source", "sim", "--share", "--host", "127.0.0.1", command=GATEWAY) as g:
        link = g.wait_for_line("token=")
        assert "token=" in link
        with urllib.request.urlopen(g.http_url + "/", timeout=timeout_s(5)) as r:
            assert r.status == 200 and b'<script type="importmap">' in r.read()
        ctrl_c(g)
