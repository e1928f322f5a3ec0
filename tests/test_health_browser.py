"""The dashboard's filter health, comparison and filter controls in a real browser (Debian's chromium)
against a real gateway: chips worded from each filter's own flags, both boards labelled, the difference
chart's warm-up note, filter descriptions and the switch note, one form of units, one set of axis colours."""

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s

pytestmark = pytest.mark.browser

MS = 1000


def open_dashboard(page: Page, g) -> list[str]:
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(g.http_url + "/")
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    return errors


def wait_sensor_time(page: Page, t_s: float, timeout: float = 30) -> None:
    page.wait_for_function(f"window.imuscope && window.imuscope.latest().t > {t_s}", timeout=timeout_s(timeout) * MS)


# Screen rectangles (CSS px) of the visible text sprites in the 3D view, by sprite name.
LABEL_RECTS_JS = """() => {
  const { view } = window.imuscope._internals;
  const cam = view.camera;
  const r = view.canvas.getBoundingClientRect();
  view.scene.updateMatrixWorld(true);
  const out = [];
  view.scene.traverse((o) => {
    if (!o.isSprite) return;
    for (let p = o; p; p = p.parent) if (!p.visible) return;
    const c = new o.position.constructor(); o.getWorldPosition(c);
    const s = new o.position.constructor(); o.getWorldScale(s);
    const v = c.applyMatrix4(cam.matrixWorldInverse);
    const px = [[-1, -1], [1, 1]].map(([dx, dy]) => {
      const q = v.clone(); q.x += (dx * s.x) / 2; q.y += (dy * s.y) / 2;
      q.applyMatrix4(cam.projectionMatrix);
      return [r.left + ((q.x + 1) / 2) * r.width, r.top + ((1 - q.y) / 2) * r.height];
    });
    out.push({ name: o.name, left: px[0][0], right: px[1][0], top: px[1][1], bottom: px[0][1],
               inside: px[0][0] >= r.left && px[1][0] <= r.right && px[1][1] >= r.top && px[0][1] <= r.bottom });
  });
  return out;
}"""


def overlap(a, b) -> bool:
    return a["left"] < b["right"] and b["left"] < a["right"] and a["top"] < b["bottom"] and b["top"] < a["bottom"]


def test_at_rest_the_chips_say_compass_heading_not_disturbed_in_one_form_of_units(page: Page, gateway_process):
    g = gateway_process("--source", "sim:rest@100")  # the default filter, vqf, given the simulator's field
    errors = open_dashboard(page, g)
    wait_sensor_time(page, 5.0)  # past VQF's 3 s warm-up
    health = page.get_by_test_id("health")
    expect(health).to_contain_text("compass heading", timeout=timeout_s(10) * MS)
    expect(health).to_contain_text("at rest", timeout=timeout_s(10) * MS)
    # the bias, in °/s like every angular rate a person reads here, once the first stats arrived
    expect(health).to_contain_text(re.compile(r"gyro bias -?\d+\.\d{2} -?\d+\.\d{2} -?\d+\.\d{2} °/s"),
                                   timeout=timeout_s(10) * MS)
    wait_sensor_time(page, 12.0)
    text = health.inner_text()
    assert "disturb" not in text and "no compass" not in text and "not yet trusted" not in text, text
    assert "rad/s" not in text
    # one form for angles: "°", never "deg", anywhere visible
    assert not re.search(r"\bdeg\b", page.inner_text("body"))
    assert errors == []


