"""Markers (gateway/outputs/markers.py, marker_control.py): the operator's `marker` control drops a
named marker into the running recording, stored in the file (an MCAP's `/imuscope/markers`
channel, a CSV's sidecar), read back for its replay (the `markers` message and hello) and deleted
with its recording; a hostile sidecar is one note, never a stopped replay."""

import json
import math

import pytest
from websockets.asyncio.client import connect

from gateway.outputs.csv_recording import read_recording
from gateway.outputs.markers import (MAX_MARKERS, MAX_SIDECAR_BYTES, TOPIC_MARKERS, MarkedRecorder, MarkerError,
                                     checked_name, read_markers, read_sidecar, sidecar_path)
from gateway.outputs.marker_control import replay_markers
from gateway.outputs.mcap_recording import open_recorder
from gateway.outputs.recordings_dir import RecordingsDir
from gateway.sample import ImuSample
from gateway.serve.access import AccessPolicy
from gateway.sources.simulated import SimulatorSource

from gateway_harness import ask, next_message, running_gateway
from test_recordings import http_request, is_recording, write_csv


@pytest.fixture
def recordings(tmp_path):
    root = tmp_path / "recordings"
    root.mkdir()
    return root


def sample(t):
    return ImuSample(t_s=t, accel_mps2=(0.0, 0.0, 9.81), gyro_radps=(0.0, 0.0, 0.0), mag_uT=(20.0, 0.0, -40.0))


# -- names -------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["knee bend", "Tür 3", "t=1.5s (left)", "a" * 64, "  padded  "])
def test_a_name_of_letters_digits_spaces_and_some_punctuation_is_kept(name):
    assert checked_name(name) == name.strip(" ")


@pytest.mark.parametrize("name", ["", "   ", "a" * 65, "tab\there", "new\nline", "<script>", "a\u202eb", 7, None,
                                  ["x"], "semi\x00colon", "💥"])
def test_any_other_name_is_one_clear_error(name):
    with pytest.raises(MarkerError) as caught:
        checked_name(name)
    text = str(caught.value)
    assert "\n" not in text and "letters, digits, spaces" in text and len(text) < 200


# -- stored in both formats ----------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_markers_are_stored_in_the_file_and_read_back(tmp_path, suffix):
    path = tmp_path / f"run{suffix}"
    recorder = MarkedRecorder(open_recorder(path))
    with pytest.raises(MarkerError, match="no sample"):
        recorder.drop("too early")
    for i in range(200):  # (received as the sensor clock runs: rx in step with t)
        t = 10.0 + i / 100
        recorder.write(sample(t), (1.0, 0.0, 0.0, 0.0), {"seq": i, "rx": 1_766_000_000.0 + t, "health": None})
        if i in (49, 150):
            recorder.drop(f"at {i}", unix_s=1_766_000_000.0 + i)
        if i == 199:
            recorder.drop("pressed earlier", 11.0)
    recorder.close()
    found = read_markers(path)
    assert found.note is None
    assert [(m.name, m.t_s, m.recording_s, m.unix_s) for m in found.markers] == [
        ("at 49", 10.49, 0.49, 1_766_000_049.0), ("pressed earlier", 11.0, 1.0, found.markers[1].unix_s),
        ("at 150", 11.5, 1.5, 1_766_000_150.0)]
    if suffix == ".csv":  # the sidecar, beside it; the recording itself is plain CSV v1
        assert sidecar_path(path) == tmp_path / "run.markers.json"
        assert json.loads(sidecar_path(path).read_text())["recording"] == "run.csv"
        assert len(list(read_recording(path))) == 200
    else:  # a JSON channel with its schema, as Foxglove lists it
        from mcap.reader import make_reader
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            [channel] = [c for c in summary.channels.values() if c.topic == TOPIC_MARKERS]
            assert channel.message_encoding == "json"
            assert summary.schemas[channel.schema_id].name == "imuscope.Marker"
            logged = [m.log_time for _, _, m in reader.iter_messages(topics=[TOPIC_MARKERS])]
            imu_times = [m.log_time for _, _, m in reader.iter_messages(topics=["/imu"])]
        # among the samples: at the last one before it, or where its sensor time was
        assert logged[0] == imu_times[49] and abs(logged[1] - imu_times[100]) < 1000
        from gateway.outputs.mcap_reader import read_imu
        assert len(read_imu(path).t_s) == 200  # the readers do not see it as IMU data


