"""Every file a command reads is safe from its output, whatever names it: --force never replaces a
folder holding the scenario, its platform file (in the file or through --set), its reference table,
or a file a reproduction's scenario names; outputs are compared by content digest, not size; a
design storage is inspected read-only before anything is written into it; a campaign folder is
never written through a planted link; and the messages say what was found and what is needed."""

from __future__ import annotations

import errno
import json
import multiprocessing
import os
import shutil
import sqlite3
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from test_data_safety import _short_scenario, _snapshot
from typer.testing import CliRunner

from stewart.cli import app
from stewart.errors import ValidationError
from stewart.io import MARKER, OutputError, atomic_output_dir, check_new_file, check_output_target, is_stewart_output

ROOT = Path(__file__).parents[1]
runner = CliRunner()


def _refused(res, *words: str) -> str:
    """The one ``error:`` line of a refusal (exit 2, no traceback), holding each of ``words``."""
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and lines and lines[0].startswith("error:"), res.output
    text = " ".join(res.output.split())
    for w in words:
        assert w in text, (w, res.output)
    return text


def _platform_file(path: Path, note: str = "# my platform, tuned by hand\n") -> Path:
    """The `mathworks` preset as a user's platform file, with a comment a rewrite would lose."""
    from stewart.platform.presets import by_name
    from stewart.platform.toml_file import platform_to_dict

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(note + tomli_w.dumps(platform_to_dict(by_name("mathworks"))))
    return path


def _scenario(path: Path, plant_file: str | None = None, reference: str | None = None) -> Path:
    """`paper` over 0.02 s, its plant a file (as the scenario names it) and its q_d a reference table."""
    _short_scenario(path)
    data = tomllib.loads(path.read_text())
    if plant_file is not None:
        data["plant"] = {"file": plant_file}
    if reference is not None:
        data["task"].pop("qd")
        data["task"].pop("q0")  # starts on the reference
        data["task"]["reference"] = {"type": "table", "file": reference}
    path.write_text(tomli_w.dumps(data))
    return path


def _track(path: Path) -> Path:
    """A reference table near `paper`'s q_d over the run (0.02 s), a few mm of motion."""
    qd = np.array(tomllib.loads((ROOT / "scenarios" / "paper.toml").read_text())["task"]["qd"])
    t = np.linspace(0.0, 0.04, 9)
    rows = [[ti, *(qd + 1e-3 * np.sin(10 * ti))] for ti in t]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("t,X,Y,Z,beta,gamma,delta\n" + "".join(",".join(repr(float(x)) for x in r) + "\n" for r in rows))
    return path


# -- 1. --force against every input ---------------------------------------------------------------


def test_the_scenario_lists_every_file_it_reads_after_the_overrides(tmp_path):
    from stewart.report.overrides import load_with_overrides

    _platform_file(tmp_path / "plat" / "mine.toml")
    _track(tmp_path / "data" / "track.csv")
    sc = _scenario(tmp_path / "sc.toml", plant_file="plat/mine.toml", reference="data/track.csv")
    assert load_with_overrides(sc).input_files == (sc, tmp_path / "plat" / "mine.toml", tmp_path / "data" / "track.csv")
    other = _platform_file(tmp_path / "other" / "p.toml")
    assert load_with_overrides(sc, ['plant={file="other/p.toml"}']).input_files[1] == other  # what was read


@pytest.mark.parametrize("named", ["in-the-file", "through-set"])
def test_force_never_replaces_the_folder_of_the_reference_table(tmp_path, named):
    track = _track(tmp_path / "data" / "track.csv")
    _track(tmp_path / "other" / "t.csv")
    sc = _scenario(tmp_path / "sc.toml", reference="data/track.csv" if named == "in-the-file" else "other/t.csv")
    sets = [] if named == "in-the-file" else ["--set", 'task.reference.file="data/track.csv"']
    before = _snapshot(tmp_path / "data")
    res = runner.invoke(app, ["run", str(sc), "--out", str(tmp_path / "data"), "--force", *sets])
    _refused(res, f"holds the input {track}")
    assert _snapshot(tmp_path / "data") == before


