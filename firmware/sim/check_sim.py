#!/usr/bin/env python3
"""Run firmware/build/imuscope_sim and check what comes out of UART0 (standard library only).

Decodes the COBS + CRC-16 frames (PROTOCOL.md), reports INFO, the SAMPLE count, seq gaps, the
sustained rate in simulated time (from t_us), the error of the decoded SI values against the ground
truth that drove the sensor models, and whether two runs are byte-identical (sha256).

  python3 firmware/sim/check_sim.py                          # 10 s, 115200, default firmware rate
  python3 firmware/sim/check_sim.py --duration 60 --rate 300
  python3 firmware/sim/check_sim.py --baud 1000000 --rate 800 --duration 60
  python3 firmware/sim/check_sim.py --no-gyro                 # a sensor that does not answer
"""
import argparse
import binascii
import hashlib
import math
import os
import re
import struct
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
G0 = 9.80665


def cobs_decode(block):
    out, i = bytearray(), 0
    while i < len(block):
        code = block[i]
        if code == 0 or i + code > len(block) + (0 if code == 0xFF else 0):
            return None
        out += block[i + 1:i + code]
        i += code
        if code != 0xFF and i < len(block):
            out.append(0)
    return bytes(out)


def cobs_encode(data):
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    out += bytes([len(block) + 1]) + block
    return bytes(out)


def command(type_byte, payload=b""):
    raw = bytes([type_byte]) + payload
    raw += struct.pack("<H", binascii.crc_hqx(raw, 0xFFFF))
    return cobs_encode(raw) + b"\x00"


def frames(data):
    bad = 0
    for block in data.split(b"\x00")[:-1]:
        if not block:
            continue  # a lone delimiter (the firmware sends one at boot)
        raw = cobs_decode(block)
        if raw is None or len(raw) < 3 or binascii.crc_hqx(raw[:-2], 0xFFFF) != struct.unpack("<H", raw[-2:])[0]:
            bad += 1
            continue
        yield raw[0], raw[1:-2]
    if bad:
        yield None, bad


INFO_FMT = "<B3BBHIBBHHfBBHHfBBHHff"
INFO_KEYS = ("protocol_version fw_major fw_minor fw_patch streaming sample_rate_hz baud "
             "accel_addr accel_id accel_odr_hz accel_fs_g accel_lsb_per_g "
             "gyro_addr gyro_whoami gyro_odr_hz gyro_fs_dps gyro_lsb_per_dps "
             "mag_addr mag_id mag_odr_chz mag_fs_mgauss mag_lsb_per_gauss_xy mag_lsb_per_gauss_z").split()


def motion_row(t):
    """Ground truth used for the check: a slow wobble about x and y plus a yaw swing (smooth, known)."""
    # orientation: roll = A sin(w1 t), pitch = B sin(w2 t), yaw = C sin(w3 t); small-angle rates are exact
    A, B, C, w1, w2, w3 = 0.5, 0.3, 1.0, 1.3, 0.7, 0.4
    r, p, y = A * math.sin(w1 * t), B * math.sin(w2 * t), C * math.sin(w3 * t)
    dr, dp, dy = A * w1 * math.cos(w1 * t), B * w2 * math.cos(w2 * t), C * w3 * math.cos(w3 * t)
    # ZYX Euler: R = Rz(y) Ry(p) Rx(r), sensor -> world
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    R = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
         [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
         [-sp, cp * sr, cp * cr]]
    def to_sensor(v):
        return [sum(R[i][j] * v[i] for i in range(3)) for j in range(3)]
    acc = to_sensor([0.0, 0.0, G0])
    mag = to_sensor([0.0, 25.0, -43.30127])
    # body rates of ZYX Euler angles
    gx = dr - sp * dy
    gy = cr * dp + sr * cp * dy
    gz = -sr * dp + cr * cp * dy
    return acc, [gx, gy, gz], mag


def write_motion(path, duration, step=0.001):
    with open(path, "w") as f:
        f.write("# t_s ax ay az gx gy gz mx my mz  (m/s^2, rad/s, uT)\n")
        for k in range(int(duration / step) + 2):
            t = k * step
            a, g, m = motion_row(t)
            f.write("%.6f %s\n" % (t, " ".join("%.6f" % v for v in a + g + m)))


