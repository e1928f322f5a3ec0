"""Files that are small by nature (a calibration, a password, a token) are read with a size limit:
a device that never ends (`/dev/zero`) or a huge file given by mistake is one line, not a read
without end."""

from __future__ import annotations

import errno
import os
from pathlib import Path

MAX_SMALL_FILE_BYTES = 4 * 2**20  # a calibration is a few KiB


def read_small_text(path: str | os.PathLike, limit: int = MAX_SMALL_FILE_BYTES) -> str:
    """The file's text (UTF-8); OSError (its strerror says why: "larger than 4 MiB") for a bigger
    one, UnicodeDecodeError for one that is not text."""
    with open(Path(path), "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise OSError(errno.EFBIG, f"larger than {limit / 2**20:g} MiB: not a file of this kind", str(path))
    return data.decode("utf-8")