def test_a_new_campaign_never_goes_into_the_folder_of_its_own_file(tmp_path):
    camp = tmp_path / "c.toml"
    camp.write_text(CAMPAIGN.format(base=(ROOT / "scenarios" / "paper.toml").as_posix()))
    before = _snapshot(tmp_path)
    _refused(runner.invoke(app, ["sweep", str(camp), "--out", str(tmp_path), "--scheduler", "serial"]), "--out")
    assert _snapshot(tmp_path) == before


def test_force_never_replaces_the_folder_of_a_platform_named_through_set(tmp_path):
    mine = _platform_file(tmp_path / "plat" / "mine.toml")
    sc = _scenario(tmp_path / "sc.toml")  # a preset in the file; the platform file comes from --set
    before = _snapshot(tmp_path / "plat")
    override = 'plant={file="plat/mine.toml"}'
    res = runner.invoke(app, ["run", str(sc), "--out", str(tmp_path / "plat"), "--force", "--set", override])
    _refused(res, f"holds the input {mine}", "not even with --force")
    assert _snapshot(tmp_path / "plat") == before


def test_force_never_replaces_a_folder_holding_a_symlink_the_scenario_reads_through(tmp_path):
    """The input as the scenario names it: a symlink inside --out to a platform file elsewhere."""
    _platform_file(tmp_path / "real" / "mine.toml")
    (tmp_path / "plat").mkdir()
    (tmp_path / "plat" / "link.toml").symlink_to(tmp_path / "real" / "mine.toml")
    sc = _scenario(tmp_path / "sc.toml", plant_file="plat/link.toml")
    before = _snapshot(tmp_path)
    _refused(runner.invoke(app, ["run", str(sc), "--out", str(tmp_path / "plat"), "--force"]), "holds the input")
    assert _snapshot(tmp_path) == before


def test_design_force_never_replaces_the_folder_of_the_plant_file(tmp_path):
    mine = _platform_file(tmp_path / "plat" / "mine.toml")
    sc = _scenario(tmp_path / "sc.toml", plant_file="plat/mine.toml")
    before = _snapshot(tmp_path)
    res = runner.invoke(
        app,
        ["design", str(sc), "--controller", "TCAC", "--out", str(tmp_path / "plat"), "--force", "--trials", "1", "--no-progress"],
    )
    _refused(res, f"holds the input {mine}")
    assert _snapshot(tmp_path) == before  # no study either: refused before the storage is made


def test_reproduce_refuses_up_front_an_out_holding_a_file_its_scenarios_name(tmp_path, monkeypatch):
    import stewart.reproduce

    mine = _platform_file(tmp_path / "plat" / "mine.toml")
    scen = tmp_path / "scen"
    scen.mkdir()
    for name in ("paper", "paper-literal"):
        data = tomllib.loads((ROOT / "scenarios" / f"{name}.toml").read_text())
        if name == "paper":
            data["plant"] = {"file": "../plat/mine.toml"}
        (scen / f"{name}.toml").write_text(tomli_w.dumps(data))

    def started(*args, **kwargs):
        raise AssertionError("the reproduction started before --out was refused")

    monkeypatch.setattr(stewart.reproduce, "reproduce", started)
    before = _snapshot(tmp_path)
    res = runner.invoke(app, ["reproduce", "--scenarios", str(scen), "--out", str(tmp_path / "plat"), "--force"])
    _refused(res, "holds the input", str(mine))
    assert _snapshot(tmp_path) == before


def test_model_save_force_never_replaces_the_platform_file_it_reads(tmp_path):
    mine = _platform_file(tmp_path / "mine.toml")
    before = mine.read_bytes()
    _refused(runner.invoke(app, ["model", str(mine), "--save", str(mine), "--force"]), f"this is the input {mine}")
    assert mine.read_bytes() == before


