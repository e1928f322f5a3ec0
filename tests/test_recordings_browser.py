"""Recording from the dashboard in a real browser (Debian's chromium via Playwright) against a real
`python -m gateway`: record, find it in /recordings, replay it, go back to live, delete it; a shared
viewer sees that a recording runs and has no record button."""

import json
import re
import urllib.request

import pytest
from playwright.sync_api import Page, expect
from websockets.sync.client import connect

from conftest import timeout_s

pytestmark = pytest.mark.browser

MS = 1000


def listed(url: str) -> dict[str, dict]:
    with urllib.request.urlopen(url, timeout=timeout_s(10)) as response:
        return {e["name"]: e for e in json.loads(response.read())["recordings"]}


def test_record_from_the_dashboard_find_replay_and_delete_it(page: Page, gateway_process, tmp_path):
    recordings = tmp_path / "recordings"
    g = gateway_process("--source", "sim:motion@100", "--recordings-dir", str(recordings))
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)

    page.get_by_role("button", name="record", exact=True).click()
    status = page.get_by_test_id("recording-status")
    expect(status).to_contain_text("● REC", timeout=timeout_s(10) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.recording().rows > 150", timeout=timeout_s(15) * MS)
    assert re.search(r"\d{8}-\d{6}-main\.csv · [\d.]+ s · \d+ rows · [\d.]+ KiB", status.inner_text())
    name = page.evaluate("window.imuscope.recording().name")
    page.get_by_role("button", name="stop recording").click()
    page.wait_for_function("window.imuscope && window.imuscope.recording().state === 'stopped'", timeout=timeout_s(10) * MS)

    entry = listed(g.http_url + "/recordings")[name]
    assert entry["rows"] > 150 and entry["running"] is False and entry["format"] == "csv"
    assert (recordings / name).stat().st_size == entry["bytes"]

    page.get_by_role("button", name="recordings", exact=True).click()
    row = page.locator(f'[data-testid="recordings-list"] tr[data-name="{name}"]')
    expect(row).to_be_visible(timeout=timeout_s(10) * MS)
    assert int(row.locator(".rec-rows").inner_text()) == entry["rows"]
    assert row.get_by_role("link", name=f"download {name}").get_attribute("href") == f"/recordings/{name}"

    row.get_by_role("button", name=f"replay {name}").click()
    expect(page.get_by_test_id("source")).to_contain_text(f"replay of {name}", timeout=timeout_s(10) * MS)
    page.get_by_role("button", name="back to live").click()
    expect(page.get_by_test_id("source")).to_contain_text("simulator", timeout=timeout_s(10) * MS)

    page.once("dialog", lambda dialog: dialog.accept())
    row.get_by_role("button", name=f"delete {name}").click()
    expect(row).to_have_count(0, timeout=timeout_s(10) * MS)
    assert name not in listed(g.http_url + "/recordings") and not (recordings / name).exists()
    assert not errors


def test_a_viewer_sees_the_recording_run_but_has_no_record_button(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:rest@50", "--share", "--host", "127.0.0.1",
                        "--recordings-dir", str(tmp_path / "recordings"))
    viewer_link = re.search(r"https?://\S+", g.wait_for_line("viewer link")).group(0)
    operator_token = g.wait_for_line("operator link").rsplit("token=", 1)[1]
    page.goto(viewer_link)
    expect(page.get_by_test_id("shared-badge")).to_be_visible(timeout=timeout_s(15) * MS)
    with connect(f"{g.ws_url}?token={operator_token}", open_timeout=timeout_s(10)) as operator:
        operator.recv(timeout=timeout_s(10))  # hello
        operator.send(json.dumps({"type": "record", "action": "start"}))
        expect(page.get_by_test_id("recording-status")).to_have_text("● recording", timeout=timeout_s(10) * MS)
        expect(page.get_by_test_id("record-toggle")).to_be_hidden()
        expect(page.get_by_test_id("recordings-toggle")).to_be_hidden()
        assert page.evaluate("window.imuscope.recording().name") is None  # no name reaches a viewer
        operator.send(json.dumps({"type": "record", "action": "stop"}))
        expect(page.get_by_test_id("recording-status")).to_be_hidden(timeout=timeout_s(10) * MS)
    assert len(list((tmp_path / "recordings").iterdir())) == 1


def test_an_mcap_recording_replays_from_its_row_and_a_foreign_one_offers_its_imu_topics(page: Page, gateway_process,
                                                                                         tmp_path):
    from test_mcap_foreign import write_foreign

    recordings = tmp_path / "recordings"
    recordings.mkdir()
    write_foreign(recordings / "robot.mcap", 400, topics=("/left/imu", "/right/imu"))
    g = gateway_process("--source", "sim:motion@100", "--recordings-dir", str(recordings))
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)

    page.get_by_test_id("record-format").select_option("mcap")
    page.get_by_role("button", name="record", exact=True).click()
    page.wait_for_function("window.imuscope && window.imuscope.recording().rows > 100", timeout=timeout_s(15) * MS)
    name = page.evaluate("window.imuscope.recording().name")
    assert name.endswith(".mcap")
    page.get_by_role("button", name="stop recording").click()
    page.wait_for_function("window.imuscope && window.imuscope.recording().state === 'stopped'", timeout=timeout_s(10) * MS)

    page.get_by_role("button", name="recordings", exact=True).click()
    row = page.locator(f'[data-testid="recordings-list"] tr[data-name="{name}"]')
    expect(row).to_be_visible(timeout=timeout_s(10) * MS)
    expect(row.get_by_test_id("recording-topic")).to_have_count(0)  # ours: one IMU topic, nothing to pick
    row.get_by_role("button", name=f"replay {name}").click()
    expect(page.get_by_test_id("source")).to_contain_text(f"replay of {name}", timeout=timeout_s(10) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.timeline && window.imuscope.timeline().end_s > 0",
                           timeout=timeout_s(10) * MS)
    page.wait_for_function("window.imuscope && window.imuscope._internals.ghost.labels().main === 'replay: vqf'",
                           timeout=timeout_s(10) * MS)  # the 3D label names a replay a replay

    foreign = page.locator('[data-testid="recordings-list"] tr[data-name="robot.mcap"]')
    expect(foreign).to_be_visible(timeout=timeout_s(10) * MS)
    pick = foreign.get_by_test_id("recording-topic")
    assert pick.locator("option").all_inner_texts() == ["/left/imu", "/right/imu"]
    pick.select_option("/right/imu")
    foreign.get_by_role("button", name="replay robot.mcap").click()
    expect(page.get_by_test_id("source")).to_contain_text("replay of robot.mcap (right/imu) at 1×", timeout=timeout_s(10) * MS)
    assert listed(g.http_url + "/recordings")["robot.mcap"]["topics"] == ["/left/imu", "/right/imu"]
    assert not errors
