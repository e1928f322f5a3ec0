"""Copies what the wheel carries besides the gateway's code into gateway/package_data/ (`make dist` runs it).

    python scripts/bundle_package_data.py [--check] [--out DIR]

- dashboard/: the pages (web/index.html, side-by-side.html, noise.html, spectrum.html) and exactly the files they load,
  found by following their references: the stylesheets and module scripts in the HTML, the import
  map, and in every module reached its static imports, re-exports, dynamic `import('...')` and
  `new URL('...', import.meta.url)` (the render worker). Each URL is resolved as the browser does
  (the import map for bare names, the importing module's URL for relative ones) and looked up in
  the gateway's own allowlist (gateway/serve/http_routes.py), so the copy holds nothing the gateway
  would not serve and nothing the pages do not load: no source maps, other builds, types or tests.
  The files keep their place under the web root (node_modules/three/build/three.module.js ...), so
  the one allowlist serves either root. Each npm package used brings its licence file along.
- firmware/: the built images (`make -C firmware`, and BUILD=build/baud1000000 BAUD=1000000):
  imuscope-115200.hex, imuscope-1000000.hex and the legacy builds imuscope_legacy-BAUD.hex.

A reference that leads nowhere (a file missing, or one the allowlist does not admit) stops it with
one line and status 1: the wheel would show a broken page. `--check` only lists what would be copied;
`--out DIR` writes there instead of gateway/package_data/ (the tests build a wheel from a copy).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from pathlib import Path
from urllib.parse import urljoin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gateway.serve.http_routes import allowed_files  # noqa: E402  (the gateway's allowlist, one truth)

WEB = ROOT / "web"
PAGES = ("/index.html", "/side-by-side.html", "/noise.html", "/spectrum.html")  # and the pages they link to
OUT = ROOT / "gateway" / "package_data"
FIRMWARE_BUILD = ROOT / "firmware" / "build"
# (built file, name in the package): the protocol v1 and legacy builds at the two shipped baud rates
FIRMWARE_IMAGES = (
    ("imuscope.hex", "imuscope-115200.hex"),
    ("imuscope_legacy.hex", "imuscope_legacy-115200.hex"),
    ("baud1000000/imuscope.hex", "imuscope-1000000.hex"),
    ("baud1000000/imuscope_legacy.hex", "imuscope_legacy-1000000.hex"),
)
LICENCE = re.compile(r"(LICEN[CS]E|COPYING)(\.md|\.txt)?", re.IGNORECASE)

_IMPORT_MAP = re.compile(r'<script\s+type="importmap"\s*>(.*?)</script>', re.DOTALL)
_HTML_REFS = re.compile(r'<(?:script|link)\b[^>]*?\b(?:src|href)="([^"]+)"')
_JS_REFS = re.compile(
    r"""(?:\bimport\s*(?:[\w*{}\s,$]+\s*from\s*)?|\bexport\s*[\w*{}\s,$]*\s*from\s*)(['"])([^'"\n]+)\1"""
    r"""|\bimport\(\s*(['"])([^'"\n]+)\3\s*\)"""
    r"""|\bnew\s+URL\(\s*(['"])([^'"\n]+)\5\s*,\s*import\.meta\.url\s*\)""")
_INLINE = re.compile(r"data:|blob:")  # (an inline `data:,` icon loads nothing)
_COMMENTS = re.compile(r"/\*.*?\*/|(?<![:'\"\\])//[^\n]*", re.DOTALL)


class BundleError(Exception):
    """What is wrong, in one line."""


def resolve(specifier: str, importer: str, import_map: dict[str, str]) -> str:
    """The URL path a module specifier names, as the browser resolves it."""
    if specifier.startswith(("/", "./", "../")) and not specifier.startswith("//"):
        return urljoin(importer, specifier)
    if specifier in import_map:
        return import_map[specifier]
    for prefix, target in import_map.items():
        if prefix.endswith("/") and specifier.startswith(prefix):
            return target + specifier[len(prefix):]
    raise BundleError(f"{importer} imports {specifier!r}, which the import map does not name")


def references(url: str, text: str) -> tuple[list[str], dict[str, str]]:
    """(specifiers, import map) of one page or module."""
    if url.endswith(".html"):
        found = _IMPORT_MAP.search(text)
        import_map = json.loads(found.group(1))["imports"] if found else {}
        return _HTML_REFS.findall(text), import_map
    if url.endswith(".js"):
        code = _COMMENTS.sub("", text)  # (a JSDoc `import('./x.js')` type names no module to load)
        return [m.group(2) or m.group(4) or m.group(6) for m in _JS_REFS.finditer(code)], {}
    return [], {}


def loaded_files(web_root: Path = WEB, pages: tuple[str, ...] = PAGES) -> dict[str, Path]:
    """URL -> file of everything the pages load, the pages included."""
    served = allowed_files(web_root)
    loaded: dict[str, Path] = {}
    for page in pages:
        queue: list[tuple[str, dict[str, str]]] = [(page, {})]
        while queue:
            url, import_map = queue.pop()
            if url in loaded:
                continue
            target = served.get(url)
            if target is None:
                raise BundleError(f"{url} is loaded by the dashboard but the gateway would not serve it "
                                  f"(missing, or outside gateway/serve/http_routes.py's ALLOWLIST; npm ci --prefix web?)")
            loaded[url] = target
            specifiers, page_map = references(url, target.read_text(encoding="utf-8"))
            import_map = page_map or import_map  # a page's map holds for the modules it loads
            queue += [(resolve(s, url, import_map), import_map) for s in specifiers if not _INLINE.match(s)]
    return loaded


def licence_files(web_root: Path, loaded: dict[str, Path]) -> list[Path]:
    """The licence files of the npm packages the loaded files come from."""
    modules = (web_root / "node_modules").resolve()
    packages = sorted({modules / p.resolve().relative_to(modules).parts[0] for p in loaded.values()
                       if p.resolve().is_relative_to(modules)})
    found = []
    for package in packages:
        licences = [f for f in sorted(package.iterdir()) if f.is_file() and LICENCE.fullmatch(f.name)]
        if not licences:
            raise BundleError(f"{package.name} has no licence file in {package}")
        found += licences
    return found


def bundle(out: Path = OUT, check: bool = False) -> list[Path]:
    """Writes out/dashboard and out/firmware afresh; returns the files written (or, with check, to write)."""
    loaded = loaded_files()
    plan = [(f, out / "dashboard" / f.resolve().relative_to(WEB.resolve())) for f in loaded.values()]
    plan += [(f, out / "dashboard" / f.relative_to(WEB.resolve())) for f in licence_files(WEB, loaded)]
    for built, name in FIRMWARE_IMAGES:
        image = FIRMWARE_BUILD / built
        if not image.is_file():
            raise BundleError(f"{image.relative_to(ROOT)} is missing: make -C firmware && "
                              "make -C firmware BUILD=build/baud1000000 BAUD=1000000")
        plan.append((image, out / "firmware" / name))
    if not check:
        shutil.rmtree(out, ignore_errors=True)
        for source, target in plan:
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)
    return [target for _, target in plan]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Copies the dashboard's files and the firmware images into "
                                            "gateway/package_data/ for the wheel.")
    p.add_argument("--check", action="store_true", help="only list what would be copied")
    p.add_argument("--out", type=Path, default=OUT, help=f"where to write (default: {OUT.relative_to(ROOT)})")
    args = p.parse_args(argv)
    try:
        written = bundle(args.out.resolve(), check=args.check)
    except (BundleError, OSError) as exc:
        print(f"bundle_package_data: {exc}", file=sys.stderr)
        return 1
    size = sum(f.stat().st_size for f in written) if not args.check else 0
    for f in written:
        print(f)
    if not args.check:
        print(f"{len(written)} files, {size / 1024:.0f} KiB in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
