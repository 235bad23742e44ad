"""Result files. A run writes into a temporary sibling folder that is renamed into place only when
everything is written, so that an interrupted run never leaves a folder that looks complete."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["FORMATS", "write_table", "write_summary", "atomic_output_dir"]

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
        from scipy.io import savemat
        savemat(path, {c: np.asarray(table[c]).reshape(-1, 1) for c in cols} | {"columns": np.array(cols, dtype=object)},
                do_compression=True, oned_as="column")
    else:
        raise ValueError(f"format = {fmt!r}: one of {FORMATS}")
    return path


def write_summary(summary: dict, path: Path) -> Path:
    """Write a JSON summary; NaN and inf become null (JSON has neither)."""
    def clean(x):
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.ndarray):
            return clean(x.tolist())
        if isinstance(x, (np.floating, float)):
            return float(x) if np.isfinite(x) else None
        if isinstance(x, np.integer):
            return int(x)
        if isinstance(x, np.bool_):
            return bool(x)
        return x
    Path(path).write_text(json.dumps(clean(summary), indent=2, sort_keys=False) + "\n")
    return Path(path)


def _remove_abandoned(target: Path) -> None:
    """Delete temporary folders for ``target`` left by runs that were killed (their pid is gone)."""
    for tmp in target.parent.glob(f".{target.name}.*.partial"):
        try:
            pid = int(tmp.name[len(target.name) + 2:].split(".")[0])
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(tmp, ignore_errors=True)
        except (ValueError, PermissionError):
            continue


@contextlib.contextmanager
def atomic_output_dir(target: Path):
    """Yield a temporary folder beside ``target``; on success, replace ``target`` with it.

    On any exception the temporary folder is removed and ``target`` is left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_abandoned(target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.{os.getpid()}.", suffix=".partial", dir=target.parent))
    try:
        yield tmp
        if target.exists():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            target.rename(old)
            tmp.rename(target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