def run(sim, args, out):
    p = subprocess.run([sim, "--out", out] + args, stderr=subprocess.PIPE, text=True)
    if p.returncode:
        sys.exit("imuscope_sim failed (%d):\n%s" % (p.returncode, p.stderr))
    m = re.search(r"^stats: (.*)$", p.stderr, re.M)
    stats = dict(kv.split("=") for kv in m.group(1).split()) if m else {}
    return open(out, "rb").read(), stats


def analyse(data, duration, step):
    info, acks, samples, bad, others = None, [], [], 0, 0
    for typ, payload in frames(data):
        if typ is None:
            bad += payload
        elif typ == 0x01 and len(payload) == 45:
            info = dict(zip(INFO_KEYS, struct.unpack(INFO_FMT, payload)))
        elif typ == 0x02 and len(payload) == 25:
            seq, t_us = struct.unpack_from("<HI", payload)
            v = struct.unpack_from("<9h", payload, 6)
            samples.append((seq, t_us, v, payload[24]))
        elif typ == 0x03:
            acks.append(tuple(payload))
        else:
            others += 1
    res = {"info": info, "acks": acks, "bad_blocks": bad, "other_frames": others, "samples": len(samples)}
    if len(samples) < 2:
        return res
    lost, t_unwrapped, t = samples[0][0], [samples[0][1]], samples[0][1]  # seq starts at 0 after boot
    flags = {}
    for (s0, t0, _, _), (s1, t1, _, f1) in zip(samples, samples[1:]):
        lost += ((s1 - s0) & 0xFFFF) - 1
        t += (t1 - t0) & 0xFFFFFFFF
        t_unwrapped.append(t)
    for _, _, _, f in samples:
        for bit, name in enumerate(("accel_invalid", "gyro_invalid", "mag_invalid", "mag_stale", "overrun", "tx_dropped")):
            if f & (1 << bit):
                flags[name] = flags.get(name, 0) + 1
    span = (t_unwrapped[-1] - t_unwrapped[0]) * 1e-6
    taken = len(samples) + lost
    res.update(lost=lost, loss_pct=100.0 * lost / taken, span_s=span,
               received_rate_hz=(len(samples) - 1) / span if span else 0,
               taken_rate_hz=(taken - 1) / span if span else 0, flags=flags)
    # scale check against the ground truth at the firmware's t_us (sensor ODR ticks lag by < 1/ODR)
    if info and info["accel_lsb_per_g"] and info["gyro_lsb_per_dps"] and info["mag_lsb_per_gauss_xy"]:
        ea = eg = em = 0.0
        for (seq, _, v, f), tu in zip(samples, t_unwrapped):
            a, g, m = motion_row(tu * 1e-6)
            ea = max(ea, max(abs(v[i] / info["accel_lsb_per_g"] * G0 - a[i]) for i in range(3)))
            eg = max(eg, max(abs(v[3 + i] / info["gyro_lsb_per_dps"] * math.pi / 180 - g[i]) for i in range(3)))
            em = max(em, max(abs(v[6 + i] / (info["mag_lsb_per_gauss_z"] if i == 2 else info["mag_lsb_per_gauss_xy"]) * 100 - m[i]) for i in range(3)))
        res.update(max_err_accel_mps2=ea, max_err_gyro_radps=eg, max_err_mag_uT=em)
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", default=os.path.join(HERE, "..", "build", "imuscope_sim"))
    ap.add_argument("--elf")
    ap.add_argument("--baud", type=int, default=115200)
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    ap.add_argument("--rate", type=int, help="SAMPLE rate: sends SET_ODR(rate) at t = 0.5 s")
    ap.add_argument("--gyro-odr", type=int, help="sends SET_ODR(gyro) at t = 0.4 s")
    ap.add_argument("--no-accel", action="store_true")
    ap.add_argument("--no-gyro", action="store_true")
    ap.add_argument("--no-mag", action="store_true")
    ap.add_argument("--once", action="store_true", help="skip the determinism re-run")
    ap.add_argument("--keep", help="keep the serial bytes of the first run in this file")
    a = ap.parse_args()

    tmp = tempfile.mkdtemp(prefix="imuscope_sim_")
    motion = os.path.join(tmp, "motion.txt")
    write_motion(motion, a.duration)
    args = ["--duration-s", str(a.duration), "--baud", str(a.baud), "--quiet"]
    if a.elf:
        args += ["--elf", a.elf]
    for flag in ("no_accel", "no_gyro", "no_mag"):
        if getattr(a, flag):
            args.append("--" + flag.replace("_", "-"))
    if a.gyro_odr:
        args += ["--send-at", "0.4", command(0x13, struct.pack("<BH", 2, a.gyro_odr)).hex()]
    if a.rate:
        args += ["--send-at", "0.5", command(0x13, struct.pack("<BH", 0, a.rate)).hex()]
    args.append(motion)

    out1 = a.keep or os.path.join(tmp, "run1.bin")
    data1, st = run(a.sim, args, out1)
    res = analyse(data1, a.duration, 0.001)
    print("run: %s %s" % (os.path.basename(a.sim), " ".join(args[:-1])))
    if res["info"]:
        i = res["info"]
        print("INFO: fw %d.%d.%d rate %d Hz baud %d | accel 0x%02x id 0x%02x %d Hz +-%d g %.3f LSB/g | "
              "gyro 0x%02x who 0x%02x %d Hz +-%d dps %.4f LSB/dps | mag 0x%02x id 0x%02x %.2f Hz +-%d mG %.0f/%.0f LSB/G"
              % (i["fw_major"], i["fw_minor"], i["fw_patch"], i["sample_rate_hz"], i["baud"],
                 i["accel_addr"], i["accel_id"], i["accel_odr_hz"], i["accel_fs_g"], i["accel_lsb_per_g"],
                 i["gyro_addr"], i["gyro_whoami"], i["gyro_odr_hz"], i["gyro_fs_dps"], i["gyro_lsb_per_dps"],
                 i["mag_addr"], i["mag_id"], i["mag_odr_chz"] / 100, i["mag_fs_mgauss"],
                 i["mag_lsb_per_gauss_xy"], i["mag_lsb_per_gauss_z"]))
    else:
        print("INFO: none decoded")
    print("ACKs: %s  bad blocks: %d" % (res["acks"], res["bad_blocks"]))
    if res["samples"] >= 2:
        print("SAMPLE frames: %d over %.3f s simulated; seq gaps (lost): %d (%.2f %%)"
              % (res["samples"], res["span_s"], res["lost"], res["loss_pct"]))
        print("rate: received %.2f /s, taken %.2f /s (simulated time, from t_us); flags: %s"
              % (res["received_rate_hz"], res["taken_rate_hz"], res["flags"] or "none"))
        if "max_err_accel_mps2" in res:
            print("vs ground truth at t_us: max |err| accel %.4f m/s^2, gyro %.5f rad/s, mag %.3f uT"
                  % (res["max_err_accel_mps2"], res["max_err_gyro_radps"], res["max_err_mag_uT"]))
    else:
        print("SAMPLE frames: %d" % res["samples"])
    if st:
        print("harness: sim %.1f s in %.1f s wall (%.2fx real time); loop per sample (first TWI START -> "
              "first SAMPLE byte) mean %.1f us [%.1f..%.1f], I2C part mean %.1f us (n=%s)"
              % (float(st["sim_s"]), float(st["wall_s"]), float(st["speed"]), float(st["loop_us_mean"]),
                 float(st["loop_us_min"]), float(st["loop_us_max"]), float(st["i2c_us_mean"]), st["samples_probed"]))
    h1 = hashlib.sha256(data1).hexdigest()
    ok = True
    if not a.once:
        data2, _ = run(a.sim, args, os.path.join(tmp, "run2.bin"))
        h2 = hashlib.sha256(data2).hexdigest()
        ok = h1 == h2
        print("deterministic: %s (sha256 %s, %d bytes)" % ("yes" if ok else "NO (%s)" % h2, h1[:16], len(data1)))
    for f in os.listdir(tmp):
        if os.path.join(tmp, f) != a.keep:
            os.unlink(os.path.join(tmp, f))
    if not a.keep:
        os.rmdir(tmp)
    return 0 if ok and res["samples"] > 0 and res["bad_blocks"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
