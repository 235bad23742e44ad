"""A vehicle log: the specific force and angular rate a motion-cueing algorithm is given.

The file (CSV or Parquet) has the columns ``time, f_x, f_y, f_z, omega_x, omega_y, omega_z``: time, the
specific force (acceleration minus gravity) at the reference point (the driver's or pilot's eye point), and
the angular rate, both in the vehicle's body frame: x forward, y to the left, z up. A vehicle at rest on
level ground has f = (0, 0, +g). The units are s, m/s^2 and rad/s unless a column's name declares another in
brackets: ``time [ms]``, ``f_x [g]`` (multiples of the standard gravity 9.80665 m/s^2), ``omega_z [deg/s]``.
Other columns are ignored. The rows must be evenly spaced in time: the cueing filters are exact for the
input interpolated linearly between them (:mod:`stewart.cueing.washout`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ValidationError

__all__ = ["VehicleLog", "COLUMNS", "UNITS", "STANDARD_GRAVITY", "EVEN_RTOL", "read_vehicle_log"]

#: The columns, in order.
COLUMNS = ("time", "f_x", "f_y", "f_z", "omega_x", "omega_y", "omega_z")
#: The standard gravity [m/s^2], the unit ``g``.
STANDARD_GRAVITY = 9.80665
#: Each quantity's accepted units and their factor to SI (the first is the default).
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "f": {"m/s^2": 1.0, "g": STANDARD_GRAVITY},
    "omega": {"rad/s": 1.0, "deg/s": np.pi / 180.0},
}
#: Rows evenly spaced to this relative tolerance of their median spacing.
EVEN_RTOL = 1e-6
#: Fewest rows a log may have.
MIN_ROWS = 2
_NAME = re.compile(r"^\s*([A-Za-z_]+)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")


@dataclass(frozen=True, eq=False)
class VehicleLog:
    """A checked vehicle log in SI units.

    Parameters
    ----------
    source : str
        Where it came from (a file name), for messages and reports.
    t : ndarray, shape (n,) [s]
        Evenly spaced, increasing times.
    f : ndarray, shape (n, 3) [m/s^2]
        Specific force at the reference point, vehicle body frame.
    omega : ndarray, shape (n, 3) [rad/s]
        Angular rate, vehicle body frame.
    """

    source: str
    t: np.ndarray = field(repr=False)
    f: np.ndarray = field(repr=False)
    omega: np.ndarray = field(repr=False)

    def __post_init__(self):
        t = np.array(self.t, dtype=float)
        f, omega = np.array(self.f, dtype=float), np.array(self.omega, dtype=float)
        if t.ndim != 1 or t.shape[0] < MIN_ROWS:
            raise ValidationError("time", t.shape, f"at least {MIN_ROWS} rows", self.source)
        for name, value in (("f", f), ("omega", omega)):
            if value.shape != (t.shape[0], 3):
                raise ValidationError(name, value.shape, f"shape ({t.shape[0]}, 3): one row per time", self.source)
        for j, name in enumerate(COLUMNS):
            column = t if j == 0 else (f[:, j - 1] if j < 4 else omega[:, j - 4])
            bad = ~np.isfinite(column)
            if bad.any():
                i = int(np.argmax(bad))
                raise ValidationError(name, float(column[i]), f"finite values (data row {i + 1} is not)", self.source)
        steps = np.diff(t)
        h = float(np.median(steps))
        if not h > 0:
            raise ValidationError("time", t[:2].tolist(), "increasing times", self.source)
        uneven = np.abs(steps - h) > EVEN_RTOL * h
        if uneven.any():
            i = int(np.argmax(uneven))
            raise ValidationError("time", t[i:i + 2].tolist(), f"evenly spaced rows: data rows {i + 1} and {i + 2} are "
                                  f"{steps[i]:g} s apart against the median spacing {h:g} s (resample the log first)",
                                  self.source)
        for a in (t, f, omega):
            a.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "f", f)
        object.__setattr__(self, "omega", omega)

    @property
    def step(self) -> float:
        """The row spacing [s]."""
        return float((self.t[-1] - self.t[0]) / (self.t.shape[0] - 1))

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])


def _unit_of(name: str, source: str) -> tuple[str, float] | None:
    """(the column, its factor to SI) of a header name like ``f_x [g]``, or None for another column."""
    match = _NAME.match(name)
    if match is None or match.group(1) not in COLUMNS:
        return None
    column, unit = match.group(1), match.group(2)
    quantity = "time" if column == "time" else column.split("_")[0]
    units = UNITS[quantity]
    if unit is None:
        return column, 1.0
    if unit not in units:
        raise ValidationError(column, f"[{unit}]", f"a unit in {', '.join(units)} (or none: {next(iter(units))})", source)
    return column, units[unit]


def read_vehicle_log(path: str | Path) -> VehicleLog:
    """Read a vehicle log from a ``.csv`` or ``.parquet`` file (the module's format); the file is only read.

    Raises
    ------
    ValidationError
        Naming the file and the column: a missing, doubled or non-numeric column, an unknown unit, a cell that
        is not finite, rows not evenly spaced; or ``path`` for a file that cannot be read.
    """
    import pyarrow as pa

    from ..platform.toml_file import open_regular_file
    from ..trajectory.table import MAX_TABLE_BYTES

    path = Path(path)
    source = str(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise ValidationError("path", source, "a vehicle log ending in .csv or .parquet", source)
    with open_regular_file(path, "vehicle log", MAX_TABLE_BYTES, source) as fh:
        try:
            if suffix == ".csv":
                import pyarrow.csv as pacsv

                table = pacsv.read_csv(fh)
            else:
                import pyarrow.parquet as pq

                table = pq.read_table(fh)
        except (pa.ArrowInvalid, pa.ArrowTypeError, UnicodeDecodeError, OSError) as err:
            first = (str(err).strip().splitlines() or [type(err).__name__])[0][:300]
            raise ValidationError("path", source, f"a {suffix[1:].upper()} table with a header row ({first})",
                                  source) from None
    found: dict[str, tuple[str, float]] = {}
    for name in table.column_names:
        unit = _unit_of(name, source)
        if unit is None:
            continue
        if unit[0] in found:
            raise ValidationError(unit[0], [found[unit[0]][0], name], f"one column for {unit[0]}", source)
        found[unit[0]] = (name, unit[1])
    columns = []
    for column in COLUMNS:
        if column not in found:
            raise ValidationError(column, "<missing>", f"a column named {column} (optionally with a unit in brackets; "
                                  f"the file has: {', '.join(table.column_names[:40])})", source)
        name, factor = found[column]
        data = table.column(name)
        if not (pa.types.is_integer(data.type) or pa.types.is_floating(data.type)):
            raise ValidationError(column, f"<{data.type} column>", "a column of numbers", source)
        columns.append(data.cast(pa.float64()).to_numpy(zero_copy_only=False).astype(float) * factor)
    return VehicleLog(source, columns[0], np.column_stack(columns[1:4]), np.column_stack(columns[4:7]))
