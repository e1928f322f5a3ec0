"""Plain HTTP on the gateway's port: only the dashboard's files, GET and HEAD, one byte range.

Odd requests go over raw sockets to a real gateway, so nothing in the client tidies them up.
"""

import asyncio
import json
import logging
import re
from pathlib import Path
from urllib.parse import urljoin

import pytest

from gateway.sources.simulated import SimulatorSource

from conftest import timeout_s
from gateway_harness import running_gateway

WEB = Path(__file__).resolve().parent.parent / "web"


class Reply:
    """One HTTP response read to the end of the connection (status None: closed without one)."""

    def __init__(self, raw: bytes) -> None:
        head, _, self.body = raw.partition(b"\r\n\r\n")
        lines = head.decode("iso-8859-1").split("\r\n")
        match = re.match(r"HTTP/1\.1 (\d{3}) ", lines[0]) if raw else None
        self.status = int(match.group(1)) if match else None
        self.headers = {k.strip().lower(): v.strip() for k, _, v in (line.partition(":") for line in lines[1:])}


async def send(port: int, request: bytes) -> Reply:
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    try:
        writer.write(request)
        await writer.drain()
        return Reply(await asyncio.wait_for(reader.read(), timeout_s(5)))
    finally:
        writer.close()


async def request(port: int, method: str, path: str, *extra_headers: str, body: bytes = b"") -> Reply:
    head = [f"{method} {path} HTTP/1.1", f"Host: 127.0.0.1:{port}", "Connection: close", *extra_headers]
    if body:
        head.append(f"Content-Length: {len(body)}")
    return await send(port, ("\r\n".join(head) + "\r\n\r\n").encode("latin-1") + body)


@pytest.fixture
async def gateway():
    async with running_gateway(SimulatorSource("rest", 50.0)) as gw:
        yield gw


@pytest.fixture
def gateway_log(caplog):
    caplog.set_level(logging.INFO, logger="websockets")
    return caplog


def assert_no_traceback(log) -> None:
    assert not [r for r in log.records if r.exc_info or r.levelno >= logging.ERROR], log.text


# -- odd paths: an answer, never a traceback, never the whole path echoed -----------------------
async def test_a_path_over_the_bound_gets_414_without_a_traceback_or_the_path_in_the_log(gateway, gateway_log):
    for length in (1100, 8000, 9000):  # past 8 KiB, websockets answers 414 itself
        path = "/" + "a" * length
        reply = await request(gateway.port, "GET", path)
        assert reply.status == 414, length
        assert "a" * 100 not in reply.body.decode("latin-1")
    assert "a" * 100 not in gateway_log.text
    assert_no_traceback(gateway_log)


@pytest.mark.parametrize("path", ["/\x00", "/index.html\x00.js", "/src/\x1bmain.js", "/\x7f", "/index.html%00",
                                  "/%0a/index.html"])
async def test_a_nul_or_control_byte_in_the_path_gets_400_without_a_traceback(gateway, gateway_log, path):
    reply = await request(gateway.port, "GET", path)
    assert reply.status == 400
    assert_no_traceback(gateway_log)


async def test_a_404_names_at_most_the_start_of_a_long_path(gateway, gateway_log):
    path = "/" + "b" * 900 + ".js"
    reply = await request(gateway.port, "GET", path)
    assert reply.status == 404
    assert len(reply.body) < 200 and b"b" * 61 not in reply.body
    assert "b" * 61 not in gateway_log.text


# -- only what the dashboard needs ---------------------------------------------------------------
@pytest.mark.parametrize("path", [
    "/./node_modules/three/package.json", "/src/../node_modules/three/package.json", "//node_modules/three/package.json",
    "/node_modules/three/package.json", "/%2e/node_modules/three/package.json", "/vendor/three/package.json",
    "/vendor/three/build/three.cjs", "/vendor/three/src/Three.js", "/vendor/uplot/dist/uPlot.d.ts",
    "/vendor/uplot/package.json", "/vendor/three/../../package.json", "/package.json", "/README.md",
    "/../pyproject.toml", "/%2e%2e/pyproject.toml", "/src/", "/src", "/vendor/three/build/", "/nope.js", "*",
])
async def test_only_the_allowlisted_files_are_served(gateway, path):
    reply = await request(gateway.port, "GET", path)
    assert reply.status == 404, path


def imports_of(js: str) -> list[str]:
    """Every module specifier in `import ... from 'x'`, `import 'x'`, `export ... from 'x'` (statements that
    begin a line: not the words "from '...'" in a comment, as three.js's loaders have) and `import('x')`."""
    statements = re.findall(r"""^[ \t]*(?:import|export)\b[^;'"]*?\bfrom\s*['"]([^'"\n]+)['"]""", js, re.M)
    statements += re.findall(r"""^[ \t]*import\s*['"]([^'"\n]+)['"]""", js, re.M)
    return statements + re.findall(r"""\bimport\(\s*['"]([^'"\n]+)['"]\s*\)""", js)


def resolve(specifier: str, importer: str, import_map: dict[str, str]) -> str:
    if specifier.startswith(("./", "../", "/")):
        return urljoin(importer, specifier)
    if specifier in import_map:
        return import_map[specifier]
    prefix = max((p for p in import_map if p.endswith("/") and specifier.startswith(p)), key=len)
    return import_map[prefix] + specifier[len(prefix):]


