"""Campaign reliability: exact run ids, refused tolerances and numbers, nothing written on a
refusal, --out that is not a folder, disk errors, unreachable schedulers, corrupt part files and
--repair, a pool worker that dies, orphaned workers, and a generated suite of malformed campaigns."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from stewart.campaign import load_campaign, read_runs, run_campaign
from stewart.campaign.expand import canonical_json, expand
from stewart.cli import app
from stewart.errors import ValidationError

ROOT = Path(__file__).parents[1]
PAPER = (ROOT / "scenarios" / "paper.toml").as_posix()
SHORT = """
[set]
"task.duration" = {T}
"disturbance.0.start" = {D}
"disturbance.0.stop" = {D2}
"""


def _campaign(folder: Path, body: str, T: float = 0.05, name: str = "c.toml", base: str = PAPER) -> Path:
    """A campaign on `paper` shortened to T seconds (the impulse at T / 2): top-level keys, then axes."""
    path = folder / name
    path.write_text(f'base = "{base}"\n' + body + SHORT.format(T=T, D=T / 2, D2=T / 2 + 0.01))
    return path


def _sweep(*args: str):
    return CliRunner().invoke(app, ["sweep", *args])


def _error_line(res) -> str:
    """The one line of a refusal: exit 2, a single non-empty line starting with `error:`."""
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and len(lines) == 1 and lines[0].startswith("error:"), res.output
    return lines[0]


TWO = 'controllers = ["TCAC"]\nbatch_size = 1\n[[axis]]\npath = "plant.actual.m_top"\nvalues = [1000.0, 1100.0]\n'


# --- 1. run ids keep integers exact ------------------------------------------------------------------


def test_integer_seeds_beyond_2_53_are_two_runs(tmp_path):
    body = 'controllers = ["TCAC"]\n[[axis]]\npath = "sensor.seed"\nvalues = [9007199254740992, 9007199254740993]\n'
    runs = expand(load_campaign(_campaign(tmp_path, body)))
    assert sorted(r.scenario.seed for r in runs) == [2**53, 2**53 + 1]  # both computed, not one
    assert len({r.run_id for r in runs}) == 2
    # a float and the integer it equals are one value (900 and 900.0 on a float field are one run)
    assert canonical_json({"x": 900}) == canonical_json({"x": 900.0}) == '{"x":900.0}'
    assert canonical_json(2**53 + 1) == "9007199254740993" != canonical_json(float(2**53 + 1))
    assert canonical_json(10**30) != canonical_json(10**30 + 1)


# --- 2. tolerances that would share a column ---------------------------------------------------------


@pytest.mark.parametrize("tols", ["[{translation = 1e-3, rotation = 1e-3}, {translation = 0.001, rotation = 1e-3}]",
                                  "[{translation = 1e-2, rotation = 1e-3}, {translation = 1.00000001e-2, rotation = 1e-3}]",
                                  '["2%", "1%", "2.0%"]', '["scenario", "scenario"]'])
def test_tolerances_that_share_a_column_are_refused(tmp_path, tols):
    camp = _campaign(tmp_path, f"tolerances = {tols}\n" + TWO)
    out = tmp_path / "out"
    line = _error_line(_sweep(str(camp), "--out", str(out), "--scheduler", "serial"))
    assert "tolerances" in line and "repeat" in line
    assert not out.exists()


# --- 3. a refusal writes nothing ----------------------------------------------------------------------


def test_axis_values_of_two_types_write_nothing(tmp_path):
    # each value is a valid noise (a scalar, a list of six), but they cannot share one column
    body = '[[axis]]\npath = "sensor.noise_q"\nvalues = [1e-4, [0.0, 0.0, 0.0, 0.0, 0.0, 1e-4]]\n'
    out = tmp_path / "out"
    line = _error_line(_sweep(str(_campaign(tmp_path, body)), "--out", str(out)))
    assert "axis[0]" in line and "one type" in line
    assert not out.exists()


@pytest.mark.slow
def test_unreachable_scheduler_fails_fast_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    t0 = time.monotonic()
    with pytest.raises(ValidationError) as err:
        run_campaign(_campaign(tmp_path, TWO), out, scheduler="tcp://127.0.0.1:1", progress=False)
    assert time.monotonic() - t0 < 15  # the 5 s connect timeout, not 30 s
    assert err.value.field == "--scheduler" and "within 5 s" in str(err.value)
    assert not out.exists()


@pytest.mark.slow
def test_tls_options_make_a_security_and_need_tls(tmp_path):
    from distributed.security import Security

    from stewart.campaign.batches import tls_security

    ca, cert = tmp_path / "ca.pem", tmp_path / "me.pem"
    ca.write_text("ca")
    cert.write_text("cert and key")
    sec = tls_security("tls://10.0.0.1:8786", ca, cert)
    assert isinstance(sec, Security) and sec.tls_ca_file == str(ca) and sec.tls_client_cert == str(cert)
    assert sec.require_encryption
    assert tls_security("tcp://10.0.0.1:8786") is None
    camp, out = _campaign(tmp_path, TWO), tmp_path / "out"
    line = _error_line(_sweep(str(camp), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1", "--tls-cert", str(cert)))
    assert "--tls-cert" in line and "tls://" in line
    line = _error_line(
        _sweep(str(camp), "--out", str(out), "--scheduler", "tls://127.0.0.1:1", "--tls-ca-file", str(tmp_path / "missing.pem"))
    )
    assert "--tls-ca-file" in line and "missing.pem" in line
    assert not out.exists()


# --- 4. bad numbers, lax types and names --------------------------------------------------------------


@pytest.mark.parametrize(
    "line, key",
    [
        (f"seed = {10**400}", "seed"),
        ("seed = true", "seed"),
        ('seed = "3"', "seed"),
        ("seed = 3.0", "seed"),
        (f'[[axis]]\npath = "sensor.seed"\nvalues = [{10**400}]', "axis[0].values[0]"),
        ('[[axis]]\npath = "task.q0.0"\ndistribution = "uniform"\nlow = -1e308\nhigh = 1e308\nsamples = 2', "axis[0]"),
        ('[[axis]]\npath = "task.q0.0"\ndistribution = "uniform"\nlow = true\nhigh = 1.0\nsamples = 2', "axis[0].low"),
        ('name = "../../etc/x"', "name"),
        ('name = "[/]"', "name"),
        (f'name = "{"n" * 65}"', "name"),
        (f'[[axis]]\npath = "{"p" * 300}"\nvalues = [1.0]', "axis[0].path"),
    ],
)
def test_bad_numbers_types_and_names_are_refused(tmp_path, line, key):
    camp = tmp_path / "c.toml"
    camp.write_text(f'base = "{PAPER}"\n' + line + "\n")
    out = tmp_path / "out"
    shown = _error_line(_sweep(str(camp), "--out", str(out)))
    assert f" {key} = " in shown
    if "[/]" in line:
        assert "'[/]'" in shown  # printed, not parsed as markup
    assert not out.exists() and sorted(os.listdir(tmp_path)) == ["c.toml"]


def test_unsafe_controller_name_in_the_base_is_refused(tmp_path):
    base = tmp_path / "base.toml"
    base.write_text(Path(PAPER).read_text().replace('name = "AC"', 'name = "../AC"'))
    out = tmp_path / "out"
    line = _error_line(_sweep(str(_campaign(tmp_path, "", base=base.as_posix())), "--out", str(out)))
    assert "controller[1].name" in line and "../AC" in line
    assert not out.exists()


# --- 5. --out that is not a folder, the marker, read-only and full disks ------------------------------


@pytest.mark.parametrize("kind", ["file", "fifo", "device"])
def test_out_that_is_not_a_folder_is_refused_untouched(tmp_path, kind):
    camp = _campaign(tmp_path, TWO)
    if kind == "device":
        out = Path("/dev/null")
    else:
        out = tmp_path / "out"
        if kind == "file":
            out.write_text("my notes\n")
        else:
            os.mkfifo(out)
    before = out.stat()
    line = _error_line(_sweep(str(camp), "--out", str(out), "--scheduler", "serial"))
    assert "--out" in line and {"file": "a regular file", "fifo": "a FIFO", "device": "a character device"}[kind] in line
    after = out.stat()
    assert (after.st_mode, after.st_size, after.st_mtime_ns) == (before.st_mode, before.st_size, before.st_mtime_ns)
    if kind == "file":
        assert out.read_text() == "my notes\n"


def test_marker_is_written_and_a_read_only_or_full_disk_is_a_clean_error(tmp_path, monkeypatch):
    camp = _campaign(tmp_path, TWO)
    ok = tmp_path / "ok"
    run_campaign(camp, ok, scheduler="serial", progress=False)
    marker = json.loads((ok / ".stewart-output").read_text())
    assert marker["tool"] == "stewart" and marker["kind"] == "campaign" and marker["version"]

    real_mkdir = Path.mkdir

    def read_only(self, *a, **k):
        if self.name == "ro":
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))
        return real_mkdir(self, *a, **k)

    monkeypatch.setattr(Path, "mkdir", read_only)
    line = _error_line(_sweep(str(camp), "--out", str(tmp_path / "ro"), "--scheduler", "serial"))
    assert "--out" in line and "Read-only file system" in line
    monkeypatch.undo()

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, "write_text", full)  # the manifest cannot be written: the new folder goes
    line = _error_line(_sweep(str(camp), "--out", str(tmp_path / "full"), "--scheduler", "serial"))
    assert "No space left on device" in line and not (tmp_path / "full").exists()
    monkeypatch.undo()

    import pyarrow.parquet

    monkeypatch.setattr(pyarrow.parquet, "write_table", lambda *a, **k: full(None))  # a part cannot be written
    line = _error_line(_sweep(str(camp), "--out", str(tmp_path / "part"), "--scheduler", "serial", "--no-progress"))
    assert "No space left on device" in line
    assert not [p for p in (tmp_path / "part" / "runs").iterdir()]  # no half-written part left behind


# --- 7. corrupt part files and --repair -----------------------------------------------------------------


@pytest.mark.slow
def test_corrupt_part_is_named_and_repair_sets_it_aside(tmp_path):
    camp, out = _campaign(tmp_path, TWO), tmp_path / "out"
    run_campaign(camp, out, scheduler="serial", progress=False)
    parts = sorted((out / "runs").glob("part-*.parquet"))
    assert len(parts) == 2
    whole = read_runs(out)
    parts[0].write_bytes(b"")  # empty
    parts[1].write_bytes(parts[1].read_bytes()[:40])  # truncated
    for args in ([str(camp), "--out", str(out), "--scheduler", "serial"], ["--summary", str(out)]):
        line = _error_line(_sweep(*args))
        assert parts[0].name in line and "--repair" in line
    res = _sweep(str(camp), "--out", str(out), "--scheduler", "serial", "--no-progress", "--repair")
    assert res.exit_code == 0, res.output
    assert "2 computed" in res.output
    aside = sorted(p.name for p in (out / "corrupt").iterdir())
    assert aside == [p.name for p in parts]  # kept under their names, never deleted
    assert (out / "corrupt" / parts[0].name).stat().st_size == 0
    again = read_runs(out)
    assert again.drop_columns(["message"]).equals(whole.drop_columns(["message"]))
    assert _sweep("--summary", str(out)).exit_code == 0
    # --summary --repair sets a damaged part aside too (a second file of one name gets a suffix)
    damaged = sorted((out / "runs").glob("part-*.parquet"))[-1]
    damaged.write_bytes(b"PAR1 not really")
    res = _sweep("--summary", str(out), "--repair")
    assert res.exit_code == 0, res.output
    assert "set aside" in res.output and "1 runs of 2" in res.output
    assert (out / "corrupt" / damaged.name).exists() or (out / "corrupt" / f"{damaged.name}.1").exists()
    assert len(list((out / "corrupt").iterdir())) == 3


# --- 8. a pool worker that dies --------------------------------------------------------------------

KILLER = '''
import os

from stewart.campaign.execute import run_batch


def run_batch_or_die(runs, keep, tolerances):
    """The pool's task, except that a run with m_top = 1234.5 ends its worker process at once."""
    if any(r.params.get("plant.actual.m_top") == 1234.5 for r in runs):
        os._exit(7)
    return run_batch(runs, keep, tolerances)