@pytest.mark.parametrize(
    "layout",
    ["input-in-out", "input-link-in-out", "out-via-symlinked-parent", "input-via-symlinked-parent", "input-is-out-parent"],
)
def test_check_output_target_finds_an_input_however_the_paths_are_spelled(tmp_path, layout):
    proj = tmp_path / "proj"
    (proj / "sub").mkdir(parents=True)
    (proj / "sub" / "x.toml").write_text("mine")
    (tmp_path / "alias").symlink_to(proj)
    (tmp_path / "elsewhere.toml").write_text("mine too")
    if layout == "input-link-in-out":
        (proj / "sub" / "link.toml").symlink_to(tmp_path / "elsewhere.toml")
    out, inp = {
        "input-in-out": (proj / "sub", proj / "sub" / "x.toml"),
        "input-link-in-out": (proj / "sub", proj / "sub" / "link.toml"),
        "out-via-symlinked-parent": (tmp_path / "alias" / "sub", proj / "sub" / "x.toml"),
        "input-via-symlinked-parent": (proj / "sub", tmp_path / "alias" / "sub" / "x.toml"),
        "input-is-out-parent": (proj, tmp_path / "alias" / "sub" / "x.toml"),
    }[layout]
    with pytest.raises(OutputError, match="holds the input"):
        check_output_target(out, force=True, inputs=[inp])


# -- 2. content digests ---------------------------------------------------------------------------


def _output(out: Path, files: dict[str, bytes]) -> None:
    with atomic_output_dir(out) as tmp:
        for rel, data in files.items():
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp / rel).write_bytes(data)


SUMMARY = b'{"runs": {"AC": {"status": "completed"}}}\n'
TABLE = b"t,e_X\n0,0.125\n0.0005,0.25\n"


@pytest.mark.parametrize("edit", ["case", "digit", "swap-lines", "same-size-file", "nested"])
def test_an_edit_that_keeps_the_size_is_not_replaced_without_force(tmp_path, edit):
    out = tmp_path / "out"
    _output(out, {"summary.json": SUMMARY, "AC.csv": TABLE, "figs/a.txt": b"abc"})
    assert is_stewart_output(out)
    path, new = {
        "case": (out / "summary.json", SUMMARY.replace(b"completed", b"COMPLETED")),
        "digit": (out / "AC.csv", TABLE.replace(b"0.125", b"0.126")),
        "swap-lines": (out / "AC.csv", b"t,e_X\n0.0005,0.25\n0,0.125\n"),
        "same-size-file": (out / "AC.csv", bytes(len(TABLE))),
        "nested": (out / "figs" / "a.txt", b"abd"),
    }[edit]
    assert len(new) == path.stat().st_size
    path.write_bytes(new)
    assert not is_stewart_output(out)
    with pytest.raises(OutputError, match="changed since stewart wrote it"):
        _output(out, {"summary.json": SUMMARY})
    assert path.read_bytes() == new
    with atomic_output_dir(out, force=True) as tmp:  # --force still replaces it: it holds no input
        (tmp / "summary.json").write_bytes(SUMMARY)
    assert is_stewart_output(out)


def test_an_edit_of_summary_json_through_stewart_run_is_refused(tmp_path):
    sc = _short_scenario(tmp_path / "s.toml")
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(sc), "--out", str(out), "--controller", "AC"])
    assert res.exit_code == 0, res.output
    text = (out / "summary.json").read_text()
    assert '"completed"' in text
    (out / "summary.json").write_text(text.replace('"completed"', '"COMPLETED"'))
    _refused(runner.invoke(app, ["run", str(sc), "--out", str(out), "--controller", "AC"]), "summary.json")
    assert '"COMPLETED"' in (out / "summary.json").read_text()


def test_a_marker_without_digests_cannot_prove_a_folder_unchanged(tmp_path):
    """A folder written before digests were recorded: replaced only with --force."""
    out = tmp_path / "out"
    _output(out, {"summary.json": SUMMARY})
    marker = json.loads((out / MARKER).read_text())
    assert set(marker["sha256"]) == {"summary.json"}
    del marker["sha256"]
    (out / MARKER).write_text(json.dumps(marker))
    with pytest.raises(OutputError, match="records no content digests"):
        check_output_target(out)
    assert (out / "summary.json").read_bytes() == SUMMARY
    check_output_target(out, force=True)