def dashboard_urls() -> set[str]:
    """What index.html and side-by-side.html load: links, scripts, and every module they import
    transitively, each page's modules resolved through that page's own import map."""
    urls, loaded = {"/", "/index.html", "/side-by-side.html"}, set()
    for page in ("index.html", "side-by-side.html"):
        html = (WEB / page).read_text()
        urls |= {u for u in re.findall(r"""(?:href|src)=["'](/[^"']*)["']""", html) if not u.endswith(".html")}
        modules = re.findall(r"""<script type="module" src="([^"]+)">""", html)
        map_block = re.search(r'<script type="importmap">(.*?)</script>', html, re.S)
        import_map = json.loads(map_block.group(1))["imports"] if map_block else {}
        modules += [v for k, v in import_map.items() if not k.endswith("/")]
        seen: set[str] = set()
        while modules:
            url = modules.pop()
            if url in seen:
                continue
            seen.add(url)
            modules += [resolve(s, url, import_map) for s in imports_of(file_of(url).read_text())]
        loaded |= seen
    return urls | loaded


def file_of(url: str) -> Path:
    """Where a URL's file is: /vendor/NAME/... is web/node_modules/NAME/..., the rest is under web/."""
    if url.startswith("/vendor/"):
        return WEB / "node_modules" / url.removeprefix("/vendor/")
    return WEB / ("index.html" if url == "/" else url.lstrip("/"))


async def test_every_file_the_dashboard_loads_is_served_with_its_type(gateway):
    urls = dashboard_urls()
    assert {"/src/main.js", "/vendor/three/build/three.core.js",
            "/vendor/three/examples/jsm/controls/OrbitControls.js"} <= urls
    types = {".js": "text/javascript", ".css": "text/css", ".html": "text/html", "/": "text/html"}
    for url in sorted(urls):
        reply = await request(gateway.port, "GET", url)
        assert reply.status == 200, url
        assert reply.body == file_of(url).read_bytes(), url
        kind = next(v for k, v in types.items() if url.endswith(k))
        assert reply.headers["content-type"].startswith(kind), url


# -- methods --------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["POST", "PUT", "DELETE", "OPTIONS", "PATCH", "TRACE"])
async def test_methods_other_than_get_and_head_get_405_with_allow(gateway, method):
    for path in ("/", "/style.css", "/nope.js", "/healthz"):
        reply = await request(gateway.port, method, path)
        assert reply.status == 405, (method, path)
        assert reply.headers["allow"] == "GET, HEAD"


async def test_a_request_with_a_body_is_never_answered_like_a_get(gateway, gateway_log):
    # websockets' parser refuses request bodies itself: it closes the connection without a response
    reply = await request(gateway.port, "POST", "/", body=b"x=1")
    assert reply.status in (None, 400, 405)
    assert_no_traceback(gateway_log)


async def test_head_gives_the_headers_without_a_body(gateway):
    size = len((WEB / "style.css").read_bytes())
    reply = await request(gateway.port, "HEAD", "/style.css")
    assert reply.status == 200 and reply.body == b""
    assert reply.headers["content-length"] == str(size)
    assert reply.headers["content-type"].startswith("text/css")
    assert (await request(gateway.port, "HEAD", "/nope.js")).status == 404
    health = await request(gateway.port, "HEAD", "/healthz")
    assert health.status == 200 and health.body == b"" and int(health.headers["content-length"]) > 0


# -- ranges ---------------------------------------------------------------------------------------
async def test_a_single_byte_range_gets_206_with_content_range(gateway):
    data = (WEB / "index.html").read_bytes()
    n = len(data)
    for spec, first, last in (("0-9", 0, 9), ("10-", 10, n - 1), ("-5", n - 5, n - 1), (f"5-{n + 100}", 5, n - 1)):
        reply = await request(gateway.port, "GET", "/index.html", f"Range: bytes={spec}")
        assert reply.status == 206, spec
        assert reply.headers["content-range"] == f"bytes {first}-{last}/{n}", spec
        assert reply.body == data[first:last + 1], spec
        assert reply.headers["content-length"] == str(last + 1 - first), spec


async def test_an_unsatisfiable_range_gets_416(gateway):
    n = len((WEB / "index.html").read_bytes())
    for spec in (f"{n}-", f"{n + 10}-{n + 20}", "-0"):
        reply = await request(gateway.port, "GET", "/index.html", f"Range: bytes={spec}")
        assert reply.status == 416, spec
        assert reply.headers["content-range"] == f"bytes */{n}", spec


async def test_ranges_the_server_does_not_support_are_ignored(gateway):
    data = (WEB / "index.html").read_bytes()
    for header in ("Range: bytes=0-1,5-6", "Range: bytes=abc", "Range: items=0-1", "Range: bytes=9-3"):
        reply = await request(gateway.port, "GET", "/index.html", header)
        assert reply.status == 200 and reply.body == data, header
    reply = await request(gateway.port, "HEAD", "/index.html", "Range: bytes=0-9")  # ranges are for GET only
    assert reply.status == 200 and reply.body == b"" and reply.headers["content-length"] == str(len(data))
    reply = await request(gateway.port, "GET", "/index.html", "Range: bytes=0-9", 'If-Range: "x"')
    assert reply.status == 200 and reply.body == data
