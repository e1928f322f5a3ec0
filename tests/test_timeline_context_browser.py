"""A replay's timeline you can read, in a real browser (Debian's chromium via Playwright) against a
real gateway: after a seek the live charts show the recording's window before the new position
(its rows, not a blank chart). Screenshots of each case at 1280x800, 1024x640 and 390x844 stay in
the test's tmp_path."""

from __future__ import annotations

import json
import math

import pytest
from playwright.sync_api import Page, expect

from gateway.outputs.csv_recording import read_recording

from conftest import timeout_s
from test_timeline_browser import open_replay, wait_for_timeline, write_recording

pytestmark = pytest.mark.browser
MS = 1000
SIZES = [(1280, 800), (1024, 640), (390, 844)]
LIVE_CHARTS = {"quat": ("qw", "qx", "qy", "qz"), "euler": ("roll", "pitch", "yaw"), "accel": ("ax", "ay", "az"),
               "gyro": ("gx", "gy", "gz"), "mag": ("mx", "my", "mz")}


def screenshots(page: Page, tmp_path, label: str) -> None:
    for width, height in SIZES:
        page.set_viewport_size({"width": width, "height": height})
        page.wait_for_function("() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))")
        page.screenshot(path=str(tmp_path / f"{label}-{width}x{height}.png"), full_page=True)
    assert all((tmp_path / f"{label}-{w}x{h}.png").stat().st_size > 10_000 for w, h in SIZES)
    page.set_viewport_size({"width": 1280, "height": 800})


def paused_at(page: Page, t_s: float) -> None:
    page.evaluate(f"window.imuscope.replayControl({{action: 'seek', t_s: {t_s}}})")
    wait_for_timeline(page, f"tl.state === 'paused' && Math.abs(tl.t_s - {t_s}) < 1e-6")
    page.wait_for_function(f"Math.abs(window.imuscope.latest().t - {t_s}) < 1e-6", timeout=timeout_s(10) * MS)


def charts_hold(page: Page, lo: float, hi: float) -> None:
    """Waits until every live chart plots from about lo to hi (s of sensor time)."""
    page.wait_for_function(f"""{json.dumps(list(LIVE_CHARTS))}.every((id) => {{
        const d = window.imuscope.chartData(id);
        return d && d.t_s.length > 100 && Math.abs(d.t_s[0] - {lo}) < 0.05 && Math.abs(d.t_s[d.t_s.length - 1] - {hi}) < 1e-6;
    }})""", timeout=timeout_s(10) * MS)


def test_after_a_seek_every_chart_shows_the_recordings_window_before_it(page: Page, gateway_process, tmp_path):
    path = write_recording(tmp_path / "session.csv", 30.0)
    rows = {round(s.t_s, 6): s for s, _ in read_recording(path)}
    g = gateway_process("--source", f"replay:{path}", "--filter", "complementary")
    page.set_viewport_size({"width": 1280, "height": 800})
    open_replay(page, g.http_url + "/")
    wait_for_timeline(page, "tl.t_s > 1")
    page.evaluate("window.imuscope.replayControl({action: 'pause'})")
    wait_for_timeline(page, "tl.state === 'paused'")
    for target, first in ((22.5, 12.5), (6.0, 0.0)):  # forward, then back to near the start
        paused_at(page, target)
        charts_hold(page, first, target)
        for chart, columns in LIVE_CHARTS.items():
            data = page.evaluate(f"window.imuscope.chartData('{chart}')")
            t = data["t_s"]
            assert all(b > a for a, b in zip(t, t[1:])), chart  # one window, in time order
            assert t[-1] - t[0] == pytest.approx(target - first, abs=0.05)
            assert max(b - a for a, b in zip(t, t[1:])) <= 0.03, chart  # no hole in it
            if chart in ("accel", "gyro", "mag"):  # the recording's own rows
                vectors = {"accel": "accel_mps2", "gyro": "gyro_radps", "mag": "mag_uT"}[chart]
                unit = math.degrees(1) if chart == "gyro" else 1.0  # the page's gyro is in °/s
                for j in range(0, len(t), 37):
                    row = rows[round(t[j], 6)]
                    got = [data["values"][c][j] for c in columns]
                    assert got == pytest.approx([v * unit for v in getattr(row, vectors)], abs=1e-3), (chart, t[j])
        screenshots(page, tmp_path, f"after-seek-to-{target:g}")


