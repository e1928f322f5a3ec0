"""The command line checked into one value (gateway/cli/options.py): pure, no source, port or file
opened; every refusal one line and exit status 2."""

from __future__ import annotations

import pytest

from gateway.cli.main import gateway_parser
from gateway.cli.options import DEFAULT_PER_CLIENT, GatewayOptions, gateway_options

def options(*argv: str) -> GatewayOptions:
    return gateway_options(gateway_parser(), list(argv), {})


def refusal(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit) as exited:
        options(*argv)
    assert exited.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m gateway: error: ")
    return lines[0]


def test_the_defaults():
    o = options()
    assert o.streams == (("main", "auto"),) and (o.host, o.port) == ("127.0.0.1", 8080)
    assert not o.share and not o.exposed and o.per_client is None and o.scheme == "http"
    assert o.record is None and o.tls is None and o.mqtt is None and o.foxglove is None and o.board is None
    assert o.recordings_dir.name == "recordings"  # in this OS's data folder (not created here)


def test_share_listens_everywhere_and_caps_each_client():
    o = options("--share")
    assert o.host == "0.0.0.0" and o.exposed and o.per_client == DEFAULT_PER_CLIENT
    assert options("--host", "192.0.2.1").exposed and not options("--host", "localhost").exposed
    assert options("--share", "--max-per-client", "3").per_client == 3


def test_several_sources_are_named_streams():
    o = options("--source", "sim", "--source", "desk=sim:rest", "--source", "sim@50")
    assert o.streams == (("sim", "sim"), ("desk", "sim:rest"), ("sim-2", "sim@50")) and o.several


def test_the_outputs_and_the_board_are_in_the_value(tmp_path):
    o = options("--record", str(tmp_path / "a.mcap"), "--foxglove", "9000", "--rate", "50", "--lsl",
                "--osc", "9001", "--tls-cert", "c.pem", "--tls-key", "k.pem")
    assert o.record == tmp_path / "a.mcap" and o.foxglove == ("127.0.0.1", 9000) and o.lsl and o.osc[1] == 9001
    assert o.board.rate_hz == 50 and o.scheme == "https"  # the files are loaded later, not here


@pytest.mark.parametrize("argv, words", [
    (("--max-viewers", "0"), "--max-viewers must be at least 1"),
    (("--tls-cert", "c.pem"), "--tls-cert and --tls-key go together"),
    (("--allow-origin", "imu.example.org"), "--allow-origin 'imu.example.org'"),
    (("--allow-host", "http://x"), "--allow-host 'http://x'"),
    (("--trusted-proxy", "nope"), "--trusted-proxy: not an address or network"),
    (("--source", "sim", "--source", "sim", "--record", "x.csv"), "--record works with one --source"),
    (("--source", "a=sim", "--source", "a=sim"), "the name 'a' is used twice"),
    (("--share", "--foxglove", "0.0.0.0:9000"), "stays on loopback"),
    (("--lsl-orientation-only",), "--lsl-orientation-only needs --lsl"),
])
def test_a_bad_combination_is_one_line(capsys, argv, words):
    assert words in refusal(capsys, *argv)


def test_files_are_looked_at_not_opened(tmp_path, capsys):
    existing = tmp_path / "taken.csv"
    existing.write_text("kept")
    assert "already exists" in refusal(capsys, "--record", str(existing))
    assert options("--record", str(existing), "--force").force and existing.read_text() == "kept"
    assert "no such directory" in refusal(capsys, "--record-raw", str(tmp_path / "no" / "raw.bin"))
    assert "not a directory" in refusal(capsys, "--recordings-dir", str(existing))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.csv"]  # nothing created