def test_a_cut_off_mcap_keeps_the_markers_before_the_cut(tmp_path):
    path = tmp_path / "cut.mcap"
    recorder = MarkedRecorder(open_recorder(path))
    for i in range(100):
        recorder.write(sample(i / 100), None)
    recorder.drop("kept")
    recorder.recorder._writer.flush()  # the chunk closed, as once a second live
    recorder.recorder._file.flush()
    data = path.read_bytes()
    recorder.close()
    path.write_bytes(data + b"\x06\x00\x00")  # killed mid-write: no summary, a record cut short
    found = read_markers(path)
    assert [m.name for m in found.markers] == ["kept"]


def test_a_cut_off_mcap_of_many_chunks_keeps_every_marker_before_the_cut(tmp_path):
    from gateway.outputs.mcap_recording import McapRecorder
    path = tmp_path / "cut.mcap"
    recorder = MarkedRecorder(McapRecorder(path, chunk_bytes=4096, flush_interval_s=None))
    for i in range(3000):
        recorder.write(sample(i / 100), None)
        if i in (700, 1900, 2999):
            recorder.drop(f"at {i}")
    recorder.recorder._file.flush()
    data = path.read_bytes()  # (the last marker's chunk is not closed yet: lost with the cut)
    recorder.close()
    path.write_bytes(data[:-100])  # and the last closed chunk cut short
    found = read_markers(path)
    assert [m.name for m in found.markers] == ["at 700", "at 1900"] and "cut off" in found.note


def test_the_sidecar_is_rewritten_whole_after_each_marker(tmp_path):
    path = tmp_path / "run.csv"
    recorder = MarkedRecorder(open_recorder(path))
    recorder.write(sample(0.0), None)
    for i in range(3):
        recorder.drop(f"m{i}")
        assert [m.name for m in read_sidecar(path).markers] == [f"m{j}" for j in range(i + 1)]  # before close
    recorder.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.markers.json"]  # no .partial left


def test_a_recording_holds_at_most_max_markers(tmp_path):
    recorder = MarkedRecorder(open_recorder(tmp_path / "run.mcap"))
    recorder.write(sample(0.0), None)
    recorder.markers = [None] * MAX_MARKERS
    with pytest.raises(MarkerError, match=f"{MAX_MARKERS} markers"):
        recorder.drop("one more")
    recorder.close()


# -- a hostile sidecar -------------------------------------------------------------------------

def _marker(**fields):
    return {"name": "ok", "t_s": 1.0, "recording_s": 1.0, "unix_s": None, **fields}


@pytest.mark.parametrize("body, says", [
    (b"\xff\xfe not text", "not a markers file"),
    (b"{", "not a markers file"),
    (b"[1, 2]", "not a markers file"),
    (b'{"format": "other", "markers": []}', "not a markers file"),
    (b"[" * 100_000, "not a markers file"),
    (b" " * (MAX_SIDECAR_BYTES + 1), "larger than"),
    (b'{"format": "imuscope-markers", "markers": [{"name": "x", "t_s": NaN, "recording_s": 0}]}', "NaN"),
])
def test_a_broken_or_hostile_sidecar_is_one_note_and_no_markers(tmp_path, body, says):
    path = tmp_path / "run.csv"
    write_csv(path, [0.0, 0.1])
    sidecar_path(path).write_bytes(body)
    found = read_sidecar(path)
    assert found.markers == [] and says in found.note and "\n" not in found.note and len(found.note) < 300


def test_bad_entries_are_skipped_and_counted_the_good_ones_kept(tmp_path):
    path = tmp_path / "run.csv"
    entries = [_marker(name="good"), _marker(name="<b>"), _marker(t_s="1"), _marker(recording_s=-1.0),
               _marker(t_s=1e400), "not an object", _marker(name="also good", t_s=0.5, recording_s=0.5)]
    sidecar_path(path).write_text(json.dumps({"format": "imuscope-markers", "markers": entries}).replace(
        "Infinity", "1e400"))
    found = read_sidecar(path)
    assert [m.name for m in found.markers] == ["also good", "good"]  # in time order
    assert found.note.startswith("5 marker(s) in run.markers.json skipped")


