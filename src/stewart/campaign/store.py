"""The campaign's Parquet dataset: a folder of part files, each written whole or not at all.

Layout of a campaign's output folder::

    DIR/.stewart-output          marker: {"tool": "stewart", "kind": "campaign", "version": ...}
    DIR/campaign.json            the manifest: campaign name, digest, axes, controllers, run count
    DIR/runs/part-000000.parquet one part file per batch of finished runs
    DIR/trajectories/<id>.parquet the tables kept (``keep``)
    DIR/journal.jsonl            one line per session, batch submitted and part written
    DIR/.lock                    held (flock) while a sweep writes to DIR
    DIR/corrupt/part-*.parquet   unreadable part files set aside by ``--repair`` (never deleted)

A part is written to ``.part-<n>.parquet.tmp``, flushed to disk and renamed into place, so a
reader (or a resumed sweep) sees every batch whole or not at all, even after SIGKILL. The parts are
numbered in the order their batches finished, so reading the folder raw (``pd.read_parquet(DIR /
"runs")``, ``pq.read_table``) gives the rows in completion order; the dataset, as :func:`read_runs`
returns it, is the concatenation of the parts sorted by ``run_id`` (a run appears once).

A part file that cannot be read (truncated, empty, overwritten by something else) is reported by
name; ``--repair`` moves it into ``DIR/corrupt/`` under its own name, so its runs count as missing
and the next sweep computes them again.

Nothing is written through a link out of ``DIR``: before a sweep, a resume, a repair or a summary
touches the folder, :func:`check_campaign_entries` refuses a symlink at any of the names above (or
in ``runs/``, ``trajectories/``, ``figures/``), a hard-linked journal (appending to it would change
the other file too) and a FIFO, device or folder where a file belongs.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from ..errors import ValidationError
from ..io.safe import MARKER, file_kind  # every stewart output folder holds MARKER (JSON), so it can be told from user files

__all__ = ["RunStore", "read_runs", "read_manifest", "row_schema", "check_columns", "repair_parts", "check_part",
           "MANIFEST", "MARKER", "marker", "CORRUPT", "JOURNAL", "check_campaign_entries"]

MANIFEST = "campaign.json"
#: One JSON line per session, batch submitted and part written.
JOURNAL = "journal.jsonl"
#: The files (``True``) and folders (``False``) stewart writes in a campaign folder, by name.
_ENTRIES = {MARKER: True, MANIFEST: True, JOURNAL: True, ".lock": True, f".{MANIFEST}.tmp": True,
            f".{MARKER}.tmp": True, "runs": False, "trajectories": False, "corrupt": False, "figures": False}
#: Where ``--repair`` sets unreadable part files aside.
CORRUPT = "corrupt"
_PART = re.compile(r"^part-(\d+)\.parquet$")
#: The columns every part file must have.
_REQUIRED = ("run_id", "status")


def marker() -> str:
    """The text of :data:`MARKER` for a campaign folder."""
    return json.dumps({"tool": "stewart", "kind": "campaign", "version": __version__}) + "\n"


def _repair_hint(path: Path) -> str:
    return (f"a readable Parquet part file; it is corrupt or empty: rerun with --repair to move it into "
            f"{path.parent.parent / CORRUPT}/ (kept, not deleted) and compute its runs again")


def check_part(path: Path, columns=_REQUIRED) -> pa.Table:
    """Read ``columns`` of one part file; a :class:`ValidationError` naming the file if it is unreadable."""
    try:
        table = pq.read_table(path, columns=list(columns) if columns is not None else None)
        missing = [c for c in _REQUIRED if c not in table.column_names]
        if missing:
            raise ValueError(f"no column {missing}")
        return table
    except (pa.ArrowException, OSError, ValueError) as err:
        raise ValidationError("part file", str(path), f"{_repair_hint(path)} ({type(err).__name__}: "
                              f"{str(err).splitlines()[0] if str(err) else ''})") from None


def _set_aside(path: Path) -> Path:
    """Move an unreadable part into ``DIR/corrupt/``, keeping its name (a suffix if one is there)."""
    dest_dir = path.parent.parent / CORRUPT
    dest_dir.mkdir(exist_ok=True)
    dest, n = dest_dir / path.name, 1
    while dest.exists():
        dest, n = dest_dir / f"{path.name}.{n}", n + 1
    os.replace(path, dest)
    return dest


def _scan(parts_dir: Path, repair: bool) -> tuple[dict[str, str], list[tuple[Path, Path]]]:
    """run_id -> status over every readable part; with ``repair``, unreadable parts are set aside
    (returned as (old, new) paths) instead of raising."""
    out, moved = {}, []
    for p in sorted(parts_dir.glob("part-*.parquet")):
        try:
            t = check_part(p)
        except ValidationError:
            if not repair:
                raise
            moved.append((p, _set_aside(p)))
            continue
        out.update(zip(t.column("run_id").to_pylist(), t.column("status").to_pylist()))
    return out, moved


def check_campaign_entries(root: Path, option: str = "--out") -> None:
    """Refuse a campaign folder with a planted link or a non-file where stewart writes (see the
    module docstring), before anything is written; touch nothing.

    Raises
    ------
    ValidationError
        ``option``: naming the entry, what it is and what is needed.
    """
    root = Path(root)

    def refuse(path: Path, what: str) -> ValidationError:
        return ValidationError(option, str(root), f"{path} is {what}, and stewart writes nothing through it; "
                               "remove it (or choose a new folder) to go on")

    for name, is_file in _ENTRIES.items():
        path = root / name
        try:
            st = path.lstat()
        except FileNotFoundError:
            continue
        except OSError as err:
            raise ValidationError(option, str(root), f"{path} cannot be inspected ({err.strerror}); a campaign "
                                  "folder stewart can read is needed") from None
        if stat.S_ISLNK(st.st_mode):
            raise refuse(path, f"a symlink (to {os.readlink(path)})")
        if is_file and not stat.S_ISREG(st.st_mode):
            raise refuse(path, f"{file_kind(st.st_mode)}, not a file")
        if not is_file and not stat.S_ISDIR(st.st_mode):
            raise refuse(path, f"{file_kind(st.st_mode)}, not a folder")
        if name == JOURNAL and st.st_nlink > 1:
            raise refuse(path, f"a hard link ({st.st_nlink} names for one file: appending would change the others)")
        if not is_file:
            for entry in os.scandir(path):
                mode = entry.stat(follow_symlinks=False).st_mode
                if stat.S_ISLNK(mode):
                    raise refuse(Path(entry.path), f"a symlink (to {os.readlink(entry.path)})")
                if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
                    raise refuse(Path(entry.path), file_kind(mode))


def _lock(root: Path):
    try:  # never through a symlink, never truncating: the file only carries the flock
        fd = os.open(root / ".lock", os.O_WRONLY | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
    except OSError as err:
        raise ValidationError("--out", str(root), f"a campaign folder stewart can write to ({err.strerror})") from None
    handle = os.fdopen(fd, "w")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise ValidationError("--out", str(root), "a folder no other `stewart sweep` is writing to") from None
    return handle


def repair_parts(root: Path) -> list[tuple[Path, Path]]:
    """Set every unreadable part file of ``root`` aside (see the module docstring); return the moves."""
    root = Path(root)
    read_manifest(root)  # only a campaign folder: refuse any other before touching it
    check_campaign_entries(root, "--repair")
    if not (root / "runs").is_dir():
        return []
    handle = _lock(root)
    try:
        return _scan(root / "runs", repair=True)[1]
    finally:
        handle.close()


def row_schema(param_types: dict[str, pa.DataType], metrics: list[str]) -> pa.Schema:
    """The schema of a row: identity, parameters (their inferred types), outcome, metrics."""
    fields = [pa.field("run_id", pa.string()), pa.field("controller", pa.string()), pa.field("type", pa.string())]
    fields += [pa.field(k, t) for k, t in param_types.items()]
    fields += [pa.field("draw", pa.int64()), pa.field("seed", pa.int64()), pa.field("status", pa.string()),
               pa.field("message", pa.string()), pa.field("samples", pa.int64()), pa.field("on_reference", pa.bool_())]
    fields += [pa.field(m, pa.float64()) for m in metrics]
    fields += [pa.field("trajectory", pa.string())]
    return pa.schema(fields)


def check_columns(root: Path, schema: pa.Schema) -> None:
    """Refuse to resume into ``root`` when its part files hold other columns than ``schema`` (a folder
    written by a stewart whose rows differ): one dataset must have one schema. Nothing is written."""
    parts = sorted((Path(root) / "runs").glob("part-*.parquet"))
    for p in parts[:1]:
        try:
            old = pq.read_schema(p)
        except (pa.ArrowException, OSError):
            return  # an unreadable part is the resume's own error, with its --repair hint
        if old.remove_metadata().equals(schema.remove_metadata()):
            return
        gone = [n for n in old.names if n not in schema.names]
        new = [n for n in schema.names if n not in old.names]
        diff = "; ".join(x for x in (f"no longer written: {', '.join(gone)}" if gone else "",
                                     f"new: {', '.join(new)}" if new else "") if x) or "the same names, other types"
        raise ValidationError("--out", str(root), f"a folder whose runs have this stewart's columns; its part files were "
                              f"written by another version ({diff}): sweep into a new --out (the folder is left untouched)")


def _fsync_replace(tmp: Path, final: Path) -> None:
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, final)


class RunStore:
    """Writes one campaign's dataset; single writer, guarded by an exclusive lock on ``DIR/.lock``.

    Parameters
    ----------
    root : Path
        The campaign's output folder (created if missing).
    schema : pyarrow.Schema
        The row schema (:func:`row_schema`); every part is written with it.
    """

    def __init__(self, root: Path, schema: pa.Schema):
        self.root = Path(root)
        check_campaign_entries(self.root)
        self.parts = self.root / "runs"
        self.parts.mkdir(parents=True, exist_ok=True)
        self.schema = schema
        self._lock = _lock(self.root)
        for stale in [*self.parts.glob(".part-*.tmp"), *self.root.glob("trajectories/.*.tmp")]:
            stale.unlink()  # left by a killed sweep: never renamed, so never counted
        nums = [int(m.group(1)) for p in self.parts.iterdir() if (m := _PART.match(p.name))]
        self._next = max(nums, default=-1) + 1

    def close(self) -> None:
        self._lock.close()

    def finished(self, repair: bool = False) -> dict[str, str]:
        """run_id -> status of every run already in the dataset.

        Raises
        ------
        ValidationError
            Naming an unreadable part file; with ``repair`` it is set aside (and logged) instead.
        """
        done, moved = _scan(self.parts, repair)
        for old, new in moved:
            self.log(event="repair", part=old.name, moved_to=str(new.relative_to(self.root)))
        self.repaired = moved
        return done

    def write_batch(self, rows: list[dict[str, Any]]) -> Path:
        """Write rows as the next part file, atomically; return its path."""
        cols = {f.name: pa.array([r.get(f.name) for r in rows], type=f.type) for f in self.schema}
        final = self.parts / f"part-{self._next:06d}.parquet"
        tmp = self.parts / f".{final.name}.tmp"
        try:
            pq.write_table(pa.table(cols, schema=self.schema), tmp)
            _fsync_replace(tmp, final)
        except BaseException:
            tmp.unlink(missing_ok=True)  # a half-written part (disk full, killed) is never counted
            raise
        self._next += 1
        return final

    def write_trajectory(self, rel: str, table: dict[str, np.ndarray]) -> None:
        """Write a kept run table to ``root/rel`` (temporary name, then rename)."""
        final = self.root / rel
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = final.with_name(f".{final.name}.tmp")
        try:
            pq.write_table(pa.table({k: np.asarray(v) for k, v in table.items()}), tmp)
            os.replace(tmp, final)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise

    def log(self, **event) -> None:
        """Append one JSON line to ``journal.jsonl`` (one write call, O_APPEND)."""
        line = (json.dumps(event, separators=(",", ":")) + "\n").encode()
        # never through a symlink, never into a FIFO (checked when the store opened; O_NOFOLLOW and
        # O_NONBLOCK cover an entry swapped since)
        flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0) | os.O_NONBLOCK
        fd = os.open(self.root / JOURNAL, flags, 0o644)
        try:
            os.write(fd, line)
        finally:
            os.close(fd)


def read_runs(root: Path) -> pa.Table:
    """The dataset of ``root`` (a campaign output folder): all parts, sorted by ``run_id``, each run once.

    The way to read a campaign back (``read_runs(root).to_pandas()`` for pandas): the part files
    alone are in completion order, which differs from one sweep to the next.

    Raises
    ------
    ValidationError
        If ``root`` holds no part file, or naming a part file that cannot be read.
    """
    parts = sorted((Path(root) / "runs").glob("part-*.parquet"))
    if not parts:
        raise ValidationError("DIR", str(root), "a campaign output folder with at least one finished batch")
    tables = [check_part(p, columns=None) for p in parts]
    for p, t in zip(parts, tables):
        if not t.schema.equals(tables[0].schema):
            raise ValidationError("part file", str(p), f"{_repair_hint(p)} (its columns differ from {parts[0].name})")
    table = pa.concat_tables(tables)
    table = table.sort_by("run_id")
    ids = table.column("run_id").to_pylist()
    first = [i for i in range(len(ids)) if i == 0 or ids[i] != ids[i - 1]]
    return table if len(first) == len(ids) else table.take(first)


def read_manifest(root: Path) -> dict:
    """The manifest ``root/campaign.json``; a ValidationError if it is missing."""
    path = Path(root) / MANIFEST
    if not path.is_file():
        raise ValidationError("DIR", str(root), f"a campaign output folder (no {MANIFEST} in it)")
    try:
        man = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValidationError(MANIFEST, str(path), f"the manifest of a campaign, as JSON ({err})") from None
    if not isinstance(man, dict):
        raise ValidationError(MANIFEST, str(path), "the manifest of a campaign, a JSON object")
    return man
