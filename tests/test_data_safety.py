"""A user's files are never destroyed: --out and --save replace only what stewart wrote."""

import errno
import json
import os
import stat
import tomllib
from pathlib import Path

import pytest
import tomli_w
from typer.testing import CliRunner

from stewart.cli import app
from stewart.io import MARKER, OutputError, atomic_output_dir, is_stewart_output

ROOT = Path(__file__).parents[1]
runner = CliRunner()


def _short_scenario(path: Path, duration: float = 0.02) -> Path:
    data = tomllib.loads((ROOT / "scenarios" / "paper.toml").read_text())
    data["task"]["duration"] = duration
    data["disturbance"] = []
    path.write_text(tomli_w.dumps(data))
    return path


def _snapshot(root: Path) -> dict:
    """Every entry under root: its type and content (bytes, link target), never following links."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(dirpath) / name
            mode = p.lstat().st_mode
            rel = p.relative_to(root).as_posix()
            if stat.S_ISLNK(mode):
                out[rel] = ("link", os.readlink(p))
            elif stat.S_ISREG(mode):
                out[rel] = ("file", p.read_bytes(), stat.S_IMODE(mode))
            else:
                out[rel] = (stat.S_IFMT(mode),)
    return out


@pytest.fixture
def tree(tmp_path):
    """A user's project: the scenario itself, a thesis, a symlink, a FIFO, a device node, a subfolder."""
    proj = tmp_path / "proj"
    proj.mkdir()
    _short_scenario(proj / "paper.toml")
    for name in ("paper.toml", "paper-literal.toml"):  # `reproduce --scenarios proj` reads these
        if name != "paper.toml":
            (proj / name).write_text((ROOT / "scenarios" / name).read_text())
    (proj / "thesis.tex").write_text("\\chapter{Results}\nSix months of work.\n")
    (proj / "link").symlink_to("thesis.tex")
    os.mkfifo(proj / "fifo")
    os.mknod(proj / "null", stat.S_IFCHR | 0o666, os.makedev(1, 3))
    (proj / "sub").mkdir()
    (proj / "sub" / "notes.txt").write_text("notes")
    return proj


def _invoke(args, cwd=None, monkeypatch=None):
    if cwd is not None:
        monkeypatch.chdir(cwd)
    return runner.invoke(app, [str(a) for a in args])


# -- the data-safety matrix ------------------------------------------------------------------------

def _commands(proj: Path, target: Path):
    scenario = proj / "paper.toml"
    yield ["run", scenario, "--out", target]
    yield ["run", scenario, "--out", target, "--force"]
    yield ["reproduce", "--scenarios", proj, "--out", target]
    yield ["reproduce", "--scenarios", proj, "--out", target, "--force"]
    yield ["model", "mathworks", "--save", target]
    if not (target.is_file() and not target.is_symlink()):  # --save --force replaces a regular file: by design
        yield ["model", "mathworks", "--save", target, "--force"]
    yield ["sweep", ROOT / "campaigns" / "payload.toml", "--out", target]


def test_user_tree_is_byte_identical_after_every_out_and_save_aimed_at_it(tree, tmp_path, monkeypatch):
    before = _snapshot(tree)
    targets = [tree] + [tree / name for name in ("paper.toml", "thesis.tex", "link", "fifo", "null", "sub")]
    monkeypatch.chdir(tmp_path)
    tried = 0
    for target in targets:
        for args in _commands(tree, target):
            if target == tree / "sub" and args[0] in ("run", "reproduce") and "--force" in args:
                continue  # a non-empty folder without inputs: --force may replace it (tested below)
            res = _invoke(args)
            tried += 1
            assert res.exit_code == 2, (args, res.output)
            assert "Traceback" not in res.output and "error:" in res.output, (args, res.output)
            assert _snapshot(tree) == before, args
    assert tried >= 40
    assert sorted(p.name for p in tmp_path.iterdir()) == ["proj"]  # nothing written beside it either


def test_out_on_a_folder_holding_a_user_file_is_refused(tmp_path):
    scenario = _short_scenario(tmp_path / "s.toml")
    folder = tmp_path / "results"
    folder.mkdir()
    (folder / "thesis.tex").write_text("precious")
    res = runner.invoke(app, ["run", str(scenario), "--out", str(folder)])
    assert res.exit_code == 2, res.output
    assert "not a stewart output" in res.output and str(folder) in res.output
    assert (folder / "thesis.tex").read_text() == "precious"
    assert sorted(p.name for p in folder.iterdir()) == ["thesis.tex"]