def test_every_filter_has_a_description_and_the_axis_colours_are_one_set(page: Page, gateway_process):
    g = gateway_process("--source", "sim:rest@100")
    errors = open_dashboard(page, g)
    options = page.evaluate("""() => [...document.querySelectorAll('[data-testid="filter-select"] option')]
        .map((o) => ({ value: o.value, text: o.textContent, title: o.title }))""")
    assert {o["value"] for o in options} >= {"vqf", "complementary", "fusion", "gyro"}
    for o in options:
        assert len(o["title"]) > 30 and o["title"] != o["value"], o
    blurb = page.get_by_test_id("filter-description")
    page.set_viewport_size({"width": 1600, "height": 900})  # (the layout hides it at 761-1499 px: titles only)
    expect(blurb).to_be_visible()
    vqf_title = next(o["title"] for o in options if o["value"] == "vqf")
    expect(blurb).to_have_text(vqf_title)

    colours = page.evaluate("""async () => {
      const { AXIS_COLOURS } = await import('/src/axis-colours.js');
      const { board, view, charts } = window.imuscope._internals;
      const hex = (m) => '#' + m.color.getHexString();
      const arrowColour = (group, i) => {
        let m = null;
        group.children[i].traverse((o) => { if (o.material && !m) m = o.material; });
        return hex(m);
      };
      const sensor = board.getObjectByName('sensor axes');
      const sensorArrows = sensor.children.filter((o) => !o.isSprite);
      const worldArrows = view.world.inset.axes.children.filter((o) => !o.isSprite); // (the display frame's axes)
      const css = getComputedStyle(document.documentElement);
      const accel = charts.charts.find((c) => c.spec.id === 'accel').spec.series.map((s) => s[2]);
      const legend = [...document.querySelectorAll('.legend3d .cx, .legend3d .cy, .legend3d .cz')].slice(0, 3)
        .map((e) => getComputedStyle(e).color);
      return { table: AXIS_COLOURS, sensor: [0, 1, 2].map((i) => hex(sensorArrows[i].children[0].material)),
               world: [0, 1, 2].map((i) => arrowColour({ children: worldArrows }, i)),
               css: ['--x', '--y', '--z'].map((v) => css.getPropertyValue(v).trim()), chart: accel, legend };
    }""")
    expected = [colours["table"][a] for a in "xyz"]
    assert colours["sensor"] == expected
    assert colours["world"] == expected
    assert colours["css"] == expected
    assert colours["chart"] == expected
    rgb = ["rgb({}, {}, {})".format(*(int(c[i:i + 2], 16) for i in (1, 3, 5))) for c in expected]
    assert colours["legend"] == rgb
    assert errors == []


def test_comparing_labels_both_boards_notes_the_warm_up_and_shows_both_filters_health(page: Page, gateway_process):
    g = gateway_process("--source", "sim:motion@100")
    errors = open_dashboard(page, g)
    wait_sensor_time(page, 4.0)
    page.get_by_test_id("compare-select").select_option("fusion")
    # the new filter starts afresh: the difference chart says it warms up instead of spiking to ~100 deg
    note = page.get_by_test_id("chart-compare-note")
    expect(note).to_contain_text("fusion warming up", timeout=timeout_s(10) * MS)
    expect(page.get_by_test_id("messages")).to_contain_text("comparing with fusion")
    expect(note).to_have_text("", timeout=timeout_s(15) * MS)
    page.wait_for_function("window.imuscope && window.imuscope.ghostQuaternion() !== null", timeout=timeout_s(10) * MS)
    wait_sensor_time(page, page.evaluate("window.imuscope.latest().t") + 1.5)
    y_max = page.evaluate("""() => window.imuscope._internals.charts.charts
        .find((c) => c.spec.id === 'compare').plot.scales.y.max""")
    assert y_max == 20  # the fixed 0..20 deg range: no warm-up spike in the window
    expect(page.get_by_test_id("chart-compare").locator(".chart-unit")).to_have_text("°")

    # both boards carry their filter's name, readable, inside the view, clear of each other and the world axes
    assert page.evaluate("window.imuscope._internals.ghost.labels()") == {
        "main": "live: vqf", "ghost": "compare: fusion (ghost)"}
    rects = {}
    for r in page.evaluate(LABEL_RECTS_JS):
        rects.setdefault(r["name"], []).append(r)
    main, ghost = rects["label live: vqf"][0], rects["label compare: fusion (ghost)"][0]
    for r in (main, ghost):
        assert r["inside"] and r["bottom"] - r["top"] >= 10, r
    assert not overlap(main, ghost)
    world = [r for n in ("label E", "label N", "label S", "label W") for r in rects.get(n, [])]
    assert len(world) >= 3  # the compass letters at the grid's edges (some may be out of view)
    # and the world axes' corner (bottom left of the view, scene.js AXES_INSET_PX)
    box = page.get_by_test_id("view3d").bounding_box()
    inset = {"left": box["x"], "right": box["x"] + 120, "top": box["y"] + box["height"] - 120,
             "bottom": box["y"] + box["height"]}
    for w in world + [inset]:
        assert not overlap(main, w) and not overlap(ghost, w), (w, main, ghost)

    # the comparison filter's own health, after the main one's
    health = page.get_by_test_id("health")
    expect(health).to_contain_text(re.compile(r"\| vs fusion: compass heading"), timeout=timeout_s(10) * MS)
    page.get_by_test_id("compare-select").select_option("gyro")
    expect(health).to_contain_text("vs gyro: gyro only: drifts", timeout=timeout_s(10) * MS)

    # a switch of the live filter says that the gateway restarts it, and why the board may jump
    page.get_by_test_id("filter-select").select_option("complementary")
    messages = page.get_by_test_id("messages")
    expect(messages).to_contain_text("restarts the filter", timeout=timeout_s(10) * MS)
    expect(messages).to_contain_text("board may jump")
    page.wait_for_function("window.imuscope && window.imuscope._internals.ghost.labels().main === 'live: complementary'",
                           timeout=timeout_s(10) * MS)
    assert errors == []


