"""Types for command-line options, for every module that declares its own (`add_arguments`): a finite
number within bounds, a port number. A bad value is an argparse error, so the command line prints it as
one line and exits with status 2 (gateway/cli/errors.py)."""

from __future__ import annotations

import argparse
import math


def number_in(low: float, high: float, what: str, kind=float, unit: str = "", low_excluded: bool = False):
    """An argparse type: a finite `kind` number from `low` to `high` (inclusive; above `low` with
    `low_excluded`; `math.inf` for no bound), named `what` in errors (`unit` after the range)."""
    if math.isinf(low) and math.isinf(high):
        span = "finite"
    elif math.isinf(high):
        span = f"{'>' if low_excluded else '>='} {low:g}{unit}"
    else:
        span = f"{low:g}..{high:g}{unit}" + (f" (not {low:g})" if low_excluded else "")

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{what} must be finite, got {text}")
        if not ((value > low if low_excluded else value >= low) and value <= high):
            raise argparse.ArgumentTypeError(f"{what} must be {span}, got {text}")
        return value

    return parse


PORT_NUMBER = number_in(0, 65535, "a port number", int)  # 0: the system picks a free one
