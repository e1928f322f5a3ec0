"""`python -m gateway export` on a 1-hour 400 Hz recording (1.44 M rows, 5.76 M messages): CSV -> MCAP
and back, each in its own child process (its wall time, CPU time and peak RSS are its own:
measured_child.py), and the anchor in this process in the same minute: foxglove-sdk's MCAP writer
writing the very messages our export wrote, pre-encoded (read back from our file chunk by chunk; only
the writer's calls are timed). Prints our times, the anchor's, the ratios (wall, and CPU, which a busy
shared machine disturbs less) and the machine's load. Targets (issue 21): CSV -> MCAP within 1.5x of
the anchor and < 30 s, MCAP -> CSV < 15 s, peak RSS <= 100 MiB.

    python -m benchmarks export            # the hour, once
    python -m benchmarks.bench_export 3600 3   # seconds of recording, runs"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.bench_offline import make_recording
from benchmarks.measured_child import ROOT, run_gateway

MAGIC = b"\x89MCAP0\r\n"


def _export(src: Path, dst: Path) -> dict:
    """One export in a child: its wall and CPU time, its own peak RSS, the output's size."""
    out = run_gateway(["export", str(src), "-o", str(dst)])
    out["output_MiB"] = dst.stat().st_size / 2**20
    return out


def _chunks(path: Path):
    """Per chunk of an MCAP: [(topic, data, log time)] of its messages, and the channels' schemas."""
    import zstandard

    schemas, channels = {}, {}
    with open(path, "rb") as f:
        assert f.read(8) == MAGIC
        while head := f.read(9):
            op, length = struct.unpack("<BQ", head)
            body = f.read(length)
            if op == 6:
                (size,) = struct.unpack_from("<Q", body, 16)
                (clen,) = struct.unpack_from("<I", body, 28)
                compression = body[32:32 + clen].decode()
                data = body[40 + clen:]
                raw = zstandard.ZstdDecompressor().decompress(data, max_output_size=size) if compression else data
                yield list(_messages(raw, schemas, channels)), channels
            elif op in (3, 4):
                list(_messages(head + body, schemas, channels))
            elif op == 2:
                return


def _messages(buf: bytes, schemas: dict, channels: dict):
    pos = 0
    while pos < len(buf):
        op, length = struct.unpack_from("<BQ", buf, pos)
        body = pos + 9
        if op == 5:
            cid, _seq, log_time = struct.unpack_from("<HIQ", buf, body)
            yield cid, buf[body + 22:body + length], log_time
        elif op == 3:
            sid, n = struct.unpack_from("<HI", buf, body)
            name = buf[body + 6:body + 6 + n].decode()
            (m,) = struct.unpack_from("<I", buf, body + 6 + n)
            enc = buf[body + 10 + n:body + 10 + n + m].decode()
            (d,) = struct.unpack_from("<I", buf, body + 10 + n + m)
            schemas[sid] = (name, enc, buf[body + 14 + n + m:body + 14 + n + m + d])
        elif op == 4:
            cid, sid, n = struct.unpack_from("<HHI", buf, body)
            topic = buf[body + 8:body + 8 + n].decode()
            (m,) = struct.unpack_from("<I", buf, body + 8 + n)
            channels[cid] = (topic, buf[body + 12 + n:body + 12 + n + m].decode(), schemas[sid])
        pos = body + length


def anchor(ours: Path, out: Path) -> dict:
    """foxglove-sdk's writer writing our file's messages, pre-encoded: wall and CPU seconds in its
    calls (CPU: this process's, every thread)."""
    import foxglove
    from foxglove.mcap import MCAPCompression, MCAPWriteOptions

    context = foxglove.Context()
    writer = foxglove.open_mcap(str(out), allow_overwrite=True, context=context,
                                writer_options=MCAPWriteOptions(compression=MCAPCompression.Zstd, profile="ros2",
                                                                chunk_size=1 << 20))
    logs: dict[int, object] = {}
    timed = cpu = 0.0
    count = 0
    for messages, channels in _chunks(ours):
        for cid, (topic, encoding, (name, schema_encoding, data)) in channels.items():
            if cid not in logs:
                logs[cid] = foxglove.Channel(topic, schema=foxglove.Schema(name=name, encoding=schema_encoding,
                                                                          data=data),
                                             message_encoding=encoding, context=context).base.log
        batch = [(logs[cid], data, log_time) for cid, data, log_time in messages]
        started, cpu_started = time.perf_counter(), time.process_time()
        for log, data, log_time in batch:
            log(data, log_time, None)
        timed += time.perf_counter() - started
        cpu += time.process_time() - cpu_started
        count += len(batch)
    started, cpu_started = time.perf_counter(), time.process_time()
    writer.close()
    timed += time.perf_counter() - started
    cpu += time.process_time() - cpu_started
    return {"seconds": timed, "cpu_s": cpu, "messages": count}