def test_accelerometer_spikes_show_an_accel_rejected_chip_long_enough_to_read(page: Page, gateway_process):
    # Fusion ignores accelerometer readings more than 10 deg off its gravity estimate (the pushes of
    # sim:bumps); a rejection lasts a few to a few hundred samples, the chip at least a second
    g = gateway_process("--source", "sim:bumps@400", "--filter", "fusion")
    errors = open_dashboard(page, g)
    # (each change with the sensor time of the newest sample shown: the chip is held for a second of it; a
    # loaded machine's page may take a backlog of samples faster than they were made, so not wall time)
    page.evaluate("""() => {
      const el = document.querySelector('[data-testid="health"]');
      const now = () => { const s = window.imuscope && window.imuscope.latest(); return s ? s.t : null; };
      window.__healthLog = [[now(), el.textContent]];
      new MutationObserver(() => window.__healthLog.push([now(), el.textContent]))
        .observe(el, { childList: true, subtree: true, characterData: true });
    }""")
    page.wait_for_function("window.__healthLog.some(([, t]) => t.includes('pushed: tilt from gyro'))",
                           timeout=timeout_s(30) * MS)
    wait_sensor_time(page, 25.0, timeout=40)
    log = page.evaluate("window.__healthLog")
    spans, start = [], None
    for t_s, text in log:
        on = "pushed" in text
        if on and start is None:
            start = t_s
        elif not on and start is not None:
            spans.append(t_s - start)
            start = None
    assert spans, log[-5:]
    assert None not in spans and min(spans) >= 0.8, spans  # held a second of sensor time, not a frame
    assert errors == []


def test_with_the_charts_hidden_the_comparison_chips_still_follow_both_filters(page: Page, gateway_process):
    # hidden charts: the page asks for `?fields=q`, whose samples carry no health; stats brings it
    g = gateway_process("--source", "sim:rest@100")
    frames: dict[str, list[str]] = {}  # the text frames each of the page's WebSockets received

    def watch(ws) -> None:
        got = frames.setdefault(ws.url, [])
        ws.on("framereceived", lambda payload: got.append(payload) if isinstance(payload, str) else None)

    page.on("websocket", watch)
    errors = open_dashboard(page, g)
    wait_sensor_time(page, 1.0)
    page.get_by_test_id("charts-toggle").click()
    page.wait_for_function("window.imuscope && window.imuscope._internals.connection.url.includes('fields=q')", timeout=timeout_s(5) * MS)
    expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
    page.evaluate("window.imuscope.setCompare('gyro')")
    health = page.get_by_test_id("health")
    expect(health).to_contain_text("vs gyro: gyro only: drifts", timeout=timeout_s(10) * MS)
    expect(health).to_contain_text(re.compile(r"^compass heading"))  # the main filter's chips stay too
    # a change of the comparison shows, not the old filter's chips
    page.evaluate("window.imuscope.setCompare('fusion')")
    expect(health).to_contain_text(re.compile(r"\| vs fusion: compass heading"), timeout=timeout_s(10) * MS)
    assert "gyro only" not in health.inner_text()
    compact = [f for url, got in frames.items() if "fields=q" in url for f in got]
    compared = [f for f in compact if '"q2":' in f]
    assert compared, "no compared sample reached the ?fields=q connection"
    assert not any('"health":' in f or '"health2":' in f for f in compact)  # the chips came from stats
    assert page.locator("body.charts-hidden").count() == 1
    assert errors == []