def test_a_replay_is_named_a_replay_with_its_file_and_one_speed(page: Page, gateway_process, tmp_path):
    """The 3D label, the source line (the file and the speed now) and the timeline's select agree; no
    other speed is shown anywhere on the page (no stale "at 1x" beside a 10x playback)."""
    path = write_recording(tmp_path / "walk.csv", 120.0)
    g = gateway_process("--source", f"replay:{path}", "--filter", "vqf")
    page.set_viewport_size({"width": 1280, "height": 800})
    open_replay(page, g.http_url + "/")
    page.wait_for_function("window.imuscope && window.imuscope._internals.ghost.labels().main === 'replay: vqf'", timeout=timeout_s(10) * MS)
    source = page.get_by_test_id("source")
    expect(source).to_have_text("replay of walk.csv at 1×", timeout=timeout_s(10) * MS)
    page.get_by_test_id("timeline-speed").select_option("10")
    wait_for_timeline(page, "tl.speed === 10")
    expect(source).to_have_text("replay of walk.csv at 10×", timeout=timeout_s(10) * MS)
    page.wait_for_function("window.imuscope && window.imuscope._internals.ghost.labels().main === 'replay: vqf'", timeout=timeout_s(10) * MS)
    for width, height in SIZES:
        page.set_viewport_size({"width": width, "height": height})
        # every speed the page shows as text: the source line's, and the select's chosen option
        texts = page.evaluate(r"""() => {
            const select = document.querySelector('[data-testid="timeline-speed"]');
            const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
            const found = [];
            for (let n = walker.nextNode(); n; n = walker.nextNode()) {
                const el = n.parentElement;
                if (!el || el.closest('option') || !el.getClientRects().length) continue;
                for (const m of n.textContent.matchAll(/\b\d+(\.\d+)?\s*[x×]\b|\b\d+(\.\d+)?\s*×/g)) found.push(m[0].trim());
            }
            return { found, selected: select.selectedOptions[0].textContent };
        }""")
        assert texts["found"] == ["10×"], (width, height, texts)
        assert texts["selected"] == "10×"
    screenshots(page, tmp_path, "replay-at-10x")


def curves_of(page: Page) -> dict:
    return page.evaluate("window.imuscope._internals.charts.state.replay.curves")


def pick(page: Page, quantity: str) -> dict:
    page.get_by_test_id("recording-quantity").select_option(quantity)
    page.wait_for_function(f"window.imuscope && window.imuscope._internals.charts.recording.spec.quantity === '{quantity}'"
                           " && window.imuscope.chartData('recording').t_s.length > 100", timeout=timeout_s(10) * MS)
    return page.evaluate("window.imuscope.chartData('recording')")


def settle(page: Page) -> None:
    page.wait_for_function("() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))")


def boxes(page: Page, testids) -> dict:
    return {t: page.get_by_test_id(t).bounding_box() for t in testids}


