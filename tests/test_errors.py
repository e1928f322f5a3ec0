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


def test_every_deliberate_error_is_under_the_base_with_its_exit_status_and_old_bases():
    from gateway.decoders.serial_protocol.errors import CrcError, ProtocolError
    from gateway.device.flash import FlashError
    from gateway.device.settings import DeviceConfigError
    from gateway.outputs.csv_recording import RecordingError
    from gateway.outputs.csv_row import CellError
    from gateway.outputs.foxglove_live import FoxgloveError
    from gateway.outputs.lsl import LslUnavailable
    from gateway.outputs.mqtt import MqttUrlError
    from gateway.quaternion import QuaternionError
    from gateway.sources.relay import BadSample

    usage = (DeviceConfigError, MqttUrlError)
    runtime = (FoxgloveError, FlashError, LslUnavailable)
    others = (ProtocolError, CrcError, RecordingError, CellError, QuaternionError, BadSample)
    for cls in usage + runtime + others:
        assert issubclass(cls, ImuscopeError), cls
    assert all(exit_status(cls("x")) == EXIT_USAGE for cls in usage)
    assert all(exit_status(cls("x")) == EXIT_RUNTIME for cls in runtime + others)
    for cls in (DeviceConfigError, MqttUrlError, RecordingError, CellError, QuaternionError, BadSample):
        assert issubclass(cls, ValueError), cls  # code that catches ValueError still does
    assert issubclass(FoxgloveError, RuntimeError) and issubclass(LslUnavailable, RuntimeError)
