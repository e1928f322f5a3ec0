"""The cells of a sample row (gateway/outputs/csv_row.py), shared by recording CSV v1 and CSV text on a serial line."""

import pytest

from gateway.outputs.csv_row import CellError, parse_number, parse_sensor_cells, parse_vector


def test_a_full_row_and_a_row_without_magnetometer():
    assert parse_sensor_cells("0.5,1,2,3,4,5,6,7,8,9".split(",")) == \
        (0.5, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (7.0, 8.0, 9.0))
    assert parse_sensor_cells("0.5,1,2,3,4,5,6,,,".split(",")) == (0.5, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0), None)
    assert parse_sensor_cells("0.5,1,2,3,4,5,6".split(",")) == (0.5, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0), None)
    assert parse_sensor_cells("0.5,,,,,,".split(",")) == (0.5, None, None, None)


@pytest.mark.parametrize("cells, message", [
    ("x,1,2,3,4,5,6", "column t: not a number: 'x'"),
    ("0,1,nan,3,4,5,6", "column ay: not finite: 'nan'"),
    ("0,1,2,3,4,inf,6", "column gy: not finite: 'inf'"),
    ("0,1,2,3,4,5,6,7,,9", "columns mx,my,mz must be all filled or all empty"),
])
def test_a_bad_cell_names_its_column(cells, message):
    with pytest.raises(CellError) as exc:
        parse_sensor_cells(cells.split(","))
    assert str(exc.value) == message


def test_numbers_and_groups():
    assert parse_number(" 1e-3 ", "t") == 1e-3
    assert parse_vector(["", " ", ""], ("a", "b", "c")) is None
    with pytest.raises(CellError, match="column b: not a number: '1,5'"):
        parse_vector(["1", "1,5", "2"], ("a", "b", "c"))
