"""Where a design study lives: an Optuna RDB storage, SQLite by default, beside the output folder.

The output folder is replaced whole at the end of a run (:func:`stewart.io.atomic_output_dir`), so
the study database never lives inside it: by default it is ``<out>.optuna.db`` next to ``<out>``,
and a ``sqlite:///`` path inside ``<out>`` is refused. A file given as SQLite storage must be
missing or an Optuna study database already, and nothing is written into it before that is known:
it is first inspected read-only (SQLite's ``immutable`` mode, which creates no ``-wal`` or ``-shm``
file beside it; ``mode=ro`` when a ``-wal`` file left by a killed run is there, whose commits the
inspection must see), and must pass SQLite's ``quick_check`` (a truncated or damaged file fails
it), hold every table of the installed Optuna's schema with its columns, and have its version rows.
Anything else (an empty file, a user's database whose tables only share some of Optuna's names, a
study of an older Optuna schema: ``optuna storage upgrade`` it first) is refused and never
written, and so is a file stewart could not write (read-only). The schema of a new SQLite study is
created under an exclusive lock on its folder (as :mod:`stewart.io.safe` locks an output's
parent; no lock file is left), so that two designs started at once on one new storage do not both
try to create it. Trials send a heartbeat
(:data:`HEARTBEAT_S`), so that the trials of a killed run are marked failed
(:data:`GRACE_S` after their last beat) and do not count.
"""

from __future__ import annotations

import contextlib
import json
import os
import sqlite3
import stat
from pathlib import Path

from ..errors import ValidationError
from ..io.safe import folder_lock, path_kind

__all__ = [
    "CONFIG_KEY",
    "GRACE_S",
    "HEARTBEAT_S",
    "SQLITE_TIMEOUT_S",
    "check_storage",
    "complete_count",
    "create_or_check_study",
    "default_storage",
    "open_storage",
    "open_study",
    "quiet_optuna",
]

#: Seconds between a running trial's heartbeats.
HEARTBEAT_S = 5
#: Seconds without a heartbeat after which a running trial counts as dead (failed).
GRACE_S = 20
#: Seconds a process waits for another to release the SQLite file.
SQLITE_TIMEOUT_S = 120
#: The study's user attribute that records what it was made for.
CONFIG_KEY = "stewart_design"
_SQLITE_MAGIC = b"SQLite format 3\x00"
#: Tables with exactly one row in an Optuna study database (beside those of its schema).
_VERSION_TABLES = ("version_info", "alembic_version")
_EXAMPLE = "an Optuna RDB URL, e.g. sqlite:///study.db or postgresql://user@host/db"


def default_storage(out: Path) -> str:
    """``sqlite:///<out>.optuna.db``, beside the output folder (absolute)."""
    out = Path(os.path.abspath(out))
    return f"sqlite:///{out.parent / (out.name + '.optuna.db')}"


