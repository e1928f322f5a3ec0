"""scripts/bundle_package_data.py: the dashboard's files are found by following the pages' references."""

from __future__ import annotations

import importlib.util

import pytest

from conftest import ROOT

spec = importlib.util.spec_from_file_location("bundle_package_data", ROOT / "scripts" / "bundle_package_data.py")
bundle = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bundle)


def write(root, files: dict[str, str]) -> None:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)


PAGE = """<link rel="icon" href="data:,"><link rel="stylesheet" href="/style.css">
<script type="importmap">{"imports": {"three": "/vendor/three/build/three.module.js",
"three/addons/": "/vendor/three/examples/jsm/"}}</script><script type="module" src="/src/main.js"></script>"""


def test_imports_dynamic_imports_workers_and_the_import_map_are_followed_comments_are_not(tmp_path):
    write(tmp_path, {
        "index.html": PAGE, "style.css": "",
        "src/main.js": "import * as THREE from 'three';\nimport { a } from './a.js';\n"
                       "/** @param {import('./unused.js').T} t */\nconst w = new Worker(new URL('./worker.js', "
                       "import.meta.url), { type: 'module' });\nconst m = await import('./lazy.js');\n",
        "src/a.js": "export { OrbitControls } from 'three/addons/controls/OrbitControls.js';\nexport const a = 1;\n",
        "src/worker.js": "export * from '/vendor/three/build/three.module.js';\n",
        "src/lazy.js": "// import './unused.js';\nexport default 1;\n", "src/unused.js": "", "src/other.js": "",
        "node_modules/three/build/three.module.js": "export * from './three.core.js';\n",
        "node_modules/three/build/three.core.js": "", "node_modules/three/build/three.webgpu.js": "",
        "node_modules/three/build/three.module.js.map": "{}", "node_modules/three/LICENSE": "MIT",
        "node_modules/three/examples/jsm/controls/OrbitControls.js": "import { Vector3 } from 'three';\n",
    })
    loaded = bundle.loaded_files(tmp_path, ("/index.html",))
    assert sorted(loaded) == ["/index.html", "/src/a.js", "/src/lazy.js", "/src/main.js", "/src/worker.js",
                              "/style.css", "/vendor/three/build/three.core.js", "/vendor/three/build/three.module.js",
                              "/vendor/three/examples/jsm/controls/OrbitControls.js"]
    assert [p.name for p in bundle.licence_files(tmp_path, loaded)] == ["LICENSE"]


def test_a_reference_that_leads_nowhere_stops_the_build(tmp_path):
    write(tmp_path, {"index.html": PAGE, "style.css": "", "src/main.js": "import './gone.js';\n"})
    with pytest.raises(bundle.BundleError, match=r"/src/gone.js is loaded by the dashboard but the gateway would not"):
        bundle.loaded_files(tmp_path, ("/index.html",))
    write(tmp_path, {"src/main.js": "import 'left-pad';\n"})
    with pytest.raises(bundle.BundleError, match="which the import map does not name"):
        bundle.loaded_files(tmp_path, ("/index.html",))


def test_the_dashboards_model_loaders_and_their_imports_are_carried():
    """Your own object's loaders (web/src/model-file.js) and what they import go into the wheel."""
    files = bundle.loaded_files()
    for url in ("/vendor/three/examples/jsm/loaders/GLTFLoader.js", "/vendor/three/examples/jsm/loaders/STLLoader.js",
                "/vendor/three/examples/jsm/loaders/OBJLoader.js", "/vendor/three/examples/jsm/utils/BufferGeometryUtils.js",
                "/vendor/three/examples/jsm/utils/SkeletonUtils.js", "/src/custom-object.js", "/src/render-worker-start.js"):
        assert url in files, url
        assert files[url].is_file()


def test_the_pages_the_dashboard_links_to_are_carried():
    """The recordings' noise report and the spectrum chart's own page, with their modules."""
    files = bundle.loaded_files()
    for url in ("/noise.html", "/src/noise-page.js", "/spectrum.html", "/src/spectrum-page.js", "/src/spectrum.js",
                "/src/spectrum-chart.js", "/src/noise-settings-panel.js", "/vendor/uplot/dist/uPlot.min.css"):
        assert url in files and files[url].is_file(), url
