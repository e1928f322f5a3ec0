"""pyarrow's CSV parser and writer as the fast path of CSV v1's block reader and exact-float writer.

`parse_lines` turns whole lines of numbers (empty cells: NaN) into a float64 array, or returns None
for anything pyarrow refuses (a cell that is not a number, a row with the wrong count of cells, a
quote): the caller then hands the block to the checking reader, which names the bad line as before.
Every check of the numpy path (`csv_recording._fast_block`) still runs on what pyarrow parsed.

`write_rows` writes float rows as `csv_recording.write_exact` does, through pyarrow's writer: the
shortest round-trip text of each float (a reader gets the very floats back), NaN as an empty cell.
Its text differs from Python's repr in form only ("1e-05" is "0.00001", "1.0" is "1", "-0.0" is
"-0"); any CSV v1 reader, ours and Python's float(), reads the same floats from both.
"""

from __future__ import annotations

import io
import os

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv

NAMES = tuple(f"c{j}" for j in range(14))
if "ARROW_DEFAULT_MEMORY_POOL" not in os.environ:  # malloc's: pyarrow's own pool keeps ~13 MiB more at the peak
    pa.set_memory_pool(pa.system_memory_pool())    # of CSV -> MCAP export (issue 21: <= 100 MiB)
_PARSE = pa_csv.ParseOptions(quote_char=False, double_quote=False, escape_char=False, newlines_in_values=False,
                             ignore_empty_lines=False)


def _options(width: int) -> tuple:
    return (pa_csv.ReadOptions(column_names=list(NAMES[:width]), use_threads=False, block_size=1 << 22),
            pa_csv.ConvertOptions(column_types={n: pa.float64() for n in NAMES[:width]}, null_values=[""],
                                  strings_can_be_null=False, quoted_strings_can_be_null=False))


_OPTIONS: dict[int, tuple] = {}


def parse_lines(body: bytes, width: int, lines: int) -> np.ndarray | None:
    """Whole lines of `width` cells as a k x width float64 array (NaN for an empty cell), k x 10
    when every quaternion cell is empty; None if pyarrow refuses the text. (`lines`: the caller's
    count of them, which the caller compares with k.)"""
    options = _OPTIONS.get(width)
    if options is None:
        options = _OPTIONS[width] = _options(width)
    try:
        table = pa_csv.read_csv(io.BytesIO(body), read_options=options[0], parse_options=_PARSE,
                                convert_options=options[1])
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return None
    rows = table.num_rows
    columns = table.columns
    if width == 14 and all(c.null_count == rows for c in columns[10:]):
        columns = columns[:10]  # a sensor recording's empty quaternion cells: no columns of NaN
    out = np.empty((rows, len(columns)))
    for j, column in enumerate(columns):
        out[:, j] = column.to_numpy()  # (a null: NaN)
    return out


_WRITE = pa_csv.WriteOptions(include_header=False, quoting_style="none", batch_size=8192)


def write_rows(out, table: np.ndarray) -> None:
    """Rows of floats (k x n) as CSV text to the text file `out`: the shortest round-trip text of
    each value, NaN as an empty cell."""
    arrays = [pa.array(table[:, j], from_pandas=True) for j in range(table.shape[1])]  # (NaN: a null)
    buf = io.BytesIO()
    pa_csv.write_csv(pa.Table.from_arrays(arrays, names=list(NAMES[:table.shape[1]])), buf, _WRITE)
    out.write(buf.getvalue().decode("ascii"))