def test_out_on_the_folder_of_the_input_scenario_is_refused_even_with_force(tmp_path):
    proj = tmp_path / "proj"
    proj.mkdir()
    scenario = _short_scenario(proj / "paper.toml")
    before = scenario.read_bytes()
    for extra in ([], ["--force"]):
        res = runner.invoke(app, ["run", str(scenario), "--out", str(proj), *extra])
        assert res.exit_code == 2, res.output
        assert scenario.read_bytes() == before
    assert "this folder holds the input" in res.output


def test_out_on_the_input_file_itself_is_refused_and_leaves_no_hidden_copy(tmp_path):
    scenario = _short_scenario(tmp_path / "paper.toml")
    before = scenario.read_bytes()
    res = runner.invoke(app, ["run", str(scenario), "--out", str(scenario), "--force"])
    assert res.exit_code == 2 and "a regular file" in res.output, res.output
    assert scenario.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper.toml"]


@pytest.mark.slow
def test_force_replaces_a_non_empty_folder_without_inputs(tmp_path):
    scenario = _short_scenario(tmp_path / "s.toml")
    folder = tmp_path / "old"
    folder.mkdir()
    (folder / "scratch.txt").write_text("x")
    res = runner.invoke(app, ["run", str(scenario), "--out", str(folder), "--force", "--controller", "AC"])
    assert res.exit_code == 0, res.output
    assert not (folder / "scratch.txt").exists() and (folder / "AC.csv").is_file()
    assert is_stewart_output(folder)


@pytest.mark.slow
def test_a_previous_output_is_replaced_but_not_once_a_user_adds_a_file_to_it(tmp_path):
    scenario = _short_scenario(tmp_path / "s.toml")
    out = tmp_path / "out"
    for _ in range(2):
        res = runner.invoke(app, ["run", str(scenario), "--out", str(out), "--controller", "AC", "--figure"])
        assert res.exit_code == 0, res.output
    marker = json.loads((out / MARKER).read_text())
    assert marker["tool"] == "stewart" and set(marker["files"]) == {"AC.csv", "summary.json", "runs.png"}
    (out / "my-analysis.ipynb").write_text("{}")
    res = runner.invoke(app, ["run", str(scenario), "--out", str(out), "--controller", "AC"])
    assert res.exit_code == 2 and "my-analysis.ipynb" in res.output, res.output
    assert (out / "my-analysis.ipynb").read_text() == "{}"
    # an edited result file is not what stewart wrote either
    (out / "my-analysis.ipynb").unlink()
    with open(out / "AC.csv", "a") as fh:
        fh.write("# my note\n")
    res = runner.invoke(app, ["run", str(scenario), "--out", str(out), "--controller", "AC"])
    assert res.exit_code == 2 and "AC.csv" in res.output, res.output
    assert (out / "AC.csv").read_text().endswith("# my note\n")


def test_out_dot_and_the_current_folder_are_refused(tmp_path, monkeypatch):
    scenario = _short_scenario(tmp_path / "s.toml")
    work = tmp_path / "work"
    work.mkdir()
    (work / "data.csv").write_text("1,2\n")
    monkeypatch.chdir(work)
    for out in (".", str(work), "..", str(tmp_path)):
        for extra in ([], ["--force"]):
            res = runner.invoke(app, ["run", str(scenario), "--out", out, *extra])
            assert res.exit_code == 2, (out, res.output)
            assert (work / "data.csv").read_text() == "1,2\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml", "work"]


