"""`--lsl`: one Lab Streaming Layer outlet per stream (pylsl, whose wheels carry liblsl), for
LabRecorder, pyxdf, and the lab's other instruments (EEG, motion capture) on one clock.

Each stream's outlet is named `imuscope-STREAM`; its source_id is `imuscope/DEVICE/STREAM` (the
calibration device: the same board gives the same id after a restart, so a recorder reconnects to
it). Full outlet (type `IMU`, 13 double channels): quaternion w,x,y,z, accel m/s^2, gyro rad/s,
mag uT, the values the gateway's /ws viewers get (calibrated, tared, rounded as on the wire; NaN
where a sensor gave nothing). `--lsl-orientation-only`: a compact outlet (type `MoCap`, the
quaternion alone). Labels, units and types are in the XML description (`channels/channel`), as the
XDF meta-data conventions have them.

Time stamps: the sample's sensor time mapped onto LSL's clock (`local_clock()`). The offset
`local_clock() - t` is measured at the first sample and kept in the description
(`imuscope/clock_offset_s`); every stamp is `t + offset`. Only when the sensor time goes back (a
replay looping) or falls behind LSL's clock by more than RESYNC_S is the offset measured again
(counted in `resyncs`): stamps stay monotonic.

The outlet is made at the first sample (the offset is known then). A missing or broken liblsl is one
line on the console and the gateway goes on without LSL. Discovery is liblsl's own (multicast and
broadcast on the local network); an `lsl_api.cfg` named by `LSLAPICFG` narrows or widens it.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from .. import __version__
from ..stream_feature import StreamFeature
from ..errors import RuntimeFailure

FULL_CHANNELS = (
    ("qw", "OrientationW", "normalized"), ("qx", "OrientationX", "normalized"),
    ("qy", "OrientationY", "normalized"), ("qz", "OrientationZ", "normalized"),
    ("accel_x", "AccelerationX", "m/s^2"), ("accel_y", "AccelerationY", "m/s^2"),
    ("accel_z", "AccelerationZ", "m/s^2"),
    ("gyro_x", "AngularVelocityX", "rad/s"), ("gyro_y", "AngularVelocityY", "rad/s"),
    ("gyro_z", "AngularVelocityZ", "rad/s"),
    ("mag_x", "MagneticFieldX", "uT"), ("mag_y", "MagneticFieldY", "uT"), ("mag_z", "MagneticFieldZ", "uT"),
)
ORIENTATION_CHANNELS = FULL_CHANNELS[:4]
RESYNC_S = 1.0  # sensor time this far behind LSL's clock (the source stalled and resumed): map again
NAN3 = (math.nan, math.nan, math.nan)


class LslUnavailable(RuntimeFailure, RuntimeError):
    """pylsl or its liblsl cannot be loaded or cannot make an outlet; the message is one line."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("Lab Streaming Layer (LabRecorder, pyxdf, other LSL instruments)")
    group.add_argument("--lsl", action="store_true",
                       help="one LSL outlet per stream, named imuscope-STREAM (type IMU: quaternion, accel m/s^2, "
                            "gyro rad/s, mag uT); found on the local network, see README for lsl_api.cfg")
    group.add_argument("--lsl-orientation-only", action="store_true",
                       help="the LSL outlet carries the quaternion w,x,y,z alone (type MoCap)")


def check_arguments(args: argparse.Namespace, parser) -> None:
    if args.lsl_orientation_only and not args.lsl:
        parser.error("--lsl-orientation-only needs --lsl")


def load_pylsl():
    """The pylsl module, or LslUnavailable with one line (no pylsl, no liblsl, a broken one)."""
    try:
        import pylsl
        pylsl.library_version()  # loads liblsl
    except Exception as exc:  # noqa: BLE001 - ImportError, RuntimeError from its loader, OSError from ctypes
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise LslUnavailable(f"LSL is not available ({first[:200]})") from None
    return pylsl


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return (text.splitlines()[0] if text else type(exc).__name__)[:200]


