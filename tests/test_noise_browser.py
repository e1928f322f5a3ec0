"""The dashboard's noise report page (web/noise.html) in a real browser against a real gateway: the
recordings list links to it, and it shows the figures and log-log charts of GET /recordings/NAME/noise."""

import json
import time
import urllib.error
import urllib.request

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from test_noise_report import write_csv

from gateway.sources.simulator import simulate

pytestmark = pytest.mark.browser

MS = 1000
NAME = "20261224-120000-main.csv"


def _report(url: str) -> dict:
    """The report, asking again while the gateway answers 202 (computing)."""
    deadline = time.monotonic() + timeout_s(60)
    while True:
        with urllib.request.urlopen(url, timeout=timeout_s(10)) as r:
            body = json.loads(r.read())
            if r.status == 200:
                return body
        assert r.status == 202 and body == {"state": "computing"} and time.monotonic() < deadline
        time.sleep(0.2)


def test_the_noise_page_draws_the_report_of_a_recording(page: Page, gateway_process, tmp_path):
    recordings = tmp_path / "recordings"
    recordings.mkdir()
    write_csv(recordings / NAME, simulate("still", 300, rate_hz=50, seed=1))
    (recordings / "20261224-120500-main.csv").write_text("t,ax,ay,az,gx,gy,gz,mx,my,mz\n0,0,0,9.8,0,0,0,,,\n")
    g = gateway_process("--source", "sim", "--recordings-dir", str(recordings))
    report = _report(f"{g.http_url}/recordings/{NAME}/noise")
    assert report["type"] == "noise_report" and set(report["sensors"]) == {"gyro", "accel", "mag"}
    with pytest.raises(urllib.error.HTTPError) as refused:
        _report(f"{g.http_url}/recordings/20261224-120500-main.csv/noise")
    assert refused.value.code == 422

    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(g.http_url + "/")
    # (the buttons work once the page's modules load, after the 3D view's first picture)
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.get_by_role("button", name="recordings", exact=True).click()
    link = page.get_by_role("link", name=f"noise report of {NAME}")
    expect(link).to_be_visible(timeout=timeout_s(10) * MS)
    assert link.get_attribute("href") == f"/noise.html?recording={NAME}"

    page.goto(f"{g.http_url}/noise.html?recording={NAME}")
    page.wait_for_function("document.body.dataset.ready === 'true'", timeout=timeout_s(60) * MS)
    for sensor in ("gyro", "accel", "mag"):
        section = page.get_by_test_id(f"noise-{sensor}")
        expect(section.locator("canvas")).to_have_count(2)
    gyro = page.get_by_test_id("noise-gyro")
    expect(gyro).to_contain_text("angle random walk")
    expect(gyro).to_contain_text("deg/√h")
    expect(gyro).to_contain_text("L3GD20H")
    arw = report["sensors"]["gyro"]["summary"]["arw_deg_rth"]
    expect(gyro).to_contain_text(f"{float(f'{arw:.3g}'):g} deg/√h")
    # the read-off lines are series of the Allan chart: N/sqrt(tau), 0.664 B, K sqrt(tau/3)
    expect(gyro.get_by_test_id("noise-gyro-adev")).to_contain_text("N/√τ")
    expect(page.get_by_test_id("noise-warnings")).to_contain_text("random walk needs")
    assert errors == []