@pytest.mark.parametrize("kind", ["file", "fifo", "device", "folder", "symlink"])
def test_save_never_replaces_without_force_nor_a_non_file_with_it(tmp_path, kind):
    target = tmp_path / "plant.toml"
    if kind == "file":
        target.write_text("mine")
    elif kind == "fifo":
        os.mkfifo(target)
    elif kind == "device":
        os.mknod(target, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    elif kind == "folder":
        target.mkdir()
    else:
        (tmp_path / "real.toml").write_text("mine")
        target.symlink_to("real.toml")
    before = _snapshot(tmp_path)
    forces = [[]] if kind == "file" else [[], ["--force"]]
    for extra in forces:
        res = runner.invoke(app, ["model", "mathworks", "--save", str(target), *extra])
        assert res.exit_code == 2 and str(target) in res.output, res.output
        assert _snapshot(tmp_path) == before


def test_save_with_force_replaces_a_regular_file_and_a_missing_parent_is_a_clean_error(tmp_path):
    target = tmp_path / "plant.toml"
    target.write_text("old")
    res = runner.invoke(app, ["model", "liu-6-3", "--save", str(target), "--force"])
    assert res.exit_code == 0, res.output
    assert 'name = "liu-6-3"' in target.read_text()
    res = runner.invoke(app, ["model", "liu-6-3", "--save", str(tmp_path / "no" / "such" / "plant.toml")])
    assert res.exit_code == 2 and "does not exist" in res.output, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.toml"]


def test_output_folder_gets_the_umask_mode(tmp_path):
    scenario = _short_scenario(tmp_path / "s.toml")
    old = os.umask(0o022)
    try:
        res = runner.invoke(app, ["run", str(scenario), "--out", str(tmp_path / "out"), "--controller", "AC"])
    finally:
        os.umask(old)
    assert res.exit_code == 0, res.output
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o755


@pytest.mark.slow
def test_mat_files_are_byte_stable(tmp_path):
    scenario = _short_scenario(tmp_path / "s.toml")
    blobs = []
    for out in ("a", "b"):
        res = runner.invoke(app, ["run", str(scenario), "--out", str(tmp_path / out), "--format", "mat",
                                  "--controller", "AC"])
        assert res.exit_code == 0, res.output
        blobs.append((tmp_path / out / "AC.mat").read_bytes())
        if out == "a":
            import time
            time.sleep(1.1)  # scipy's header has a one-second clock in it
    assert blobs[0] == blobs[1]
    from scipy.io import loadmat
    assert loadmat(tmp_path / "a" / "AC.mat")["t"].shape[1] == 1


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS])
def test_disk_full_or_read_only_is_a_clean_exit_2_with_nothing_left(tmp_path, monkeypatch, code):
    import stewart.report.runner as runner_mod
    scenario = _short_scenario(tmp_path / "s.toml")

    def failing_write(*args, **kwargs):
        raise OSError(code, os.strerror(code))
    monkeypatch.setattr(runner_mod, "write_table", failing_write)
    res = runner.invoke(app, ["run", str(scenario), "--out", str(tmp_path / "deep" / "out"), "--controller", "AC"])
    assert res.exit_code == 2, res.output
    assert os.strerror(code) in res.output and "Traceback" not in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # not even the parent folder stays


def test_atomic_output_dir_leaves_the_old_output_when_the_body_fails(tmp_path):
    out = tmp_path / "out"
    with atomic_output_dir(out) as tmp:
        (tmp / "a.txt").write_text("first")
    with pytest.raises(RuntimeError), atomic_output_dir(out) as tmp:
        (tmp / "a.txt").write_text("second")
        raise RuntimeError("boom")
    assert (out / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    with pytest.raises(OutputError):
        with atomic_output_dir(tmp_path / "out" / "a.txt"):
            pass


@pytest.mark.slow
def test_concurrent_writers_to_one_out_all_succeed_and_leave_a_whole_folder(tmp_path):
    """Writers that finish at the same moment: each swap waits for the other's (a lock on the
    parent folder), so none fails with "Directory not empty" and the folder is always whole."""
    import threading
    out = tmp_path / "out"
    errors = []

    def writer(barrier, tag):
        try:
            with atomic_output_dir(out) as tmp:
                for i in range(20):
                    (tmp / f"f{i}.txt").write_text(tag)
                barrier.wait()  # both bodies end together, then both swap
        except Exception as err:  # noqa: BLE001 (collected and asserted below)
            errors.append(err)
    for round_ in range(30):
        barrier = threading.Barrier(2)
        threads = [threading.Thread(target=writer, args=(barrier, f"{round_}-{k}")) for k in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert not errors, errors
        tags = {p.read_text() for p in out.glob("f*.txt")}
        assert len(tags) == 1 and len(list(out.glob("f*.txt"))) == 20  # one writer's folder, whole
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
