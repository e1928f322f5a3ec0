"""The firmware in the simulator (firmware/sim): sustained sample rate and frame loss in simulated
time at 115200 baud and at the fast rate, the firmware's time per sample, flash and RAM.
Targets: >= 200 Hz 9-axis at 115200 with zero loss over 10 simulated minutes; >= 400 Hz fast."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parents[1] / "firmware"
CHECK = FIRMWARE / "sim" / "check_sim.py"


def sizes() -> list[str]:
    out = subprocess.run(["make", "-s", "-C", str(FIRMWARE)], capture_output=True, text=True, check=True).stdout
    return [line.strip() for line in out.splitlines() if "flash" in line]


def check(duration_s: float, *args: str) -> dict[str, str]:
    out = subprocess.run([sys.executable, str(CHECK), "--sim", str(FIRMWARE / "build" / "imuscope_sim"),
                          "--duration", str(duration_s), *args], capture_output=True, text=True, timeout=3600)
    text = out.stdout + out.stderr
    frames = re.search(r"SAMPLE frames: (\d+) over ([\d.]+) s simulated; seq gaps \(lost\): (\d+)", text)
    rate = re.search(r"rate: received ([\d.]+) /s, taken ([\d.]+) /s", text)
    loop = re.search(r"loop per sample .*? mean ([\d.]+) us", text)
    speed = re.search(r"\(([\d.]+)x real time\)", text)
    return {"frames": frames and frames.group(1), "simulated_s": frames and frames.group(2),
            "lost": frames and frames.group(3), "received_hz": rate and rate.group(1),
            "taken_hz": rate and rate.group(2), "loop_us": loop and loop.group(1),
            "x_real_time": speed and speed.group(1)}


def run(minutes: float = 10.0) -> list[dict[str, str]]:
    subprocess.run(["make", "-s", "-C", str(FIRMWARE), "sim"], check=True, capture_output=True)
    rows = [{"case": "115200 baud, default 200 Hz", **check(minutes * 60)},
            {"case": "1000000 baud, 400 Hz", **check(60, "--baud", "1000000", "--rate", "400")},
            {"case": "1000000 baud, 800 Hz asked (gyro 800 Hz)",
             **check(60, "--baud", "1000000", "--rate", "800", "--gyro-odr", "800")}]
    return rows


if __name__ == "__main__":
    for line in sizes():
        print(line)
    for row in run(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0):
        print(row)
