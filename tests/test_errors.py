"""One error base class for the package, mapped to exit statuses in one place (cli_errors)."""

from __future__ import annotations

import pytest

from gateway.calibration.errors import CalibrationError
from gateway.cli.errors import EXIT_RUNTIME, EXIT_USAGE, exit_status, fail
from gateway.errors import ImuscopeError, RuntimeFailure, UsageError
from gateway.sources import SourceError
from gateway.serve.wire import WireError


@pytest.mark.parametrize("error, status", [(UsageError("x"), EXIT_USAGE), (SourceError("x"), EXIT_USAGE),
                                           (CalibrationError("x"), EXIT_USAGE), (RuntimeFailure("x"), EXIT_RUNTIME),
                                           (WireError("x"), EXIT_RUNTIME), (OSError(98, "Address in use"), EXIT_RUNTIME)])
def test_each_error_has_its_exit_status(error, status):
    assert exit_status(error) == status


def test_the_package_errors_share_one_base_and_keep_their_old_bases():
    for cls in (SourceError, CalibrationError, WireError):
        assert issubclass(cls, ImuscopeError)
    assert issubclass(CalibrationError, ValueError) and issubclass(WireError, ValueError)


def test_a_failure_is_one_line_on_stderr(capsys):
    assert fail("python -m gateway", OSError(98, "Address already in use")) == EXIT_RUNTIME
    assert fail("python -m gateway", SourceError("--source 'x': unknown source")) == EXIT_USAGE
    err = capsys.readouterr().err.splitlines()
    assert err == ["python -m gateway: error: Address already in use",
                   "python -m gateway: error: --source 'x': unknown source"]