def test_too_many_entries_keep_the_first_max_markers(tmp_path):
    path = tmp_path / "run.csv"
    entries = [{"name": "m", "t_s": i, "recording_s": i} for i in range(MAX_MARKERS + 5)]
    sidecar_path(path).write_text(json.dumps({"format": "imuscope-markers", "markers": entries}))
    found = read_sidecar(path)
    assert len(found.markers) == MAX_MARKERS and f"only the first {MAX_MARKERS}" in found.note


def test_a_symlinked_or_odd_sidecar_is_not_followed(tmp_path):
    path = tmp_path / "run.csv"
    secret = tmp_path / "secret.json"
    secret.write_text(json.dumps({"format": "imuscope-markers", "markers": [_marker()]}))
    sidecar_path(path).symlink_to(secret)
    assert read_sidecar(path).markers == [] and "symbolic link" in read_sidecar(path).note
    sidecar_path(path).unlink()
    sidecar_path(path).mkdir()
    assert "not a regular file" in read_sidecar(path).note
    assert read_sidecar(tmp_path / "none.csv").markers == [] and read_sidecar(tmp_path / "none.csv").note is None


def test_replay_markers_land_on_the_rows_and_outside_ones_are_left_out():
    import numpy as np
    from gateway.outputs.markers import Marker, ReadMarkers
    t = np.array([5.0, 5.01, 5.02, 5.03])
    found = ReadMarkers([Marker("before", 1.0, 0.0), Marker("stamp", 5.0200000004, 0.02), Marker("last", 5.03, 0.03),
                         Marker("after", 9.0, 4.0)])
    assert replay_markers(found, t) == [{"name": "stamp", "t_s": 5.02, "recording_s": 0.02},
                                        {"name": "last", "t_s": 5.03, "recording_s": 0.03}]
    assert replay_markers(found, np.empty(0)) == []


# -- the control, the replay, the directory --------------------------------------------------------

@pytest.mark.parametrize("fmt", ["csv", "mcap"])
async def test_the_operator_drops_markers_and_the_replay_sends_them(recordings, fmt):
    async with running_gateway(SimulatorSource("motion", 100.0), recordings_dir=recordings) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            refused, _ = await ask(ws, {"type": "marker", "name": "nothing runs"})
            assert refused["error"] == "recording" and "no recording is running" in refused["detail"]
            started, _ = await ask(ws, {"type": "record", "action": "start", "format": fmt})
            await next_message(ws, lambda m: is_recording("running")(m) and m["rows"] > 20)
            first, _ = await ask(ws, {"type": "marker"})
            assert first["type"] == "ack" and first["name"] == "marker 1" and first["count"] == 1, first
            assert first["recording"] == started["name"] and first["recording_s"] > 0
            bad, _ = await ask(ws, {"type": "marker", "name": "a\nb"})
            assert bad["error"] == "bad-value" and "letters, digits" in bad["detail"]
            await next_message(ws, lambda m: is_recording("running")(m) and m["rows"] > first["recording_s"] * 100 + 30)
            for t_s in (first["t_s"] - 100, "1", True, [1], first["t_s"] + 3600):
                bad, _ = await ask(ws, {"type": "marker", "t_s": t_s})
                assert bad["error"] == "bad-value" and "inside the recording" in bad["detail"], (t_s, bad)
            pressed = first["t_s"] + 0.2  # the key pressed then, the name typed after it
            second, _ = await ask(ws, {"type": "marker", "name": " jump ", "t_s": pressed})
            assert second["name"] == "jump" and second["count"] == 2 and second["t_s"] == pressed
            running = await next_message(ws, is_recording("running"))
            assert running["markers"] == 2
            stop, _ = await ask(ws, {"type": "record", "action": "stop"})
            assert stop["markers"] == 2

            await ask(ws, {"type": "replay", "name": started["name"]})
            shown = await next_message(ws, lambda m: m["type"] == "markers" and m["recording"] is not None)
            assert shown["recording"] == started["name"] and shown["note"] is None
            assert [(m["name"], m["t_s"]) for m in shown["markers"]] == [("marker 1", first["t_s"]),
                                                                        ("jump", second["t_s"])]
            timeline = await next_message(ws, lambda m: m["type"] == "timeline" and m["end_s"] is not None)
            assert math.isclose(shown["markers"][1]["recording_s"], second["t_s"] - timeline["start_s"], abs_tol=1e-6)
            await ask(ws, {"type": "replay_control", "action": "pause"})
            seek, _ = await ask(ws, {"type": "replay_control", "action": "seek", "t_s": shown["markers"][1]["t_s"]})
            assert seek["type"] == "ack"
            await next_message(ws, lambda m: m["type"] == "timeline" and m["t_s"] == second["t_s"])  # on the marker

            async with connect(gw.url) as late:  # a viewer that comes later gets them in its hello
                hello = json.loads(await late.recv())
            assert hello["markers"] == {k: v for k, v in shown.items() if k != "type"}
            _, others = await ask(ws, {"type": "live"})
            [cleared] = [m for m in others if m["type"] == "markers"]
            assert cleared["recording"] is None and cleared["markers"] == []
            refused, _ = await ask(ws, {"type": "marker"})
            assert refused["error"] == "recording"