def _same_values(csv_in: Path, csv_back: Path) -> bool:
    from gateway.outputs.csv_recording import read_blocks
    a = np.concatenate(list(read_blocks(csv_in)))
    b = np.concatenate(list(read_blocks(csv_back)))
    return a.shape == b.shape and bool(np.array_equal(a[:, :7], b[:, :7]) and np.array_equal(
        a[:, 10:], b[:, 10:], equal_nan=True) and np.allclose(a[:, 7:10], b[:, 7:10], rtol=1e-15, atol=0,
                                                                equal_nan=True))


def make_fused_recording(path: Path, seconds: float) -> int:
    """The simulator's recording with the default filter's orientation in its q columns (a
    dashboard recording: all four channels in the MCAP)."""
    from gateway.cli.export import write_csv_arrays
    from gateway.filters import DEFAULT_FILTER, make_filter
    from gateway.outputs.csv_recording import read_blocks

    raw = path.with_name("raw.csv")
    make_recording(raw, seconds)
    table = np.concatenate(list(read_blocks(raw)))
    raw.unlink()
    q = np.asarray(make_filter(DEFAULT_FILTER).run_batch(table[:, 0], table[:, 4:7], table[:, 1:4], table[:, 7:10]))
    return write_csv_arrays(path, table[:, 0], table[:, 1:4], table[:, 4:7], table[:, 7:10], q)


def run(seconds: float = 3600.0, repeats: int = 1) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        csv_in, mcap, csv_back = Path(tmp) / "in.csv", Path(tmp) / "out.mcap", Path(tmp) / "back.csv"
        # made in a child: a child's peak RSS starts from its parent's size at the fork, so this
        # process stays small while the exports run
        rows = int(subprocess.run([sys.executable, "-c", "import sys; from benchmarks.bench_export import "
                                   "make_fused_recording as m; print(m(__import__('pathlib').Path(sys.argv[1]), "
                                   "float(sys.argv[2])))", str(csv_in), str(seconds)], cwd=ROOT, check=True,
                                  capture_output=True, text=True).stdout.split()[-1])
        load_before = os.getloadavg()[0]
        ours, anchors, backs = [], [], []
        for _ in range(repeats):
            mcap.unlink(missing_ok=True)
            csv_back.unlink(missing_ok=True)
            to_mcap = _export(csv_in, mcap)
            ours.append(to_mcap)
            anchors.append(anchor(mcap, Path(tmp) / "anchor.mcap"))
            backs.append(_export(mcap, csv_back))
        best = min(r["seconds"] for r in ours)
        best_anchor = min(a["seconds"] for a in anchors)
        best_cpu, best_anchor_cpu = min(r["cpu_s"] for r in ours), min(a["cpu_s"] for a in anchors)

        def runs(results, key="seconds"):
            return " ".join(f"{r[key]:.1f}" for r in results)
        return {
            "rows": rows, "messages": anchors[0]["messages"],
            "CSV size (MiB)": round(csv_in.stat().st_size / 2**20, 1),
            "CSV -> MCAP wall s (runs)": runs(ours),
            "anchor: foxglove-sdk writer, pre-encoded, wall s (runs)": runs(anchors),
            "ratio ours / anchor, wall (best of each)": round(best / best_anchor, 2),
            "ratio ours / anchor, wall (each run / its anchor)": " ".join(
                f"{r['seconds'] / a['seconds']:.2f}" for r, a in zip(ours, anchors)),
            "CSV -> MCAP CPU s (runs)": runs(ours, "cpu_s"),
            "anchor CPU s (runs)": runs(anchors, "cpu_s"),
            "ratio ours / anchor, CPU (best of each)": round(best_cpu / best_anchor_cpu, 2),
            "ratio ours / anchor, CPU (each run / its anchor)": " ".join(
                f"{r['cpu_s'] / a['cpu_s']:.2f}" for r, a in zip(ours, anchors)),
            "CSV -> MCAP peak RSS (MiB, the child's own)": round(max(r["peak_rss_MiB"] for r in ours), 1),
            "MCAP size (MiB, zstd)": round(ours[0]["output_MiB"], 1),
            "MCAP -> CSV wall s (runs)": runs(backs),
            "MCAP -> CSV CPU s (runs)": runs(backs, "cpu_s"),
            "MCAP -> CSV peak RSS (MiB, the child's own)": round(max(r["peak_rss_MiB"] for r in backs), 1),
            "same values back": "yes" if _same_values(csv_in, csv_back) else "NO",
            "load average (1 min) before / after": f"{load_before:.2f} / {os.getloadavg()[0]:.2f}",
            "CPUs": os.cpu_count(),
        }


if __name__ == "__main__":
    for key, value in run(float(sys.argv[1]) if len(sys.argv) > 1 else 3600.0,
                          int(sys.argv[2]) if len(sys.argv) > 2 else 1).items():
        print(f"{key:56s} {value}")
