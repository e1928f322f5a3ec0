"""The command line's one error path, for every subcommand: a bad argument is one line on stderr
and exit status 2, a runtime failure one line and status 1 (README: Command line)."""

from __future__ import annotations

import argparse
import sys

from ..errors import ImuscopeError, UsageError

EXIT_USAGE = 2
EXIT_RUNTIME = 1


def exit_status(exc: BaseException) -> int:
    """The exit status of a failure: 2 for a usage error, 1 for anything else (the one mapping)."""
    return EXIT_USAGE if isinstance(exc, UsageError) else EXIT_RUNTIME


def fail(prog: str, exc: ImuscopeError | OSError) -> int:
    """Prints the failure as one line on stderr and returns its exit status. An OSError says its
    reason and, if it has one, the file (`out/x.csv: Permission denied`), never its errno."""
    text = str(exc)
    if isinstance(exc, OSError) and exc.strerror:
        text = f"{_short(str(exc.filename))}: {exc.strerror}" if exc.filename is not None else exc.strerror
    print(f"{prog}: error: {' '.join(text.split())}", file=sys.stderr)
    return exit_status(exc)


def _short(name: str, limit: int = 120) -> str:
    """A file name as an error line shows it: a long one (ENAMETOOLONG) cut in the middle."""
    return name if len(name) <= limit else f"{name[:limit // 2]}…{name[-(limit // 3):]}"


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump) and exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")
