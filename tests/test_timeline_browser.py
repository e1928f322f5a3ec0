"""The replay timeline in a real browser (Debian's chromium via Playwright) against a real gateway:
pause, seek and read the chart cursor (the CSV row at that time), speed, the end, a viewer following."""

import time

import pytest
from playwright.sync_api import Page, expect

from gateway.outputs.csv_recording import CsvRecorder, read_recording
from gateway.sources.simulator import Simulator

from conftest import timeout_s

pytestmark = pytest.mark.browser
MS = 1000


def write_recording(path, seconds: float, rate_hz: float = 100.0):
    with CsvRecorder(path) as rec:
        for s in Simulator("motion", rate_hz, seed=11).samples(seconds):
            rec.write(s, None)
    return path


def row_at(path, t_s: float):
    """The CSV row the chart shows at t_s: the last one at or before it."""
    rows = [s for s, _ in read_recording(path)]
    return [s for s in rows if s.t_s <= t_s][-1]


def open_replay(page: Page, url: str) -> None:
    page.goto(url)
    expect(page.get_by_test_id("timeline")).to_be_visible(timeout=timeout_s(15) * MS)


def wait_for_timeline(page: Page, condition: str) -> None:
    """condition: a JS expression over `tl` (the timeline the page shows)."""
    page.wait_for_function(f"(() => {{ const tl = window.imuscope && window.imuscope.timeline(); return tl && ({condition}); }})()",
                           timeout=timeout_s(10) * MS)


def test_pause_seek_and_read_the_cursor_value_of_the_csv_row(page: Page, gateway_process, tmp_path):
    path = write_recording(tmp_path / "session.csv", 20.0)
    g = gateway_process("--source", f"replay:{path}", "--filter", "complementary")
    open_replay(page, g.http_url + "/")
    wait_for_timeline(page, "tl.state === 'playing'")
    page.get_by_test_id("timeline-play").click()  # pause
    expect(page.get_by_test_id("timeline-state")).to_have_text("paused", timeout=timeout_s(10) * MS)
    page.get_by_test_id("timeline-slider").fill("7.5")  # as a drag ends there
    wait_for_timeline(page, "tl.t_s === 7.5")
    page.wait_for_function("window.imuscope && window.imuscope.latest().t === 7.5", timeout=timeout_s(10) * MS)
    # hover the accelerometer chart at that time: the cursor shows the row's values, with the unit (the
    # chart holds the 10 s before the seek's position too: the nearest of its points, a pixel apart)
    point = page.evaluate("window.imuscope.chartPoint('accel', 7.5)")
    page.mouse.move(point["x"], point["y"])
    page.wait_for_function("window.imuscope && window.imuscope.cursorValues('accel') !== null", timeout=timeout_s(10) * MS)
    shown = page.evaluate("window.imuscope.cursorValues('accel')")
    assert shown["t_s"] == pytest.approx(7.5, abs=0.05)
    expected = row_at(path, shown["t_s"])
    assert expected.t_s == pytest.approx(shown["t_s"], abs=1e-9)
    assert [shown["values"][c] for c in ("ax", "ay", "az")] == pytest.approx(list(expected.accel_mps2), abs=1e-4)
    label = page.get_by_test_id("cursor-accel-ax").inner_text()
    assert label.endswith("m/s²") and float(label.split()[0]) == pytest.approx(expected.accel_mps2[0], abs=1e-2)
    # every other chart's cursor follows (one synced cursor)
    assert page.get_by_test_id("cursor-gyro-gx").inner_text().endswith("°/s")


def test_the_speed_select_changes_the_pace(page: Page, gateway_process, tmp_path):
    path = write_recording(tmp_path / "session.csv", 60.0)
    g = gateway_process("--source", f"replay:{path}")
    open_replay(page, g.http_url + "/")
    wait_for_timeline(page, "tl.t_s > 0.5")
    page.get_by_test_id("timeline-speed").select_option("10")
    wait_for_timeline(page, "tl.speed === 10")
    t0 = page.evaluate("window.imuscope.timeline().t_s")
    started = time.monotonic()
    wait_for_timeline(page, f"tl.t_s >= {t0 + 8}")  # 8 s of recording: 0.8 s at 10x, 8 s at 1x
    assert time.monotonic() - started < timeout_s(4)


