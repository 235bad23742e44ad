"""Read a ``stewart run`` output folder back: the runs' poses and forces, and the platform they
moved, rebuilt from the scenario file the summary names.

The folder holds ``summary.json`` and one table per controller, ``<controller>.csv``,
``.parquet`` or ``.mat`` (docs/outputs.md). Only the columns an animation draws are read.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._internal.names import check_name
from ..errors import ValidationError
from ..io.output import FORMATS
from ..io.safe import path_kind
from ..kinematics import leg_lengths
from ..platform import Platform
from ..platform.toml_file import open_regular_file
from ..simulation import load_scenario
from ..simulation.scenario import Scenario

__all__ = ["RunTrack", "RunFolder", "load_run_folder", "POSE_AXES"]

#: The pose axes, in the order of q: X, Y, Z [m], beta, gamma, delta [rad].
POSE_AXES = ("X", "Y", "Z", "beta", "gamma", "delta")

_Q = tuple(f"q_{a}" for a in POSE_AXES)
_QD = tuple(f"qd_{a}" for a in POSE_AXES)
_TAU = tuple(f"tau_{i}" for i in range(1, 7))
_L = tuple(f"L_{i}" for i in range(1, 7))
_REQUIRED = ("t", *_Q, *_TAU)

#: A summary.json larger than this is not one stewart wrote (a few hundred kB at most).
_MAX_SUMMARY_BYTES = 16 << 20
#: A result table larger than this is refused before it is read: 4 GiB of CSV is some 2.5 million
#: rows, over 20 minutes of simulated time at 0.5 ms, far more than an animation can show.
_MAX_TABLE_BYTES = 4 << 30
# Leg lengths recomputed from the table's q must match its L_* columns this closely [m]: the
# table stores them to full precision, so a larger gap means the platform is not the run's.
_LENGTH_TOL = 1e-7
_WHAT = "a `stewart run` output folder"


@dataclass(frozen=True, eq=False)
class RunTrack:
    """One controller's run, as an animation draws it.

    Parameters
    ----------
    controller : str
        The controller's name.
    status : str
        The run's status (``completed``, ``diverged``, ``stroke_limit``, ...).
    t : ndarray, shape (N,) [s]
        Times of the table rows, increasing.
    q, qd : ndarray, shape (N, 6) [m, rad]
        The pose and the reference pose q_d(t) at each row.
    tau : ndarray, shape (N, 6) [N]
        The applied leg forces at each row.
    kind : str or None
        The controller's type (``tcac``, ``ac``, ``pd``, ...), which picks its colour
        (:func:`stewart._internal.styles.controller_style`) when its name is not one of the known ones.
    """

    controller: str
    status: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    kind: str | None = None

    @property
    def end_time(self) -> float:
        """Time of the last row [s]."""
        return float(self.t[-1])


@dataclass(frozen=True, eq=False)
class RunFolder:
    """A run folder read back: the scenario, the facts of the summary, and the chosen runs."""

    path: Path
    scenario: Scenario
    force_limit: float  #: [N], as the run used it
    duration: float  #: [s]
    runs: tuple[RunTrack, ...]

    @property
    def platform(self) -> Platform:
        """The platform that was simulated."""
        return self.scenario.plant

    @property
    def stroke(self) -> tuple[float, float] | None:
        """The legs' end-stops ``(L_min, L_max)`` [m], or None."""
        return self.scenario.stroke


