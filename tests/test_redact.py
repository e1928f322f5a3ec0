"""What a viewer reads of a path (serve/redact.py): the last part only, for the folder names people
really have (spaces, commas, dashes, non-Latin letters, OneDrive and iCloud folders, Windows drives
and shares), relative or absolute, in a source spec or inside a sentence (issue 24, finding 10)."""

from __future__ import annotations

import pytest

from gateway.serve.redact import public_source, public_text

# (the text, what must not reach a viewer, what it becomes)
CASES = [
    ("replay:My Documents/client-acme/run.csv", ("Documents", "client-acme"), "replay:run.csv"),
    ("replay:My Documents/client-acme/run.csv@2", ("Documents", "client-acme"), "replay:run.csv@2"),
    ("replay:/home/ada/My Documents/client-acme/run.csv", ("ada", "Documents", "client-acme"), "replay:run.csv"),
    (r"replay:C:\Users\Ada Lovelace\OneDrive - Contoso Ltd\Desktop\run.csv", ("Ada", "Contoso", "Desktop"),
     "replay:run.csv"),
    (r"cannot open C:\Users\Smith, John\Documents\imu data\run.csv: No such file or directory",
     ("Smith", "John", "imu data"), "cannot open run.csv: No such file or directory"),
    ("replay stopped: /Users/ada/Library/Mobile Documents/com~apple~CloudDocs/trial 3/run.csv: row 2: bad value",
     ("ada", "Mobile", "CloudDocs", "trial 3"), "replay stopped: run.csv: row 2: bad value"),
    ("/media/ada/USB DISK/Проект Альфа/run.csv is not a recording", ("USB DISK", "Проект"),
     "run.csv is not a recording"),
    (r"cannot open \\fileserver\imu share\client, acme\run.csv: Permission denied", ("fileserver", "acme"),
     "cannot open run.csv: Permission denied"),
    ("cannot open client-acme/2024 runs/run.csv: No such file", ("client-acme", "2024 runs"),
     "cannot open run.csv: No such file"),
    ("~/secret project/run.csv: empty", ("secret",), "run.csv: empty"),
    ("serial:/dev/serial/by-id/usb-Arduino_Uno-if00 (lost)", ("/dev",), "serial:usb-Arduino_Uno-if00 (lost)"),
]


@pytest.mark.parametrize("text, hidden, shown", CASES)
def test_a_path_reaches_a_viewer_as_its_last_part(text, hidden, shown):
    public = public_text(text)
    for secret in hidden:
        assert secret not in public, public
    assert public == shown


@pytest.mark.parametrize("text", [
    "gyro above 2000 deg/s on an axis", "accel 9.81 m/s^2, mag 48 uT", "rate 400 Hz, 1/2 of the link",
    "the port is busy: try again", "no data since 12:03:04",
])
def test_text_without_paths_is_left_as_it_is(text):
    assert public_text(text) == text


def test_a_source_description_keeps_the_names_only():
    source = {"kind": "replay", "spec": "replay:My Documents/client-acme/run.csv",
              "description": "replay of run.csv at 1x", "detail": {"file": r"C:\Users\Ada\run.csv"}}
    assert public_source(source) == {"kind": "replay", "spec": "replay:run.csv",
                                     "description": "replay of run.csv at 1x", "detail": {"file": "run.csv"}}
