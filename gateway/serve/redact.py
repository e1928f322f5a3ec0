"""What a viewer may read of what the operator sees: names instead of paths, bounded details.

A shared (read-only) view learns which stream it watches, not where the gateway's files are:
`replay:/home/ada/rec/run.csv@2` becomes `replay:run.csv@2`, and every detail passed on from a
source or an upstream is cut to a bounded length.
"""

from __future__ import annotations

import re
from typing import Any

DETAIL_MAX_CHARS = 200
# a path: an optional drive, then at least one separator-led segment (`/dev/ttyACM0`, `C:\\x\\y`, `./a/b`)
_PATH = re.compile(r"(?<![\w/\\.~])(?:[A-Za-z]:|\.{1,2}|~)?(?:[\\/][^\s\\/@,;:()'\"]+)+[\\/]?")


def _basename(match: re.Match) -> str:
    parts = [p for p in re.split(r"[\\/]", match.group(0)) if p]
    return parts[-1] if parts else ""


def public_text(text: str, limit: int = DETAIL_MAX_CHARS) -> str:
    """`text` with every path shortened to its last part, cut to `limit` characters."""
    text = str(text)[: limit * 4]  # bound the work before the regex
    shortened = _PATH.sub(_basename, text)
    return shortened if len(shortened) <= limit else shortened[: limit - 1] + "…"


def public_source(description: dict[str, Any]) -> dict[str, Any]:
    """A source's description (kind, spec, description, ...) as a viewer may see it."""
    return {key: public_text(value) if isinstance(value, str) else
            public_source(value) if isinstance(value, dict) else value
            for key, value in description.items()}
