#!/usr/bin/env python3
"""Flash time through the simulated Optiboot: avrdude write + verify, wall seconds, several runs.

    make -C firmware sim-boot && python3 firmware/sim/measure_flash.py [--runs 5] [--image build/imuscope.hex]

Each run: a fresh `imuscope_sim --boot` board (empty application flash), then the exact avrdude line
`python -m gateway flash` runs. Prints each run (total wall time, avrdude's own write / verify bar
times) and the mean, min, max and standard deviation.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parents[1]
HARNESS = FIRMWARE / "build" / "imuscope_sim"
OPTIBOOT = FIRMWARE / "build" / "optiboot" / "optiboot_atmega328.hex"


def start_board(link: Path) -> subprocess.Popen:
    proc = subprocess.Popen([str(HARNESS), "--boot", str(OPTIBOOT), "--pty", "--pty-link", str(link), "--quiet",
                             "rest"], stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 20
    while not link.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            raise SystemExit("measure_flash: the harness did not start (make -C firmware sim-boot?)")
        time.sleep(0.02)
    return proc


def flash_once(image: Path) -> tuple[float, float, float]:
    """(wall s, avrdude's write s, avrdude's verify s) for one upload onto a fresh board."""
    with tempfile.TemporaryDirectory(prefix="imuscope-flash-") as tmp:
        link = Path(tmp) / "tty"
        board = start_board(link)
        try:
            t0 = time.monotonic()
            result = subprocess.run(["avrdude", "-p", "atmega328p", "-c", "arduino", "-P", str(link), "-b", "115200",
                                     "-D", "-U", f"flash:w:{image}:i"], capture_output=True, text=True, timeout=120)
            wall = time.monotonic() - t0
        finally:
            board.terminate()
            board.wait(10)
    if result.returncode != 0:
        raise SystemExit(f"measure_flash: avrdude failed: {result.stderr.strip().splitlines()[-1]}")
    bars = dict(re.findall(r"(Writing|Reading) \|[ #]*\| 100% ([\d.]+)s", result.stderr))
    return wall, float(bars["Writing"]), float(bars["Reading"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--image", type=Path, default=FIRMWARE / "build" / "imuscope.hex")
    args = ap.parse_args()
    runs = []
    for i in range(args.runs):
        wall, write, verify = flash_once(args.image)
        runs.append((wall, write, verify))
        print(f"run {i + 1}: {wall:.2f} s wall (avrdude: write {write:.2f} s, verify {verify:.2f} s)", flush=True)
    for name, values in zip(("wall", "write", "verify"), zip(*runs)):
        spread = statistics.stdev(values) if len(values) > 1 else 0.0
        print(f"{name:>6}: mean {statistics.mean(values):.2f} s, min {min(values):.2f}, max {max(values):.2f}, "
              f"sd {spread:.2f} over {len(values)} runs")
    print(f"image {args.image.name}: {os.path.getsize(args.image)} B of hex; cpus {os.cpu_count()}; "
          f"load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
