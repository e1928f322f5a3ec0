"""Where the dashboard's files are: a checkout's web/, else the copy inside the installed package.

A checkout (web/index.html beside gateway/) serves web/ as it is, its npm packages from
web/node_modules (`make run` installs them). An installed wheel has no web/: it carries the pages and
exactly the npm files they load in gateway/package_data/dashboard/, laid out as under web/
(scripts/bundle_package_data.py, run by `make dist`), so http_routes.py's one allowlist serves either.
"""

from __future__ import annotations

from pathlib import Path

CHECKOUT_WEB = Path(__file__).resolve().parents[2] / "web"
PACKAGED_WEB = Path(__file__).resolve().parents[1] / "package_data" / "dashboard"


def dashboard_root(checkout: Path = CHECKOUT_WEB, packaged: Path = PACKAGED_WEB) -> Path:
    """The checkout's web/ when there is one, else the packaged copy (also when neither exists: the
    warning about missing packages then names the checkout's folder)."""
    if (checkout / "index.html").is_file() or not (packaged / "index.html").is_file():
        return checkout
    return packaged