async def test_a_viewer_cannot_drop_a_marker(recordings):
    access = AccessPolicy(share=True)
    async with running_gateway(SimulatorSource("rest", 50.0), access=access, recordings_dir=recordings) as gw:
        async with connect(f"{gw.url}?token={access.operator_token}") as op, \
                connect(f"{gw.url}?token={access.viewer_token}") as viewer:
            await op.recv(), await viewer.recv()
            await ask(op, {"type": "record", "action": "start"})
            await next_message(op, lambda m: is_recording("running")(m) and m["rows"] > 5)
            refused, _ = await ask(viewer, {"type": "marker", "name": "mine"})
            assert refused["error"] == "forbidden"
            await ask(op, {"type": "record", "action": "stop"})
    assert not any(p.name.endswith(".markers.json") for p in recordings.iterdir())


async def test_a_record_file_takes_markers_too(tmp_path):
    from gateway.outputs.record_files import RecordFile
    path = tmp_path / "session.csv"
    async with running_gateway(SimulatorSource("rest", 100.0),
                               features=[lambda stream: RecordFile(stream, path)]) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            await next_message(ws, lambda m: m["type"] == "stats")
            reply, _ = await ask(ws, {"type": "marker", "name": "from the console run"})
    assert reply["type"] == "ack" and reply["recording"] == "session.csv"
    assert [m.name for m in read_sidecar(path).markers] == ["from the console run"]


async def test_a_hostile_sidecar_is_a_note_and_the_replay_plays(recordings):
    write_csv(recordings / "run.csv", [i / 50 for i in range(100)])
    sidecar_path(recordings / "run.csv").write_bytes(b'{"format": "imuscope-markers", "markers": [' + b"[" * 5000)
    async with running_gateway(SimulatorSource("rest", 50.0), recordings_dir=recordings) as gw:
        async with connect(gw.url) as ws:
            await ws.recv()
            await ask(ws, {"type": "replay", "name": "run.csv"})
            shown = await next_message(ws, lambda m: m["type"] == "markers" and m["recording"] == "run.csv")
            await next_message(ws, lambda m: m["type"] == "samples" or m["type"] == "sample")
    assert shown["markers"] == [] and shown["note"].startswith("run.markers.json ignored")


async def test_the_sidecar_goes_with_its_recording_when_deleted(recordings):
    write_csv(recordings / "run.csv", [0.0, 0.1])
    sidecar_path(recordings / "run.csv").write_text(json.dumps({"format": "imuscope-markers", "markers": []}))
    write_csv(recordings / "other.csv", [0.0, 0.1])
    async with running_gateway(SimulatorSource("rest", 50.0), recordings_dir=recordings) as gw:
        _, _, body = await http_request(gw.port, "GET", "/recordings")
        assert sorted(e["name"] for e in json.loads(body)["recordings"]) == ["other.csv", "run.csv"]  # not listed
        assert (await http_request(gw.port, "GET", "/recordings/run.markers.json"))[0] == 400
        status, _, _ = await http_request(gw.port, "DELETE", "/recordings/run.csv")
    assert status == 200 and sorted(p.name for p in recordings.iterdir()) == ["other.csv"]


