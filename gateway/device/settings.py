"""The board settings a gateway may ask for: the allowed values and their checks, the serial link
budget, and the command-line options that carry them to the sources.

- Allowed values (firmware/PROTOCOL.md, the datasheets): SAMPLE rate 1..1000 Hz; accelerometer
  +-2/4/8/16 g; gyro +-245/500/2000 dps; magnetometer (LSM303DLHC gains) +-1.3/1.9/2.5/4.0/4.7/5.6/8.1
  gauss. A value outside them is refused with the list (`DeviceConfigError`, one line).
- The link budget, in one place (`budget_refusal`): one SAMPLE frame is 30 bytes on the wire, 300 bit
  times at 8N1 (10 bits a byte), so RATE Hz needs 300 x RATE bit/s. At most LINK_SHARE (80 %) of
  the baud may go to SAMPLE frames: the rest is for the ACK + INFO bursts a command brings and the
  UNO's 2.1 % baud error at 115200. 400 Hz at 115200 is refused ("400 Hz needs 120,000 bit/s; the
  link has 115,200 ..."), 300 Hz fits (78 %).
- `Wanted`: the settings asked for (by the command line or the `device` control), what a source's
  `device_link` (`gateway/device/link.py`) sends to the board.
- The command line: `--rate`, `--accel-fs`, `--gyro-fs`, `--mag-fs` (`add_arguments`), given to every
  source once they are checked against its kind and its baud (`apply_to_sources`).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any

from ..full_scales import ACCEL_FS_G, GYRO_FS_DPS, MAG_FS_GAUSS
from ..errors import UsageError

RATE_MIN_HZ, RATE_MAX_HZ = 1, 1000
RATE_CHOICES_HZ = (25, 50, 100, 200, 300, 400, 500, 800, 1000)  # the dashboard's list
SAMPLE_WIRE_BYTES = 30  # PROTOCOL.md: a SAMPLE frame on the wire
BITS_PER_BYTE = 10  # 8N1: start bit, 8 data bits, stop bit
LINK_SHARE = 0.8  # the most of the baud SAMPLE frames may use


class DeviceConfigError(UsageError, ValueError):
    """A value outside what the board supports, or a rate the link cannot carry; one line."""


# ---------------------------------------------------------------- the allowed values

def _fmt(values) -> str:
    return ", ".join(f"{v:g}" for v in values)


def check_rate(value: float) -> int:
    if value != int(value) or not RATE_MIN_HZ <= value <= RATE_MAX_HZ:
        raise DeviceConfigError(f"the rate must be a whole number of Hz from {RATE_MIN_HZ} to {RATE_MAX_HZ}, "
                                f"got {value:g}")
    return int(value)


def check_accel_fs(value: float) -> int:
    if value not in ACCEL_FS_G:
        raise DeviceConfigError(f"the accelerometer full scale must be one of {_fmt(ACCEL_FS_G)} g, "
                                f"got {value:g}")
    return int(value)


def check_gyro_fs(value: float) -> int:
    if value == 250:  # the L3GD20's name for the same range
        value = 245
    if value not in GYRO_FS_DPS:
        raise DeviceConfigError(f"the gyro full scale must be one of {_fmt(GYRO_FS_DPS)} dps, got {value:g}")
    return int(value)


def check_mag_fs(value: float) -> int:
    """Gauss -> milligauss, the unit of SET_FS and INFO."""
    if not any(abs(value - g) < 1e-9 for g in MAG_FS_GAUSS):
        raise DeviceConfigError(f"the magnetometer full scale must be one of {_fmt(MAG_FS_GAUSS)} gauss, "
                                f"got {value:g}")
    return round(value * 1000)


# ---------------------------------------------------------------- the link budget

def needed_bps(rate_hz: float) -> int:
    return round(rate_hz * SAMPLE_WIRE_BYTES * BITS_PER_BYTE)


def max_rate_hz(baud: int) -> int:
    return int(baud * LINK_SHARE // (SAMPLE_WIRE_BYTES * BITS_PER_BYTE))


def link_use(rate_hz: float, baud: int) -> float:
    """The share of the line SAMPLE frames take at this rate (0.52 for 200 Hz at 115200)."""
    return needed_bps(rate_hz) / baud if baud else 0.0


def budget_refusal(rate_hz: float, baud: int) -> str | None:
    """None if the link carries RATE Hz of SAMPLE frames within LINK_SHARE of its baud, else why not."""
    if needed_bps(rate_hz) <= baud * LINK_SHARE:
        return None
    return (f"{rate_hz:g} Hz needs {needed_bps(rate_hz):,} bit/s; the link has {baud:,} "
            f"(SAMPLE frames may use {LINK_SHARE:.0%} of it: at most {max_rate_hz(baud)} Hz at this baud)")


@dataclass(frozen=True)
class Wanted:
    """Settings the operator asked for; None: leave as the board has it."""

    rate_hz: int | None = None
    accel_fs_g: int | None = None
    gyro_fs_dps: int | None = None
    mag_fs_mgauss: int | None = None
    streaming: bool | None = None

    def given(self) -> dict[str, Any]:
        return {k: v for k, v in vars(self).items() if v is not None}


# ---------------------------------------------------------------- the command line

def _option_type(check, allowed: str):
    """An argparse `type=` that runs CHECK on the number; the refusal (one line) names the allowed values."""
    def parse(text: str):
        try:
            return check(float(text))
        except DeviceConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        except (ValueError, OverflowError):
            raise argparse.ArgumentTypeError(f"not a number: {text[:20]!r}; {allowed}") from None
    return parse


def add_arguments(parser) -> None:
    parser.add_argument("--rate", type=_option_type(check_rate, f"give {RATE_MIN_HZ}..{RATE_MAX_HZ} Hz"),
                        metavar="HZ",
                        help=f"the board's SAMPLE rate, {RATE_MIN_HZ}..{RATE_MAX_HZ} Hz (serial and firmware-sim "
                             f"sources; refused if the baud cannot carry it)")
    parser.add_argument("--accel-fs", type=_option_type(check_accel_fs, f"give one of {_fmt(ACCEL_FS_G)} g"),
                        metavar="G", help=f"accelerometer full scale, +-{_fmt(ACCEL_FS_G)} g")
    parser.add_argument("--gyro-fs", type=_option_type(check_gyro_fs, f"give one of {_fmt(GYRO_FS_DPS)} dps"),
                        metavar="DPS", help=f"gyro full scale, +-{_fmt(GYRO_FS_DPS)} dps")
    parser.add_argument("--mag-fs",
                        type=_option_type(check_mag_fs, f"give one of {_fmt(MAG_FS_GAUSS)} gauss"),
                        metavar="GAUSS", help=f"magnetometer full scale, +-{_fmt(MAG_FS_GAUSS)} gauss")


def wanted_from_args(args) -> Wanted | None:
    wanted = Wanted(rate_hz=args.rate, accel_fs_g=args.accel_fs, gyro_fs_dps=args.gyro_fs,
                    mag_fs_mgauss=args.mag_fs)
    return wanted if wanted.given() else None


def apply_to_sources(wanted: Wanted, sources) -> str | None:
    """Gives the command line's settings to every source; the refusal (one line) if one cannot take them."""
    for source in sources:
        if source.device_link is None:
            return (f"--rate/--accel-fs/--gyro-fs/--mag-fs set a board's configuration: they work with serial and "
                    f"firmware-sim sources, not {source.kind!r} ({source.spec})")
        if wanted.rate_hz is not None:
            refusal = budget_refusal(wanted.rate_hz, source.baud)
            if refusal is not None:
                return f"--rate {wanted.rate_hz}: {refusal}"
    for source in sources:
        source.device_link.want(wanted)
    return None
