"""Result files: tables (CSV, Parquet, MATLAB) and JSON summaries.

The same table gives the same bytes in every format: CSV and Parquet by construction, and the
MATLAB file because its header, which scipy stamps with the current time, is replaced by a fixed
one. Where these files go, and what may be replaced, is :mod:`stewart.io.safe`'s business."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

__all__ = ["FORMATS", "write_table", "write_summary", "json_ready"]

FORMATS = ("csv", "parquet", "mat")


def write_table(table: dict[str, np.ndarray], path: Path, fmt: str = "csv") -> Path:
    """Write a result table (column name -> 1-D array) as CSV, Parquet or a MATLAB .mat file.

    CSV holds every float in its shortest exact decimal form, so a re-read gives the same numbers
    and the same inputs give the same bytes.
    """
    path = Path(path)
    cols = list(table)
    if fmt == "csv":
        # Arrow writes each double in its shortest exact form: a re-read gives the same numbers,
        # and the same inputs give the same bytes. (numpy's savetxt with %.17g is 4x slower.)
        import pyarrow as pa
        import pyarrow.csv as pacsv
        with open(path, "wb") as fh:
            fh.write((",".join(cols) + "\n").encode())  # plain header: Arrow would quote the names
            pacsv.write_csv(pa.table({c: np.asarray(table[c], dtype=float) for c in cols}), fh,
                            write_options=pacsv.WriteOptions(include_header=False, quoting_style="none"))
    elif fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq
        pq.write_table(pa.table({c: np.asarray(table[c]) for c in cols}), path)
    elif fmt == "mat":
        path.write_bytes(_mat_bytes(table, cols))
    else:
        raise ValueError(f"format = {fmt!r}: one of {FORMATS}")
    return path


#: Length of the text part of a MATLAB 5 file header (then 8 bytes of subsystem offset, version, endian).
_MAT_TEXT = 116


def _mat_bytes(table: dict[str, np.ndarray], cols: list[str]) -> bytes:
    """A MATLAB 5 file of the table, with a fixed header text (scipy writes the time into it)."""
    from scipy.io import savemat

    from .. import __version__
    buf = io.BytesIO()
    savemat(buf, {c: np.asarray(table[c]).reshape(-1, 1) for c in cols} | {"columns": np.array(cols, dtype=object)},
            do_compression=True, oned_as="column")
    data = bytearray(buf.getvalue())
    text = f"MATLAB 5.0 MAT-file, written by stewart {__version__}".encode().ljust(_MAT_TEXT, b" ")
    data[:_MAT_TEXT] = text[:_MAT_TEXT]
    return bytes(data)


def json_ready(x):
    """``x`` with numpy scalars and arrays made plain Python, and NaN and inf as ``None`` (JSON has
    neither); dict keys become strings."""
    if isinstance(x, dict):
        return {str(k): json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_ready(v) for v in x]
    if isinstance(x, np.ndarray):
        return json_ready(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def write_summary(summary: dict, path: Path) -> Path:
    """Write a JSON summary; NaN and inf become null (JSON has neither)."""
    Path(path).write_text(json.dumps(json_ready(summary), indent=2, sort_keys=False) + "\n", encoding="utf-8")
    return Path(path)