def load_run_folder(run_dir: Path, controllers: tuple[str, ...] = (), scenario: Path | None = None) -> RunFolder:
    """Read a ``stewart run`` output folder.

    Parameters
    ----------
    run_dir : Path
        The folder ``stewart run --out`` wrote.
    controllers : tuple of str
        The runs to read, in order; empty: every run of the summary, in its order.
    scenario : Path, optional
        The scenario file to rebuild the platform from; default: the one ``summary.json`` names
        (a relative path is read from the current folder, as ``stewart run`` was given it).

    Raises
    ------
    ValidationError
        If the folder is not a stewart run, a controller is unknown, the scenario file is gone or
        describes another platform than the run's, or a table lacks the columns drawn.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        what = "nothing" if not run_dir.exists() else "not a folder"
        raise ValidationError("RUN_DIR", str(run_dir), f"there is {what} at that path; {_WHAT} is needed")
    summary_path = run_dir / "summary.json"
    summary = _read_summary(summary_path)
    src = str(summary_path)
    known = list(summary["runs"])
    names = list(dict.fromkeys(controllers)) or known
    for name in names:
        if name not in known:
            raise ValidationError("--controller", name, f"one of {known}", src)
        check_name(name, "--controller", src)  # it names a file in the folder
    sc = _scenario(summary, scenario, src)
    runs = tuple(_read_run(run_dir, name, summary["runs"][name], sc) for name in names)
    return RunFolder(run_dir, sc, float(summary["force_limit"]), float(summary["duration"]), runs)


def _read_summary(path: Path) -> dict:
    if path_kind(path) == "nothing":
        raise ValidationError("RUN_DIR", str(path.parent), f"it holds no summary.json; {_WHAT} (with its summary.json) is needed")
    try:
        # A regular file under the cap, refused from its stat otherwise: a FIFO is never waited on.
        with open_regular_file(path, "summary.json", _MAX_SUMMARY_BYTES, str(path.parent)) as fh:
            summary = json.loads(fh.read(_MAX_SUMMARY_BYTES + 1).decode("utf-8"))
    except ValidationError:
        raise
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ValidationError("RUN_DIR", str(path.parent), f"its summary.json cannot be read ({err}); {_WHAT} with a readable "
                              "summary.json is needed") from None
    ok = (isinstance(summary, dict) and isinstance(summary.get("runs"), dict) and summary["runs"]
          and isinstance(summary.get("source"), str)
          and all(_positive(summary.get(k)) for k in ("duration", "force_limit")))
    if not ok:
        raise ValidationError("RUN_DIR", str(path.parent), "its summary.json lacks the runs, the scenario source, "
                              f"the duration or the force limit; {_WHAT} with a whole summary.json is needed")
    return summary


def _positive(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


def _scenario(summary: dict, given: Path | None, src: str) -> Scenario:
    path = Path(given) if given is not None else Path(summary["source"])
    if given is None and path_kind(path) == "nothing":
        raise ValidationError("source", summary["source"], "the scenario file the run was made from, which is gone "
                              "(a relative path is read from the current folder); give --scenario FILE", src)
    return load_scenario(path)  # a FIFO, a device or a folder there is refused by the scenario reader


def _table_file(run_dir: Path, name: str) -> Path:
    # Whatever is there counts, a FIFO too: it is then refused by name when it is opened.
    found = [run_dir / f"{name}.{fmt}" for fmt in FORMATS if path_kind(run_dir / f"{name}.{fmt}") != "nothing"]
    if len(found) != 1:
        listed = ", ".join(f"{name}.{fmt}" for fmt in FORMATS)
        why = "none" if not found else "more than one"
        raise ValidationError("RUN_DIR", str(run_dir), f"it holds {why} of the tables of the run {name!r} "
                              f"({listed}); {_WHAT} with exactly one is needed")
    return found[0]


def _read_columns(path: Path, wanted: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The columns of ``wanted`` that the table has, as float arrays (N,). The table is read through
    one open handle of a regular file under the size cap (a FIFO or a device is refused unopened)."""
    with open_regular_file(path, "result table", _MAX_TABLE_BYTES, str(path.parent)) as fh:
        return _read_open_table(fh, path, wanted)


