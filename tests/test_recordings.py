"""Recording from the dashboard: the directory (names, listing, safe look-ups), the `record`,
`replay` and `live` control messages with their `recording` broadcasts, and `/recordings` over
real HTTP (http.client; raw sockets for what http.client would refuse to send)."""

import asyncio
import http.client
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from websockets.asyncio.client import connect

from gateway.serve.access import AccessPolicy
from gateway.outputs.mcap_recording import McapRecorder
from gateway.outputs.csv_recording import CsvRecorder, read_recording
from gateway.outputs.recordings_dir import RecordingsDir, default_recordings_dir, recording_name
from gateway.sample import ImuSample
from gateway.sources.simulated import SimulatorSource

from conftest import ROOT, timeout_s
from gateway_harness import ask, next_message, running_gateway, samples_of, wait_until

NAME_PATTERN = re.compile(r"\d{8}-\d{6}-main\.csv")


# -- helpers -----------------------------------------------------------------------------------


next_of = next_message  # the next message that matches


async def stop_recording(ws):
    """Sends `record stop`: (its ack, the `stopped` broadcast, which comes just before the ack)."""
    ack, others = await ask(ws, {"type": "record", "action": "stop"})
    return ack, next(m for m in others if is_recording("stopped")(m))


def is_recording(state):
    return lambda m: m["type"] == "recording" and m["state"] == state


