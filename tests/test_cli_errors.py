"""The command line's number options (gateway/cli/errors.py number_in): one check, one wording."""

import argparse
import math

import pytest

from gateway.option_types import PORT_NUMBER, number_in


@pytest.mark.parametrize("parse, text, says", [
    (PORT_NUMBER, "http", "not a port number: 'http'"),
    (PORT_NUMBER, "70000", "a port number must be 0..65535, got 70000"),
    (PORT_NUMBER, "-1", "a port number must be 0..65535, got -1"),
    (number_in(0.1, 1000, "a rate", unit=" Hz"), "0", "a rate must be 0.1..1000 Hz, got 0"),
    (number_in(0, math.inf, "a number of seconds", low_excluded=True), "0", "a number of seconds must be > 0, got 0"),
    (number_in(0, math.inf, "a number of seconds", low_excluded=True), "inf", "must be finite, got inf"),
    (number_in(-math.inf, math.inf, "a number of degrees"), "nan", "a number of degrees must be finite, got nan"),
])
def test_a_number_out_of_its_range_or_no_number_says_which(parse, text, says):
    with pytest.raises(argparse.ArgumentTypeError) as error:
        parse(text)
    assert says in str(error.value)


def test_a_number_in_range_is_returned_as_its_kind():
    assert PORT_NUMBER("0") == 0 and isinstance(PORT_NUMBER("8080"), int)
    assert number_in(0, math.inf, "a number of seconds", low_excluded=True)("0.5") == 0.5
    assert number_in(-math.inf, math.inf, "a number of degrees")("-30") == -30.0
