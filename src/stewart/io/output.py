"""Result files: tables (CSV, Parquet, MATLAB) and JSON summaries.

The same table gives the same bytes in every format: CSV and Parquet by construction, and the
MATLAB file because its header, which scipy stamps with the current time, is replaced by a fixed
one. Where these files go, and what may be replaced, is :mod:`stewart.io.safe`'s business.

Units and the run's metadata travel inside the Parquet and MATLAB files (see :func:`write_table`);
CSV stays a plain header and numbers, and its units are those of :func:`column_unit`."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np

from ..errors import ValidationError

__all__ = ["FORMATS", "METADATA_KEY", "column_unit", "json_ready", "metadata_json", "write_summary", "write_table"]

FORMATS = ("csv", "parquet", "mat")
#: Key of the run's metadata (JSON text) in a Parquet file's schema metadata.
METADATA_KEY = "stewart"

_POSE = r"(?P<pose>X|Y|Z|beta|gamma|delta)"
#: (pattern, unit) of the result-table columns; for a pose axis, unit is (translation, rotation).
_UNITS: tuple[tuple[re.Pattern, str | tuple[str, str]], ...] = tuple((re.compile(p), u) for p, u in (
    (r"t", "s"),
    (rf"(e|q|qd)_{_POSE}", ("m", "rad")),
    (rf"(qdot|qd_dot)_{_POSE}", ("m/s", "rad/s")),
    (r"(tau|tau_cmd)_[1-6]", "N"),
    (r"phi_hat_[1-3]", "kg"),
    (r"L_[1-6]", "m"),
    (r"Ldot_[1-6]", "m/s"),
    (r"cond_J", "1"),
))


def column_unit(name: str) -> str:
    """Unit of a result-table column, as text: "s", "m", "rad", "m/s", "rad/s", "N", "kg", or "1"
    (dimensionless, ``cond_J``).

    ``t`` [s]; ``e_*``, ``q_*``, ``qd_*`` [m for X, Y, Z; rad for beta, gamma, delta]; ``qdot_*``
    and ``qd_dot_*`` [m/s, rad/s]; ``tau_i``, ``tau_cmd_i`` [N]; ``phi_hat_k`` [kg]; ``L_i`` [m];
    ``Ldot_i`` [m/s]; ``cond_J`` ["1"].

    A name outside that list gives "" (unit not known) rather than an error: a table may carry
    extra columns (a plug-in's, a later version's), and writing them must not fail for want of a
    unit.
    """
    for pattern, unit in _UNITS:
        match = pattern.fullmatch(name)
        if match:
            if isinstance(unit, tuple):
                return unit[0] if match["pose"] in ("X", "Y", "Z") else unit[1]
            return unit
    return ""


def metadata_json(metadata: dict) -> str:
    """The run's metadata as one line of JSON with sorted keys (stable bytes), NaN and inf as null.

    Raises
    ------
    ValidationError
        If ``metadata`` is not a dict of JSON values (str, numbers, bool, None, lists, dicts).
    """
    allowed = "a dict of JSON values (str, numbers, bool, None, lists, dicts)"
    if not isinstance(metadata, dict):
        raise ValidationError("metadata", metadata, allowed, "write_table")
    try:
        return json.dumps(json_ready(metadata), sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError):
        raise ValidationError("metadata", metadata, allowed, "write_table") from None


def write_table(table: dict[str, np.ndarray], path: Path, fmt: str = "csv", metadata: dict | None = None) -> Path:
    """Write a result table (column name -> 1-D array) as CSV, Parquet or a MATLAB .mat file.

    Parameters
    ----------
    table : dict of str to ndarray, shape (N,)
    path : Path
    fmt : {"csv", "parquet", "mat"}
    metadata : dict, optional
        JSON-ready facts about the run (scenario, controller, status, control period, ...); the
        caller decides. Written as one line of JSON with sorted keys (:func:`metadata_json`).

    Notes
    -----
    * CSV: a header of column names, then the numbers, each float in its shortest exact decimal
      form (a re-read gives the same numbers). Nothing else, so every CSV reader reads it; the
      units are those of :func:`column_unit`, and ``metadata`` is not written.
    * Parquet: each field carries its unit as field metadata ``unit`` (:func:`column_unit`), and
      the schema carries ``metadata`` as JSON text under the key ``stewart``
      (:data:`METADATA_KEY`).
    * MATLAB: one N x 1 variable per column, ``columns`` (cell array of the names), ``units``
      (cell array of the units, same order; "" for a column of unknown unit) and ``metadata``
      (the JSON text, a char row: ``jsondecode(metadata)`` in MATLAB,
      ``json.loads(loadmat(f)["metadata"][0])`` in Python). JSON text rather than a struct
      because a struct cannot hold null, and loadmat returns structs as nested object arrays.

    The same inputs give the same bytes in every format.
    """
    path = Path(path)
    cols = list(table)
    meta = None if metadata is None else metadata_json(metadata)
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
        arrays = [pa.array(np.asarray(table[c])) for c in cols]
        schema = pa.schema([pa.field(c, a.type, metadata={"unit": column_unit(c)}) for c, a in zip(cols, arrays)],
                           metadata=None if meta is None else {METADATA_KEY: meta})
        pq.write_table(pa.Table.from_arrays(arrays, schema=schema), path)
    elif fmt == "mat":
        path.write_bytes(_mat_bytes(table, cols, meta))
    else:
        raise ValueError(f"format = {fmt!r}: one of {FORMATS}")
    return path


#: Length of the text part of a MATLAB 5 file header (then 8 bytes of subsystem offset, version, endian).
_MAT_TEXT = 116


def _mat_bytes(table: dict[str, np.ndarray], cols: list[str], meta: str | None) -> bytes:
    """A MATLAB 5 file of the table, with a fixed header text (scipy writes the time into it)."""
    from scipy.io import savemat

    from .._internal.version import __version__
    buf = io.BytesIO()
    variables = {c: np.asarray(table[c]).reshape(-1, 1) for c in cols}
    variables["columns"] = np.array(cols, dtype=object)
    variables["units"] = np.array([column_unit(c) for c in cols], dtype=object)
    if meta is not None:
        variables["metadata"] = meta
    savemat(buf, variables, do_compression=True, oned_as="column")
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
