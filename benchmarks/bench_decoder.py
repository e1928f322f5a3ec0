"""Serial protocol decoder: throughput, frames lost per fault, link utilization per baud rate.

    .venv/bin/python benchmarks/bench_decoder.py [--frames 100000]

Throughput is measured on the byte pump (FrameDecoder.feed, 4 kB chunks like a serial read) and
on the full path to ImuSample (SerialProtocolDecoder.feed). Fault figures: 100,000 SAMPLE frames
through a channel with bit flips (BER 1e-4, 1e-3) or byte drops (1e-3); "lost per fault" is
frames not published divided by fault events (frames hit by at least one fault), and "corrupt"
counts published samples that differ from the one sent (must be 0).
Utilization: one SAMPLE is 30 bytes on the wire, 10 bit times a byte on the UART (8N1).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.decoders import serial_protocol as p  # noqa: E402

INFO = p.InfoFrame(1, (1, 0, 0), True, 200, 115200, p.AccelInfo(0x19, 0x33, 400, 2, 1000.0),
                   p.GyroInfo(0x6B, 0xD7, 400, 245, 1 / 0.00875), p.MagInfo(0x1E, 0x48, 22000, 1300, 1100.0, 980.0))
INFO = p.FrameDecoder().feed(p.encode(INFO))[0]  # the f32 scales as the gateway receives them
BAUDS = (115200, 500000, 1000000)
RATES_HZ = (100, 200, 400, 800)
BITS_PER_BYTE = 10
CHUNK = 4096


def make_frames(n: int, seed: int = 1) -> list[p.SampleFrame]:
    rng = np.random.default_rng(seed)
    acc = rng.integers(-2048, 2048, size=(n, 3)).tolist()
    gyr = rng.integers(-32768, 32768, size=(n, 3)).tolist()
    mag = rng.integers(-2048, 2048, size=(n, 3)).tolist()
    return [p.SampleFrame(i & 0xFFFF, (5000 * i) & 0xFFFFFFFF, tuple(acc[i]), tuple(gyr[i]), tuple(mag[i]), 0)
            for i in range(n)]


def _chunks(data: bytes):
    return [data[i:i + CHUNK] for i in range(0, len(data), CHUNK)]


def throughput(frames: list[p.SampleFrame]) -> dict[str, float]:
    data = p.encode(INFO) + b"".join(p.encode(f) for f in frames)
    chunks = _chunks(data)
    out: dict[str, float] = {}
    for name, make in (("frames", p.FrameDecoder), ("samples", p.SerialProtocolDecoder)):
        best = float("inf")
        for _ in range(3):
            d = make()
            t0 = time.perf_counter()
            n = 0
            for c in chunks:
                n += len(d.feed(c))
            best = min(best, time.perf_counter() - t0)
        out[f"decode_{name}_per_s"] = len(frames) / best
        out[f"decode_{name}_MB_per_s"] = len(data) / best / 1e6
    return out


def fault_run(frames: list[p.SampleFrame], kind: str, rate: float, seed: int = 7) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    wires = [p.encode(f) for f in frames]
    starts = np.concatenate([[0], np.cumsum([len(w) for w in wires])[:-1]])
    buf = np.frombuffer(b"".join(wires), dtype=np.uint8).copy()
    if kind == "flip":
        bits = rng.choice(buf.size * 8, size=rng.binomial(buf.size * 8, rate), replace=False)
        np.bitwise_xor.at(buf, bits // 8, (1 << (bits % 8)).astype(np.uint8))
        fault_bytes, damaged = bits // 8, buf.tobytes()
    else:
        drop = rng.random(buf.size) < rate
        fault_bytes, damaged = np.flatnonzero(drop), buf[~drop].tobytes()
    events = len(set((np.searchsorted(starts, fault_bytes, side="right") - 1).tolist()))
    d = p.SerialProtocolDecoder()
    published = []
    for c in _chunks(p.encode(INFO) + damaged):
        published += d.feed(c)
    check = p.SampleConverter()
    check.on_info(INFO)
    corrupt = 0
    for s in published:
        f = frames[s.seq] if 0 <= s.seq < len(frames) else None
        ref = check.convert(f) if f is not None else None
        check._prev_seq = None  # compare values only
        if ref is None or (s.accel_mps2, s.gyro_radps, s.mag_uT) != (ref.accel_mps2, ref.gyro_radps, ref.mag_uT) \
                or s.t_s != f.t_us / 1e6:
            corrupt += 1
    lost = len(frames) - len(published)
    return {"fault_events": events, "frames_lost": lost, "lost_per_fault": lost / events if events else 0.0,
            "corrupt_published": corrupt, "crc_errors": d.frames.crc_errors, "cobs_errors": d.frames.cobs_errors,
            "bad_length": d.frames.bad_length}


def utilization() -> dict[str, float]:
    wire = len(p.encode(make_frames(1)[0]))
    out = {"sample_wire_bytes": wire}
    for baud in BAUDS:
        out[f"max_samples_per_s@{baud}"] = baud / (wire * BITS_PER_BYTE)
        for hz in RATES_HZ:
            out[f"util@{baud}@{hz}Hz"] = hz * wire * BITS_PER_BYTE / baud
    return out


def run(n_frames: int = 100_000) -> dict[str, float]:
    """Measure; returns figures by name (for an aggregating bench runner)."""
    frames = make_frames(n_frames)
    out: dict[str, float] = {"frames": n_frames}
    out |= throughput(frames)
    for kind, rate in (("flip", 1e-4), ("flip", 1e-3), ("drop", 1e-3)):
        for k, v in fault_run(frames, kind, rate).items():
            out[f"{kind}{rate:g}.{k}"] = v
    out |= utilization()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100_000)
    args = ap.parse_args()
    r = run(args.frames)
    print(f"decode throughput ({args.frames} SAMPLE frames, {CHUNK} B chunks):")
    print(f"  frames only:    {r['decode_frames_per_s']:>10,.0f} frames/s  {r['decode_frames_MB_per_s']:.1f} MB/s")
    print(f"  to ImuSample:   {r['decode_samples_per_s']:>10,.0f} frames/s  {r['decode_samples_MB_per_s']:.1f} MB/s")
    print("faults (frames lost per fault event; corrupt samples published):")
    for kind, rate, label in (("flip", 1e-4, "bit flips BER 1e-4"), ("flip", 1e-3, "bit flips BER 1e-3"),
                              ("drop", 1e-3, "byte drops 1e-3")):
        k = f"{kind}{rate:g}."
        print(f"  {label:<20} events {r[k + 'fault_events']:>6.0f}  lost {r[k + 'frames_lost']:>6.0f}  "
              f"lost/fault {r[k + 'lost_per_fault']:.3f}  corrupt {r[k + 'corrupt_published']:.0f}")
    print(f"link utilization (SAMPLE = {r['sample_wire_bytes']:.0f} B = {r['sample_wire_bytes'] * 10:.0f} bit times):")
    print("  baud       " + "".join(f"{hz:>8} Hz" for hz in RATES_HZ) + "   ceiling")
    for baud in BAUDS:
        cells = "".join(f"{100 * r[f'util@{baud}@{hz}Hz']:>10.1f}%" for hz in RATES_HZ)
        print(f"  {baud:<9}{cells}   {r[f'max_samples_per_s@{baud}']:.0f}/s")


if __name__ == "__main__":
    main()
