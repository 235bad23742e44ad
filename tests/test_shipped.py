"""The shipped scenarios and campaigns: their list, the rule that turns an argument into a file, the
loaders and commands that take a name, and `stewart list`. (The wheel itself: test_packaging.py.)"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import stewart._internal.shipped as shipped_mod
from stewart._internal.shipped import (
    describe,
    resolve,
    resolve_campaign,
    resolve_scenario,
    shipped,
    shipped_dir,
)
from stewart.campaign import load_campaign, load_campaign_spec
from stewart.cli import app
from stewart.errors import ValidationError
from stewart.simulation import load_scenario

runner = CliRunner()
PACKAGE = Path(__file__).resolve().parents[1] / "src" / "stewart"
#: Each shipped file and the first clause of its opening comment, as the files say it.
EXPECTED = {
    ("scenario", "certified"): "Gains designed under the continuous-time certificate for both controllers",
    ("scenario", "cueing"): "A motion simulator for cueing whose tracking can be certified for the loop that runs",
    ("scenario", "demo"): "The MathWorks `mech_stewart_control` demo's motion as a tracking task for the paper's "
                          "controllers",
    ("scenario", "demo-literal"): "The MathWorks `mech_stewart_control` demo as its own files define it, on its own "
                                  "plant",
    ("scenario", "paper"): "The feasible counterpart of the paper's Section 4",
    ("scenario", "paper-literal"): "Exactly Section 4 and Table 1 of the paper, with errata 5 and 8 applied",
    ("scenario", "paper-planned"): "`paper`'s plant, start and set point, reached by a planned 4 s move",
    ("scenario", "simulator"): "A motion simulator of its own tracking a heave and a pitch at 1 kHz under 20 kN",
    ("campaign", "gains"): "Gain sweep on the `paper` scenario",
    ("campaign", "payload"): "Payload robustness, the platform's true mass swept from 900 kg to 1700 kg",
}


def test_the_list_is_every_toml_of_the_package_folders_with_its_description():
    items = shipped()
    assert {(s.kind, s.name): s.description for s in items} == EXPECTED
    assert [s.kind for s in items] == ["scenario"] * 8 + ["campaign"] * 2  # scenarios first, each kind by name
    for s in items:
        assert s.path == PACKAGE / f"{s.kind}s" / f"{s.name}.toml" and s.path.is_file()
    assert [s.name for s in shipped("campaign")] == ["gains", "payload"]


def test_the_root_links_lead_to_the_package_folders():
    root = PACKAGE.parents[1]
    for folder in ("scenarios", "campaigns"):
        assert (root / folder).resolve() == (PACKAGE / folder).resolve()


@pytest.mark.parametrize("text, expected", [
    ("# One: two\n# three.\nname = 'x'\n", "One"),
    ("\n\n# A long first\n# sentence; then more\n", "A long first sentence"),
    ("# Ends here.\n", "Ends here"),
    ("# At 0.5 s. Next\n", "At 0.5 s"),  # ". " cuts; a dot inside a number does not
    ("name = 'x'\n# a comment after a key is no description\n", ""),
    ("#\n#   spaced   \n", "spaced"),
])
def test_describe_takes_the_first_clause_of_the_opening_comment(text, expected):
    assert describe(text) == expected


def test_a_bare_name_resolves_to_the_shipped_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing here: the names are the shipped files'
    assert resolve_scenario("paper") == PACKAGE / "scenarios" / "paper.toml"
    assert resolve_scenario("paper-literal") == PACKAGE / "scenarios" / "paper-literal.toml"
    assert resolve_campaign("payload") == PACKAGE / "campaigns" / "payload.toml"
    assert load_scenario("paper").name == "paper" and load_scenario("paper").source.endswith("scenarios/paper.toml")
    assert load_campaign("payload").base_path.resolve() == (PACKAGE / "scenarios" / "paper.toml").resolve()
    assert load_campaign_spec("gains").name == "gains"


def test_an_existing_path_wins_over_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = (PACKAGE / "scenarios" / "paper.toml").read_text().replace('name = "paper"', 'name = "mine"')
    Path("paper").write_text(text)
    assert resolve_scenario("paper") == Path("paper")
    assert load_scenario("paper").name == "mine"
    Path("paper").unlink()
    Path("paper").mkdir()  # whatever is there is the user's: the loader says why it is no scenario
    assert resolve_scenario("paper") == Path("paper")
    with pytest.raises(ValidationError, match="this is a folder"):
        load_scenario("paper")


@pytest.mark.parametrize("value, hint", [("papr", "paper"), ("scenarios/paper.toml", "paper"),
                                         ("paper.toml", "paper"), ("nothing-like-it", None), ("", None),
                                         ("x" * 5000, None)])
def test_anything_else_names_the_argument_the_value_and_the_names(tmp_path, monkeypatch, value, hint):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValidationError) as err:
        resolve(value, "scenario", "SCENARIO")
    assert err.value.field == "SCENARIO" and err.value.value == value
    message = str(err.value)
    assert "certified, cueing, demo, demo-literal, paper, paper-literal, paper-planned, simulator" in message
    assert "stewart list" in message
    assert (f"did you mean {hint!r}?" in message) if hint else "did you mean" not in message
    with pytest.raises(ValidationError, match="gains, payload.*did you mean 'payload'"):
        load_campaign("paylod")
    with pytest.raises(ValidationError) as err:
        load_scenario("nowhere.toml")  # the Python API's field is the path, as for a missing file before
    assert err.value.field == "path" and "an existing scenario file" in str(err.value)


@pytest.mark.slow  # a few seconds: the quick subset keeps the resolver's and check's other tests
def test_commands_take_a_shipped_name_and_refuse_an_unknown_one_with_exit_2(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["check", "paper-literal", "--samples", "20"])
    assert res.exit_code == 0, res.output
    assert "paper-literal" in res.output
    for args, word in ((["run", "papr", "--out", "o"], "SCENARIO = 'papr'"),
                       (["check", "paper-literl"], "did you mean 'paper-literal'?"),
                       (["certify", "certifed"], "did you mean 'certified'?"),
                       (["design", "demo-lit", "--controller", "TCAC", "--out", "o"], "did you mean 'demo-literal'?"),
                       (["sweep", "paylod", "--out", "o"], "CAMPAIGN = 'paylod'")):
        res = runner.invoke(app, args)
        assert res.exit_code == 2 and word in res.output, (args, res.output)
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_no_output_replaces_the_shipped_folder_given_by_name(tmp_path, monkeypatch):
    """The output checks get the resolved file: --out on the folder that holds it is refused, even with --force."""
    folder = tmp_path / "scenarios"
    shutil.copytree(PACKAGE / "scenarios", folder)
    real = shipped_mod.shipped_dir
    monkeypatch.setattr(shipped_mod, "shipped_dir", lambda kind: folder if kind == "scenario" else real(kind))
    before = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}  # platforms/ too
    for args in (["run", "paper", "--out", str(folder), "--force"],
                 ["design", "certified", "--controller", "TCAC", "--out", str(folder), "--force", "--trials", "1"]):
        res = runner.invoke(app, args)
        assert res.exit_code == 2 and f"holds the input {folder}" in res.output, (args, res.output)
    assert {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()} == before


def test_stewart_list_prints_every_name_with_its_description():
    res = runner.invoke(app, ["list"], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    assert "scenarios (8)" in res.output and "campaigns (2)" in res.output
    for (_, name), text in EXPECTED.items():
        assert any(line.split(None, 1) == [name, text] for line in res.output.splitlines()), name
    res = runner.invoke(app, ["list", "--paths"], env={"COLUMNS": "400"})
    assert str(PACKAGE / "campaigns" / "payload.toml") in res.output


def test_help_says_a_shipped_name_will_do():
    for cmd in ("run", "check", "certify", "design", "sweep"):
        res = runner.invoke(app, [cmd, "--help"], env={"COLUMNS": "200"})
        assert "or shipped name (stewart list)" in " ".join(res.output.split()), cmd


@pytest.mark.subprocess
def test_the_list_modules_import_no_numerical_library():
    code = ("import sys, stewart\nbefore = set(sys.modules)\nimport stewart.cli.list_shipped, stewart._internal.shipped\n"
            "print(sorted(m for m in set(sys.modules) - before if m.split('.')[0] in ('numpy', 'scipy', 'numba')))")
    res = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "[]", res.stdout + res.stderr


def test_a_campaign_base_may_be_a_shipped_name_and_a_file_beside_it_wins(tmp_path):
    """`base = "paper"` with no such file beside the campaign is the shipped paper.toml; a file of
    that name beside the campaign is used instead; an unknown name names `base` and the shipped names."""
    text = 'base = "{base}"\ncontrollers = ["TCAC"]\n[set]\n"task.duration" = 0.1\n'
    (tmp_path / "c.toml").write_text(text.format(base="paper"))
    campaign = load_campaign(tmp_path / "c.toml")
    assert campaign.base_path.resolve() == (shipped_dir("scenario") / "paper.toml").resolve()
    own = tmp_path / "paper"  # a local file named exactly as written wins, as on the command line
    own.write_text((shipped_dir("scenario") / "paper.toml").read_text().replace('name = "paper"', 'name = "mine"'))
    assert load_campaign(tmp_path / "c.toml").base_path == own
    (tmp_path / "d.toml").write_text(text.format(base="papr"))
    with pytest.raises(ValidationError) as err:
        load_campaign(tmp_path / "d.toml")
    assert err.value.field == "base" and "paper-literal" in err.value.allowed and "did you mean 'paper'" in str(err.value)
