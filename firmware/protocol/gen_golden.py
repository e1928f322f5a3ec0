#!/usr/bin/env python3
"""Regenerate golden_vectors.json: an independent reference encoder for imuscope serial protocol v1.

This script is a tool, not a build step: golden_vectors.json is committed and is the single
source of truth that the firmware's host tests (C++) and the gateway's tests (Python) check.
Run it only when PROTOCOL.md changes, then review the diff:

    python3 firmware/protocol/gen_golden.py > firmware/protocol/golden_vectors.json

It uses only the standard library (binascii.crc_hqx is CRC-16/CCITT-FALSE with init 0xFFFF).
"""
import binascii
import json
import struct
import sys

T_INFO, T_SAMPLE, T_ACK = 0x01, 0x02, 0x03
T_GET_INFO, T_START, T_STOP, T_SET_ODR, T_SET_FS = 0x10, 0x11, 0x12, 0x13, 0x14
TYPE_NAMES = {T_INFO: "INFO", T_SAMPLE: "SAMPLE", T_ACK: "ACK", T_GET_INFO: "GET_INFO",
              T_START: "START", T_STOP: "STOP", T_SET_ODR: "SET_ODR", T_SET_FS: "SET_FS"}
FLAG_NAMES = ["accel_invalid", "gyro_invalid", "mag_invalid", "mag_stale", "overrun", "tx_dropped"]


def crc16(data: bytes) -> int:
    return binascii.crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """Standard COBS (Cheshire & Baker): no trailing block after a full 254-byte run at the end."""
    out = bytearray()
    block = bytearray()
    ended_on_full_block = False
    for b in data:
        ended_on_full_block = False
        if b == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(b)
            if len(block) == 254:
                out.append(0xFF)
                out += block
                block.clear()
                ended_on_full_block = True
    if not ended_on_full_block:
        out.append(len(block) + 1)
        out += block
    return bytes(out)


