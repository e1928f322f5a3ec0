"""The 3D picture sharp on a high-density screen (issue 20, "the 3D picture sharp at device scale 3"), in a
real browser (Debian's chromium, software WebGL) against a real gateway, at 1280x800, 1024x640 and
390x844 with device scale factor 3 and screenshots (tmp dir): the picture's pixels are the view's CSS
size times the pixel ratio the page chose (the device's, at most 2 in software, times the software
half-resolution rule: 1 render pixel per CSS pixel by default, 2 with ?scale=1), drawn in the render
worker and in the page alike. The pixel ratio was capped at 1, so such a screen got half a pixel."""

import pytest
from playwright.sync_api import expect

from conftest import timeout_s

pytestmark = pytest.mark.browser

MS = 1000
SIZES = [(1280, 800), (1024, 640), (390, 844)]

MATCHES = """(want) => {
  const d = window.imuscope.drawnView(), c = document.querySelector('[data-testid=view3d]');
  if (!d.picture_size || d.pixel_ratio !== want || !(d.shown_id > 0)) return false;
  return d.picture_size[0] === Math.floor(c.clientWidth * want) && d.picture_size[1] === Math.floor(c.clientHeight * want);
}"""


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
@pytest.mark.parametrize(("query", "ratio"), [("", 1.0), ("?scale=1", 2.0), ("?render=page", 1.0)],
                         ids=["default", "scale1", "in-page"])
def test_at_device_scale_3_the_picture_has_the_pixels_of_its_ratio(browser, gateway_process, tmp_path, size, query,
                                                                   ratio):
    g = gateway_process("--source", "sim:motion@100")
    context = browser.new_context(viewport={"width": size[0], "height": size[1]}, device_scale_factor=3)
    page = context.new_page()
    page.set_default_timeout(timeout_s(30) * MS)
    try:
        page.goto(g.http_url + "/" + query)
        expect(page.get_by_test_id("connection")).to_have_text("connected", timeout=timeout_s(15) * MS)
        assert page.evaluate("window.devicePixelRatio") == 3
        page.wait_for_function("window.imuscope && window.imuscope.samplesReceived() > 20", timeout=timeout_s(15) * MS)
        page.wait_for_function(MATCHES, arg=ratio, timeout=timeout_s(20) * MS)
        drawn = page.evaluate("window.imuscope.drawnView()")
        assert drawn["software"] is True and drawn["mode"] == ("page" if "render=page" in query else "worker")
        css = page.evaluate("(() => { const c = document.querySelector('[data-testid=view3d]');"
                            " return [c.clientWidth, c.clientHeight, c.width, c.height]; })()")
        if drawn["mode"] == "page":  # the WebGL canvas's own backing store
            assert css[2:] == [int(css[0] * ratio), int(css[1] * ratio)], css
        page.get_by_test_id("view3d").screenshot(path=str(tmp_path / f"view3d-dsf3{query[1:]}-{size[0]}x{size[1]}.png"))
    finally:
        context.close()