def _read_open_table(fh, path: Path, wanted: tuple[str, ...]) -> dict[str, np.ndarray]:
    try:
        if path.suffix == ".csv":
            import pyarrow.csv as pacsv
            header = fh.readline().decode("utf-8").strip().split(",")
            fh.seek(0)
            cols = [c for c in wanted if c in header]
            tab = pacsv.read_csv(fh, convert_options=pacsv.ConvertOptions(
                include_columns=cols, column_types={c: "float64" for c in cols}))
            return {c: tab[c].to_numpy() for c in cols}
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq
            names = pq.read_schema(fh).names
            fh.seek(0)
            tab = pq.read_table(fh, columns=[c for c in wanted if c in names])
            return {c: np.asarray(tab[c].to_numpy(), dtype=float) for c in tab.column_names}
        from scipy.io import loadmat
        # every variable, not just the wanted ones: a file cut short after them must not read as whole
        data = loadmat(fh)
        return {c: np.asarray(data[c], dtype=float).ravel() for c in wanted if c in data}
    except Exception as err:  # noqa: BLE001 (pyarrow, scipy and the OS each raise their own kinds for a bad file)
        raise ValidationError("table", str(path), f"a result table stewart wrote, readable ({type(err).__name__}: "
                                                  f"{err})") from None


def _read_run(run_dir: Path, name: str, facts: dict, sc: Scenario) -> RunTrack:
    path = _table_file(run_dir, name)
    cols = _read_columns(path, _REQUIRED + _QD + _L)
    missing = [c for c in _REQUIRED if c not in cols]
    if missing:
        raise ValidationError("table", str(path), f"a result table with the columns t, q_*, tau_*; it lacks {missing}")
    n = len(cols["t"])
    if n == 0 or any(len(v) != n for v in cols.values()):
        raise ValidationError("table", str(path), "a result table with at least one row and columns of equal length")
    t = cols["t"]
    q = np.column_stack([cols[c] for c in _Q])
    tau = np.column_stack([cols[c] for c in _TAU])
    qd = (np.column_stack([cols[c] for c in _QD]) if all(c in cols for c in _QD)
          else _reference(sc, t))  # tables written before the qd_* columns existed
    # A run that failed may end in a non-finite row: draw the rows before it.
    finite = np.isfinite(t) & np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(tau), axis=1) \
        & np.all(np.isfinite(qd), axis=1)
    if not finite.any():
        raise ValidationError("table", str(path), "a result table with at least one finite row")
    keep = np.flatnonzero(finite)
    t, q, qd, tau = t[keep], q[keep], qd[keep], tau[keep]
    if np.any(np.diff(t) <= 0):
        raise ValidationError("table", str(path), "a result table whose times t increase")
    if all(c in cols for c in _L):
        _check_platform(sc, q, np.column_stack([cols[c] for c in _L])[keep], path)
    facts = facts if isinstance(facts, dict) else {}
    status, kind = facts.get("status"), facts.get("type")
    return RunTrack(name, status if isinstance(status, str) else "unknown", t, q, qd, tau,
                    kind if isinstance(kind, str) else None)


def _reference(sc: Scenario, t: np.ndarray) -> np.ndarray:
    """q_d at the times ``t``, shape (N, 6), from the scenario: its reference or its set point."""
    if sc.reference is not None:
        return sc.reference.evaluate(t)[0]
    return np.broadcast_to(sc.qd, (len(t), 6)).copy()


def _check_platform(sc: Scenario, q: np.ndarray, L: np.ndarray, path: Path) -> None:
    """Refuse a scenario file whose platform is not the one the run moved (edited since, or another
    file): its leg lengths at the run's poses differ from the table's ``L_*``."""
    rows = np.unique(np.linspace(0, len(q) - 1, min(len(q), 9)).astype(int))
    gap = max(float(np.max(np.abs(leg_lengths(sc.plant, q[k]) - L[k]))) for k in rows)
    if gap > _LENGTH_TOL:
        raise ValidationError("scenario", sc.source, f"the platform the run moved: at the run's poses its leg lengths "
                              f"differ from the table's L_* by up to {gap:.3g} m (the file changed since the run, "
                              f"or it is another one; give --scenario with the file the run used)", str(path))