def http_call(port, method, path, headers=None):
    """(status, headers, body) over http.client, in the calling thread."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout_s(10))
    try:
        conn.request(method, path, headers=headers or {})
        response = conn.getresponse()
        return response.status, {k.lower(): v for k, v in response.getheaders()}, response.read()
    finally:
        conn.close()


async def http_request(port, method, path, headers=None):
    return await asyncio.to_thread(http_call, port, method, path, headers)


async def raw_request(port, request_line: bytes) -> int | None:
    """The status of a request sent byte for byte (None: closed without an answer)."""
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    try:
        writer.write(request_line + f"\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n".encode())
        await writer.drain()
        raw = await asyncio.wait_for(reader.read(), timeout_s(5))
    finally:
        writer.close()
    match = re.match(rb"HTTP/1\.1 (\d{3}) ", raw)
    return int(match.group(1)) if match else None


def write_csv(path: Path, times) -> None:
    with CsvRecorder(path) as recorder:
        for t in times:
            recorder.write(ImuSample(t_s=t, accel_mps2=(0.0, 0.0, 9.81), gyro_radps=(0.0, 0.0, 0.0),
                                     mag_uT=(20.0, 0.0, -40.0)), (1.0, 0.0, 0.0, 0.0))


@pytest.fixture
def recordings(tmp_path):
    root = tmp_path / "recordings"
    root.mkdir()
    return root


# -- the directory -----------------------------------------------------------------------------

def test_the_default_directory_is_the_users_data_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    assert default_recordings_dir() == tmp_path / "imuscope" / "recordings"
    home = Path.home() / ".local" / "share" / "imuscope" / "recordings"
    monkeypatch.delenv("XDG_DATA_HOME")
    assert default_recordings_dir() == home
    monkeypatch.setenv("XDG_DATA_HOME", "relative/dir")
    assert default_recordings_dir() == home  # the spec: absolute only


def test_a_taken_name_gets_the_next_number_and_nothing_is_overwritten(recordings):
    when = time.mktime((2026, 5, 9, 14, 3, 7, 0, 0, -1))
    first = recording_name("main", "csv", when)
    assert first == "20260509-140307-main.csv"
    (recordings / first).write_text("keep me")
    (recordings / "20260509-140307-main-2.csv").symlink_to("/nonexistent")  # a dangling link is taken too
    directory = RecordingsDir(recordings)
    made = [directory.create_recorder("main", "csv", CsvRecorder, when=when) for _ in range(2)]
    for recorder in made:
        recorder.close()
    assert [r.path.name for r in made] == ["20260509-140307-main-3.csv", "20260509-140307-main-4.csv"]
    assert (recordings / first).read_text() == "keep me"
    odd = directory.create_recorder("desk/../x", "mcap", McapRecorder, when=when)
    odd.close()
    assert odd.path.parent == recordings and odd.path.name == "20260509-140307-desk____x.mcap"


def test_only_plain_recording_files_directly_inside_are_found(recordings, tmp_path):
    write_csv(recordings / "good.csv", [0.0, 0.01])
    outside = tmp_path / "secret.csv"
    outside.write_text("t\n")
    (recordings / "out.csv").symlink_to(outside)
    (recordings / "in.csv").symlink_to(recordings / "good.csv")  # a link, even to a recording inside
    (recordings / "folder.csv").mkdir()
    (recordings / "notes.txt").write_text("x")
    (recordings / ".hidden.csv").write_text("x")
    directory = RecordingsDir(recordings)
    assert directory.find("good.csv") == recordings / "good.csv"
    for name in ("out.csv", "in.csv", "folder.csv", "notes.txt", ".hidden.csv", "..", "../secret.csv",
                 "%2e%2e", "a/good.csv", "good.csv\x00", "good.csv/", "", "missing.csv", "good.CSV", None, 3):
        assert directory.find(name) is None, name
    assert [e["name"] for e in directory.listing({})] == ["good.csv"]


def test_the_listing_reads_rows_and_duration_cheaply_and_skips_a_cut_off_row(recordings):
    times = [10.0 + i / 100 for i in range(250)]
    write_csv(recordings / "a.csv", times)
    with open(recordings / "a.csv", "a") as f:
        f.write("12.9,0.0,0.")  # killed mid-row: not a row
    directory = RecordingsDir(recordings)
    [entry] = directory.listing({})
    assert entry["rows"] == 250 and entry["duration_s"] == pytest.approx(2.49)
    assert entry["format"] == "csv" and entry["bytes"] == (recordings / "a.csv").stat().st_size
    assert entry["start"] is None and entry["running"] is False  # not a gateway-made name
    assert directory.listing({})[0] == entry  # served from the cache the second time
    write_csv(recordings / "20260509-140307-main.mcap.csv", [0.0])
    with McapRecorder(recordings / "20260509-140307-main.mcap", live=False) as mcap:
        for t in times[:40]:
            mcap.write(ImuSample(t_s=t, accel_mps2=(0.0, 0.0, 9.81), gyro_radps=(0.0, 0.0, 0.0)), (1, 0, 0, 0))
    by_name = {e["name"]: e for e in directory.listing({})}
    mcap_entry = by_name["20260509-140307-main.mcap"]
    assert mcap_entry["format"] == "mcap" and mcap_entry["rows"] == 40
    assert mcap_entry["duration_s"] == pytest.approx(0.39)
    assert mcap_entry["start"] == time.mktime((2026, 5, 9, 14, 3, 7, 0, 0, -1))
    assert by_name["20260509-140307-main.mcap.csv"]["rows"] == 1
    assert by_name["20260509-140307-main.mcap.csv"]["duration_s"] == 0.0


# -- control messages --------------------------------------------------------------------------

async def test_the_operator_records_from_the_dashboard_and_every_row_is_in_the_file(recordings):
    async with running_gateway(SimulatorSource("motion", 200.0), recordings_dir=recordings) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            ack, _ = await ask(ws, {"type": "record", "action": "start", "format": "csv"})
            assert ack["type"] == "ack" and NAME_PATTERN.fullmatch(ack["name"]), ack
            running = await next_of(ws, lambda m: is_recording("running")(m) and m["rows"] > 100)
            assert running["name"] == ack["name"] and running["bytes"] > 0 and running["duration_s"] > 0
            again, _ = await ask(ws, {"type": "record", "action": "start"})
            assert again["type"] == "error" and again["error"] == "recording"
            stop, stopped = await stop_recording(ws)
    path = recordings / ack["name"]
    rows = list(read_recording(path))
    assert stop["type"] == "ack" and stopped["error"] is None
    assert len(rows) == stopped["rows"] == stop["rows"] >= running["rows"]
    assert stopped["bytes"] == path.stat().st_size
    times = [sample.t_s for sample, _ in rows]
    assert times == sorted(times) and all(q is not None for _, q in rows)


async def test_bad_record_requests_get_clear_errors(recordings):
    async with running_gateway(SimulatorSource("rest", 50.0), recordings_dir=recordings) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            for request, code in (({"type": "record"}, "bad-value"),
                                  ({"type": "record", "action": "pause"}, "bad-value"),
                                  ({"type": "record", "action": "start", "format": "xlsx"}, "bad-value"),
                                  ({"type": "record", "action": "start", "format": ["csv"]}, "bad-value"),
                                  ({"type": "record", "action": "stop"}, "recording"),
                                  ({"type": "replay", "name": "../../etc/passwd"}, "bad-value"),
                                  ({"type": "replay"}, "bad-value")):
                reply, _ = await ask(ws, request)
                assert reply["type"] == "error" and reply["error"] == code, (request, reply)
                assert "Traceback" not in reply["detail"]
    assert gw.recorder is None and list(recordings.iterdir()) == []


async def test_an_mcap_recording_from_the_dashboard_is_complete_when_stopped(recordings):
    from gateway.outputs.mcap_recording import McapRows
    async with running_gateway(SimulatorSource("motion", 100.0), recordings_dir=recordings) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            ack, _ = await ask(ws, {"type": "record", "action": "start", "format": "mcap"})
            await next_of(ws, lambda m: is_recording("running")(m) and m["rows"] >= 30)
            _, stopped = await stop_recording(ws)
    assert ack["name"].endswith("-main.mcap")
    with McapRows(recordings / ack["name"]) as rows:
        assert len(list(rows)) == stopped["rows"] >= 30
    [entry] = RecordingsDir(recordings).listing({})
    assert entry["rows"] == stopped["rows"] and entry["format"] == "mcap"


async def test_a_viewer_sees_that_a_recording_runs_and_nothing_more(recordings):
    access = AccessPolicy(share=True)
    async with running_gateway(SimulatorSource("rest", 50.0), access=access, recordings_dir=recordings) as gw:
        async with connect(f"{gw.url}?token={access.operator_token}") as op, \
                connect(f"{gw.url}?token={access.viewer_token}") as viewer:
            await op.recv(), await viewer.recv()
            refused, _ = await ask(viewer, {"type": "record", "action": "start"})
            assert refused["error"] == "forbidden" and gw.recorder is None
            await ask(op, {"type": "record", "action": "start"})
            seen = await next_of(viewer, is_recording("running"))
            operator_sees = await next_of(op, is_recording("running"))
            await ask(op, {"type": "record", "action": "stop"})
            gone = await next_of(viewer, is_recording("stopped"))
    assert seen == {"type": "recording", "state": "running"} and gone == {"type": "recording", "state": "stopped"}
    assert {"name", "rows", "bytes", "duration_s"} <= set(operator_sees)


@pytest.mark.slow
async def test_a_write_error_stops_the_recording_keeps_the_rows_and_each_sample_is_filtered_once(recordings):
    async with running_gateway(SimulatorSource("motion", 200.0), recordings_dir=recordings) as gw:
        updates = {"n": 0}
        real_update = gw.pipeline.filter.update

        def counting(*args):
            updates["n"] += 1
            return real_update(*args)

        gw.pipeline.filter.update = counting
        before = gw.pipeline.samples
        async with connect(gw.url) as ws:
            await ws.recv()
            ack, _ = await ask(ws, {"type": "record", "action": "start"})
            recorder = gw.recorder.recorder  # the CsvRecorder under the session
            real_write = recorder.write

            def filling_disk(*args):  # (rows written before this wrapper took over count too)
                if recorder.rows >= 40:
                    raise OSError(28, "No space left on device")
                real_write(*args)

            recorder.write = filling_disk
            stopped = await next_of(ws, is_recording("stopped"))
            status = await next_of(ws, lambda m: m["type"] == "status")
            at_stop = gw.pipeline.samples
            await wait_until(lambda: gw.pipeline.samples > at_stop + 40, what="the stream going on")
            assert updates["n"] == gw.pipeline.samples - before
    assert stopped["name"] == ack["name"] and "No space left" in stopped["error"]
    assert str(recordings) not in stopped["error"]  # names, not paths
    assert "recording stopped: No space left on device" in status["detail"]
    assert gw.recorder is None and gw.feature("recordings").session is None
    assert len(list(read_recording(recordings / ack["name"]))) == recorder.rows == stopped["rows"] == 40


async def test_replay_opens_a_recording_as_the_source_and_live_goes_back(recordings):
    write_csv(recordings / "run.csv", [i / 50 for i in range(400)])
    async with running_gateway(SimulatorSource("rest", 50.0), recordings_dir=recordings) as gw:
        async with connect(gw.url) as ws, connect(gw.url) as other:
            await ws.recv(), await other.recv()
            ack, _ = await ask(ws, {"type": "replay", "name": "run.csv"})
            assert ack == {"type": "ack", "request": "replay", "name": "run.csv"}
            announced = await next_of(other, lambda m: m["type"] == "source")
            assert announced["source"]["kind"] == "replay" and str(recordings) not in json.dumps(announced)
            replayed = await next_of(other, lambda m: bool(samples_of(m)))
            assert samples_of(replayed)[0]["accel_mps2"] == [0.0, 0.0, 9.81]
            back, _ = await ask(ws, {"type": "live"})
            assert back["type"] == "ack" and back["source"] == "sim:rest@50"
            live = await next_of(other, lambda m: m["type"] == "source")
            assert live["source"]["kind"] == "sim"
    assert gw.source.kind == "sim" and gw.feature("recordings").replaying is None


async def test_switching_the_source_stops_a_running_recording_first(recordings):
    write_csv(recordings / "run.csv", [i / 50 for i in range(100)])
    async with running_gateway(SimulatorSource("rest", 100.0), recordings_dir=recordings) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            started, _ = await ask(ws, {"type": "record", "action": "start"})
            await next_of(ws, lambda m: is_recording("running")(m) and m["rows"] > 10)
            _, others = await ask(ws, {"type": "replay", "name": "run.csv"})
            stopped = next(m for m in others if is_recording("stopped")(m))
    assert stopped["error"] == "the stream's source changed" and gw.recorder is None
    assert all(sample.t_s >= 0 for sample, _ in read_recording(recordings / started["name"]))


# -- /recordings over HTTP ---------------------------------------------------------------------

async def test_list_download_range_and_delete_over_http(recordings):
    write_csv(recordings / "old.csv", [i / 100 for i in range(50)])
    async with running_gateway(SimulatorSource("rest", 100.0), recordings_dir=recordings) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            ack, _ = await ask(ws, {"type": "record", "action": "start"})
            await next_of(ws, lambda m: is_recording("running")(m) and m["rows"] > 5)
            status, headers, body = await http_request(gw.port, "GET", "/recordings")
            assert status == 200 and headers["content-type"] == "application/json"
            listed = {e["name"]: e for e in json.loads(body)["recordings"]}
            assert listed[ack["name"]]["running"] is True and listed[ack["name"]]["rows"] > 5
            assert listed["old.csv"]["rows"] == 50 and listed["old.csv"]["running"] is False
            refused = await http_request(gw.port, "DELETE", f"/recordings/{ack['name']}")
            assert refused[0] == 409 and (recordings / ack["name"]).exists()
            await ask(ws, {"type": "record", "action": "stop"})
        status, headers, body = await http_request(gw.port, "GET", "/recordings/old.csv")
        assert status == 200 and body == (recordings / "old.csv").read_bytes()
        assert headers["content-disposition"] == 'attachment; filename="old.csv"'
        status, headers, body = await http_request(gw.port, "GET", "/recordings/old.csv", {"Range": "bytes=0-1"})
        assert status == 206 and body == b"t," and headers["content-range"].startswith("bytes 0-1/")
        status, headers, body = await http_request(gw.port, "HEAD", "/recordings/old.csv")
        assert status == 200 and body == b"" and int(headers["content-length"]) > 0
        status, _, body = await http_request(gw.port, "DELETE", "/recordings/old.csv")
        assert status == 200 and json.loads(body) == {"deleted": "old.csv"} and not (recordings / "old.csv").exists()
        assert (await http_request(gw.port, "DELETE", "/recordings/old.csv"))[0] == 404
        assert (await http_request(gw.port, "PUT", "/recordings/old.csv"))[0] == 405
        assert (await http_request(gw.port, "POST", "/recordings"))[0] == 405
        _, _, body = await http_request(gw.port, "GET", "/recordings")
        assert [e["name"] for e in json.loads(body)["recordings"]] == [ack["name"]]


async def test_a_file_over_the_download_cap_goes_in_byte_ranges(recordings, monkeypatch):
    import gateway.outputs.recordings_http
    monkeypatch.setattr(gateway.outputs.recordings_http, "MAX_DOWNLOAD_BYTES", 100)
    write_csv(recordings / "big.csv", [i / 100 for i in range(20)])
    content = (recordings / "big.csv").read_bytes()
    async with running_gateway(SimulatorSource("rest", 50.0), recordings_dir=recordings) as gw:
        whole = await http_request(gw.port, "GET", "/recordings/big.csv")
        parts = [await http_request(gw.port, "GET", "/recordings/big.csv", {"Range": f"bytes={first}-"})
                 for first in range(0, len(content), 100)]
    assert whole[0] == 501 and b"byte ranges" in whole[2]
    assert all(status == 206 and len(body) <= 100 for status, _, body in parts)
    assert b"".join(body for _, _, body in parts) == content


async def test_no_path_outside_the_directory_can_be_reached(recordings, tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text("t,ax\nTOP-SECRET-ROW\n")
    (recordings / "link.csv").symlink_to(secret)
    (recordings / "ok.csv").write_text("t\n")
    async with running_gateway(SimulatorSource("rest", 50.0), recordings_dir=recordings) as gw:
        for path in ("/recordings/..", "/recordings/%2e%2e", "/recordings/%2E%2E/secret.csv",
                     "/recordings/..%2fsecret.csv", "/recordings/%2e%2e%2fsecret.csv", "/recordings/x%2fok.csv",
                     "/recordings/ok.csv%00", "/recordings/ok.csv%2500", "/recordings/%c0%ae%c0%ae",
                     "/recordings/ok.csv/", "/recordings/sub/ok.csv", "/recordings/%5c..%5csecret.csv"):
            for method in ("GET", "DELETE"):
                status, _, body = await http_request(gw.port, method, path)
                assert status == 400 and b"TOP-SECRET" not in body, (method, path, status)
        for method in ("GET", "DELETE"):
            status, _, body = await http_request(gw.port, method, "/recordings/link.csv")
            assert status == 404 and b"TOP-SECRET" not in body
        assert await raw_request(gw.port, b"GET /recordings/ok.csv\x00 HTTP/1.1") in (400, None)
        assert await raw_request(gw.port, b"GET /recordings/../secret.csv HTTP/1.1") == 400
        status, _, _ = await http_request(gw.port, "GET", "/recordings/ok.csv")
    assert status == 200 and secret.exists() and (recordings / "link.csv").is_symlink()


async def test_only_the_operator_reaches_recordings_when_shared(recordings):
    (recordings / "a.csv").write_text("t\n")
    access = AccessPolicy(share=True)
    async with running_gateway(SimulatorSource("rest", 50.0), access=access, recordings_dir=recordings) as gw:
        for path in ("/recordings", "/recordings/a.csv"):
            for method in ("GET", "DELETE"):
                assert (await http_request(gw.port, method, path))[0] == 401
                assert (await http_request(gw.port, method, f"{path}?token=wrong"))[0] == 401
                assert (await http_request(gw.port, method, f"{path}?token={access.viewer_token}"))[0] == 403
        operator = f"?token={access.operator_token}"
        foreign = {"Origin": "http://evil.example"}
        assert (await http_request(gw.port, "DELETE", f"/recordings/a.csv{operator}", foreign))[0] == 403
        assert (recordings / "a.csv").exists()
        status, _, body = await http_request(gw.port, "GET", f"/recordings{operator}")
        assert status == 200 and [e["name"] for e in json.loads(body)["recordings"]] == ["a.csv"]
        own = {"Origin": f"http://127.0.0.1:{gw.port}"}
        assert (await http_request(gw.port, "DELETE", f"/recordings/a.csv{operator}", own))[0] == 200
    assert not (recordings / "a.csv").exists()


async def test_a_gateway_without_recordings_answers_404(recordings):
    async with running_gateway(SimulatorSource("rest", 50.0)) as gw:
        status, _, body = await http_request(gw.port, "GET", "/recordings")
    assert status == 404 and b"no recordings" in body


@pytest.mark.slow
def test_a_recordings_dir_that_is_a_file_is_a_one_line_usage_error(tmp_path):
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("")
    result = subprocess.run([sys.executable, "-m", "gateway", "--source", "sim", "--port", "0",
                             "--recordings-dir", str(not_a_dir)], cwd=ROOT, capture_output=True, text=True,
                            timeout=timeout_s(30))
    assert result.returncode == 2 and "not a directory" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.external  # unshare and mount: a small tmpfs of its own in a mount namespace
@pytest.mark.slow
def test_starting_on_a_full_disk_says_disk_full_once_and_leaves_no_file(tmp_path):
    """A real full filesystem (a 64 KiB tmpfs, filled): the recorder that fails its first write
    removes its file, the next names are not tried (a full disk is no race for a name), the
    operator reads "disk full" once, and /recordings lists nothing (it listed 999 empty files)."""
    full = tmp_path / "full"
    full.mkdir()
    script = (f"mount -t tmpfs -o size=64k tmpfs {full} && "
              f"(dd if=/dev/zero of={full}/filler bs=4k 2>/dev/null; true) && "
              f"exec {sys.executable} -m gateway --source sim:rest@50 --port 0 --recordings-dir {full}")
    proc = subprocess.Popen(["unshare", "-rm", "sh", "-c", script], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        for line in proc.stdout:
            if "dashboard at " in line:
                url = line.split("dashboard at ", 1)[1].split()[0].rstrip("/")
                break
        else:
            pytest.fail("the gateway did not start")
        port = int(url.rsplit(":", 1)[1])

        async def start_twice():
            async with connect(url.replace("http://", "ws://") + "/ws") as ws:
                await ws.recv()
                replies = [(await ask(ws, {"type": "record", "action": "start"}))[0] for _ in range(2)]
                return replies

        replies = asyncio.run(start_twice())
        for reply in replies:
            assert reply["type"] == "error" and reply["error"] == "recording", reply
            assert reply["detail"].count("disk full") == 1 and "no free name" not in reply["detail"], reply
        status, _, body = http_call(port, "GET", "/recordings")
        assert status == 200 and json.loads(body)["recordings"] == []
    finally:
        proc.terminate()
        proc.wait(timeout_s(10))


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
async def test_a_record_file_in_the_recordings_dir_is_listed_running_and_cannot_be_deleted(recordings, suffix):
    """`--record FILE` inside the recordings directory: listed as running while written, DELETE is
    409 as for the dashboard's own (it answered 200 and everything written after was lost)."""
    from gateway.outputs.mcap_recording import open_recorder
    recordings.mkdir(exist_ok=True)
    path = recordings / f"by-hand{suffix}"
    recorder = open_recorder(path)
    async with running_gateway(SimulatorSource("rest", 100.0), recorder=recorder, recordings_dir=recordings) as gw:
        await wait_until(lambda: recorder.rows > 5, what="rows recorded")
        status, _, body = await http_request(gw.port, "GET", "/recordings")
        listed = {e["name"]: e for e in json.loads(body)["recordings"]}
        assert listed[path.name]["running"] is True and listed[path.name]["rows"] > 5
        assert listed[path.name]["format"] == suffix[1:]
        status, _, body = await http_request(gw.port, "DELETE", f"/recordings/{path.name}")
        assert status == 409 and b"being recorded" in body and path.exists()
    recorder.close()
    assert path.exists()
