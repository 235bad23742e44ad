"""A reference sampled in a file (CSV or Parquet), interpolated by a cubic spline.

The file has a column ``t`` [s] and the six pose columns ``X, Y, Z, beta, gamma, delta`` (or
``qd_X ... qd_delta``, the columns stewart's own result tables hold, so that a run's desired pose
can be fed back). Other columns are ignored. The file is only read, never written.

A recorded table carries measurement noise, and a spline's second derivative multiplies it by
about ``12 / h^2`` (h: the row spacing): 0.2 mm of noise at 1 kHz is kilometres per second squared
of q_d'', which the reference feedforward then commands. ``cutoff`` [Hz] low-passes every pose
column before the spline with a zero-phase Butterworth filter (``scipy.signal.sosfiltfilt``: the
filter of order ``filter_order`` run forwards and backwards, so no lag and twice the order's
roll-off). Without it, :meth:`Table.high_frequency_warning` says when the spline's q_d'' peak is set
by the table's content above half its Nyquist frequency.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from pydantic import Field

from ..errors import ValidationError
from ..platform.toml_file import open_regular_file
from .base import AXES, Reference, ReferenceParams
from .registry import register_reference

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

__all__ = ["MAX_TABLE_BYTES", "MIN_ROWS", "SPAN_TOLERANCE", "SUFFIXES", "Table", "low_pass", "MAX_FILTER_ORDER",
           "CHECK_NYQUIST_SHARE", "CHECK_RATIO"]

#: Fewest rows a table may have: a not-a-knot cubic spline needs four points to be a cubic at all
#: (scipy turns it into a parabola through three points and a line through two, whose q_d'' is a
#: constant or zero: not the motion the table describes).
MIN_ROWS = 4
#: Largest table file read [bytes] (a run's whole result table at 1e6 rows is about 0.5 GiB).
MAX_TABLE_BYTES = 2**30
#: Relative slack on the span (times ``max(1 s, |t|)``): t_k = k T_c may overshoot by rounding.
SPAN_TOLERANCE = 1e-9
#: The file formats read, by suffix.
SUFFIXES = (".csv", ".parquet")


#: Filter orders accepted (each pass; the zero-phase filter's roll-off is twice the order).
MAX_FILTER_ORDER = 8
#: Rows evenly spaced to this relative tolerance of their median spacing may be filtered.
EVEN_ROWS_RTOL = 1e-6
#: The check's cutoff as a share of the table's Nyquist frequency, and the ratio of the raw spline's
#: q_d'' peak over the low-passed one above which it warns (a motion sampled at 8 or more rows per
#: period of its fastest component loses under 4 % of its q_d'' peak to the check's filter).
CHECK_NYQUIST_SHARE, CHECK_RATIO = 0.5, 1.5


class TableParams(ReferenceParams):
    """``[task.reference]`` keys of ``type = "table"``."""

    file: str = Field(min_length=1, max_length=4096)
    cutoff: float | None = Field(None, gt=0, description="Low-pass every pose column at this frequency [Hz] before "
                                 "the spline (zero-phase Butterworth); unset: the rows as they are.")
    filter_order: int = Field(2, ge=1, le=MAX_FILTER_ORDER, description="The Butterworth filter's order per pass "
                              "(forwards and backwards: twice the roll-off).")


@register_reference
@dataclass(frozen=True, eq=False)
class Table(Reference):
    """q_d(t) interpolated through the rows ``(t, pose)`` by a not-a-knot cubic spline.

    Not-a-knot assumes nothing about the motion at the ends (clamped would force q_d' = 0 there,
    natural q_d'' = 0), so a table sampled from a smooth motion is reproduced to O(h^4) in q_d,
    O(h^3) in q_d' and O(h^2) in q_d'' up to both ends (h: the row spacing). The spline is twice
    continuously differentiable, so q_d' and q_d'' are continuous (q_d''' jumps at the rows).

    Parameters
    ----------
    path : str
        The file the rows came from (for :meth:`describe`).
    t : array_like, shape (m,) [s]
        Strictly increasing finite times, m >= :data:`MIN_ROWS`.
    pose : array_like, shape (m, 6) [m, rad]
        Finite poses, as read.
    cutoff : float, optional [Hz]
        Low-pass the pose columns at ``cutoff`` before the spline (module docstring); the rows must
        then be evenly spaced (to :data:`EVEN_ROWS_RTOL`) and ``cutoff`` below their Nyquist frequency.
        ``filtered`` holds the poses the spline passes through.
    filter_order : int, optional
        The Butterworth filter's order per pass, 1 to :data:`MAX_FILTER_ORDER`.

    :meth:`evaluate` refuses times outside ``[t[0], t[-1]]`` (beyond a rounding slack of
    :data:`SPAN_TOLERANCE`): a cubic extrapolated past the last row runs away.
    """

    type: ClassVar[str] = "table"
    Params: ClassVar = TableParams

    path: str
    t: np.ndarray = field(repr=False)
    pose: np.ndarray = field(repr=False)
    cutoff: float | None = None
    filter_order: int = 2
    filtered: np.ndarray = field(init=False, repr=False)
    _spline: "CubicSpline" = field(init=False, repr=False)

    def __post_init__(self):
        t, pose = _checked_rows(self.t, self.pose, ("t", "pose"), str(self.path))
        object.__setattr__(self, "path", str(self.path))
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "pose", pose)
        if self.cutoff is not None:
            _check_filter(self.cutoff, self.filter_order, str(self.path))
            object.__setattr__(self, "cutoff", float(self.cutoff))
        smooth = pose if self.cutoff is None else low_pass(t, pose, self.cutoff, self.filter_order, str(self.path))
        smooth.setflags(write=False)
        object.__setattr__(self, "filtered", smooth)
        object.__setattr__(self, "_spline", _spline(t, smooth, "t", str(self.path)))

    @classmethod
    def from_file(cls, path: str | Path) -> Table:
        """Read a reference table from a ``.csv`` or ``.parquet`` file.

        Raises
        ------
        ValidationError
            With the file as its source: ``path`` for a file that cannot be read (missing, not a
            regular file, too large, an unknown suffix, not CSV or Parquet), or the column at fault
            (``t``, ``X``, ``qd_beta``...) for a missing, ambiguous, non-numeric or non-finite one,
            times not strictly increasing, or fewer than :data:`MIN_ROWS` rows.
        """
        path = Path(path)
        source = str(path)
        suffix = path.suffix.lower()
        if suffix not in SUFFIXES:
            raise ValidationError("path", source, f"a table file ending in {' or '.join(SUFFIXES)}", source)
        with open_regular_file(path, "table", MAX_TABLE_BYTES, str(path)) as fh:
            names, columns = (_read_csv if suffix == ".csv" else _read_parquet)(fh, source)
        t, pose = _checked_rows(columns[0], np.column_stack(columns[1:]) if columns[0].size else
                                np.empty((0, 6)), names, source)
        return cls(source, t, pose)

    @classmethod
    def from_params(cls, params: TableParams, *, base_dir: Path | None, duration: float) -> Table:
        path = Path(params.file)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        try:
            table = cls.from_file(path)
            if params.cutoff is not None:
                table = cls(table.path, table.t, table.pose, params.cutoff, params.filter_order)
        except ValidationError as err:
            if err.field in ("cutoff", "filter_order"):
                raise ValidationError(err.field, err.value, f"{err.allowed} ({path})") from None
            detail = f"{err.allowed} ({path})" if err.field == "path" else f"a reference table (in {err})"
            raise ValidationError("file", params.file, detail) from None
        lo, hi = table.span
        slack = SPAN_TOLERANCE * max(1.0, duration)
        if not (lo <= slack and hi >= duration - slack):
            raise ValidationError("file", params.file, f"a table spanning the run [0, {duration:g}] s: its t runs "
                                  f"from {lo:g} to {hi:g} s ({path})")
        return table

    @property
    def span(self) -> tuple[float, float]:
        """The first and last time of the table [s]."""
        return float(self.t[0]), float(self.t[-1])

    def describe(self) -> dict:
        out = {"type": self.type, "file": self.path, "rows": int(self.t.shape[0])}
        if self.cutoff is not None:
            out.update(cutoff_hz=self.cutoff, filter_order=self.filter_order, filter="zero-phase Butterworth")
        return out

    def high_frequency_warning(self) -> str | None:
        """A sentence when the spline's q_d'' peak is set by the table's high-frequency content, else None.

        The rows (evenly resampled by the spline at their median spacing h, when they are not evenly
        spaced) are low-passed at :data:`CHECK_NYQUIST_SHARE` of the Nyquist frequency ``1 / (2 h)``
        (zero phase, order 2); where an axis's peak |q_d''| over the rows and their midpoints exceeds
        the filtered spline's by :data:`CHECK_RATIO`, the peak comes from content above that cutoff:
        noise, or a motion the table samples too coarsely to be differentiated twice. A table
        filtered by ``cutoff`` is not checked (its cutoff is the user's statement).
        """
        return self._high_frequency_text

    @cached_property
    def _high_frequency_text(self) -> str | None:  # once per table: a campaign's runs share their reference
        if self.cutoff is not None:
            return None
        span = float(self.t[-1] - self.t[0])
        h = max(float(np.median(np.diff(self.t))), span / (4 * self.t.shape[0]))  # rows bunched: no huge grid
        m = int(round(span / h)) + 1
        if m < _min_filter_rows(2):
            return None  # too short to filter: nothing to compare with
        grid = self.t[0] + h * np.arange(m)
        grid[-1] = min(grid[-1], self.t[-1])
        fc = CHECK_NYQUIST_SHARE / (2 * h)
        raw = self._spline(np.clip(grid, self.t[0], self.t[-1]))
        smooth = _spline(grid, low_pass(grid, raw, fc, 2, self.path), "t", self.path)
        at = np.sort(np.concatenate([grid, (grid[:-1] + grid[1:]) / 2]))
        peak_raw = np.abs(self._spline(np.clip(at, self.t[0], self.t[-1]), 2)).max(axis=0)
        peak_smooth = np.abs(smooth(at, 2)).max(axis=0)
        ratio = peak_raw / np.maximum(peak_smooth, np.finfo(float).tiny)
        j = int(np.argmax(ratio))
        if not ratio[j] > CHECK_RATIO:
            return None
        unit = "m/s^2" if j < 3 else "rad/s^2"
        return (f"reference table {self.path}: its q_d'' peaks at {peak_raw[j]:.3g} {unit} on {AXES[j]}, but "
                f"{peak_smooth[j]:.3g} {unit} once its content above {fc:.3g} Hz is filtered out ({ratio[j]:.3g} "
                "times less): the feedforward's peak comes from the table's high frequencies (noise, or rows too "
                "coarse to differentiate twice); set cutoff [Hz] in [task.reference], a little above the fastest "
                "motion the table holds, to low-pass it with zero phase")

    def compute(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        lo, hi = self.span
        slack = SPAN_TOLERANCE * max(1.0, abs(lo), abs(hi))
        outside = (t < lo - slack) | (t > hi + slack)
        if outside.any():
            raise ValidationError("t", float(t[np.argmax(outside)]), f"times within the table's span [{lo:g}, {hi:g}] s "
                                  f"({self.path})")
        return self.evaluate_on_board(t)

    @property
    def c_params(self) -> tuple[np.ndarray, np.ndarray]:
        """The C core's spline: its breaks (m,) [s] and its coefficients (4, m - 1, 6), highest power first,
        both C-contiguous (:class:`scipy.interpolate.PPoly`'s layout)."""
        return np.ascontiguousarray(self._spline.x), np.ascontiguousarray(self._spline.c)

    def evaluate_on_board(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, q_d', q_d'' (each (n, 6)) at the times ``t`` (n,) [s], clipped to the span, by the C core's
        ``stewart_spline_rows``: the very function an exported controller evaluates on board, which sums each
        cubic in scipy's order (the same bits as ``self._spline(t, nu)``)."""
        from .._jit.c_core import call_rows

        t = np.ascontiguousarray(t, dtype=np.float64)
        breaks, coeffs = self.c_params
        return call_rows("stewart_spline_rows", t.shape[0], breaks, coeffs, breaks.shape[0] - 1, t, t.shape[0])


def _check_filter(cutoff, order, source: str) -> None:
    """``cutoff`` a positive finite number [Hz], ``order`` an integer from 1 to :data:`MAX_FILTER_ORDER`."""
    number = isinstance(cutoff, (int, float, np.integer, np.floating)) and not isinstance(cutoff, bool)
    if not (number and np.isfinite(cutoff) and cutoff > 0):
        raise ValidationError("cutoff", cutoff, "a positive finite frequency [Hz]", source)
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= MAX_FILTER_ORDER:
        raise ValidationError("filter_order", order, f"an integer from 1 to {MAX_FILTER_ORDER}", source)


def _min_filter_rows(order: int) -> int:
    """Fewest rows :func:`scipy.signal.sosfiltfilt` pads and filters at ``order``: more than its
    default pad of ``3 (2 n_sections + 1 - min(#zeros, #poles of the last section))`` rows."""
    sections = (order + 1) // 2
    return 3 * (2 * sections + 1) + 1


def low_pass(t: np.ndarray, pose: np.ndarray, cutoff: float, order: int, source: str) -> np.ndarray:
    """``pose`` (m, 6) [m, rad] low-passed at ``cutoff`` [Hz] along evenly spaced times ``t`` (m,) [s]:
    a Butterworth filter of ``order`` run forwards and backwards (zero phase), shape (m, 6).

    Raises
    ------
    ValidationError
        ``t`` not evenly spaced (to :data:`EVEN_ROWS_RTOL`), ``cutoff`` not below the Nyquist
        frequency ``1 / (2 h)``, or fewer rows than the filter's padding needs.
    """
    from scipy.signal import butter, sosfiltfilt

    steps = np.diff(t)
    h = float(np.median(steps))
    if not np.all(np.abs(steps - h) <= EVEN_ROWS_RTOL * h):
        i = int(np.argmax(np.abs(steps - h) > EVEN_ROWS_RTOL * h))
        raise ValidationError("cutoff", cutoff, f"a filter of evenly spaced rows only: data rows {i + 1} and {i + 2} are "
                              f"{steps[i]:g} s apart against the median spacing {h:g} s (resample the table first)",
                              source)
    nyquist = 0.5 / h
    if not cutoff < nyquist:
        raise ValidationError("cutoff", cutoff, f"a frequency below the rows' Nyquist frequency {nyquist:g} Hz "
                              f"(rows {h:g} s apart)", source)
    need = _min_filter_rows(order)
    if t.shape[0] < need:
        raise ValidationError("cutoff", cutoff, f"a table of at least {need} rows to filter at order {order} (it "
                              f"has {t.shape[0]})", source)
    sos = butter(order, cutoff, btype="low", fs=1.0 / h, output="sos")
    return np.ascontiguousarray(sosfiltfilt(sos, pose, axis=0))


def _checked_rows(t, pose, names, source: str) -> tuple[np.ndarray, np.ndarray]:
    """``t`` (m,) and ``pose`` (m, 6) as read-only float64 arrays, checked; ``names``: the column
    names to report, ``(t, pose)`` or ``(t, X, Y, Z, beta, gamma, delta)`` as the file spells them."""
    t_name = names[0]
    pose_name = (lambda j: names[1 + j]) if len(names) == 7 else (lambda j: f"{names[1]}[:, {j}]")
    try:
        t_raw, pose_raw = np.asarray(t), np.asarray(pose)
        ok = t_raw.dtype.kind in "iuf" and t_raw.ndim == 1
        ok_pose = pose_raw.dtype.kind in "iuf" and pose_raw.shape == (t_raw.shape[0] if ok else -1, 6)
    except (TypeError, ValueError):
        ok = ok_pose = False
    if not ok:
        raise ValidationError(t_name, t, "a 1-D array of times [s]", source)
    if not ok_pose:
        raise ValidationError(names[1] if len(names) == 2 else "pose", pose,
                              f"an array of shape ({t_raw.shape[0]}, 6): one pose per time", source)
    t_arr, pose_arr = t_raw.astype(np.float64), pose_raw.astype(np.float64)
    m = t_arr.shape[0]
    if m < MIN_ROWS:
        raise ValidationError(t_name, t_arr, f"at least {MIN_ROWS} rows (got {m}): a not-a-knot cubic spline "
                              "needs four points to be a cubic (through three or two it degrades to a parabola "
                              "or a line, whose q_d'' is constant or zero)", source)
    bad = ~np.isfinite(t_arr)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValidationError(t_name, float(t_arr[i]), f"finite times (data row {i + 1} is not)", source)
    steps = np.diff(t_arr)
    if not np.all(steps > 0):
        i = int(np.argmax(~(steps > 0)))
        raise ValidationError(t_name, t_arr[i:i + 2], f"strictly increasing times: data row {i + 2} "
                              f"({t_arr[i + 1]:g} s) does not come after row {i + 1} ({t_arr[i]:g} s)", source)
    for j in range(6):
        bad = ~np.isfinite(pose_arr[:, j])
        if bad.any():
            i = int(np.argmax(bad))
            raise ValidationError(pose_name(j), float(pose_arr[i, j]), f"finite values (data row {i + 1} is not: "
                                  "an empty, NaN or infinite cell)", source)
    t_arr.setflags(write=False)
    pose_arr.setflags(write=False)
    return t_arr, pose_arr


def _spline(t: np.ndarray, pose: np.ndarray, t_name: str, source: str) -> "CubicSpline":
    """The not-a-knot spline through the checked rows, refused unless its cubics are finite.

    Rows closer than the arithmetic can divide by (a sub-normal spacing, or times near the float
    range's edge) make the spline's system singular or its coefficients overflow: q_d' and q_d''
    would be inf or NaN between them.
    """
    # imported on first use: scipy.interpolate costs 0.7 s to import, and most runs have no table
    from scipy.interpolate import CubicSpline

    try:
        with np.errstate(all="ignore"):  # the overflow is refused below, not printed as a warning
            spline = CubicSpline(t, pose, axis=0, bc_type="not-a-knot", extrapolate=True)
            finite = np.isfinite(spline.c).all(axis=(0, 2))  # per interval
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError):
        finite = np.zeros(t.shape[0] - 1, dtype=bool)
    if not finite.all():
        i = int(np.argmax(~finite))
        raise ValidationError(t_name, t[i:i + 2], f"rows a cubic spline can pass through with finite q_d' and q_d'': "
                              f"between data rows {i + 1} and {i + 2} ({t[i]:g} s and {t[i + 1]:g} s, "
                              f"{t[i + 1] - t[i]:g} s apart) its cubic overflows or cannot be solved", source)
    return spline


def _pick_columns(available: list[str], source: str) -> list[str]:
    """The names of ``t`` and the six pose columns in a file's header (plain or ``qd_`` names)."""
    def one(names: tuple[str, ...], what: str) -> str:
        found = [n for n in names if n in available]
        if not found:
            shown = ", ".join(repr(n) for n in available[:40]) + (", ..." if len(available) > 40 else "")
            raise ValidationError(what, "<missing>", f"a column named {' or '.join(names)} (the file has: "
                                  f"{shown or 'no columns'})", source)
        if len(found) > 1:
            raise ValidationError(what, found, f"one column for {what}, not both {' and '.join(found)}", source)
        if available.count(found[0]) > 1:
            raise ValidationError(found[0], "<duplicate>", "a column name that appears once in the header", source)
        return found[0]
    return [one(("t",), "t")] + [one((a, f"qd_{a}"), a) for a in AXES]


def _read_csv(fh, source: str) -> tuple[list[str], list[np.ndarray]]:
    import pyarrow as pa
    import pyarrow.csv as pacsv
    try:
        names = pacsv.open_csv(fh).schema.names  # the header (and the first block, for its types)
        names = _pick_columns(names, source)
        fh.seek(0)
        table = pacsv.read_csv(fh, convert_options=pacsv.ConvertOptions(
            include_columns=names, column_types={n: pa.float64() for n in names}))
    except (pa.ArrowInvalid, pa.ArrowTypeError, UnicodeDecodeError) as err:
        raise ValidationError("path", source, f"a CSV table of numbers with a header row ({_first_line(err)})",
                              source) from None
    except OSError as err:  # a read that fails (EIO) after the open succeeded
        raise ValidationError("path", source, f"a readable table file ({_first_line(err)})", source) from None
    return names, [_as_floats(table.column(n), n, source) for n in names]


def _read_parquet(fh, source: str) -> tuple[list[str], list[np.ndarray]]:
    import pyarrow as pa
    import pyarrow.parquet as pq
    try:
        parquet = pq.ParquetFile(fh)
        names = _pick_columns(parquet.schema_arrow.names, source)
        table = parquet.read(columns=names)
    except (pa.ArrowInvalid, pa.ArrowTypeError, OSError) as err:
        raise ValidationError("path", source, f"a Parquet table ({_first_line(err)})", source) from None
    return names, [_as_floats(table.column(n), n, source) for n in names]


def _as_floats(column, name: str, source: str) -> np.ndarray:
    """An Arrow column of integers or floats as float64, missing cells as NaN (refused later, with the row)."""
    import pyarrow as pa
    if not (pa.types.is_integer(column.type) or pa.types.is_floating(column.type)):
        raise ValidationError(name, f"<{column.type} column>", "a column of numbers", source)
    return column.cast(pa.float64()).to_numpy(zero_copy_only=False).astype(np.float64, copy=True)


def _first_line(err: Exception) -> str:
    return (str(err).strip().splitlines() or [type(err).__name__])[0][:300]
