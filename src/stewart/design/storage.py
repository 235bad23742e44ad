"""Where a design study lives: an Optuna RDB storage, SQLite by default, beside the output folder.

The output folder is replaced whole at the end of a run (:func:`stewart.io.atomic_output_dir`), so
the study database never lives inside it: by default it is ``<out>.optuna.db`` next to ``<out>``,
and a ``sqlite:///`` path inside ``<out>`` is refused. A file given as SQLite storage must be
missing or an Optuna database already (it has Optuna's ``studies`` and ``version_info`` tables);
anything else, an empty file included (stewart did not make it), is refused and never written. Trials send a heartbeat
(:data:`HEARTBEAT_S`), so that the trials of a killed run are marked failed
(:data:`GRACE_S` after their last beat) and do not count.
"""

from __future__ import annotations

import json
import os
import sqlite3
import stat
from pathlib import Path

from ..errors import ValidationError
from ..io.safe import path_kind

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
_OPTUNA_TABLES = {"studies", "version_info"}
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
        raise ValidationError("--storage", url, "a SQLite database file (sqlite:///PATH): an in-memory study "
                              "cannot be resumed nor shared with worker processes")
    path = Path(os.path.abspath(db))
    if out is not None and _inside(Path(os.path.realpath(path.parent)) / path.name,
                                   Path(os.path.realpath(Path(out).parent)) / Path(out).name):
        raise ValidationError("--storage", url, f"a database outside --out {out} (that folder is replaced whole "
                              "at the end of a run)")
    if not path.parent.is_dir() and not (missing_folder_ok and path_kind(path.parent) == "nothing"):
        raise ValidationError("--storage", url, f"a path in an existing folder ({path.parent} is {path_kind(path.parent)})")
    try:
        st = path.lstat()
    except FileNotFoundError:
        st = None
    except OSError as err:
        raise ValidationError("--storage", url, f"a path that can be inspected ({err.strerror})") from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise ValidationError("--storage", url, f"a database file; {path} is {path_kind(path)}, which stewart "
                                  "never writes")
        if not _is_optuna_db(path):  # an empty file too: someone else's, not a study stewart began
            raise ValidationError("--storage", url, f"a new file or an Optuna study database; {path} is neither, "
                                  "and stewart never overwrites it")
    return parsed.set(database=str(path)).render_as_string(hide_password=False)


def _is_optuna_db(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            if fh.read(len(_SQLITE_MAGIC)) != _SQLITE_MAGIC:
                return False
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=SQLITE_TIMEOUT_S)
        try:
            names = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        finally:
            con.close()
    except (OSError, sqlite3.Error):
        return False
    return _OPTUNA_TABLES <= names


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


def open_storage(url: str):
    """An :class:`optuna.storages.RDBStorage` with heartbeats; a ValidationError if it cannot be opened."""
    import optuna
    from sqlalchemy import event
    quiet_optuna()
    sqlite = url.startswith("sqlite")
    kwargs = {"connect_args": {"timeout": SQLITE_TIMEOUT_S}} if sqlite else {}
    try:
        storage = optuna.storages.RDBStorage(url, engine_kwargs=kwargs, heartbeat_interval=HEARTBEAT_S,
                                             grace_period=GRACE_S)
    except Exception as err:  # noqa: BLE001 (a missing driver, a refused connection, a bad database)
        text = str(err).splitlines()[0] if str(err) else ""
        raise ValidationError("--storage", url, f"{_EXAMPLE} that can be opened ({type(err).__name__}: {text})") from None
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

