"""The package's one error base class, and the two kinds the command line tells apart.

Every error the gateway raises on purpose derives from `ImuscopeError`: its message is one line for
people (what failed and, where it helps, what to do). `UsageError`: the input was wrong (a bad
argument, a malformed spec or file): exit status 2. `RuntimeFailure`: the input was fine but the run
could not go on (a port in use, a device gone): exit status 1. The statuses are mapped in one place,
`gateway/cli/errors.py`.
"""

from __future__ import annotations


class ImuscopeError(Exception):
    """An error with a one-line message for people."""


class UsageError(ImuscopeError):
    """A bad argument, spec or input file: the command line exits with status 2."""


class RuntimeFailure(ImuscopeError):
    """The run could not go on (a port in use, a device that went away): status 1."""