def test_the_whole_recording_shows_the_picked_quantity_and_leaves_the_charts_be(page: Page, gateway_process, tmp_path):
    path = write_recording(tmp_path / "session.csv", 30.0)
    rows = [s for s, _ in read_recording(path)]
    g = gateway_process("--source", f"replay:{path}", "--filter", "complementary")
    page.set_viewport_size({"width": 1280, "height": 800})
    open_replay(page, g.http_url + "/")
    wait_for_timeline(page, "tl.t_s > 1")
    charts = [f"chart-{c}" for c in LIVE_CHARTS]
    strip = page.get_by_test_id("recording-strip")
    expect(strip).to_be_visible(timeout=timeout_s(20) * MS)
    page.evaluate("window.imuscope.replayControl({action: 'pause'})")
    wait_for_timeline(page, "tl.state === 'paused'")
    paused_at(page, 15.0)
    for width, height in SIZES:  # the strip takes the 3D view's room, never the charts'
        page.set_viewport_size({"width": width, "height": height})
        settle(page)
        shown = boxes(page, charts + ["recording-strip", "view3d"])
        assert shown["recording-strip"]["x"] >= 0 and shown["recording-strip"]["x"] + shown["recording-strip"]["width"] <= width
        if width <= 760:
            continue  # a phone's one column: the strip under the timeline, the charts further down the page
        page.add_style_tag(content=".recording-strip { display: none !important; }")  # as if there were none
        settle(page)
        without = boxes(page, charts)
        page.evaluate("document.head.lastElementChild.remove()")
        settle(page)
        assert {t: shown[t] for t in charts} == without, (width, height)
        strip_box, view = shown["recording-strip"], shown["view3d"]
        assert strip_box["y"] == pytest.approx(view["y"] + view["height"], abs=1.5)  # under the 3D view
        assert strip_box["y"] + strip_box["height"] <= height
        assert strip_box["x"] + strip_box["width"] <= shown["chart-quat"]["x"] + 1
    page.set_viewport_size({"width": 1280, "height": 800})
    # no comparison: no "roll₂", and no filter difference to pick
    header = page.get_by_test_id("chart-recording").locator("header")
    expect(header).to_contain_text("roll")
    expect(header).not_to_contain_text("₂")
    assert page.locator('[data-testid="recording-quantity"] option[value="compare"]').is_disabled()
    curves = curves_of(page)
    ts = curves["t_s"]
    assert len(ts) > 500 and ts[0] == 0.0 and ts[-1] == pytest.approx(rows[-1].t_s)
    by_t = {round(s.t_s, 4): s for s in rows}
    for quantity, columns, field, unit in (("accel", ("ax", "ay", "az"), "accel_mps2", 1.0),
                                           ("gyro", ("gx", "gy", "gz"), "gyro_radps", math.degrees(1)),
                                           ("mag", ("mx", "my", "mz"), "mag_uT", 1.0)):
        data = pick(page, quantity)
        assert data["t_s"] == pytest.approx(ts)
        for j in range(0, len(ts), 97):  # the recording's rows, as the live chart shows them
            got = [data["values"][c][j] for c in columns]
            assert got == pytest.approx([v * unit for v in getattr(by_t[round(ts[j], 4)], field)], abs=1e-3)
        screenshots(page, tmp_path, f"whole-recording-{quantity}")
    data = pick(page, "quat")
    assert list(data["values"]) == ["qw", "qx", "qy", "qz"]
    norms = [math.sqrt(sum(data["values"][c][j] ** 2 for c in data["values"])) for j in range(len(ts))]
    assert norms == pytest.approx([1.0] * len(ts), abs=1e-5)
    # the position line sits where the replay is
    line = page.get_by_test_id("recording-position").bounding_box()
    at = page.evaluate("window.imuscope.chartPoint('recording', 15.0)")
    assert line["x"] == pytest.approx(at["x"], abs=1.5)
    # a comparison: its series (dashed) and the filter difference; stopped: gone again
    page.evaluate("window.imuscope.setCompare('gyro')")
    page.wait_for_function("(() => { const c = window.imuscope._internals.charts.state.replay.curves;"
                           " return c && c.compare === 'gyro'; })()", timeout=timeout_s(20) * MS)
    charts_hold(page, 5.0, 15.0)  # the switch while paused replays the cursor's row: the charts keep their window
    pick(page, "euler")
    expect(header).to_contain_text("roll₂")
    data = pick(page, "compare")
    assert list(data["values"]) == ["cmp"] and max(data["values"]["cmp"]) > 0
    screenshots(page, tmp_path, "whole-recording-difference")
    page.evaluate("window.imuscope.setCompare(null)")
    page.wait_for_function("window.imuscope && window.imuscope._internals.charts.recording.spec.quantity === 'euler'",
                           timeout=timeout_s(20) * MS)
    expect(header).not_to_contain_text("₂", timeout=timeout_s(10) * MS)
