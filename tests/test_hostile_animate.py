"""`stewart animate` on damaged run folders and aimed at paths it must not write.

Every case exits 2 with one ``error:`` line that names the damaged file (or the refused ``--out``),
writes nothing and changes nothing under the test's folder, and returns at once: a FIFO or a device
where a file belongs is refused from its ``stat``, never opened and waited on.

One small valid run folder of each table format is made once for the module (a 0.02 s `stewart run`
of `paper` without the impulse); each case damages a copy.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import threading
import time
from pathlib import Path

import pytest
from conftest import CachedCliRunner
from test_data_safety import _short_scenario, _snapshot

from stewart.cli import app

runner = CachedCliRunner()


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """Format -> a valid run folder (TCAC and AC, 0.02 s), written by `stewart run`."""
    root = tmp_path_factory.mktemp("animate-runs")
    scenario = _short_scenario(root / "short.toml")
    out = {}
    for fmt in ("csv", "parquet", "mat"):
        res = runner.invoke(app, ["run", str(scenario), "--out", str(root / fmt), "--format", fmt])
        assert res.exit_code == 0, res.output
        out[fmt] = root / fmt
    return out


def _unblock_later(fifo: Path) -> None:
    """Open the FIFO's write end after a while, so that a reader waiting on it (the bug) gets an
    end of file and the test fails on its message instead of hanging."""

    def writer():
        time.sleep(3.0)
        try:
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        except OSError as err:  # ENXIO: nobody opened it, as it should be
            assert err.errno in (errno.ENXIO, errno.ENOENT)

    threading.Thread(target=writer, daemon=True).start()


def _fifo(path: Path) -> None:
    path.unlink(missing_ok=True)
    os.mkfifo(path)
    _unblock_later(path)


def _device(path: Path) -> None:
    path.unlink(missing_ok=True)
    path.symlink_to("/dev/null")


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _all_nan_csv(path: Path) -> None:
    header, *rows = path.read_text().splitlines()
    n = header.count(",") + 1
    path.write_text("\n".join([header, *([",".join(["nan"] * n)] * len(rows))]) + "\n")


def _folder(path: Path) -> None:
    path.unlink()
    path.mkdir()


def _huge(path: Path) -> None:
    with open(path, "r+b") as fh:  # sparse: costs no disk
        fh.truncate(17 << 20)


def _second_table(path: Path) -> None:
    shutil.copy(path, path.with_suffix(".mat"))


#: (case id, format of the folder, the file damaged, what is done to it, what the error line must say).
DAMAGE = [
    ("summary-truncated", "csv", "summary.json", _truncate, "summary.json"),
    ("summary-empty", "csv", "summary.json", lambda p: p.write_bytes(b""), "summary.json"),
    ("summary-not-utf8", "csv", "summary.json", lambda p: p.write_bytes(b"\xff\xfe{\x00"), "summary.json"),
    ("summary-fifo", "csv", "summary.json", _fifo, "FIFO"),
    ("summary-device", "csv", "summary.json", _device, "character device"),
    ("summary-folder", "csv", "summary.json", _folder, "summary.json"),
    ("summary-over-the-cap", "csv", "summary.json", _huge, "summary.json"),
    (
        "summary-nan-duration",
        "csv",
        "summary.json",
        lambda p: p.write_text(p.read_text().replace('"duration": 0.02', '"duration": NaN')),
        "summary.json",
    ),
    ("table-truncated-csv", "csv", "TCAC.csv", _truncate, "TCAC.csv"),
    ("table-empty-csv", "csv", "TCAC.csv", lambda p: p.write_bytes(b""), "TCAC.csv"),
    ("table-header-only-csv", "csv", "TCAC.csv", lambda p: p.write_text(p.read_text().splitlines()[0] + "\n"), "TCAC.csv"),
    ("table-all-nan-csv", "csv", "TCAC.csv", _all_nan_csv, "TCAC.csv"),
    ("table-binary-csv", "csv", "TCAC.csv", lambda p: p.write_bytes(os.urandom(4096)), "TCAC.csv"),
    ("table-fifo", "csv", "TCAC.csv", _fifo, "FIFO"),
    ("table-device", "csv", "TCAC.csv", _device, "character device"),
    ("table-folder", "csv", "TCAC.csv", _folder, "TCAC.csv"),
    ("table-corrupt-parquet", "parquet", "TCAC.parquet", lambda p: p.write_bytes(b"PAR1" + os.urandom(2000)), "TCAC.parquet"),
    ("table-truncated-parquet", "parquet", "TCAC.parquet", _truncate, "TCAC.parquet"),
    ("table-fifo-parquet", "parquet", "TCAC.parquet", _fifo, "FIFO"),
    ("table-corrupt-mat", "mat", "TCAC.mat", lambda p: p.write_bytes(b"MATLAB 5.0" + os.urandom(2000)), "TCAC.mat"),
    ("table-truncated-mat", "mat", "TCAC.mat", _truncate, "TCAC.mat"),
    ("two-tables-for-one-run", "csv", "TCAC.csv", _second_table, "TCAC"),
]


def _one_error_line(output: str) -> str:
    lines = [line for line in output.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in output, output
    return errors[0]


@pytest.mark.parametrize("case, fmt, name, damage, needle", DAMAGE, ids=[d[0] for d in DAMAGE])
def test_a_damaged_run_folder_is_refused_naming_the_file(made, tmp_path, case, fmt, name, damage, needle):
    run = tmp_path / "run"
    shutil.copytree(made[fmt], run)
    damage(run / name)
    before = _snapshot(tmp_path)
    t0 = time.perf_counter()
    res = runner.invoke(app, ["animate", str(run), "--out", str(tmp_path / "anim.html")])
    assert time.perf_counter() - t0 < 2.5, "it waited on the FIFO until the test's writer opened it"
    line = _one_error_line(res.output)
    assert res.exit_code == 2, res.output
    assert needle in line and (name in line or "TCAC" in line), line
    assert _snapshot(tmp_path) == before  # nothing written, nothing changed


def test_the_scenario_the_summary_names_as_a_fifo_is_refused(made, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(made["csv"], run)
    fifo = tmp_path / "short.toml"
    _fifo(fifo)
    summary = json.loads((run / "summary.json").read_text())
    summary["source"] = str(fifo)
    (run / "summary.json").write_text(json.dumps(summary))
    before = _snapshot(tmp_path)
    res = runner.invoke(app, ["animate", str(run), "--out", str(tmp_path / "anim.html")])
    line = _one_error_line(res.output)
    assert res.exit_code == 2 and "short.toml" in line and "FIFO" in line, line
    assert _snapshot(tmp_path) == before


def _out_user_file(tmp: Path, run: Path) -> tuple[Path, list[str]]:
    (tmp / "mine.html").write_text("my page")
    return tmp / "mine.html", []


def _out_symlink_to_user_file(tmp: Path, run: Path) -> tuple[Path, list[str]]:
    (tmp / "mine.html").write_text("my page")
    (tmp / "link.html").symlink_to("mine.html")
    return tmp / "link.html", ["--force"]


def _out_dangling_symlink(tmp: Path, run: Path) -> tuple[Path, list[str]]:
    (tmp / "link.html").symlink_to("elsewhere.html")
    return tmp / "link.html", ["--force"]


def _out_inside_run(tmp: Path, run: Path) -> tuple[Path, list[str]]:
    return run / "anim.html", []


def _out_inside_run_through_a_link(tmp: Path, run: Path) -> tuple[Path, list[str]]:
    (tmp / "alias").symlink_to(run)
    return tmp / "alias" / "anim.html", []


def _out_fifo(tmp: Path, run: Path) -> tuple[Path, list[str]]:
    _fifo(tmp / "pipe.html")
    return tmp / "pipe.html", ["--force"]


def _out_folder(tmp: Path, run: Path) -> tuple[Path, list[str]]:
    (tmp / "page.html").mkdir()
    (tmp / "page.html" / "keep.txt").write_text("mine")
    return tmp / "page.html", ["--force"]


def _out_the_summary(tmp: Path, run: Path) -> tuple[Path, list[str]]:
    return run / "summary.json", ["--force"]


OUT = [
    _out_user_file,
    _out_symlink_to_user_file,
    _out_dangling_symlink,
    _out_inside_run,
    _out_inside_run_through_a_link,
    _out_fifo,
    _out_folder,
    _out_the_summary,
]


@pytest.mark.parametrize("aim", OUT, ids=[f.__name__.removeprefix("_out_") for f in OUT])
def test_out_at_a_path_it_must_not_write_is_refused(made, tmp_path, aim):
    run = tmp_path / "run"
    shutil.copytree(made["csv"], run)
    out, extra = aim(tmp_path, run)
    before = _snapshot(tmp_path)
    res = runner.invoke(app, ["animate", str(run), "--out", str(out), *extra])
    line = _one_error_line(res.output)
    assert res.exit_code == 2 and "--out" in line and out.name in line, line
    assert _snapshot(tmp_path) == before


def test_the_undamaged_copy_animates(made, tmp_path):
    """The base of every case above is a folder animate accepts, in each format."""
    for fmt, folder in made.items():
        run = tmp_path / fmt
        shutil.copytree(folder, run)
        res = runner.invoke(app, ["animate", str(run), "--out", str(tmp_path / f"{fmt}.html")])
        assert res.exit_code == 0 and (tmp_path / f"{fmt}.html").is_file(), res.output
