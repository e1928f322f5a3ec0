"""Your own object in place of the board: a GLB and an STL picked from a file (tiny ones made here) are
shown by the render worker, turned by "forward" / "up", kept in the browser across a reload; a file that
is no model says so in one line; "the board" brings the UNO back. Debian's chromium via Playwright
against a real gateway."""

import base64
import json
import struct

import re

import pytest
from playwright.sync_api import Page, expect

from conftest import timeout_s
from test_first_screen_browser import TARGETS_JS
from test_render_worker_browser import blue_share

pytestmark = pytest.mark.browser
MS = 1000

# a unit cube: 8 corners, 12 triangles (outward)
CORNERS = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
FACES = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6),
         (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
ORANGE = [1.0, 0.35, 0.0, 1.0]


def tiny_glb(size=(30.0, 10.0, 5.0)) -> bytes:
    """A GLB holding one orange box mesh (glTF 2.0: a JSON chunk and a BIN chunk)."""
    sx, sy, sz = size
    positions = b"".join(struct.pack("<3f", x * sx / 2, y * sy / 2, z * sz / 2) for x, y, z in CORNERS)
    indices = b"".join(struct.pack("<3H", *f) for f in FACES)
    binary = positions + indices
    binary += b"\0" * (-len(binary) % 4)
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": ORANGE, "metallicFactor": 0.0}}],
        "buffers": [{"byteLength": len(binary)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(positions)},
                        {"buffer": 0, "byteOffset": len(positions), "byteLength": len(indices)}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
                       "min": [-sx / 2, -sy / 2, -sz / 2], "max": [sx / 2, sy / 2, sz / 2]},
                      {"bufferView": 1, "componentType": 5123, "count": 36, "type": "SCALAR"}],
    }
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(binary), b"BIN\0") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def tiny_stl(size=(40.0, 20.0, 8.0)) -> bytes:
    """A binary STL of a box: 80-byte header, the triangle count, 50 bytes per triangle."""
    sx, sy, sz = size
    out = [b"imuscope test box".ljust(80, b" "), struct.pack("<I", len(FACES))]
    for f in FACES:
        out.append(struct.pack("<3f", 0, 0, 0))  # (a zero normal: the loader's own)
        for i in f:
            x, y, z = CORNERS[i]
            out.append(struct.pack("<3f", x * sx / 2, y * sy / 2, z * sz / 2))
        out.append(struct.pack("<H", 0))
    return b"".join(out)


ORANGE_PIXELS_JS = """async (b64) => {
  const img = new Image(); img.src = 'data:image/png;base64,' + b64; await img.decode();
  const c = document.createElement('canvas'); c.width = img.width; c.height = img.height;
  const ctx = c.getContext('2d'); ctx.drawImage(img, 0, 0);
  const d = ctx.getImageData(0, 0, c.width, c.height).data; let n = 0;
  for (let i = 0; i < d.length; i += 4) if (d[i] > 120 && d[i] > d[i + 1] + 50 && d[i + 1] > d[i + 2] + 10) n++;
  return n / (d.length / 4); }"""


GREY_PIXELS_JS = ORANGE_PIXELS_JS.replace(
    "d[i] > 120 && d[i] > d[i + 1] + 50 && d[i + 1] > d[i + 2] + 10",
    "d[i] > 100 && Math.abs(d[i] - d[i + 1]) < 25 && Math.abs(d[i + 1] - d[i + 2]) < 30")


def orange_share(page: Page) -> float:
    return page.evaluate(ORANGE_PIXELS_JS, base64.b64encode(page.get_by_test_id("view3d").screenshot()).decode())


def grey_share(page: Page) -> float:  # a lit grey object (not black: its normals are right)
    return page.evaluate(GREY_PIXELS_JS, base64.b64encode(page.get_by_test_id("view3d").screenshot()).decode())


def drawn_object_is(page: Page, name) -> None:
    """Waits until the worker's picture on screen shows `name` (null: the board), the stream stopped."""
    page.wait_for_function("(n) => { const d = window.imuscope.drawnView(); return d.shown_id === d.sent_id && d.object === n; }",
                           arg=name, timeout=timeout_s(60) * MS)


