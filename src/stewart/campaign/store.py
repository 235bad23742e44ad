"""The campaign's Parquet dataset: a folder of part files, each written whole or not at all.

Layout of a campaign's output folder::

    DIR/campaign.json            the manifest: campaign name, digest, axes, controllers, run count
    DIR/runs/part-000000.parquet one part file per batch of finished runs
    DIR/trajectories/<id>.parquet the tables kept (``keep``)
    DIR/journal.jsonl            one line per session, batch submitted and part written
    DIR/.lock                    held (flock) while a sweep writes to DIR

A part is written to ``.part-<n>.parquet.tmp``, flushed to disk and renamed into place, so a
reader (or a resumed sweep) sees every batch whole or not at all, even after SIGKILL. The dataset
is the concatenation of the parts, sorted by ``run_id`` (a run appears once).
"""

from __future__ import annotations

import fcntl
import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import ValidationError

__all__ = ["RunStore", "read_runs", "read_manifest", "row_schema", "MANIFEST"]

MANIFEST = "campaign.json"
_PART = re.compile(r"^part-(\d+)\.parquet$")


def row_schema(param_types: dict[str, pa.DataType], metrics: list[str]) -> pa.Schema:
    """The schema of a row: identity, parameters (their inferred types), outcome, metrics."""
    fields = [pa.field("run_id", pa.string()), pa.field("controller", pa.string()), pa.field("type", pa.string())]
    fields += [pa.field(k, t) for k, t in param_types.items()]
    fields += [pa.field("draw", pa.int64()), pa.field("seed", pa.int64()), pa.field("status", pa.string()),
               pa.field("message", pa.string()), pa.field("samples", pa.int64())]
    fields += [pa.field(m, pa.float64()) for m in metrics]
    fields += [pa.field("trajectory", pa.string())]
    return pa.schema(fields)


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
        self.parts = self.root / "runs"
        self.parts.mkdir(parents=True, exist_ok=True)
        self.schema = schema
        self._lock = open(self.root / ".lock", "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise ValidationError("--out", str(root), "a folder no other `stewart sweep` is writing to") from None
        for stale in [*self.parts.glob(".part-*.tmp"), *self.root.glob("trajectories/.*.tmp")]:
            stale.unlink()  # left by a killed sweep: never renamed, so never counted
        nums = [int(m.group(1)) for p in self.parts.iterdir() if (m := _PART.match(p.name))]
        self._next = max(nums, default=-1) + 1

    def close(self) -> None:
        self._lock.close()

    def finished(self) -> dict[str, str]:
        """run_id -> status of every run already in the dataset."""
        out = {}
        for p in sorted(self.parts.glob("part-*.parquet")):
            t = pq.read_table(p, columns=["run_id", "status"])
            out.update(zip(t.column("run_id").to_pylist(), t.column("status").to_pylist()))
        return out

    def write_batch(self, rows: list[dict[str, Any]]) -> Path:
        """Write rows as the next part file, atomically; return its path."""
        cols = {f.name: pa.array([r.get(f.name) for r in rows], type=f.type) for f in self.schema}
        final = self.parts / f"part-{self._next:06d}.parquet"
        tmp = self.parts / f".{final.name}.tmp"
        pq.write_table(pa.table(cols, schema=self.schema), tmp)
        _fsync_replace(tmp, final)
        self._next += 1
        return final

    def write_trajectory(self, rel: str, table: dict[str, np.ndarray]) -> None:
        """Write a kept run table to ``root/rel`` (temporary name, then rename)."""
        final = self.root / rel
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = final.with_name(f".{final.name}.tmp")
        pq.write_table(pa.table({k: np.asarray(v) for k, v in table.items()}), tmp)
        os.replace(tmp, final)

    def log(self, **event) -> None:
        """Append one JSON line to ``journal.jsonl`` (one write call, O_APPEND)."""
        line = (json.dumps(event, separators=(",", ":")) + "\n").encode()
        fd = os.open(self.root / "journal.jsonl", os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        try:
            os.write(fd, line)
        finally:
            os.close(fd)


def read_runs(root: Path) -> pa.Table:
    """The dataset of ``root`` (a campaign output folder): all parts, sorted by ``run_id``.

    Raises
    ------
    ValidationError
        If ``root`` holds no part file.
    """
    parts = sorted((Path(root) / "runs").glob("part-*.parquet"))
    if not parts:
        raise ValidationError("DIR", str(root), "a campaign output folder with at least one finished batch")
    table = pa.concat_tables([pq.read_table(p) for p in parts])
    table = table.sort_by("run_id")
    ids = table.column("run_id").to_pylist()
    first = [i for i in range(len(ids)) if i == 0 or ids[i] != ids[i - 1]]
    return table if len(first) == len(ids) else table.take(first)


def read_manifest(root: Path) -> dict:
    """The manifest ``root/campaign.json``; a ValidationError if it is missing."""
    path = Path(root) / MANIFEST
    if not path.is_file():
        raise ValidationError("DIR", str(root), f"a campaign output folder (no {MANIFEST} in it)")
    return json.loads(path.read_text())
