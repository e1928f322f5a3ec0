"""The dashboard's layout at three screen sizes (1280x800, 1024x640, 390x844) in a real browser
(Debian's chromium) against a real gateway: every visible control and readout is inside the
viewport across, the first screen's key items are on it, and no two of them overlap (bounding
boxes clipped by the scrolling boxes around them; an element and what it contains do not count,
nor overlays inside the 3D view). Screenshots of each screen stay in the test's tmp_path."""

from __future__ import annotations

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from test_timeline_browser import write_recording

pytestmark = pytest.mark.browser
MS = 1000
SIZES = [(1280, 800), (1024, 640), (390, 844)]

# What is a control or a readout: every interactive element, the top bar's and the readouts' fields,
# the health chips, the chart canvases and headers, the 3D canvas.
ITEMS = ("button, select, input, a[href], [data-testid='connection'], .bar-status > .field, .readouts > .field,"
         " .chip, .shared-badge, .rec-status, .filter-blurb, .timeline > span, .chart header,"
         " .chart-plot canvas, [data-testid='view3d'], .legend3d")
# The first screen's key items: on it at scroll 0 (desktop: the top bar too).
KEY = ["view3d", "quaternion", "euler", "health", "rate", "connection", "source"]
KEY_DESKTOP = KEY + ["charts-toggle"]

MEASURE = """(selector) => {
  const vw = document.documentElement.clientWidth, vh = window.innerHeight;
  const view3d = document.querySelector('[data-testid="view3d"]');
  const clipOf = (el) => {  // the element's box cut by every ancestor that clips its overflow
    const r = el.getBoundingClientRect();
    let box = { l: r.left, t: r.top, r: r.right, b: r.bottom };
    for (let a = el.parentElement; a; a = a.parentElement) {
      const cs = getComputedStyle(a);
      if (cs.overflowX === 'visible' && cs.overflowY === 'visible') continue;
      if (a === document.body || a === document.documentElement) continue;
      const q = a.getBoundingClientRect();
      box = { l: Math.max(box.l, q.left), t: Math.max(box.t, q.top), r: Math.min(box.r, q.right), b: Math.min(box.b, q.bottom) };
    }
    return { raw: { l: r.left, t: r.top, r: r.right, b: r.bottom }, box };
  };
  const shown = (el) => {
    if (!el.getClientRects().length) return false;
    const cs = getComputedStyle(el);
    return cs.visibility !== 'hidden' && cs.display !== 'none' && Number(cs.opacity) > 0;
  };
  const all = [...document.querySelectorAll(selector)].filter(shown);
  const items = [];
  for (const el of all) {
    const { raw, box } = clipOf(el);
    if (box.r - box.l < 1 || box.b - box.t < 1) continue;  // scrolled out of its box
    const name = el.dataset.testid || `${el.tagName.toLowerCase()}.${el.className || ''}:` + (el.textContent || '').trim().slice(0, 24);
    items.push({ el, name, raw, box, overlay: view3d && el !== view3d && view3d.parentElement.contains(el) });
  }
  const out = { vw, vh, outside: [], overlaps: [], names: items.map((i) => i.name) };
  for (const i of items) {
    if (i.raw.l < -0.5 || i.raw.r > vw + 0.5) out.outside.push(`${i.name} [${Math.round(i.raw.l)}, ${Math.round(i.raw.r)}]`);
  }
  for (let a = 0; a < items.length; a++) for (let b = a + 1; b < items.length; b++) {
    const A = items[a], B = items[b];
    if (A.el.contains(B.el) || B.el.contains(A.el)) continue;
    // overlays of the 3D view (its reset button, legend, panels) lie on its canvas by design
    if ((A.el === view3d && B.overlay) || (B.el === view3d && A.overlay)) continue;
    const w = Math.min(A.box.r, B.box.r) - Math.max(A.box.l, B.box.l);
    const h = Math.min(A.box.b, B.box.b) - Math.max(A.box.t, B.box.t);
    if (w > 1 && h > 1) out.overlaps.push(`${A.name} x ${B.name} (${Math.round(w)}x${Math.round(h)} px)`);
  }
  return out;
}"""