def _inside(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def check_storage(url: str, out: Path | None = None, missing_folder_ok: bool = False) -> str:
    """Validate a storage URL before anything is written; return it (a SQLite path made absolute).

    ``missing_folder_ok``: the default storage beside ``out`` may be in a folder that does not
    exist yet (the run creates it, as it creates ``out``'s).

    Raises
    ------
    ValidationError
        ``--storage``: not an RDB URL; an in-memory SQLite; a SQLite path inside ``out``, in a
        missing folder, that is not a regular file, or a file with content that is not an
        Optuna database.
    """
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError
    if not isinstance(url, str) or not url.strip():
        raise ValidationError("--storage", url, _EXAMPLE)
    try:
        parsed = make_url(url)
    except (ArgumentError, ValueError) as err:
        raise ValidationError("--storage", url, f"{_EXAMPLE} ({err})") from None
    if not parsed.drivername.startswith("sqlite"):
        return url
    db = parsed.database
    if not db or db == ":memory:" or db.startswith("file:"):
        raise ValidationError("--storage", url, "an in-memory study cannot be resumed nor shared with worker "
                              "processes; a SQLite database file (sqlite:///PATH) is needed")
    path = Path(os.path.abspath(db))
    if out is not None and _inside(Path(os.path.realpath(path.parent)) / path.name,
                                   Path(os.path.realpath(Path(out).parent)) / Path(out).name):
        raise ValidationError("--storage", url, f"it is inside --out {out}, which is replaced whole at the end of a "
                              "run; a database outside that folder is needed")
    if not path.parent.is_dir() and not (missing_folder_ok and path_kind(path.parent) == "nothing"):
        raise ValidationError("--storage", url, f"{path.parent} is {path_kind(path.parent)}; a path in an existing "
                              "folder is needed")
    _check_existing_study(url, path)
    return parsed.set(database=str(path)).render_as_string(hide_password=False)


def _check_existing_study(url: str, path: Path) -> None:
    """Refuse the file at ``path`` unless it is absent or an Optuna study stewart may write into."""
    try:
        st = path.lstat()
    except FileNotFoundError:
        return
    except OSError as err:
        raise ValidationError("--storage", url, f"it cannot be inspected ({err.strerror}); a path stewart can "
                              "inspect is needed") from None
    _check_study_file(url, path, st)


def _check_study_file(url: str, path: Path, st: os.stat_result) -> None:
    """Refuse an existing SQLite storage file that is not an Optuna study stewart may write into."""
    if not stat.S_ISREG(st.st_mode):
        raise ValidationError("--storage", url, f"{path} is {path_kind(path)}, which stewart never writes; a "
                              "database file is needed")
    why = _not_a_study(path)  # an empty file too: someone else's, not a study stewart began
    if why is not None:
        raise ValidationError("--storage", url, f"{path} is not an Optuna study ({why}), and stewart never writes "
                              "into it; a new file or an Optuna study database is needed")
    # trials write the file and SQLite's journal goes beside it; a file without write bits is read-only
    # by its owner's choice even where the user (root) could write it anyway
    for where, writable in ((path, st.st_mode & 0o222 and os.access(path, os.W_OK)),
                            (path.parent, os.access(path.parent, os.W_OK))):
        if not writable:
            raise ValidationError("--storage", url, f"{where} is read-only; a study stewart can write to is needed "
                                  "(trials are stored in it)")


def _not_a_study(path: Path) -> str | None:
    """Why the SQLite file ``path`` is not an Optuna study database, in words; None if it is one.

    Read-only and without creating anything beside it (see the module docstring)."""
    from optuna.storages._rdb import models  # the schema RDBStorage itself creates

    try:
        with open(path, "rb") as fh:
            if fh.read(len(_SQLITE_MAGIC)) != _SQLITE_MAGIC:
                return "no SQLite header"
        wal = path.with_name(path.name + "-wal")
        mode = "mode=ro" if os.path.lexists(wal) else "immutable=1"
        con = sqlite3.connect(f"{path.as_uri()}?{mode}", uri=True, timeout=SQLITE_TIMEOUT_S)
        try:
            check = con.execute("PRAGMA quick_check").fetchone()
            if check is None or check[0] != "ok":
                return f"SQLite's quick_check: {check[0] if check else 'no answer'}"
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            for name, table in sorted(models.BaseModel.metadata.tables.items()):
                if name not in tables:
                    return f"no table {name!r}"
                have = {r[1] for r in con.execute(f'PRAGMA table_info("{name}")')}
                missing = sorted(set(table.columns.keys()) - have)
                if missing:
                    return f"table {name!r} lacks the column {missing[0]!r}"
            for name in _VERSION_TABLES:
                if name not in tables:
                    return f"no table {name!r}"
                rows = con.execute(f'SELECT COUNT(*) FROM "{name}"').fetchone()[0]
                if rows != 1:
                    return f"table {name!r} has {rows} rows, not one"
        finally:
            con.close()
    except OSError as err:
        return f"unreadable: {err.strerror or err}"
    except sqlite3.Error as err:
        return f"SQLite: {err}"
    return None


@contextlib.contextmanager
def _schema_lock(url: str, recheck: bool):
    """For a SQLite storage, hold an exclusive lock on the database's folder and, with ``recheck``,
    check again that the file is missing or a study (another process may have made it since
    :func:`check_storage`); for any other storage, nothing."""
    if not url.startswith("sqlite"):
        yield
        return
    from sqlalchemy.engine import make_url
    path = Path(make_url(url).database)
    with folder_lock(path.parent):
        if recheck:
            _check_existing_study(url, path)
        yield


def quiet_optuna() -> None:
    """Optuna's per-trial log lines and its experimental-feature warnings off (stewart prints its own)."""
    import warnings

    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    # Each trial writes ~25 small transactions. With SQLite's default journal every one of them
    # waits for an fsync (0.5 s a trial here); WAL with synchronous=NORMAL keeps the database
    # consistent after a crash or SIGKILL of any process (only a power cut may lose the last
    # commits) and costs 0.1 s a trial. WAL needs the file on a local file system.
    cur = dbapi_connection.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.close()


def open_storage(url: str, recheck: bool = True):
    """An :class:`optuna.storages.RDBStorage` with heartbeats; a ValidationError if it cannot be opened.

    ``recheck=False`` is for the worker processes of a design: they open the study that the leading
    process has already checked and created, and which other workers write while they open it, so
    the read-only inspection (SQLite's ``immutable`` mode assumes a file nobody writes) is skipped."""
    import optuna
    from sqlalchemy import event
    quiet_optuna()
    sqlite = url.startswith("sqlite")
    kwargs = {"connect_args": {"timeout": SQLITE_TIMEOUT_S}} if sqlite else {}
    try:
        with _schema_lock(url, recheck):  # RDBStorage creates the schema of a new database
            storage = optuna.storages.RDBStorage(url, engine_kwargs=kwargs, heartbeat_interval=HEARTBEAT_S,
                                                 grace_period=GRACE_S)
    except ValidationError:
        raise
    except Exception as err:  # noqa: BLE001 (a missing driver, a refused connection, a bad database)
        text = str(err).splitlines()[0] if str(err) else ""
        raise ValidationError("--storage", url, f"it could not be opened ({type(err).__name__}: {text}); {_EXAMPLE} "
                              "that stewart can open is needed") from None
    if sqlite:
        event.listen(storage.engine, "connect", _sqlite_pragmas)
        storage.engine.dispose()  # the connections made so far lack the pragmas
    return storage


def _first_difference(a: dict, b: dict) -> str | None:
    for key in sorted(set(a) | set(b)):
        if a.get(key) != b.get(key):
            return key
    return None


def create_or_check_study(storage, study_name: str, config: dict):
    """Create the study, or load it and check it was made for the same ``config``.

    Raises
    ------
    ValidationError
        ``--study-name``: the study exists with another configuration (or was not made by
        ``stewart design``).
    """
    import optuna

    from .objective import OBJECTIVE_NAMES
    config = json.loads(json.dumps(config))  # the form it is stored in
    try:
        study = optuna.create_study(storage=storage, study_name=study_name, directions=["minimize"] * 3)
        study.set_metric_names(list(OBJECTIVE_NAMES))
        study.set_user_attr(CONFIG_KEY, config)
        return study
    except optuna.exceptions.DuplicatedStudyError:
        study = optuna.load_study(study_name=study_name, storage=storage)
    old = study.user_attrs.get(CONFIG_KEY)
    if old is None and not study.trials:  # another process is creating it this very moment
        study.set_user_attr(CONFIG_KEY, config)
        return study
    if not isinstance(old, dict):
        raise ValidationError("--study-name", study_name, "a new study name, or a study made by stewart design")
    if isinstance(old.get("tolerance"), (int, float)) and not isinstance(config.get("tolerance"), (int, float)):
        # its settling times were measured to one number for all six axes (m and rad mixed): not comparable
        raise ValidationError("--study-name", study_name, f"a new study name (or another --storage): this study was "
                              f"begun by an older stewart design that scored settling to one tolerance for all six "
                              f"axes alike, {_short(old['tolerance'])} m on X, Y, Z and rad on the angles; this one "
                              f"scores it per axis, {_short(config.get('tolerance'))} [m, m, m, rad, rad, rad], and "
                              f"the two sets of trials cannot be mixed in one study")
    key = _first_difference(old, config)
    if key is not None:
        raise ValidationError("--study-name", study_name, f"a new study name, or one made with the same settings: "
                              f"this study's {key!r} is {_short(old.get(key))}, this run's {_short(config.get(key))}")
    return study


def _short(value) -> str:
    text = json.dumps(value)
    return text if len(text) <= 120 else text[:117] + "..."


def open_study(storage, study_name: str, sampler=None):
    """Load an existing study (in a worker)."""
    import optuna
    return optuna.load_study(study_name=study_name, storage=storage, sampler=sampler)


def complete_count(study) -> int:
    """Trials that finished (state COMPLETE); a killed run's trials do not count."""
    from optuna.trial import TrialState
    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))