def open_page(page: Page, url: str) -> None:
    page.goto(url)
    page.wait_for_function("window.imuscope && window.imuscope.drawnView().first_picture_ms !== null "
                           "&& window.imuscope.samplesReceived() > 5", timeout=timeout_s(60) * MS)
    page.evaluate("window.imuscope.disconnect()")  # the picture changes only with the object


def pick(page: Page, name: str, data: bytes) -> None:
    if page.get_by_test_id("object-panel").is_hidden():
        page.get_by_test_id("object-toggle").click()
    page.get_by_test_id("object-file").set_input_files({"name": name, "mimeType": "application/octet-stream", "buffer": data})


def test_a_glb_and_an_stl_become_the_board_and_stay(page: Page, gateway_process, tmp_path):
    g = gateway_process("--source", "sim:rest@100")
    page.set_viewport_size({"width": 1280, "height": 800})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    open_page(page, g.http_url + "/")
    drawn_object_is(page, None)
    blue_board = blue_share(page)
    assert blue_board > 0.01 and orange_share(page) < 0.002

    pick(page, "box.glb", tiny_glb())
    expect(page.get_by_test_id("object-status")).to_have_text("showing box.glb (12 triangles)")
    assert page.evaluate("window.imuscope.object()") == {"name": "box.glb", "format": "gltf", "triangles": 12,
                                                         "forward": "+z", "up": "+y"}
    drawn_object_is(page, "box.glb")
    assert orange_share(page) > 0.01  # the worker draws the orange box ...
    assert blue_share(page) < blue_board / 3  # ... and not the UNO (only the blue z arrow is left)
    page.screenshot(path=str(tmp_path / "object-glb.png"))

    # "this way is forward / up": the file's +x forward, +z up
    page.get_by_test_id("object-forward").select_option("+x")
    page.get_by_test_id("object-up").select_option("+z")
    assert page.evaluate("window.imuscope.object()")["forward"] == "+x"
    assert page.evaluate("window.imuscope.object()")["up"] == "+z"
    page.evaluate("window.imuscope.turnObject('+z', '-z')")
    expect(page.get_by_test_id("object-status")).to_have_text("forward and up must be two different axes (+z, -z)")
    expect(page.get_by_test_id("object-status")).to_have_attribute("data-error", "true")

    # kept in the browser: after a reload it is there again, with its orientation
    open_page(page, g.http_url + "/")
    assert page.evaluate("window.imuscope.objectRestored()") == {"name": "box.glb", "format": "gltf", "triangles": 12,
                                                                 "forward": "+x", "up": "+z"}
    drawn_object_is(page, "box.glb")
    assert orange_share(page) > 0.01

    pick(page, "box.stl", tiny_stl())
    expect(page.get_by_test_id("object-status")).to_have_text("showing box.stl (12 triangles)")
    assert page.evaluate("window.imuscope.object()")["format"] == "stl"
    drawn_object_is(page, "box.stl")
    assert orange_share(page) < 0.002 and blue_share(page) < blue_board / 3
    assert grey_share(page) > 0.01  # a lit grey box
    page.screenshot(path=str(tmp_path / "object-stl.png"))

    # not a model: one line, the object shown stays
    pick(page, "junk.stl", b"this is not a model\n" * 7)
    expect(page.get_by_test_id("object-status")).to_have_attribute("data-error", "true")
    assert "junk.stl" in page.get_by_test_id("object-status").text_content()
    assert page.evaluate("window.imuscope.object()")["name"] == "box.stl"

    page.get_by_test_id("object-board").click()
    assert page.evaluate("window.imuscope.object()") is None
    drawn_object_is(page, None)
    assert blue_share(page) > blue_board / 2
    open_page(page, g.http_url + "/")
    assert page.evaluate("window.imuscope.objectRestored()") is None  # forgotten too
    assert not errors