def check_every_size(page: Page, tmp_path, label: str, extra_key: tuple[str, ...] = ()) -> None:
    for width, height in SIZES:
        page.set_viewport_size({"width": width, "height": height})
        page.evaluate("window.scrollTo(0, 0)")
        page.wait_for_function("() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))")
        page.screenshot(path=str(tmp_path / f"{label}-{width}x{height}.png"), full_page=True)
        found = page.evaluate(MEASURE, ITEMS)
        assert len(found["names"]) > 15, found["names"]
        assert found["outside"] == [], f"{label} at {width}x{height}: outside the viewport: {found['outside']}"
        assert found["overlaps"] == [], f"{label} at {width}x{height}: overlapping: {found['overlaps']}"
        key = (KEY_DESKTOP if width > 760 else KEY) + list(extra_key)
        for testid in key:
            item = page.get_by_test_id(testid)
            if not item.is_visible():
                continue  # e.g. an operator control on a viewer's page
            box = item.bounding_box()
            assert box["y"] >= 0 and box["y"] + min(box["height"], 40) <= height, \
                f"{label} at {width}x{height}: {testid} is not on the first screen: {box}"


def wait_connected(page: Page) -> None:
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 20", timeout=timeout_s(15) * MS)


def test_the_simulator_dashboard_comparing_two_filters(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:motion@100")
    page.goto(g.http_url + "/")
    wait_connected(page)
    page.get_by_test_id("compare-select").select_option("gyro")
    expect(page.get_by_test_id("chart-compare")).to_be_visible(timeout=timeout_s(10) * MS)
    check_every_size(page, tmp_path, "sim-compare")


def test_with_the_calibration_panel_open(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:motion@100", "--calibration", str(tmp_path / "cal.json"))
    page.goto(g.http_url + "/")
    wait_connected(page)
    page.get_by_test_id("calibration-toggle").click()
    expect(page.get_by_test_id("calibration-panel")).to_be_visible()
    check_every_size(page, tmp_path, "calibration")


def test_a_shared_stream_for_the_operator_and_a_viewer(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:motion@100", "--share", "--host", "127.0.0.1")
    viewer = g.wait_for_line("viewer link").split("): ", 1)[1].strip()
    operator = g.wait_for_line("operator link").split("): ", 1)[1].strip()
    page.goto(operator)
    wait_connected(page)
    check_every_size(page, tmp_path, "shared-operator")
    page.goto(viewer)
    wait_connected(page)
    expect(page.get_by_test_id("shared-badge")).to_be_visible()
    check_every_size(page, tmp_path, "shared-viewer", ("shared-badge",))


def test_a_replay_with_its_timeline(page: Page, gateway_process, tmp_path):
    path = write_recording(tmp_path / "session.csv", 30.0)
    g = gateway_process("--source", f"replay:{path}")
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("timeline")).to_be_visible(timeout=timeout_s(15) * MS)
    wait_connected(page)
    check_every_size(page, tmp_path, "replay", ("timeline-play",))


def test_the_screenshots_are_kept(page: Page, gateway_process, tmp_path):
    """One screen per size, for a person to look at (tmp_path), beside the overlap checks."""
    g = gateway_process("--source", "sim:motion@100")
    page.goto(g.http_url + "/")
    wait_connected(page)
    check_every_size(page, tmp_path, "plain")
    shots = sorted(p.name for p in tmp_path.glob("plain-*.png"))
    assert shots == ["plain-1024x640.png", "plain-1280x800.png", "plain-390x844.png"]
    assert all((tmp_path / s).stat().st_size > 10_000 for s in shots)


# --- issue 20, finding 3: a layout that does not move, chips that read whole ---------------------------

LONGEST_FLAGS = {"mode": "9D", "heading": "disturbed", "accel_rejected": True, "mag_disturbed": True, "at_rest": True,
                 "warming_up": False, "pushed": True}
FORCE_FLAGS = """(f) => {  // every sample from now on carries these flags, for both filters
  const c = window.imuscope._internals.connection;
  const handle = c.handleMessage.bind(c);
  const set = (s) => { if (s && typeof s === 'object') { s.health = f; s.health2 = f; } };
  c.handleMessage = (m) => {
    if (m && m.type === 'sample') set(m);
    if (m && m.type === 'samples' && Array.isArray(m.samples)) m.samples.forEach(set);
    handle(m);
  };
}"""
CHIPS = """() => {
  const health = document.querySelector('[data-testid="health"]');
  const box = health.closest('.health-field').getBoundingClientRect();
  return { fit: health.dataset.fit, title: health.title, label: health.getAttribute('aria-label'),
    chips: [...health.querySelectorAll('.chip')].filter((c) => c.getClientRects().length).map((c) => {
      const r = c.getBoundingClientRect();
      const after = getComputedStyle(c, '::after').content;
      return { text: c.textContent, shown: after && after !== 'none' && after !== 'normal' ? after : c.textContent,
        title: c.title, cut: c.scrollWidth > c.clientWidth + 1, inside: r.left >= box.left - 0.5 && r.right <= box.right + 0.5 };
    }) };
}"""


@pytest.mark.parametrize("size", SIZES[:2], ids=[f"{w}x{h}" for w, h in SIZES[:2]])
def test_the_longest_health_chips_read_whole_or_by_a_short_name(page: Page, gateway_process, tmp_path, size):
    page.set_viewport_size({"width": size[0], "height": size[1]})
    g = gateway_process("--source", "sim:motion@100")
    page.goto(g.http_url + "/")
    wait_connected(page)
    for flags, compare, label in ((None, None, "plain"), (LONGEST_FLAGS, None, "longest"),
                                  (LONGEST_FLAGS, "complementary", "longest-comparing")):
        if compare:
            page.get_by_test_id("compare-select").select_option(compare)
            expect(page.get_by_test_id("health")).to_contain_text(f"vs {compare}", timeout=timeout_s(10) * MS)
        if flags:
            page.evaluate(FORCE_FLAGS, flags)
            expect(page.get_by_test_id("health")).to_contain_text("magnetic disturbance", timeout=timeout_s(10) * MS)
        page.wait_for_function("() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))")
        found = page.evaluate(CHIPS)
        page.screenshot(path=str(tmp_path / f"health-{label}-{size[0]}x{size[1]}.png"))
        assert found["chips"], found
        for chip in found["chips"]:
            # what the chip shows reads whole, inside the row; its whole text is its title's start
            assert not chip["cut"] and chip["inside"], (label, size, found)
            assert chip["title"].startswith(chip["text"].rstrip(":")), chip
        # the row's whole text for hover and screen readers, whatever the chips show
        assert found["label"] == f"health: {found['title']}" and "—" not in found["title"]
        if label == "longest-comparing":
            assert "vs complementary" in found["title"] and "magnetic disturbance" in found["title"]
        if size[0] == 1024 and flags:
            assert found["fit"] in ("short", "fold", "tight"), found  # 1024 px has no room for the whole texts


ROWS = """() => {
  const rect = (el) => { const r = el.getBoundingClientRect(); return [Math.round(r.top), Math.round(r.height)]; };
  const shown = (el) => el.getClientRects().length > 0;
  return {
    topbar: rect(document.querySelector('.topbar')),
    rows: [...document.querySelectorAll('.readout-row')].map(rect),
    readouts: rect(document.querySelector('.readouts')),
    view: rect(document.querySelector('[data-testid="view3d"]')),
    charts: [...document.querySelectorAll('.chart:not([hidden]) header')].filter(shown).map(rect),
    // each select: its chosen option's text, and whether the select is wide enough to show it whole
    selects: [...document.querySelectorAll('.topbar select')].filter(shown).map((s) => {
      const o = s.selectedOptions[0];
      const probe = document.createElement('span');
      probe.style.cssText = `position:absolute;visibility:hidden;white-space:nowrap;font:${getComputedStyle(s).font}`;
      probe.textContent = o ? o.textContent : '';
      document.body.append(probe);
      const need = probe.getBoundingClientRect().width;
      probe.remove();
      return { id: s.dataset.testid, text: o ? o.textContent : '', whole: need <= s.clientWidth - 4 };
    }),
  };
}"""


@pytest.mark.parametrize("size", SIZES[:2], ids=[f"{w}x{h}" for w, h in SIZES[:2]])
def test_no_row_moves_when_recording_starts_the_source_changes_or_the_health_text_changes(
        page: Page, gateway_process, tmp_path, size):
    page.set_viewport_size({"width": size[0], "height": size[1]})
    g = gateway_process("--source", "sim:motion@100", "--recordings-dir", str(tmp_path / "rec"))
    page.goto(g.http_url + "/")
    wait_connected(page)
    settle = "() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))"
    page.wait_for_function(settle)
    before = page.evaluate(ROWS)
    assert all(s["whole"] for s in before["selects"]), before["selects"]

    def same(label: str, *, selects: bool = True) -> None:
        page.wait_for_function(settle)
        now = page.evaluate(ROWS)
        page.screenshot(path=str(tmp_path / f"rows-{label}-{size[0]}x{size[1]}.png"))
        for part in ("topbar", "rows", "readouts", "view", "charts"):
            assert now[part] == before[part], f"{label} at {size}: {part} moved: {before[part]} -> {now[part]}"
        assert all(s["whole"] for s in now["selects"]), (label, now["selects"])
        if selects:
            assert now["selects"] == before["selects"], (label, before["selects"], now["selects"])

    page.get_by_test_id("record-toggle").click()
    expect(page.get_by_test_id("recording-status")).to_contain_text("REC", timeout=timeout_s(10) * MS)
    page.wait_for_function("document.querySelector('[data-testid=recording-status]').textContent.includes('rows')",
                           timeout=timeout_s(10) * MS)
    same("recording")
    page.evaluate(FORCE_FLAGS, LONGEST_FLAGS)  # the longest health text of one filter
    expect(page.get_by_test_id("health")).to_contain_text("magnetic disturbance", timeout=timeout_s(10) * MS)
    same("recording-longest-health")
    page.get_by_test_id("record-toggle").click()
    expect(page.get_by_test_id("recording-status")).to_be_hidden(timeout=timeout_s(10) * MS)
    same("stopped")
    # another source: a replay of that recording (its timeline row comes with it, by design: the top bar
    # and the readouts stay), then the live source again (everything as before)
    page.get_by_test_id("recordings-toggle").click()
    replay = page.get_by_test_id("recording-replay")
    expect(replay.first).to_be_visible(timeout=timeout_s(10) * MS)
    replay.first.click()
    page.wait_for_function("window.imuscope && window.imuscope._internals.state.source.kind === 'replay'", timeout=timeout_s(10) * MS)
    page.get_by_test_id("recordings-close").click()
    expect(page.get_by_test_id("timeline")).to_be_visible(timeout=timeout_s(10) * MS)
    page.wait_for_function(settle)
    during = page.evaluate(ROWS)
    page.screenshot(path=str(tmp_path / f"rows-replay-{size[0]}x{size[1]}.png"))
    assert during["topbar"] == before["topbar"] and during["rows"] == before["rows"], (before, during)
    assert during["readouts"] == before["readouts"] and all(s["whole"] for s in during["selects"]), during
    page.get_by_test_id("recordings-toggle").click()
    page.get_by_test_id("recordings-live").click()
    page.wait_for_function("window.imuscope && window.imuscope._internals.state.source.kind !== 'replay'", timeout=timeout_s(10) * MS)
    page.get_by_test_id("recordings-close").click()
    expect(page.get_by_test_id("recordings-panel")).to_be_hidden()
    expect(page.get_by_test_id("timeline")).to_be_hidden(timeout=timeout_s(10) * MS)
    same("live-again", selects=False)  # (the filter select names the live source's filter again)


# --- issue 21: the replay bar keeps one row with a recording's markers ---------------------------------

TIMELINE_ROWS = """() => {
  const bar = document.querySelector('[data-testid="timeline"]');
  const r = bar.getBoundingClientRect();
  const parts = [...bar.querySelectorAll(':scope > *, .marker-tools > *')]
    .filter((el) => el.getClientRects().length && !el.classList.contains('timeline-markers')
      && !el.classList.contains('marker-tools'))
    .map((el) => { const b = el.getBoundingClientRect();
      return { name: el.dataset.testid || el.tagName.toLowerCase(), top: b.top, bottom: b.bottom, left: b.left, right: b.right }; });
  return { top: r.top, height: r.height, parts,
    scroll: document.documentElement.scrollWidth - document.documentElement.clientWidth };
}"""


def test_a_replay_with_markers_keeps_its_timeline_on_one_row(page: Page, gateway_process, tmp_path):
    """The marker tools (previous, the list, next) join the bar without a second row at 1280x800 and
    1024x640, the rows around it where they are without markers; at 390x844 nothing scrolls sideways."""
    from gateway.outputs.markers import Marker, write_sidecar
    plain = write_recording(tmp_path / "plain.csv", 30.0)
    marked = write_recording(tmp_path / "20261224-101500-marked.csv", 30.0)
    write_sidecar(marked, [Marker("start of the long jump run-up", 3.0, 3.0), Marker("landing", 21.5, 21.5)])
    settle = "() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))"
    shown = {}
    for label, path in (("plain", plain), ("markers", marked)):
        g = gateway_process("--source", f"replay:{path}")
        page.set_viewport_size({"width": 1280, "height": 800})
        page.goto(g.http_url + "/")
        expect(page.get_by_test_id("timeline")).to_be_visible(timeout=timeout_s(15) * MS)
        wait_connected(page)
        if label == "markers":
            expect(page.get_by_test_id("marker-tick")).to_have_count(2, timeout=timeout_s(15) * MS)
            expect(page.get_by_test_id("marker-list")).to_be_visible()
        for width, height in SIZES:
            page.set_viewport_size({"width": width, "height": height})
            page.wait_for_function(settle)
            page.screenshot(path=str(tmp_path / f"timeline-{label}-{width}x{height}.png"))
            shown[label, width] = {**page.evaluate(TIMELINE_ROWS), "rows": page.evaluate(ROWS)}
        check_every_size(page, tmp_path, f"timeline-{label}", ("timeline-play",))
        if label == "markers":  # the longest state text ("computing filters N %", after a filter switch)
            page.evaluate("window.imuscope.replayControl({action: 'pause'})")
            page.wait_for_function("window.imuscope && window.imuscope.timeline().state === 'paused'", timeout=timeout_s(10) * MS)
            page.evaluate("""() => {  // every timeline message from now on says the pass is at 45 %
              const c = window.imuscope._internals.connection;
              const handle = c.handleMessage.bind(c);
              c.handleMessage = (m) => handle(m && m.type === 'timeline' ? { ...m, filters_progress: 0.45 } : m);
            }""")
            for width, height in SIZES[:2]:
                page.set_viewport_size({"width": width, "height": height})
                page.wait_for_function(settle)
                expect(page.get_by_test_id("timeline-state")).to_have_attribute("title", "paused · computing filters 45 %")
                page.screenshot(path=str(tmp_path / f"timeline-computing-{width}x{height}.png"))
                shown["computing", width] = page.evaluate(TIMELINE_ROWS)
        g.stop()
    for width, _ in SIZES:
        got = shown["markers", width]
        assert got["scroll"] <= 0, (width, got)  # no sideways scroll at any size
        names = [p["name"] for p in got["parts"]]
        assert {"marker-prev", "marker-list", "marker-next", "timeline-slider", "timeline-play"} <= set(names), names
        if width < 760:
            continue
        # one row: every part of the bar beside every other (none below another), the bar as high as without
        for p in got["parts"]:
            assert p["top"] < min(q["bottom"] for q in got["parts"]), (width, p, got["parts"])
        assert got["height"] == shown["plain", width]["height"], (width, got["height"], shown["plain", width]["height"])
        computing = shown["computing", width]
        assert computing["height"] == got["height"], (width, computing)
        for p in computing["parts"]:
            assert p["top"] < min(q["bottom"] for q in computing["parts"]), (width, p, computing["parts"])
        for part in ("topbar", "readouts", "view", "charts"):
            assert got["rows"][part] == shown["plain", width]["rows"][part], (width, part)
        # the slider keeps room to be aimed at
        slider = next(p for p in got["parts"] if p["name"] == "timeline-slider")
        assert slider["right"] - slider["left"] >= 120, (width, slider)