def test_deleting_a_recording_whose_sidecar_is_a_symlink_removes_the_link_only(recordings, tmp_path):
    write_csv(recordings / "run.csv", [0.0, 0.1])
    target = tmp_path / "elsewhere.json"
    target.write_text("{}")
    sidecar_path(recordings / "run.csv").symlink_to(target)
    assert RecordingsDir(recordings).delete("run.csv")
    assert list(recordings.iterdir()) == [] and target.read_text() == "{}"


def test_a_new_csv_recording_does_not_take_an_old_sidecar_of_its_name(tmp_path):
    path = tmp_path / "session.csv"
    sidecar_path(path).write_text(json.dumps({"format": "imuscope-markers", "markers": [_marker()]}))
    recorder = MarkedRecorder(open_recorder(path))
    recorder.write(sample(0.0), None)
    recorder.close()
    assert read_sidecar(path).markers == [] and not sidecar_path(path).exists()


def test_export_carries_the_markers_csv_to_mcap_and_back(tmp_path, capsys):
    from gateway.cli.export import run_export
    src = tmp_path / "run.csv"
    recorder = MarkedRecorder(open_recorder(src))
    for i in range(300):
        recorder.write(sample(2.0 + i / 100), (1.0, 0.0, 0.0, 0.0))
        if i in (10, 250):
            recorder.drop(f"m {i}", unix_s=1_766_000_000.0)
    recorder.close()
    assert run_export([str(src), "-o", str(tmp_path / "run.mcap")]) == 0
    assert "2 marker(s)" in capsys.readouterr().err
    assert read_markers(tmp_path / "run.mcap").markers == read_markers(src).markers
    assert run_export([str(tmp_path / "run.mcap"), "-o", str(tmp_path / "back.csv")]) == 0
    assert "2 marker(s)" in capsys.readouterr().err
    assert read_markers(tmp_path / "back.csv").markers == read_markers(src).markers
    assert json.loads(sidecar_path(tmp_path / "back.csv").read_text())["recording"] == "back.csv"
    # a recording without markers exported over it with --force: the old sidecar goes
    plain = tmp_path / "plain.mcap"
    with open_recorder(plain) as rec:
        rec.write(sample(0.0), None)
    assert run_export([str(plain), "-o", str(tmp_path / "back.csv"), "--force"]) == 0
    assert not sidecar_path(tmp_path / "back.csv").exists()


async def test_the_list_counts_markers_and_they_download_as_a_markers_file(recordings):
    for suffix in (".csv", ".mcap"):
        recorder = MarkedRecorder(open_recorder(recordings / f"run{suffix}"))
        recorder.write(sample(0.0), None)
        recorder.write(sample(0.5), None)
        recorder.drop("one")
        recorder.drop("two", 0.0)
        recorder.close()
    write_csv(recordings / "none.csv", [0.0, 0.1])
    async with running_gateway(SimulatorSource("rest", 50.0), recordings_dir=recordings) as gw:
        _, _, body = await http_request(gw.port, "GET", "/recordings")
        listed = {e["name"]: e["markers"] for e in json.loads(body)["recordings"]}
        assert listed == {"run.csv": 2, "run.mcap": 2, "none.csv": 0}
        for name in ("run.csv", "run.mcap"):
            status, headers, body = await http_request(gw.port, "GET", f"/recordings/{name}/markers")
            assert status == 200 and headers["content-disposition"] == 'attachment; filename="run.markers.json"'
            document = json.loads(body)
            assert document["format"] == "imuscope-markers" and document["recording"] == name
            assert [(m["name"], m["t_s"]) for m in document["markers"]] == [("two", 0.0), ("one", 0.5)]
        assert (await http_request(gw.port, "GET", "/recordings/nope.csv/markers"))[0] == 404
        assert (await http_request(gw.port, "GET", "/recordings/..%2Fx.csv/markers"))[0] == 404