def test_a_replay_that_ends_says_ended_and_plays_again(page: Page, gateway_process, tmp_path):
    path = write_recording(tmp_path / "short.csv", 1.0)
    g = gateway_process("--source", f"replay:{path}@5")
    open_replay(page, g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("ended", timeout=timeout_s(15) * MS)
    expect(page.get_by_test_id("timeline-play")).to_have_text("play again")
    before = page.evaluate("window.imuscope.samplesReceived()")
    page.get_by_test_id("timeline-play").click()
    # it plays the second again (100 rows; "connected" lasts 0.2 s at 5x, too short to be sure to see)
    # and ends again
    page.wait_for_function(f"window.imuscope && window.imuscope.samplesReceived() >= {before} + 90", timeout=timeout_s(10) * MS)
    expect(page.get_by_test_id("connection")).to_have_text("ended", timeout=timeout_s(10) * MS)
    expect(page.get_by_test_id("timeline-play")).to_have_text("play again")


def test_a_viewer_follows_the_operators_seek_and_cannot_control(page: Page, gateway_process, tmp_path):
    path = write_recording(tmp_path / "session.csv", 20.0)
    g = gateway_process("--source", f"replay:{path}", "--share", "--host", "127.0.0.1")
    viewer_link = g.wait_for_line("viewer link").split("): ", 1)[1].strip()
    operator_link = g.wait_for_line("operator link").split("): ", 1)[1].strip()
    open_replay(page, operator_link)
    viewer = page.context.new_page()
    open_replay(viewer, viewer_link)
    expect(viewer.get_by_test_id("timeline-slider")).to_be_disabled()
    expect(viewer.get_by_test_id("timeline-play")).to_be_disabled()
    wait_for_timeline(page, "tl.state === 'playing'")  # (so the click is a pause)
    page.get_by_test_id("timeline-play").click()
    wait_for_timeline(page, "tl.state === 'paused'")
    page.evaluate("window.imuscope.replayControl({action: 'seek', t_s: 12.0})")
    wait_for_timeline(viewer, "tl.state === 'paused' && tl.t_s === 12")
    viewer.wait_for_function("window.imuscope && window.imuscope.latest().t === 12", timeout=timeout_s(10) * MS)
    expect(viewer.get_by_test_id("timeline-position")).to_have_text(  # (drawn in the next frame) last row of 20 s at 100 Hz
        "00:12.000 / 00:19.990", timeout=timeout_s(10) * MS)
    # what the viewer sends is refused (its controls are off; the message itself too)
    viewer.evaluate("window.imuscope.replayControl({action: 'play'})")
    expect(viewer.get_by_test_id("messages")).to_contain_text("forbidden", timeout=timeout_s(10) * MS)


def test_the_timeline_counts_recording_time_from_the_first_sample_and_shows_the_wall_clock_start(
        page: Page, gateway_process, tmp_path):
    """A device clock that started long before the recording (t from 6.76 s): the bar reads 0 at the
    first sample and the duration the recordings list gives; the file's name tells the start."""
    import dataclasses
    import json
    import urllib.request

    recordings = tmp_path / "recordings"
    recordings.mkdir()
    name = "20261224-130512-main.csv"
    with CsvRecorder(recordings / name) as rec:
        for s in Simulator("motion", 100.0, seed=11).samples(10.0):
            rec.write(dataclasses.replace(s, t_s=round(s.t_s + 6.76, 6)), None)
    g = gateway_process("--source", f"replay:{recordings / name}", "--recordings-dir", str(recordings))
    open_replay(page, g.http_url + "/")
    page.evaluate("window.imuscope.replayControl({action: 'pause'})")  # playing: paused; ended: stays
    page.evaluate("window.imuscope.replayControl({action: 'seek', t_s: 6.76 + 2.5})")  # and paused there
    wait_for_timeline(page, "tl.state === 'paused' && Math.abs(tl.t_s - 9.26) < 1e-6")
    with urllib.request.urlopen(g.http_url + "/recordings", timeout=timeout_s(10)) as response:
        entry = {e["name"]: e for e in json.loads(response.read())["recordings"]}[name]
    expect(page.get_by_test_id("timeline-position")).to_have_text(
        f"00:02.500 / 00:{entry['duration_s']:06.3f}", timeout=timeout_s(10) * MS)
    assert entry["duration_s"] == pytest.approx(9.99)
    expect(page.get_by_test_id("timeline-wall-start")).to_have_text("started 2026-12-24 13:05:12")
    # the charts' cursor reads recording time too (the device clock's 9.26 s is 2.5 s into the recording)
    page.wait_for_function("window.imuscope && window.imuscope.latest().t === 9.26", timeout=timeout_s(10) * MS)
    point = page.evaluate("window.imuscope.chartPoint('accel', 9.26)")
    page.mouse.move(point["x"], point["y"])
    page.wait_for_function("window.imuscope && window.imuscope.cursorValues('accel') !== null", timeout=timeout_s(10) * MS)
    shown = page.evaluate("window.imuscope.cursorValues('accel')")
    expect(page.get_by_test_id("cursor-accel-t")).to_have_text(f"t {shown['t_s'] - 6.76:.3f} s")
    assert shown["t_s"] == pytest.approx(9.26, abs=0.05)
    page.mouse.move(0, 0)
    page.evaluate("window.imuscope.replayControl({action: 'seek', t_s: 6.76})")  # the first sample
    expect(page.get_by_test_id("timeline-position")).to_have_text("00:00.000 / 00:09.990", timeout=timeout_s(10) * MS)