@pytest.mark.parametrize("when", ["added", "edited-same-size"])
def test_a_file_dropped_into_out_while_the_command_runs_is_kept(tmp_path, when):
    """Between the first check and the swap a user touches the old output: the swap, re-checked
    under the lock, refuses, and the user's file and edit stay."""
    out = tmp_path / "out"
    _output(out, {"summary.json": SUMMARY})
    with pytest.raises(OutputError):
        with atomic_output_dir(out) as tmp:
            (tmp / "summary.json").write_bytes(b"{}")
            if when == "added":
                (out / "notes.txt").write_text("mine")
            else:
                (out / "summary.json").write_bytes(SUMMARY.replace(b"completed", b"COMPLETED"))
    assert (out / "notes.txt").read_text() == "mine" if when == "added" else b"COMPLETED" in (out / "summary.json").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # the temporary folder is gone


def test_four_writers_to_one_out_all_succeed_and_leave_one_whole_output(tmp_path):
    """Each swap re-checks the folder under the lock, digests included: the output another writer
    has just put in place is stewart's and unchanged, so every writer succeeds in turn."""
    import threading

    out, errors = tmp_path / "out", []

    def writer(barrier, tag):
        try:
            with atomic_output_dir(out) as tmp:
                for i in range(10):
                    (tmp / f"f{i}.txt").write_text(tag * (i + 1))
                barrier.wait()
        except Exception as err:  # noqa: BLE001 (collected and asserted below)
            errors.append(err)

    for round_ in range(5):
        barrier = threading.Barrier(4)
        threads = [threading.Thread(target=writer, args=(barrier, f"{round_}{k}")) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert not errors, errors
        assert len({p.read_text()[:2] for p in out.glob("f*.txt")}) == 1 and is_stewart_output(out)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# -- 3. design storage ----------------------------------------------------------------------------


def _optuna_study(path: Path) -> Path:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    optuna.create_study(storage=f"sqlite:///{path}", study_name="s")
    return path


def _sqlite(path: Path, *tables: str) -> Path:
    con = sqlite3.connect(path)
    for t in tables:
        con.execute(f"CREATE TABLE {t} (note TEXT)")
        con.execute(f"INSERT INTO {t} VALUES ('mine')")
    con.commit()
    con.close()
    return path


def _storage_case(tmp_path: Path, case: str) -> str:
    """The URL of a hostile --storage, its files made under tmp_path."""
    f = tmp_path / "s.db"
    if case == "random-bytes":
        f.write_bytes(np.random.default_rng(0).bytes(4096))
    elif case == "sqlite-header-then-junk":
        f.write_bytes(b"SQLite format 3\x00" + bytes(range(256)) * 8)
    elif case == "user-sqlite":
        _sqlite(f, "measurements")
    elif case == "optuna-like-names":
        _sqlite(f, "studies", "version_info")
    elif case == "every-optuna-table-name":
        from optuna.storages._rdb import models

        _sqlite(f, *models.BaseModel.metadata.tables, "alembic_version")
    elif case in ("truncated-study", "truncated-tail"):  # cut at a third, or only its last pages (3 %)
        data = _optuna_study(tmp_path / "whole.db").read_bytes()
        (tmp_path / "whole.db").unlink()
        f.write_bytes(data[: len(data) // 3 if case == "truncated-study" else int(0.97 * len(data))])
    elif case == "read-only-study":
        _optuna_study(f).chmod(0o444)
    elif case == "symlink-to-study":
        _optuna_study(tmp_path / "real.db")
        (tmp_path / "link.db").symlink_to(tmp_path / "real.db")
        return f"sqlite:///{tmp_path / 'link.db'}"
    elif case == "folder":
        return f"sqlite:///{tmp_path}"
    elif case == "fifo":
        os.mkfifo(f)
    elif case == "empty-file":
        f.touch()
    else:
        return {
            "dev-null": "sqlite:////dev/null",
            "memory": "sqlite:///:memory:",
            "no-path": "sqlite://",
            "uri-memory": "sqlite:///file:x?mode=memory&cache=shared",
            "blank": "  ",
            "not-a-url": "study.db",
            "missing-folder": f"sqlite:///{tmp_path}/no/such/s.db",
            "http": "http://example.com/db",
        }[case]
    return f"sqlite:///{f}"


STORAGE_CASES = [
    "random-bytes",
    "sqlite-header-then-junk",
    "user-sqlite",
    "optuna-like-names",
    "every-optuna-table-name",
    "truncated-study",
    "truncated-tail",
    "read-only-study",
    "symlink-to-study",
    "folder",
    "fifo",
    "empty-file",
    "dev-null",
    "memory",
    "no-path",
    "uri-memory",
    "blank",
    "not-a-url",
    "missing-folder",
    "http",
]


@pytest.mark.parametrize("case", STORAGE_CASES)
def test_a_storage_that_is_not_a_study_is_refused_before_anything_is_written(tmp_path, case):
    from stewart.design.storage import check_storage, create_or_check_study, open_storage

    url = _storage_case(tmp_path, case)
    before = _snapshot(tmp_path)
    with pytest.raises(ValidationError) as err:  # what `stewart design` does, up to the first trial
        study = create_or_check_study(open_storage(check_storage(url, tmp_path / "out")), "x", {"a": 1})
        study.get_trials()
    assert err.value.field == "--storage"
    assert _snapshot(tmp_path) == before  # no table added, no -wal or -shm beside it, nothing else


def test_design_refuses_a_user_database_named_like_optuna_s_and_leaves_it_byte_identical(tmp_path):
    from test_design import short_scenario_file

    db = _sqlite(tmp_path / "user.db", "studies", "version_info")
    sc = short_scenario_file(tmp_path, duration=0.5)
    before = _snapshot(tmp_path)
    res = runner.invoke(
        app,
        [
            "design",
            str(sc),
            "--controller",
            "TCAC",
            "--out",
            str(tmp_path / "out"),
            "--trials",
            "1",
            "--storage",
            f"sqlite:///{db}",
            "--no-progress",
        ],
    )
    _refused(res, "--storage", "is not an Optuna study", "a new file or an Optuna study database is needed")
    assert _snapshot(tmp_path) == before


def test_an_optuna_study_is_accepted_and_a_second_look_creates_nothing(tmp_path):
    from stewart.design.storage import check_storage

    db = _optuna_study(tmp_path / "s.db")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert check_storage(f"sqlite:///{db}") == f"sqlite:///{db}"
    assert sorted(p.name for p in tmp_path.iterdir()) == names  # inspected immutable: no -shm, no -wal


def _open_at_once(url, barrier, results):
    from stewart.design.storage import check_storage, create_or_check_study, open_storage

    try:
        checked = check_storage(url)
        barrier.wait(timeout=60)
        create_or_check_study(open_storage(checked), "race", {"a": 1})
        results.put("ok")
    except Exception as err:  # noqa: BLE001 (reported to the test)
        results.put(f"{type(err).__name__}: {err}")


@pytest.mark.slow
@pytest.mark.subprocess
def test_two_designs_starting_on_one_new_storage_both_open_it(tmp_path):
    """Both see no file, then both create the schema: serialised by a lock on the folder, the
    second finds the first one's study. (Without the lock, 7 rounds in 8 failed here.)"""
    ctx = multiprocessing.get_context("fork")
    for i in range(4):
        url = f"sqlite:///{tmp_path / f'r{i}.db'}"
        barrier, results = ctx.Barrier(2), ctx.Queue()
        procs = [ctx.Process(target=_open_at_once, args=(url, barrier, results)) for _ in range(2)]
        for p in procs:
            p.start()
        outcome = [results.get(timeout=120) for _ in procs]
        for p in procs:
            p.join(timeout=60)
        assert outcome == ["ok", "ok"], outcome


# -- 4. campaign folders with planted links ----------------------------------------------------------


CAMPAIGN = """base = "{base}"
controllers = ["TCAC"]
batch_size = 1
[[axis]]
path = "plant.actual.m_top"
values = [1000.0, 1100.0]
[set]
"task.duration" = 0.02
"disturbance.0.start" = 0.01
"disturbance.0.stop" = 0.015
"""


@pytest.fixture(scope="module")
def campaign_folder(tmp_path_factory):
    """A finished two-run campaign (its file and its output folder), made once for this module."""
    root = tmp_path_factory.mktemp("campaign")
    camp = root / "c.toml"
    camp.write_text(CAMPAIGN.format(base=(ROOT / "scenarios" / "paper.toml").as_posix()))
    res = runner.invoke(app, ["sweep", str(camp), "--out", str(root / "out"), "--scheduler", "serial", "--no-progress"])
    assert res.exit_code == 0, res.output
    return camp, root / "out"


def _plant(out: Path, user: Path, how: str) -> None:
    """Plant a link (or a non-file) where a resume or a summary writes."""
    (user / "thesis.tex").write_text("six months of work\n")
    (user / "folder").mkdir()
    (user / "folder" / "notes.txt").write_text("mine\n")
    if how == "journal-symlink":
        (out / "journal.jsonl").unlink()
        (out / "journal.jsonl").symlink_to(user / "thesis.tex")
    elif how == "journal-hardlink":
        (out / "journal.jsonl").unlink()
        os.link(user / "thesis.tex", out / "journal.jsonl")
    elif how in ("runs-symlink", "trajectories-symlink", "figures-symlink"):
        name = how.split("-")[0]
        shutil.rmtree(out / name, ignore_errors=True)
        (out / name).symlink_to(user / "folder")
    elif how == "part-symlink":
        (out / "runs" / "part-000009.parquet").symlink_to(user / "thesis.tex")
    elif how == "manifest-symlink":
        shutil.copy(out / "campaign.json", user / "campaign.json")
        (out / "campaign.json").unlink()
        (out / "campaign.json").symlink_to(user / "campaign.json")
    elif how == "figure-symlink":
        (out / "figures").mkdir(exist_ok=True)
        (out / "figures" / "peak_force.png").unlink(missing_ok=True)
        (out / "figures" / "peak_force.png").symlink_to(user / "thesis.tex")
    elif how == "figures-file":
        shutil.rmtree(out / "figures", ignore_errors=True)
        (out / "figures").write_text("not a folder")


RESUME_LINKS = ["journal-symlink", "journal-hardlink", "runs-symlink", "trajectories-symlink", "part-symlink", "manifest-symlink"]
SUMMARY_LINKS = ["figures-symlink", "figure-symlink", "figures-file", "runs-symlink", "journal-symlink"]


@pytest.mark.parametrize("how", RESUME_LINKS)
def test_a_resume_never_writes_through_a_link_planted_in_the_campaign_folder(tmp_path, campaign_folder, how):
    camp, done = campaign_folder
    out, user = tmp_path / "out", tmp_path / "user"
    shutil.copytree(done, out, symlinks=True)
    user.mkdir()
    _plant(out, user, how)
    before, inside = _snapshot(user), _snapshot(out)
    res = runner.invoke(app, ["sweep", str(camp), "--out", str(out), "--scheduler", "serial", "--no-progress"])
    _refused(res, "--out", "stewart writes nothing through it")
    assert _snapshot(user) == before and _snapshot(out) == inside


@pytest.mark.parametrize("how", SUMMARY_LINKS)
def test_a_summary_never_writes_through_a_link_planted_in_the_campaign_folder(tmp_path, campaign_folder, how):
    _, done = campaign_folder
    out, user = tmp_path / "out", tmp_path / "user"
    shutil.copytree(done, out, symlinks=True)
    user.mkdir()
    _plant(out, user, how)
    before = _snapshot(user)
    res = runner.invoke(app, ["sweep", "--summary", str(out)], env={"COLUMNS": "200"})
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    assert "error:" in res.output and "stewart writes nothing through it" in " ".join(res.output.split())
    assert _snapshot(user) == before


def test_a_fifo_journal_is_refused_not_waited_on(tmp_path):
    from stewart.campaign.store import check_campaign_entries

    os.mkfifo(tmp_path / "journal.jsonl")
    with pytest.raises(ValidationError, match="a FIFO, not a file"):
        check_campaign_entries(tmp_path)


def test_a_summary_of_a_read_only_folder_prints_its_tables_then_one_clean_error(tmp_path, campaign_folder, monkeypatch):
    _, done = campaign_folder
    out = tmp_path / "out"
    shutil.copytree(done, out, symlinks=True)
    shutil.rmtree(out / "figures", ignore_errors=True)
    real_mkdir = os.mkdir

    def read_only(path, *args, **kwargs):
        if Path(path) == out / "figures":
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(os, "mkdir", read_only)
    res = runner.invoke(app, ["sweep", "--summary", str(out)], env={"COLUMNS": "200"})
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    text = " ".join(res.output.split())
    assert "TCAC" in text and "error: --summary" in text and os.strerror(errno.EROFS) in text
    assert not (out / "figures").exists()


# -- 5. file systems: a read-only parent for the writing commands ----------------------------------


def _read_only_writes(monkeypatch):
    """Every temporary file or folder stewart would make fails as on a read-only file system."""
    import tempfile

    def fail(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, "mkdtemp", fail)
    monkeypatch.setattr(tempfile, "mkstemp", fail)


@pytest.mark.parametrize("command", ["run", "model-save", "platform-new"])
def test_a_read_only_parent_is_one_clean_error_and_leaves_nothing(tmp_path, monkeypatch, command):
    sc = _short_scenario(tmp_path / "s.toml")
    target = tmp_path / "deep" / "out" if command == "run" else tmp_path / "p.toml"
    args = {
        "run": ["run", str(sc), "--out", str(target), "--controller", "AC"],
        "model-save": ["model", "mathworks", "--save", str(target)],
        "platform-new": ["platform", "new", "--out", str(target)],
    }[command]
    _read_only_writes(monkeypatch)
    res = runner.invoke(app, args)
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    assert "error:" in res.output and os.strerror(errno.EROFS) in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


# -- 6. messages: what was found, and what is needed ----------------------------------------------


def test_an_existing_output_file_is_said_to_exist(tmp_path):
    (tmp_path / "paper.html").write_text("mine")
    with pytest.raises(OutputError) as err:
        check_new_file(tmp_path / "paper.html", option="--out")
    assert str(err.value).endswith("paper.html already exists; give --force to replace it")
    with pytest.raises(OutputError) as err:
        check_new_file(tmp_path / "no" / "x.png", option="--out")
    assert f"{tmp_path / 'no'} does not exist (an existing folder is needed)" in str(err.value)


@pytest.mark.parametrize("kind", ["missing", "folder", "fifo", "big"])
def test_a_platform_file_that_cannot_be_read_is_said_to_be_what_it_is(tmp_path, kind):
    from stewart.platform.toml_file import MAX_FILE_BYTES, load_platform

    path = tmp_path / "plant.toml"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "big":
        with open(path, "wb") as fh:
            fh.truncate(MAX_FILE_BYTES + 1)
    with pytest.raises(ValidationError) as err:
        load_platform(path)
    found = {
        "missing": "no such file (an existing platform file is needed)",
        "folder": "this is a folder; a regular platform file is needed",
        "fifo": "this is a FIFO; a regular platform file is needed",
        "big": f"it has {MAX_FILE_BYTES + 1} bytes; a platform file of at most",
    }[kind]
    assert found in str(err.value)


def test_a_folder_holding_an_input_is_said_to_hold_it(tmp_path):
    (tmp_path / "sc.toml").write_text("x")
    with pytest.raises(OutputError) as err:
        check_output_target(tmp_path, force=True, inputs=[tmp_path / "sc.toml"])
    assert f"this folder holds the input {tmp_path / 'sc.toml'}, which no output replaces" in str(err.value)
