"""imuscope as a user gets it: the wheel `make dist` builds, installed into a new venv outside the
checkout, run with no node, npm, make, avr-gcc or checkout in reach.

The wheel is built once per session the way `make dist` does (scripts/bundle_package_data.py, then
`python -m build`: the sdist, and the wheel from the sdist), from a copy of the sources in a temporary
folder, so the checkout is not touched. The new venv gets the wheel with pip (--no-deps) and, for
the locked dependencies, the checkout venv's site-packages on its path through a .pth file (no
network, no second copy of numpy and scipy); the gateway it imports is the installed one (asserted).
"""

from __future__ import annotations

import asyncio
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import urllib.request
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT, GatewayProcess, timeout_s
from test_flash import built  # noqa: F401 - the fixture: the harness and Optiboot built
from gateway import __version__

PYTHON = Path(sys.executable)
MS = 1000
NOT_INSTALLED = ("node", "npm", "make", "avr-gcc", "avr-g++", "imuscope_sim")


class Installed:
    """The wheel, the venv it is installed in, and the environment a user's shell would give it."""

    def __init__(self, base: Path) -> None:
        self.base = base
        self.home = base / "home"
        self.home.mkdir()
        self.venv = base / "venv"
        self.tools = base / "tools"  # what PATH offers besides the venv: avrdude only
        self.tools.mkdir()
        self.wheel: Path | None = None

    @property
    def imuscope(self) -> str:
        return str(self.venv / "bin" / "imuscope")

    def env(self) -> dict[str, str]:
        keep = {k: v for k, v in os.environ.items()
                if not k.startswith(("XDG_", "IMUSCOPE_CONFIG", "PYTHON", "VIRTUAL_ENV")) and k != "PATH"}
        return {**keep, "PATH": f"{self.venv / 'bin'}{os.pathsep}{self.tools}", "HOME": str(self.home)}

    def run(self, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
        return subprocess.run([self.imuscope, *args], cwd=self.base, env=self.env(), capture_output=True, text=True,
                              timeout=timeout_s(timeout))


def build_wheel(out: Path) -> Path:
    """`make dist`'s steps on a copy of the sources: firmware images, the bundle, python -m build."""
    for variant in ([], ["BUILD=build/baud1000000", "BAUD=1000000"]):
        made = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), *variant], capture_output=True, text=True,
                              timeout=timeout_s(600))
        assert made.returncode == 0, made.stderr[-2000:]
    source = out / "source"
    shutil.copytree(ROOT / "gateway", source / "gateway",
                    ignore=shutil.ignore_patterns("__pycache__", "package_data", "*.pyc"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    bundled = subprocess.run([str(PYTHON), str(ROOT / "scripts" / "bundle_package_data.py"), "--out",
                              str(source / "gateway" / "package_data")], capture_output=True, text=True,
                             timeout=timeout_s(120))
    assert bundled.returncode == 0, bundled.stderr
    built = subprocess.run([str(PYTHON), "-m", "build", "--no-isolation", "--outdir", str(out / "dist"), str(source)],
                           capture_output=True, text=True, timeout=timeout_s(300))
    assert built.returncode == 0, built.stderr[-3000:]
    wheels = list((out / "dist").glob("imuscope-*-py3-none-any.whl"))
    assert len(wheels) == 1 and list((out / "dist").glob("imuscope-*.tar.gz")), list((out / "dist").iterdir())
    return wheels[0]


@pytest.fixture(scope="session")
def installed(tmp_path_factory) -> Installed:
    inst = Installed(tmp_path_factory.mktemp("user"))
    assert not inst.base.resolve().is_relative_to(ROOT.resolve())  # outside the checkout
    inst.wheel = build_wheel(tmp_path_factory.mktemp("build"))
    base_python = getattr(sys, "_base_executable", sys.executable)
    made = subprocess.run([base_python, "-m", "venv", "--without-pip", str(inst.venv)], capture_output=True,
                          text=True, timeout=timeout_s(120))
    assert made.returncode == 0, made.stderr
    site = Path(subprocess.run([str(inst.venv / "bin" / "python"), "-c", "import sysconfig; "
                                "print(sysconfig.get_paths()['purelib'])"], capture_output=True, text=True,
                               check=True).stdout.strip())
    (site / "imuscope-test-dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    pip = subprocess.run([str(PYTHON), "-m", "pip", "--python", str(inst.venv / "bin" / "python"), "install",
                          "--no-deps", "--no-index", "--disable-pip-version-check", "-q", str(inst.wheel)],
                         capture_output=True, text=True, timeout=timeout_s(300))
    assert pip.returncode == 0, pip.stderr
    avrdude = shutil.which("avrdude")
    if avrdude is not None:
        (inst.tools / "avrdude").symlink_to(avrdude)
    where = subprocess.run([str(inst.venv / "bin" / "python"), "-c", "import gateway; print(gateway.__file__)"],
                           env=inst.env(), cwd=inst.base, capture_output=True, text=True, check=True).stdout.strip()
    assert Path(where).is_relative_to(site), where  # the installed gateway, not the checkout's
    return inst


def test_the_wheel_holds_the_gateway_the_pages_and_exactly_the_files_they_load(installed):
    names = zipfile.ZipFile(installed.wheel).namelist()
    size_kib = installed.wheel.stat().st_size / 1024
    print(f"wheel: {installed.wheel.name} {size_kib:.0f} KiB, {len(names)} files")
    dashboard = "gateway/package_data/dashboard/"
    for needed in ("index.html", "side-by-side.html", "style.css", "src/main.js", "src/render-worker.js",
                   "node_modules/three/build/three.module.js", "node_modules/three/build/three.core.js",
                   "node_modules/three/examples/jsm/controls/OrbitControls.js",
                   "node_modules/uplot/dist/uPlot.esm.js", "node_modules/uplot/dist/uPlot.min.css",
                   "node_modules/mqtt/dist/mqtt.esm.js", "node_modules/three/LICENSE", "node_modules/uplot/LICENSE",
                   "node_modules/mqtt/LICENSE.md"):
        assert dashboard + needed in names, needed
    for hex_name in ("imuscope-115200.hex", "imuscope-1000000.hex", "imuscope_legacy-115200.hex"):
        assert "gateway/package_data/firmware/" + hex_name in names
    assert "gateway/cli/main.py" in names and "gateway/serve/server.py" in names
    unwanted = [n for n in names if n.endswith((".map", ".ts", ".cjs", ".min.js")) or "/test/" in n
                or "three.webgpu" in n or "three.tsl" in n or n.startswith(("tests/", "web/", "firmware/"))]
    assert unwanted == []
    assert size_kib < 1500  # three.js is most of it


def test_the_installed_command_says_its_version(installed):
    result = installed.run("--version")
    assert (result.returncode, result.stdout.strip()) == (0, f"imuscope {__version__}")
    for tool in NOT_INSTALLED:
        assert shutil.which(tool, path=installed.env()["PATH"]) is None, tool


def test_the_installed_gateway_serves_the_packaged_dashboard(installed):
    g = GatewayProcess("--source", "sim", command=[installed.imuscope], env=installed.env(), cwd=installed.base)
    try:
        assert not any("packages are missing" in line for line in g.lines), g.lines
        with urllib.request.urlopen(g.http_url + "/", timeout=timeout_s(5)) as r:
            assert b'<script type="importmap">' in r.read()
        with urllib.request.urlopen(g.http_url + "/vendor/three/build/three.module.js", timeout=timeout_s(5)) as r:
            assert r.status == 200 and r.headers["Content-Type"].startswith("text/javascript")
    finally:
        output = g.stop()
    assert g.proc.returncode == 0 and "Traceback" not in output, output


@pytest.mark.browser
def test_the_installed_dashboard_draws_moves_records_and_replays(installed, page):
    from playwright.sync_api import expect

    from test_dashboard_browser import canvas_shot, changed_pixels, distinct_colours
    recordings = installed.home / ".local" / "share" / "imuscope" / "recordings"  # the default, per OS
    g = GatewayProcess("--source", "sim:motion@100", command=[installed.imuscope], env=installed.env(),
                       cwd=installed.base)
    try:
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(g.http_url + "/")
        expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
        page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 150",
                               timeout=timeout_s(15) * MS)
        assert distinct_colours(page, canvas_shot(page)) > 50  # the board, grid and axes are drawn
        charts = page.locator("#charts")
        before = charts.screenshot()
        page.wait_for_timeout(1000)  # (the charts scroll with the stream: a second later they differ)
        assert changed_pixels(page, before, charts.screenshot()) > 0.001

        page.get_by_role("button", name="record", exact=True).click()
        page.wait_for_function("window.imuscope && window.imuscope.recording().rows > 100", timeout=timeout_s(15) * MS)
        name = page.evaluate("window.imuscope.recording().name")
        page.get_by_role("button", name="stop recording").click()
        page.wait_for_function("window.imuscope && window.imuscope.recording().state === 'stopped'", timeout=timeout_s(10) * MS)
        assert (recordings / name).stat().st_size > 0

        page.get_by_role("button", name="recordings", exact=True).click()
        row = page.locator(f'[data-testid="recordings-list"] tr[data-name="{name}"]')
        expect(row).to_be_visible(timeout=timeout_s(10) * MS)
        row.get_by_role("button", name=f"replay {name}").click()
        expect(page.get_by_test_id("source")).to_contain_text(f"replay of {name}", timeout=timeout_s(10) * MS)
        page.get_by_role("button", name="back to live").click()
        expect(page.get_by_test_id("source")).to_contain_text("simulator", timeout=timeout_s(10) * MS)
        assert not errors
    finally:
        output = g.stop()
    assert g.proc.returncode == 0 and "Traceback" not in output, output


@pytest.mark.external
def test_the_installed_flash_uploads_the_packaged_image_through_optiboot(installed, built, tmp_path):
    from test_flash import SimulatedUno, hex_data, last_line
    assert shutil.which("avrdude", path=installed.env()["PATH"]) is not None
    assert shutil.which("avr-gcc", path=installed.env()["PATH"]) is None
    board = SimulatedUno(tmp_path)
    try:
        result = installed.run("flash", "--port", board.port, timeout=120)
        assert result.returncode == 0, result.stderr[-2000:]
        assert "image: imuscope-115200.hex from the package (protocol v1, 115200 baud)" in result.stdout
        packaged = installed.venv.glob("lib/python*/site-packages/gateway/package_data/firmware/imuscope-115200.hex")
        image_bytes = len(hex_data(next(packaged)))
        assert re.search(rf"flashed {image_bytes} bytes and verified them", result.stdout), result.stdout
        assert last_line(result.stdout).startswith("running: firmware "), result.stdout
    finally:
        if board.proc.poll() is None:
            board.stop()


pytestmark = pytest.mark.slow