'''


@pytest.mark.slow
def test_a_dying_worker_is_retried_then_recorded_and_the_sweep_ends(tmp_path, monkeypatch):
    plugin = tmp_path / "plugin"
    plugin.mkdir()
    (plugin / "stewart_test_killer.py").write_text(KILLER)
    monkeypatch.syspath_prepend(str(plugin))  # spawned workers receive this sys.path
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(plugin), os.environ.get("PYTHONPATH", "")]))
    import stewart_test_killer

    from stewart.campaign import batches as runner

    monkeypatch.setattr(runner, "run_batch", stewart_test_killer.run_batch_or_die)
    body = (
        'controllers = ["TCAC"]\nbatch_size = 1\n'
        '[[axis]]\npath = "plant.actual.m_top"\nvalues = [1000.0, 1234.5, 1100.0, 1200.0]\n'
    )
    res = run_campaign(_campaign(tmp_path, body), tmp_path / "out", workers=1, progress=False)
    assert res["computed"] == 4
    rows = {r["plant.actual.m_top"]: r for r in read_runs(tmp_path / "out").to_pylist()}
    assert rows[1234.5]["status"] == "error" and "worker process died" in rows[1234.5]["message"]
    assert all(rows[m]["status"] == "completed" for m in (1000.0, 1100.0, 1200.0))
    journal = [json.loads(x) for x in (tmp_path / "out" / "journal.jsonl").read_text().splitlines()]
    assert sum(e["event"] == "pool_broken" for e in journal) == 2  # once with others, once alone


# --- 9. no orphans after SIGKILL ----------------------------------------------------------------------


def _marked(mark: str) -> list[int]:
    """Live (not zombie) processes whose environment holds `mark`."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if mark.encode() in (d / "environ").read_bytes() and (d / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z":
                pids.append(int(d.name))
        except OSError:
            continue
    return pids


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


@pytest.mark.slow
# Two pool workers: CPython's pool spawns them one per submitted job, so the second is told to the
# watchdog after the first. One Dask worker: a LocalCluster starts its workers together, and every
# orphan of the kill imports the whole stack before it notices (seconds of CPU each).
@pytest.mark.parametrize("scheduler, workers", [("processes", 2), ("local:1", 1)], ids=["processes", "local"])
@pytest.mark.subprocess
def test_sigkill_right_after_start_leaves_no_worker(tmp_path, scheduler, workers):
    camp = _campaign(tmp_path, TWO.replace("[1000.0, 1100.0]", "[1000.0, 1100.0, 1200.0, 1300.0]"), T=1.0)
    mark = f"STEWART_TEST_MARK={uuid.uuid4().hex}"
    env = dict(os.environ, STEWART_TEST_MARK=mark.split("=")[1])
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "stewart.cli",
            "sweep",
            str(camp),
            "--out",
            str(tmp_path / "out"),
            "--workers",
            str(workers),
            "--scheduler",
            scheduler,
            "--no-progress",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers = []
    try:
        deadline = time.monotonic() + 60
        while not workers:  # kill as soon as a worker exists: it is still importing
            assert proc.poll() is None and time.monotonic() < deadline, "no worker started"
            workers = [p for p in _marked(mark) if p != proc.pid and b"spawn_main" in _cmdline(p)]
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        # pool workers are given the sweep's pid and end at once; a Dask worker ends when its
        # start-up imports are done and distributed's own parent watch runs (seconds, on a busy machine)
        deadline = time.monotonic() + (10 if scheduler == "processes" else 30)
        while _marked(mark) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = _marked(mark)
    finally:
        if proc.poll() is None:
            proc.kill()
    for pid in left:  # clean up before failing
        os.kill(pid, signal.SIGKILL)
    assert not left, f"workers outlived the killed sweep: {left}"


# --- acceptance: generated malformed campaigns --------------------------------------------------------

COUNTS: dict[str, int] = {}
VALID = {"seed": "0", "keep": '"none"', "tolerances": '["2%", {translation = 1e-3, rotation = 1e-3}]'}
GRID = '[[axis]]\npath = "plant.actual.m_top"\nvalues = [1000.0, 1100.0]\n'
RAND = '[[axis]]\npath = "task.q0.0"\ndistribution = "uniform"\nlow = 0.5\nhigh = 0.7\nsamples = 2\n'
HUGE = str(10**400)


def _case(top: str = "", axes: str = GRID, base: str | None = PAPER, files: dict | None = None, short: bool = True):
    """(campaign text, extra input files) of a campaign: top-level lines, then axes, then [set]."""
    text = (
        top
        + ("" if base is None else f'\nbase = "{base}"\n')
        + "\n"
        + axes
        + (SHORT.format(T=0.05, D=0.02, D2=0.03) if short else "")
    )
    return text, files or {}


_words = st.sampled_from(["seed", "samples", "keep", "batch_size", "tolerances", "controllers", "name", "base"])


@st.composite
def typos(draw):
    kind = draw(st.integers(0, 4))
    if kind == 0:  # a top-level key misspelled
        word = draw(_words)
        i = draw(st.integers(0, len(word) - 1))
        typo = word[:i] + draw(st.sampled_from("xqz")) + word[i + 1 :]
        return _case(f"{typo} = 1\n"), typo
    if kind == 1:  # an axis key misspelled
        typo = draw(st.sampled_from(["vales", "value", "pth", "Path", "distribtion", "sample", "hi", "lo"]))
        return _case(axes=f'[[axis]]\npath = "task.q0.0"\n{typo} = [0.5]\nvalues = [0.6]\n'), typo
    if kind == 2:  # a scenario path misspelled
        path = draw(
            st.sampled_from(
                ["plant.actual.m_tpo", "task.q00.1", "controller.TCAC.LP9", "sensor.noise", "plant.actul.m_top", "task.durration"]
            )
        )
        return _case(axes=f'[[axis]]\npath = "{path}"\nvalues = [1.0]\n'), "axis[0].path"
    if kind == 3:  # an enumerated value misspelled
        word, key = draw(
            st.sampled_from([("failde", "keep"), ("All", "keep"), ("unifrom", "distribution"), ("gauss", "distribution")])
        )
        if key == "keep":
            return _case(f'keep = "{word}"\n'), "keep"
        return _case(axes=f'[[axis]]\npath = "task.q0.0"\ndistribution = "{word}"\nsamples = 2\n'), "distribution"
    path = draw(st.sampled_from(["task.duratoin", "sensor.sed", "plant.actual.mtop"]))
    return (f'base = "{PAPER}"\n[set]\n"{path}" = 1.0\n', {}), "set"


@st.composite
def missing_keys(draw):
    kind = draw(st.integers(0, 4))
    if kind == 0:
        return _case(base=None), "base"
    if kind == 1:
        return _case(axes='[[axis]]\nvalues = [1.0]\n'), "axis[0].path"
    if kind == 2:
        which = draw(st.sampled_from(["low", "high"]))
        axis = RAND.replace(f"{which} = {'0.5' if which == 'low' else '0.7'}\n", "")
        return _case(axes=axis), "axis[0]"
    if kind == 3:
        return _case(axes=RAND.replace("samples = 2\n", "")), "axis[0].samples"
    return _case(axes='[[axis]]\npath = "task.q0.0"\n'), "axis[0]"


@st.composite
def bad_numbers(draw):
    big = draw(st.sampled_from([HUGE, "1e400", "-1e400", "nan", "inf", str(2**64), str(-(2**63) - 1)]))
    kind = draw(st.integers(0, 6))
    if kind == 0:
        return _case(f"seed = {big}\n" if big in (HUGE, str(2**64)) else f"seed = {draw(st.sampled_from(['-1', big]))}\n"), "seed"
    if kind == 1:
        return _case(axes=f'[[axis]]\npath = "sensor.seed"\nvalues = [3, {big}]\n'), "axis[0].values[1]"
    if kind == 2:
        lo = draw(st.sampled_from(["-1e308", "-1.7e308", "-9e307"]))
        hi = draw(st.sampled_from(["1e308", "1.7e308", "9e307"]))  # high - low overflows
        return _case(axes=RAND.replace("low = 0.5", f"low = {lo}").replace("high = 0.7", f"high = {hi}")), "axis[0]"
    if kind == 3:
        std = draw(st.sampled_from(["1e307", "1e308", "1.7e308"]))
        axis = f'[[axis]]\npath = "task.q0.0"\ndistribution = "normal"\nmean = 0.6\nstd = {std}\nsamples = 2\n'
        return _case(axes=axis), "axis[0]"
    if kind == 4:
        key = draw(st.sampled_from(["samples", "batch_size"]))
        return _case(f"{key} = {draw(st.sampled_from([HUGE, '0', '-3', str(2**64)]))}\n"), key
    if kind == 5:
        bad = draw(st.sampled_from(['1e400', '-1e-3', '0.0', 'nan', HUGE]))
        return _case(f'tolerances = ["2%", {{translation = 1e-3, rotation = {bad}}}]\n'), "tolerances[1].rotation"
    return _case(
        axes=f'[[axis]]\npath = "plant.actual.m_top"\nvalues = [1000.0, {draw(st.sampled_from(["-5.0", "0.0"]))}]\n'
    ), "m_top"


@st.composite
def lax_types(draw):
    key, value, shown = draw(
        st.sampled_from(
            [
                ("seed", "true", "seed"),
                ("seed", '"3"', "seed"),
                ("seed", "3.0", "seed"),
                ("seed", "[1]", "seed"),
                ("samples", "true", "samples"),
                ("samples", "2.0", "samples"),
                ("batch_size", '"4"', "batch_size"),
                ("batch_size", "1.5", "batch_size"),
                ("tolerances", '["1e-3"]', "tolerances[0]"),
                ("tolerances", "[true]", "tolerances[0]"),
                ("tolerances", "1e-3", "tolerances"),
                ("keep", "1", "keep"),
                ("controllers", '"TCAC"', "controllers"),
                ("controllers", "[1]", "controllers[0]"),
                ("name", "7", "name"),
                ("set", "3", "set"),
                ("base", "1", "base"),
                ("axis", "1", "axis"),
            ]
        )
    )
    if key in ("set", "axis"):
        return _case(f"{key} = {value}\n", axes="", short=False), shown
    if key == "base":
        return _case(f"base = {value}\n", base=None), shown
    return _case(f"{key} = {value}\n"), shown


@st.composite
def axis_lax_types(draw):
    key, value = draw(
        st.sampled_from(
            [("low", "true"), ("low", '"0.5"'), ("high", '"1"'), ("samples", "true"), ("samples", "2.5"), ("low", "[0.5]")]
        )
    )
    axis = RAND.replace(f"{key} = ", f"{key}_old = ") + f"{key} = {value}\n"
    axis = "\n".join(line for line in axis.splitlines() if not line.startswith(f"{key}_old"))
    return _case(axes=axis + "\n"), f"axis[0].{key}"


_unsafe = st.one_of(
    st.sampled_from(
        [
            "../escape",
            "a/b",
            "/abs",
            "[/]",
            "[bold red]x[/]",
            "",
            " x",
            ".hidden",
            "-dash",
            "a b",
            "caf\u00e9",
            "x" * 65,
            "..",
            "a\\b",
            "tab\there",
            "new\nline",
        ]
    ),
    st.text(alphabet="/[]\\ .:*?<>|", min_size=1, max_size=8),
)


@st.composite
def bad_names(draw):
    name = draw(_unsafe)
    where = draw(st.integers(0, 2))
    esc = json.dumps(name)[1:-1]  # a JSON string is a TOML basic string
    if where == 0:
        return _case(f'name = "{esc}"\n'), "name"
    if where == 1:
        return _case(f'controllers = ["TCAC", "{esc}"]\n'), "controllers[1]"
    text = Path(PAPER).read_text().replace('name = "TCAC"', f'name = "{esc}"')
    text = text.replace('"TCAC"', f'"{esc}"')  # keep the base self-consistent but for the unsafe name
    return _case('controllers = ["AC"]\n', axes="", base="base.toml", files={"base.toml": text}), "controller[0].name"


@st.composite
def bad_paths(draw):
    kind = draw(st.integers(0, 4))
    if kind == 0:
        base = draw(st.sampled_from(["", "missing.toml", "../" * 40 + "x.toml", "/dev/null", "/proc", "sub/"]))
        return _case(base=base), "base"
    if kind == 1:
        path = draw(
            st.sampled_from(
                [
                    "",
                    "plant..m_top",
                    ".task.q0",
                    "task.q0.",
                    "task.q0.99",
                    "task.q0.-1",
                    "controller.PID.KP",
                    "/etc/passwd",
                    "../../x",
                    "p" * 300,
                    "[/].x",
                ]
            )
        )
        return _case(axes=f'[[axis]]\npath = "{path}"\nvalues = [1.0]\n'), "axis[0].path"
    if kind == 2:
        return _case('controllers = ["TCAC"]\n', axes='[[axis]]\npath = "controller.AC.LP"\nvalues = [1e5]\n'), "axis[0].path"
    if kind == 3:
        return _case(axes='[[axis]]\npath = "disturbance.5.start"\nvalues = [0.01]\n'), "axis[0].path"
    name = draw(st.sampled_from(["a" * 5000, "x/" * 100]))
    return _case(base=name), "base"


@st.composite
def overlapping_axes(draw):
    a, b = draw(
        st.sampled_from(
            [
                ("task.q0", "task.q0.1"),
                ("task.q0.1", "task.q0.1"),
                ("controller.TCAC", "controller.TCAC.LP2"),
                ("plant.actual.m_top", "plant.actual.m_top"),
                ("plant.actual", "plant.actual.m_top"),
            ]
        )
    )
    if draw(st.booleans()):
        return _case(axes=f'[[axis]]\npath = "{a}"\nvalues = [1.0]\n[[axis]]\npath = "{b}"\nvalues = [2.0]\n'), "axis[1].path"
    # an axis on a field that [set] also sets
    return _case(axes='[[axis]]\npath = "task.duration"\nvalues = [0.04]\n'), "set.task.duration"


@st.composite
def duplicate_tolerances(draw):
    m = draw(st.integers(1, 999))
    e = draw(st.integers(-8, -1))
    t = m * 10.0**e
    twin = draw(st.sampled_from([repr(t), f"{t:.3e}", f"{t * (1 + 1e-12)!r}", f"{t:.10f}" if e > -6 else repr(t)]))
    others = draw(st.lists(st.sampled_from(["0.5", "0.25"]), max_size=2, unique=True))
    items = [f"{{translation = {x}, rotation = 0.5}}" for x in (repr(t), *others, twin)]
    return _case(f"tolerances = [{', '.join(items)}]\n"), "tolerances"


@st.composite
def unreadable_bases(draw):
    kind = draw(st.integers(0, 3))
    if kind == 0:
        blob = draw(st.binary(min_size=1, max_size=64))
        return _case(base="base.toml", files={"base.toml": b"\xff\xfe\x00" + blob}), "base"
    if kind == 1:
        return _case(base="folder.toml", files={"folder.toml": None}), "base"
    if kind == 2:
        return _case(base=draw(st.sampled_from(["gone.toml", "nowhere/paper.toml"]))), "base"
    depth = draw(st.integers(2000, 20000))
    nest = draw(st.sampled_from(["array", "table"]))
    text = (
        ("x = " + "[" * depth + "]" * depth + "\n") if nest == "array" else ("x = " + "{a = " * depth + "1" + "}" * depth + "\n")
    )
    return _case(base="deep.toml", files={"deep.toml": text}), "base"


FAMILIES = {
    "typos": (typos(), 50),
    "missing keys": (missing_keys(), 30),
    "bad numbers": (bad_numbers(), 60),
    "lax types": (lax_types(), 40),
    "lax axis types": (axis_lax_types(), 20),
    "bad names": (bad_names(), 50),
    "bad paths": (bad_paths(), 40),
    "overlapping axes": (overlapping_axes(), 25),
    "duplicate tolerances": (duplicate_tolerances(), 30),
    "unreadable base files": (unreadable_bases(), 35),
}


@st.composite
def _with_context(draw, family):
    """A family's case, with a valid campaign seed in front (when the case sets none) or a comment,
    so that the same fault is tried in more than one file."""
    (text, files), key = draw(family)
    n = draw(st.integers(0, 2**32))
    lead = f"seed = {n}\n" if "seed" not in text.split("[", 1)[0] and draw(st.booleans()) else f"# variant {n}\n"
    return (lead + text, files), key


def _check_refused(family: str, case) -> None:
    (text, files), key = case
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        camp = folder / "c.toml"
        camp.write_text(text)
        for name, content in files.items():
            if content is None:
                (folder / name).mkdir()
            elif isinstance(content, bytes):
                (folder / name).write_bytes(content)
            else:
                (folder / name).write_text(content)
        inputs = sorted(os.listdir(folder))
        out = folder / "out"
        res = _sweep(str(camp), "--out", str(out))
        line = _error_line(res)
        assert key in line, (key, line, text)
        assert not out.exists() and sorted(os.listdir(folder)) == inputs
    COUNTS[family] = COUNTS.get(family, 0) + 1


def _family_test(family: str):
    strategy, n = FAMILIES[family]

    @settings(
        max_examples=n,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )
    @given(case=_with_context(strategy))
    def test(case):
        _check_refused(family, case)

    test.__name__ = f"test_malformed_{family.replace(' ', '_')}"
    return test


for _family in FAMILIES:
    globals()[f"test_malformed_{_family.replace(' ', '_')}"] = _family_test(_family)


def test_zz_malformed_counts():
    """At least 300 generated malformed campaigns ran (the family tests above run first, in file order)."""
    print("malformed campaigns per family:", json.dumps(COUNTS))
    if len(COUNTS) == len(FAMILIES):
        assert sum(COUNTS.values()) >= 300, COUNTS


@pytest.mark.subprocess
def test_the_watchdog_ignores_the_groups_ctrl_c_and_forgets_pids_of_a_closed_pool():
    """Ctrl-C reaches the whole process group: the forked watchdog must not unwind a second copy of
    the sweep (it did, and the sweep then died of BrokenPipeError), and it must never SIGKILL a pid
    it was told is gone (a reused pid may be anyone's)."""
    import signal as _signal
    import time as _time

    from stewart.campaign.batches import _Reaper

    victim = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        reaper = _Reaper()

        class FakePool:
            _processes = {victim.pid: None}

        reaper.watch(FakePool())
        reaper.forget()  # that pool was shut down
        os.kill(reaper.pid, _signal.SIGINT)
        _time.sleep(0.3)
        assert _proc_alive(reaper.pid), "the watchdog died of the group's SIGINT"
        os.kill(reaper.pid, _signal.SIGKILL)  # as if the sweep were gone without saying 'done' ...
        os.waitpid(reaper.pid, 0)
        reaper.close()  # ... and close() copes with a watchdog that is gone
        assert victim.poll() is None  # a forgotten pid is left alone
    finally:
        victim.kill()
        victim.wait()


def _proc_alive(pid):
    from stewart._internal.processes import pid_alive

    return pid_alive(pid)


def test_out_below_a_dangling_symlink_is_a_clean_error(tmp_path):
    (tmp_path / "dl").symlink_to(tmp_path / "nowhere")
    res = _sweep(str(_campaign(tmp_path, "")), "--out", str(tmp_path / "dl" / "x"))
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and "error:" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml", "dl"]


def test_summary_repair_refuses_a_folder_that_is_not_a_campaign(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "part-000000.parquet").write_bytes(b"my bytes")
    (tmp_path / ".lock").write_text("a user's file")
    res = _sweep("--summary", str(tmp_path), "--repair")
    assert res.exit_code == 2, res.output
    assert (tmp_path / ".lock").read_text() == "a user's file"
    assert (tmp_path / "runs" / "part-000000.parquet").read_bytes() == b"my bytes"
    assert not (tmp_path / "corrupt").exists()