class LslOutlet(StreamFeature):
    """One stream's outlet, fed by the hub: `start()` puts `tap` on the hub, `stop()` takes it off
    and destroys the outlet (recorders see the stream end). A stream feature
    (gateway/stream_feature.py): /healthz shows `snapshot()` under "lsl", the link counters its state."""

    name = "lsl"

    def __init__(self, gateway, pylsl, orientation_only: bool = False) -> None:
        self.gateway = gateway
        self.pylsl = pylsl
        self.orientation_only = orientation_only
        self.outlet_name = f"imuscope-{gateway.name}"
        calibration = gateway.feature("calibration")  # the calibration's device name, if it has one
        device = (calibration.device if calibration is not None else None) or gateway.source.device_name()
        self.source_id = f"imuscope/{device}/{gateway.name}"
        self.channels = ORIENTATION_CHANNELS if orientation_only else FULL_CHANNELS
        self.kind = "MoCap" if orientation_only else "IMU"
        self.state = "waiting"  # waiting (for the first sample) | streaming | failed | stopped
        self.last_error: str | None = None
        self.offset_s: float | None = None  # LSL clock - sensor time, measured at the first sample
        self.pushed = 0
        self.resyncs = 0
        self._last_stamp = -math.inf
        self._outlet = None

    def start(self) -> None:
        self.gateway.hub.taps.append(self.tap)

    def stop(self) -> None:
        if self.tap in self.gateway.hub.taps:
            self.gateway.hub.taps.remove(self.tap)
        self._outlet = None  # the only reference: CPython destroys the outlet now (lsl_destroy_outlet)
        self.state = "stopped"

    def _info(self, offset_s: float):
        pylsl = self.pylsl
        rate = self.gateway.source.rate_hz or pylsl.IRREGULAR_RATE
        info = pylsl.StreamInfo(self.outlet_name, self.kind, len(self.channels), rate, pylsl.cf_double64,
                                self.source_id)
        desc = info.desc()
        channels = desc.append_child("channels")
        for label, kind, unit in self.channels:
            ch = channels.append_child("channel")
            ch.append_child_value("label", label)
            ch.append_child_value("type", kind)
            ch.append_child_value("unit", unit)
        ours = desc.append_child("imuscope")
        ours.append_child_value("gateway", f"imuscope {__version__}")
        ours.append_child_value("stream", self.gateway.name)
        ours.append_child_value("source", self.gateway.source.describe().get("kind", ""))
        ours.append_child_value("clock_offset_s", repr(offset_s))
        ours.append_child_value("time_mapping", "timestamp = sensor time t + clock_offset_s (LSL local_clock)")
        ours.append_child_value("frame", "ENU world; quaternion rotates board to world")
        acq = desc.append_child("acquisition")
        acq.append_child_value("manufacturer", "imuscope")
        return info

    def tap(self, message: dict[str, Any]) -> None:
        kind = message.get("type")
        if kind == "sample":
            self._push(message)
        elif kind == "samples":
            for sample in message.get("samples", ()):
                self._push(sample)

    def _push(self, m: dict[str, Any]) -> None:
        if self.state in ("failed", "stopped"):
            return
        t = m["t"]
        now = self.pylsl.local_clock()
        if self.offset_s is None:
            self.offset_s = now - t
            try:
                self._outlet = self.pylsl.StreamOutlet(self._info(self.offset_s))
            except Exception as exc:  # noqa: BLE001 - liblsl's own failure: LSL stops, the gateway goes on
                self.state, self.last_error = "failed", _one_line(exc)
                print(f"imuscope: warning: LSL outlet {self.outlet_name!r} failed ({self.last_error}); going on "
                      "without LSL", flush=True)
                return
            self.state = "streaming"
        stamp = t + self.offset_s
        if stamp <= self._last_stamp or now - stamp > RESYNC_S:
            self.offset_s = now - t  # time went back, or the source stalled: stamps stay monotonic
            stamp = max(t + self.offset_s, math.nextafter(self._last_stamp, math.inf))
            self.resyncs += 1
        self._last_stamp = stamp
        q = m["q"]
        values = [q["w"], q["x"], q["y"], q["z"]]
        if not self.orientation_only:
            values += (m.get("accel_mps2") or NAN3) + (m.get("gyro_radps") or NAN3) + (m.get("mag_uT") or NAN3)
        self._outlet.push_sample(values, stamp)
        self.pushed += 1

    def open(self) -> None:
        self.start()

    def close(self) -> None:
        self.stop()

    def health(self) -> dict[str, Any]:
        return {"lsl": self.snapshot()}

    def link_stats(self) -> dict[str, Any]:
        return {"lsl": self.state}

    def snapshot(self) -> dict[str, Any]:
        return {"name": self.outlet_name, "type": self.kind, "source_id": self.source_id, "state": self.state,
                "channels": len(self.channels), "clock_offset_s": self.offset_s, "pushed": self.pushed,
                "resyncs": self.resyncs, "has_consumers": bool(self._outlet is not None and
                                                              self._outlet.have_consumers()),
                "last_error": self.last_error}


def start_outlets(gateways, orientation_only: bool = False) -> list[LslOutlet]:
    """One outlet per stream; [] with one console line when liblsl cannot be used."""
    try:
        pylsl = load_pylsl()
    except LslUnavailable as exc:
        print(f"imuscope: warning: {exc}; going on without LSL", flush=True)
        return []
    outlets = [gateway.add_feature(LslOutlet(gateway, pylsl, orientation_only)) for gateway in gateways]
    for outlet in outlets:
        outlet.start()
    return outlets


def stop_outlets(outlets: list[LslOutlet]) -> None:
    for outlet in outlets:
        outlet.stop()
        outlet.gateway.remove_feature(outlet)