def f32(x: float) -> float:
    """The exact value a float32 field carries."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def frame(type_byte: int, payload: bytes):
    raw = bytes([type_byte]) + payload
    raw += struct.pack("<H", crc16(raw))
    return raw, cobs_encode(raw) + b"\x00"


def sample_payload(f) -> bytes:
    return struct.pack("<HI3h3h3hB", f["seq"], f["t_us"], *f["accel"], *f["gyro"], *f["mag"], f["flags"])


def info_payload(f) -> bytes:
    a, g, m = f["accel"], f["gyro"], f["mag"]
    return (struct.pack("<B3BBHI", f["protocol_version"], *f["fw_version"], int(f["streaming"]),
                        f["sample_rate_hz"], f["baud"])
            + struct.pack("<BBHHf", a["addr"], a["id"], a["odr_hz"], a["fs_g"], a["lsb_per_g"])
            + struct.pack("<BBHHf", g["addr"], g["whoami"], g["odr_hz"], g["fs_dps"], g["lsb_per_dps"])
            + struct.pack("<BBHHff", m["addr"], m["id"], m["odr_chz"], m["fs_mgauss"],
                          m["lsb_per_gauss_xy"], m["lsb_per_gauss_z"]))


def ack_payload(f) -> bytes:
    return struct.pack("<BB", f["command"], f["status"])


def cmd_payload(t, f) -> bytes:
    if t in (T_SET_ODR, T_SET_FS):
        return struct.pack("<BH", f["target"], f["value"])
    return b""


def frame_case(name, t, fields, note=None):
    if t == T_SAMPLE:
        payload = sample_payload(fields)
        fields = dict(fields, flag_names=[n for i, n in enumerate(FLAG_NAMES) if fields["flags"] >> i & 1])
    elif t == T_INFO:
        payload = info_payload(fields)
    elif t == T_ACK:
        payload = ack_payload(fields)
    else:
        payload = cmd_payload(t, fields)
    raw, wire = frame(t, payload)
    case = {"name": name, "kind": "frame", "type": TYPE_NAMES[t], "type_byte": t,
            "direction": "device_to_host" if t < 0x10 else "host_to_device",
            "fields": fields, "raw_hex": raw.hex(), "wire_hex": wire.hex()}
    if note:
        case["note"] = note
    return case


def default_info(**over):
    f = {
        "protocol_version": 1, "fw_version": [1, 0, 0], "streaming": True, "sample_rate_hz": 200,
        "baud": 115200,
        "accel": {"addr": 0x19, "id": 0x33, "odr_hz": 400, "fs_g": 2, "lsb_per_g": f32(1000.0)},
        "gyro": {"addr": 0x6B, "whoami": 0xD7, "odr_hz": 400, "fs_dps": 245, "lsb_per_dps": f32(1000.0 / 8.75)},
        "mag": {"addr": 0x1E, "id": 0x48, "odr_chz": 22000, "fs_mgauss": 1300,
                "lsb_per_gauss_xy": f32(1100.0), "lsb_per_gauss_z": f32(980.0)},
    }
    f.update(over)
    return f


def main():
    cases = []
    for text in (b"123456789", b"", b"\x00", b"\x02\x00\x00"):
        cases.append({"name": "crc_" + (text.decode() if text.isalnum() else text.hex() or "empty"),
                      "kind": "crc", "input_hex": text.hex(), "crc": crc16(text)})
    for name, data in (("empty", b""), ("one_zero", b"\x00"), ("two_zeros", b"\x00\x00"),
                       ("no_zero", b"\x11\x22\x33"), ("mixed", b"\x11\x00\x22\x00\x00\x33"),
                       ("run_254", bytes(range(1, 255))), ("run_255", bytes(range(1, 256))),
                       ("run_254_then_zero", bytes(range(1, 255)) + b"\x00")):
        cases.append({"name": "cobs_" + name, "kind": "cobs", "decoded_hex": data.hex(),
                      "encoded_hex": cobs_encode(data).hex()})

    cases.append(frame_case("info_default_all_sensors", T_INFO, default_info(),
                            note="boot INFO with the defaults and an L3GD20H"))
    cases.append(frame_case("info_l3g4200d_no_mag_1mbaud", T_INFO, default_info(
        streaming=False, sample_rate_hz=800, baud=1000000,
        accel={"addr": 0x19, "id": 0x33, "odr_hz": 1344, "fs_g": 16, "lsb_per_g": f32(1000.0 / 12.0)},
        gyro={"addr": 0x69, "whoami": 0xD3, "odr_hz": 800, "fs_dps": 2000, "lsb_per_dps": f32(1000.0 / 70.0)},
        mag={"addr": 0, "id": 0, "odr_chz": 0, "fs_mgauss": 0, "lsb_per_gauss_xy": 0.0, "lsb_per_gauss_z": 0.0}),
        note="magnetometer not found: addr 0 and all its fields 0"))
    cases.append(frame_case("sample_basic", T_SAMPLE, {
        "seq": 1, "t_us": 1000000, "accel": [12, -34, 1002], "gyro": [5, -7, 3], "mag": [220, -110, -400],
        "flags": 0}, note="contains zero bytes, so COBS code bytes matter"))
    cases.append(frame_case("sample_negative_extremes", T_SAMPLE, {
        "seq": 65535, "t_us": 4294967295, "accel": [-2048, 2047, -1], "gyro": [-32768, 32767, -256],
        "mag": [-4096, 2047, -2048], "flags": 0}, note="seq and t_us at their wrap points"))
    cases.append(frame_case("sample_mag_stale", T_SAMPLE, {
        "seq": 513, "t_us": 5000, "accel": [0, 0, 1000], "gyro": [0, 0, 0], "mag": [300, 0, -500],
        "flags": 0x08}, note="mag_stale: mag repeats the previous reading"))
    cases.append(frame_case("sample_gyro_missing_overrun", T_SAMPLE, {
        "seq": 42, "t_us": 123456789, "accel": [-1000, 16, 32], "gyro": [0, 0, 0], "mag": [1, 2, 3],
        "flags": 0x02 | 0x10 | 0x20}, note="gyro invalid (values 0), overrun and tx_dropped"))
    cases.append(frame_case("ack_get_info_ok", T_ACK, {"command": T_GET_INFO, "status": 0}))
    cases.append(frame_case("ack_set_odr_bad_value", T_ACK, {"command": T_SET_ODR, "status": 3}))
    cases.append(frame_case("ack_unknown_command", T_ACK, {"command": 0x7F, "status": 1}))

    cases.append(frame_case("cmd_get_info", T_GET_INFO, {}))
    cases.append(frame_case("cmd_start", T_START, {}))
    cases.append(frame_case("cmd_stop", T_STOP, {}))
    cases.append(frame_case("cmd_set_odr_rate_400hz", T_SET_ODR, {"target": 0, "value": 400}))
    cases.append(frame_case("cmd_set_odr_accel_1344hz", T_SET_ODR, {"target": 1, "value": 1344}))
    cases.append(frame_case("cmd_set_odr_gyro_800hz", T_SET_ODR, {"target": 2, "value": 800}))
    cases.append(frame_case("cmd_set_odr_mag_75hz", T_SET_ODR, {"target": 3, "value": 7500}))
    cases.append(frame_case("cmd_set_fs_accel_8g", T_SET_FS, {"target": 1, "value": 8}))
    cases.append(frame_case("cmd_set_fs_gyro_2000dps", T_SET_FS, {"target": 2, "value": 2000}))
    cases.append(frame_case("cmd_set_fs_mag_4000mgauss", T_SET_FS, {"target": 3, "value": 4000}))

    good = bytes.fromhex(cases[-1]["raw_hex"])
    bad_crc = good[:-1] + bytes([good[-1] ^ 0x01])
    cases.append({"name": "invalid_bad_crc", "kind": "invalid", "reason": "crc",
                  "wire_hex": (cobs_encode(bad_crc) + b"\x00").hex(),
                  "note": "SET_FS with the last CRC byte flipped: drop silently"})
    cases.append({"name": "invalid_cobs_code_past_end", "kind": "invalid", "reason": "cobs",
                  "wire_hex": "0511223300", "note": "code byte 0x05 promises 4 bytes, 3 follow"})
    cases.append({"name": "invalid_too_short", "kind": "invalid", "reason": "length",
                  "wire_hex": (cobs_encode(b"\x10\x00") + b"\x00").hex(),
                  "note": "fewer than 3 bytes (type + CRC) after COBS decoding"})
    raw = b"\x7f"
    raw += struct.pack("<H", crc16(raw))
    cases.append({"name": "invalid_unknown_type", "kind": "invalid", "reason": "unknown_type",
                  "wire_hex": (cobs_encode(raw) + b"\x00").hex(), "type_byte": 0x7F,
                  "note": "valid CRC, unknown type: the device answers ACK status 1 (unknown command)"})
    raw = bytes([T_SET_ODR, 0x01, 0x90])
    raw += struct.pack("<H", crc16(raw))
    cases.append({"name": "invalid_bad_length", "kind": "invalid", "reason": "bad_length",
                  "wire_hex": (cobs_encode(raw) + b"\x00").hex(), "type_byte": T_SET_ODR,
                  "note": "SET_ODR with a 2-byte payload: the device answers ACK status 2 (bad length)"})

    doc = {
        "protocol": "imuscope serial protocol v1 (see firmware/PROTOCOL.md)",
        "protocol_version": 1,
        "crc": {"name": "CRC-16/CCITT-FALSE", "width": 16, "poly": "0x1021", "init": "0xFFFF",
                "refin": False, "refout": False, "xorout": "0x0000", "check": "0x29B1",
                "covers": "type byte + payload", "byte_order": "little-endian"},
        "framing": "COBS(type | payload | crc16_le) followed by one 0x00 delimiter",
        "flag_bits": {n: 1 << i for i, n in enumerate(FLAG_NAMES)},
        "cases": cases,
    }
    json.dump(doc, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
