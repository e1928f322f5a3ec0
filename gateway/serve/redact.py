"""What a viewer may read of what the operator sees: names instead of paths, bounded details.

A shared (read-only) view learns which stream it watches, not where the gateway's files are:
`replay:/home/ada/rec/run.csv@2` becomes `replay:run.csv@2`, `replay:My Documents/client-acme/run.csv`
and `C:\\Users\\Smith, John\\imu data\\run.csv` become `run.csv` (paths of every OS, with the folder
names people have: see `_PATH`), and every detail passed on from a source or an upstream is cut to a
bounded length.
"""

from __future__ import annotations

import re
from typing import Any

DETAIL_MAX_CHARS = 200

# Folder names have spaces, commas, dashes, tildes and any letters ("My Documents", "Smith, John",
# "OneDrive - Contoso Ltd", "com~apple~CloudDocs", "Проект"): inside a path (a name followed by a
# separator) those are part of it; a folder name does not begin or end with a space or hold ": " (the
# separator of a message's parts). The last part (what a viewer is shown) ends at a space, a comma,
# a colon, `@` (a spec's speed) or a bracket.
_SEP = r"[\\/]"
_NAME_CH = r"[^\\/\n\r\t\"'<>|;()*?]"
_NAME_END = r"[^\s\\/\"'<>|;()*?:]"
_DIR = rf"{_NAME_END}(?:(?:(?!: ){_NAME_CH})*{_NAME_END})?{_SEP}"
_LAST = r"[^\s\\/@,;:()'\"<>|]*"
_PATH = re.compile("|".join((
    # absolute: a drive, a share (\\server), home (~), . or .., or a separator first
    rf"(?<![\w/\\.~-])(?:[A-Za-z]:|~|\.{{1,2}})?(?:\\\\|{_SEP})(?:{_DIR})*{_LAST}",
    # relative, right after a source kind (`replay:My Documents/run.csv`): its first folder may have spaces
    rf"(?<=[A-Za-z]:)(?!{_SEP})(?:{_DIR})+{_LAST}",
    # relative inside a sentence: a first folder without spaces, then two parts or more ...
    rf"(?<![\w.~\\/:-])[\w.~-]+{_SEP}(?:{_DIR})+{_LAST}",
    # ... or one file name with an extension (`rec/run.csv`; not `deg/s`, `m/s^2`, `1/2`)
    rf"(?<![\w.~\\/:-])[\w.~-]+{_SEP}[\w~-]*\.\w{{1,8}}\b",
)))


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
