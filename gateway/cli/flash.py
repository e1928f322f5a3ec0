"""`python -m gateway flash`: its options and its one error path; the steps are gateway/device/flash.py."""

from __future__ import annotations

import argparse
import math
import sys

from ..device.flash import (DEFAULT_TIMEOUT_S, FIRMWARE_BAUDS, FlashError, build_image, check_port_free,
                            find_avrdude, find_board_port, upload, verify_running)
from ..option_types import number_in
from .errors import EXIT_RUNTIME, Parser

PROG = "python -m gateway flash"


def _firmware_baud(text: str) -> int:
    try:
        baud = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a baud rate: {text!r}") from None
    if baud not in FIRMWARE_BAUDS:
        raise argparse.ArgumentTypeError(f"the firmware runs at {', '.join(map(str, FIRMWARE_BAUDS))} baud, not {baud}")
    return baud


_seconds = number_in(0, math.inf, "a number of seconds", low_excluded=True)


def flash_parser() -> Parser:
    p = Parser(prog=PROG, description="Builds the imuscope firmware, uploads it to an Arduino UNO through its "
                                      "bootloader with avrdude, then reads the board's INFO frame to check it runs.")
    p.add_argument("--port", metavar="PATH", help="the board's serial port (default: the first board found, as the "
                                                  "`auto` source finds it)")
    p.add_argument("--legacy", action="store_true", help="flash the legacy build (on-board fusion, `w x y z` lines)")
    p.add_argument("--baud", type=_firmware_baud, default=115200,
                   help="the firmware's serial rate, compiled in (default: 115200; the bootloader always uses 115200)")
    p.add_argument("--timeout", type=_seconds, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help=f"how long to wait for the flashed firmware to answer (default: {DEFAULT_TIMEOUT_S:g} s)")
    return p


def run_flash(argv: list[str]) -> int:
    args = flash_parser().parse_args(argv)
    try:
        avrdude = find_avrdude()
        port = args.port or find_board_port()
        check_port_free(port)
        image = build_image(args.legacy, args.baud)
        upload(avrdude, port, image)
        print(verify_running(port, args.baud, args.legacy, args.timeout), flush=True)
    except FlashError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr, flush=True)
        return EXIT_RUNTIME
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; the board may hold a partial image: flash it again", file=sys.stderr)
        return EXIT_RUNTIME
    return 0