def test_on_a_phone_the_object_and_the_world_frame_are_a_tap_away(browser, gateway_process, tmp_path):
    """390x844 by touch: "object" is among the 3D view's tools; its panel (a sheet at the foot of the
    screen) holds the file picker and the world frame, every control a finger's size, the view above it
    still in sight and still scrolled by one finger, nothing wider than the screen."""
    g = gateway_process("--source", "sim:rest@100")
    phone = browser.new_context(viewport={"width": 390, "height": 844}, has_touch=True, is_mobile=True,
                                device_scale_factor=3)
    page = phone.new_page()
    page.set_default_timeout(timeout_s(30) * MS)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    open_page(page, g.http_url + "/")
    toggle = page.get_by_test_id("object-toggle")
    tools = page.evaluate("""() => [...document.querySelectorAll('.view-tools button')].filter((b) => b.offsetParent)
        .map((b) => { const r = b.getBoundingClientRect(); return [b.dataset.testid, r.top, r.right]; })""")
    assert [t[0] for t in tools] == ["reset-view", "object-toggle", "tare", "untare"]
    assert len({t[1] for t in tools}) == 1 and max(t[2] for t in tools) <= 390, tools  # one row, on screen
    toggle.tap()
    panel = page.get_by_test_id("object-panel")
    expect(panel).to_be_visible()
    expect(toggle).to_have_attribute("aria-expanded", "true")
    small = [t for t in page.evaluate(TARGETS_JS) if t["w"] < 44 or t["h"] < 44]
    assert small == [], small
    sheet = panel.bounding_box()
    view = page.get_by_test_id("view3d").bounding_box()
    assert sheet["x"] >= 0 and sheet["x"] + sheet["width"] <= 390 and sheet["y"] + sheet["height"] <= 844, sheet
    assert view["y"] + view["height"] <= sheet["y"], (view, sheet)  # the whole 3D view above the sheet
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    assert page.evaluate("getComputedStyle(document.querySelector('[data-testid=\"view3d\"]')).touchAction") == "pan-y"
    assert page.evaluate("window.imuscope._internals.view.controls.touches.ONE") == -1
    # a touch screen has no file to drag onto the view: the words offer the picker alone
    expect(panel.locator(".obj-note")).to_have_text("it is kept in this browser", use_inner_text=True)
    expect(page.get_by_test_id("object-status")).to_have_text(re.compile(r"^the board; pick a "))
    page.screenshot(path=str(tmp_path / "phone-object-panel-390x844.png"))

    # your own object, picked with the sheet's file button
    page.get_by_test_id("object-file").set_input_files({"name": "box.stl", "mimeType": "application/octet-stream",
                                                        "buffer": tiny_stl()})
    expect(page.get_by_test_id("object-status")).to_have_text("showing box.stl (12 triangles)")
    drawn_object_is(page, "box.stl")
    assert grey_share(page) > 0.01
    expect(toggle).to_have_text("object ✓")
    page.get_by_test_id("object-up").select_option("+y")
    assert page.evaluate("window.imuscope.object()")["up"] == "+y"
    # the world frame, chosen in the same sheet: the readouts and the view's axes follow
    page.get_by_test_id("display-frame").select_option("NED")
    expect(page.get_by_test_id("euler-key")).to_have_text("roll pitch yaw ° NED")
    page.wait_for_function("window.imuscope && window.imuscope.drawnView().world_frame === 'NED'", timeout=timeout_s(10) * MS)
    small = [t for t in page.evaluate(TARGETS_JS) if t["w"] < 44 or t["h"] < 44]
    assert small == [], small
    tops = page.evaluate("[...document.querySelectorAll('.view-tools button')].filter((b) => b.offsetParent)"
                         ".map((b) => b.getBoundingClientRect().top)")
    assert len(set(tops)) == 1, tops  # "object ✓" still fits the row
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    page.screenshot(path=str(tmp_path / "phone-object-loaded-390x844.png"))
    page.get_by_test_id("object-close").tap()
    expect(panel).to_be_hidden()
    expect(toggle).to_be_focused()
    assert not errors
    phone.close()
