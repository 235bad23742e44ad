"""The certificate file (`stewart certify --save FILE`, stewart.certify.record): written, read back, its
numbers those of the certificate computed; refused targets write nothing; a malformed or foreign file
read back names the field; docs/schemas.md lists exactly the model's fields."""

import copy
import hashlib
import json
import os
import typing
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from conftest import CachedCliRunner
from pydantic import BaseModel
from test_data_safety import _snapshot, tree  # noqa: F401 (tree is a fixture)

from stewart.certify import record
from stewart.cli import app
from stewart.errors import ValidationError
from stewart.platform.presets import mathworks
from stewart.platform.toml_file import platform_to_dict
from stewart.report import schema_docs

ROOT = Path(__file__).parents[1]
CERTIFIED = ROOT / "scenarios" / "certified.toml"
runner = CachedCliRunner()


def _strict_json(text: str):
    """json.loads that fails on a NaN or Infinity token (JSON has neither)."""

    def refuse(token):
        raise AssertionError(f"non-JSON token {token} in a certificate")

    return json.loads(text, parse_constant=refuse)


def _no_proof(*args, **kwargs):
    raise AssertionError("a proof ran although the --save target is refused")


def _one_error_line(output: str) -> str:
    lines = [line for line in output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and "Traceback" not in output, output
    return lines[0]


# -- refused targets: nothing written, exit 2, before any proof --------------------------------------


def test_save_targets_stewart_may_not_replace_are_refused_before_any_proof(tree, tmp_path, monkeypatch):  # noqa: F811
    """Every target of the user's tree: the input scenario, a file of theirs (without --force), a
    symlink, a FIFO, a device, folders; a missing parent folder; the platform file the scenario
    reads (through --set): 16 cases."""
    monkeypatch.setattr("stewart.certify.envelope.certify_scenario", _no_proof)
    monkeypatch.chdir(tmp_path)
    (tree / "plat.toml").write_text(tomli_w.dumps(platform_to_dict(mathworks())))
    before = _snapshot(tree)
    scenario = tree / "paper.toml"
    cases = []
    for name in ("paper.toml", "thesis.tex", "link", "fifo", "null", "sub", "."):
        for force in ([], ["--force"]):
            if name == "thesis.tex" and force:
                continue  # --force replaces a regular file that is no input: by design (tested below)
            cases.append((tree / name if name != "." else tree, force))
    cases.append((tree / "no" / "such" / "cert.json", []))
    cases += [(tree / "plat.toml", force) for force in ([], ["--force"])]
    for target, force in cases:
        plant = ["--set", 'plant={file="plat.toml"}'] if target.name == "plat.toml" else []
        res = runner.invoke(app, ["certify", str(scenario), "--controller", "TCAC", *plant, "--save", str(target), *force])
        assert res.exit_code == 2, (target, force, res.output)
        line = _one_error_line(res.output)
        assert "--save" in line and str(target) in line, line
        assert _snapshot(tree) == before, (target, force)
        if target.name == "thesis.tex":
            assert "thesis.tex already exists; give --force to replace it" in line
        if target.name in ("paper.toml", "plat.toml") and force:
            assert "this is the input" in line and "not even with --force" in line
        if target.name in ("sub", "proj", "fifo", "null", "link"):
            assert "which stewart never replaces" in line
        if target.name == "cert.json":
            assert "does not exist" in line
    assert len(cases) == 16
    assert sorted(p.name for p in tmp_path.iterdir()) == ["proj"]


def test_a_refused_scenario_writes_a_certificate_that_proves_nothing_and_force_replaces_a_file(tmp_path):
    target = tmp_path / "cert.json"
    target.write_text("an older certificate of mine")
    args = ["certify", str(CERTIFIED), "--controller", "TCAC", "--set", "actuator.rate_limit=1e5", "--save", str(target)]
    res = runner.invoke(app, args)
    assert res.exit_code == 2 and "cert.json already exists; give --force to replace it" in res.output, res.output
    assert target.read_text() == "an older certificate of mine"
    res = runner.invoke(app, [*args, "--force"])
    assert res.exit_code == 3, res.output  # written, and not certified: the exit code says so
    assert f"wrote {target}" in res.output
    doc = _strict_json(target.read_text())
    assert doc["schema"] == "stewart.certificate/1"
    assert doc["scenario"]["overrides"] == ["actuator.rate_limit=1e5"]
    assert doc["scenario"]["sha256"] == hashlib.sha256(CERTIFIED.read_bytes()).hexdigest()
    (cert,) = doc["certificates"]
    assert cert["kind"] == "envelope" and cert["controller"] == "TCAC" and cert["type"] == "tcac"
    assert cert["verdict"]["certified"] is False and cert["verdict"]["failed_link"] == "assumptions"
    assert cert["covers"]["loop"] is None  # nothing proven: no loop is covered
    assert any("actuator.rate_limit" in text for text in cert["covers"]["not_covered"])
    # nothing proven is written as proven: every bound is null, not 0 and not a number
    assert cert["tube"]["radius"] == [None] * 6 and cert["speed"]["bound"] == [None] * 6
    assert cert["force"]["per_leg"] == [None] * 6 and cert["force"]["overall"] is None
    assert cert["constants"] == {"m_bar": None, "m_low": None, "xi_chi": None}
    assert cert["budget"]["iterations"] == 0 and cert["budget"]["leaves"] is None
    back = record.read_certificate(target)
    assert back.certificates[0].verdict.text == cert["verdict"]["text"]
    assert [p.name for p in tmp_path.iterdir()] == ["cert.json"]  # no temporary file left


def test_box_certificate_records_the_numbers_the_box_proof_printed(tmp_path):
    """One run prints the --box document (--json) and writes the certificate: the same numbers."""
    q = "0.3,0.2,0.6,0.2,0.5,1.0"
    target = tmp_path / "box.json"
    res = runner.invoke(app, ["certify", str(CERTIFIED), "--controller", "AC", "--box", q, q, "--json", "--save", str(target)])
    assert res.exit_code == 0, res.output
    printed = _strict_json(res.output)
    doc = _strict_json(target.read_text())
    (cert,) = doc["certificates"]
    (shown,) = printed["controllers"]
    assert cert["kind"] == "box" and cert["type"] == "ac" and cert["verdict"]["certified"] is True
    assert cert["verdict"]["text"] == shown["verdict"]
    assert cert["force"]["per_leg"] == shown["upper"] and cert["force"]["overall"] == max(shown["upper"])
    assert cert["force"]["bound39"] == shown["upper39"] and cert["force"]["found"] == max(shown["found"])
    assert cert["force"]["limit"] == 5e5 and cert["force"]["overall"] < 5e5
    assert cert["constants"] == {"m_bar": printed["m_bar"], "m_low": printed["m_low"], "xi_chi": None}
    assert cert["region"]["lower"] == cert["region"]["upper"] == [0.3, 0.2, 0.6, 0.2, 0.5, 1.0]
    assert "tube" not in cert  # a box makes no claim about the motion
    assert any("where the motion goes" in text for text in cert["covers"]["not_covered"])
    assert record.read_certificate(target).certificates[0].force.overall == cert["force"]["overall"]


# -- reading back: a malformed or foreign file names the field ---------------------------------------


@pytest.fixture(scope="module")
def refused():
    """The scenario and envelope of a refused certificate, cheap to make: the certified scenario with a rate
    limit (refused at once, at the assumptions link)."""
    from stewart.certify.envelope import certify_scenario
    from stewart.report.overrides import load_with_overrides

    sc = load_with_overrides(CERTIFIED, ["actuator.rate_limit=1e5"])
    return sc, certify_scenario(sc, "TCAC")


@pytest.fixture(scope="module")
def refused_document(refused):
    """A valid document of the refused certificate."""
    sc, env = refused
    return record.certificate_record(sc, [record.envelope_certificate(env, sc)], overrides=["actuator.rate_limit=1e5"])


def _set(path, value):
    def change(doc):
        *head, last = path
        for key in head:
            doc = doc[key]
        if value is KeyError:
            del doc[last]
        else:
            doc[last] = value

    return change


#: A valid ``sampled_data`` record (the numbers of AC's 20 ms, 0.2 ms certificate, rounded).
SAMPLED_DATA = {
    "period": 0.0002,
    "duration": 0.02,
    "periods": 101,
    "acceleration": 694.25,
    "hold_per_period": 0.2645,
    "adaptation_per_period": [0.1406, 0.0398, 0.0665],
    "adaptation_once": [0.694, 0.282, 0.596],
    "adaptation_bound": ["A", "A", "A"],
    "rate": 2557.2,
    "disturbance": 0.0,
    "V0": 181.9,
    "level": 235.1,
    "candidate": 240.9,
    "holds": True,
}


CERT, SAMPLED = ["certificates", 0], "certificates[0].sampled_data"


def _set_sampled(key, value):
    """The document with a ``sampled_data`` record whose ``key`` is ``value`` (KeyError: left out)."""

    def change(doc):
        sampled = dict(SAMPLED_DATA)
        _set([key], value)(sampled)
        doc["certificates"][0]["sampled_data"] = sampled

    return change


# (name, what the file holds: a change of the valid document, or raw bytes, or a kind of path; field named)
MALFORMED = [
    ("another tool's JSON", b'{"scenario": "certified", "envelopes": []}', "schema"),
    ("a JSON list", b"[1, 2]", "schema"),
    ("an empty object", b"{}", "schema"),
    ("a later schema id", _set(["schema"], "stewart.certificate/2"), "schema"),
    ("the schema id as a number", _set(["schema"], 1), "schema"),
    ("not JSON", b'{"schema": ', "json"),
    ("a NaN token", b'{"schema": NaN}', "json"),
    ("an Infinity token", b'{"schema": "stewart.certificate/1", "x": -Infinity}', "json"),
    ("a number past a double", b'{"schema": "stewart.certificate/1", "x": 1e400}', "json"),
    ("not UTF-8", b'{"schema": "\xff"}', "path"),
    ("no certificate", _set(["certificates"], []), "certificates"),
    ("an unknown kind", _set(["certificates", 0, "kind"], "tube"), "certificates[0].kind"),
    ("a bound as text", _set(["certificates", 0, "force", "overall"], "1e5"), "certificates[0].force.overall"),
    ("a verdict as a number", _set(["certificates", 0, "verdict", "certified"], 1), "certificates[0].verdict.certified"),
    ("five legs", _set(["certificates", 0, "force", "per_leg"], [1.0] * 5), "certificates[0].force.per_leg"),
    ("no verdict", _set(["certificates", 0, "verdict"], KeyError), "certificates[0].verdict"),
    ("no limit", _set(["certificates", 0, "force", "limit"], None), "certificates[0].force.limit"),
    ("a digest that is no digest", _set(["scenario", "sha256"], "abc"), "scenario.sha256"),
    ("a link without holds", _set(["certificates", 0, "links", 0, "holds"], KeyError), "certificates[0].links[0].holds"),
    # the fields the sampled-data link added
    ("a sampled level as text", _set_sampled("level", "235.1"), "certificates[0].sampled_data.level"),
    ("no sampled level", _set_sampled("level", KeyError), "certificates[0].sampled_data.level"),
    ("periods as a float", _set_sampled("periods", 101.0), "certificates[0].sampled_data.periods"),
    ("two adaptation shares", _set_sampled("adaptation_per_period", [0.1, 0.2]), f"{SAMPLED}.adaptation_per_period"),
    ("an unknown adaptation bound", _set_sampled("adaptation_bound", ["A", "C", "-"]), f"{SAMPLED}.adaptation_bound[1]"),
    ("sampled holds as a number", _set_sampled("holds", 1), "certificates[0].sampled_data.holds"),
    ("the sampled data as a list", _set(["certificates", 0, "sampled_data"], [235.1]), "certificates[0].sampled_data"),
    ("the largest period as text", _set(["certificates", 0, "largest_period"], "2e-4"), "certificates[0].largest_period"),
    ("the continuous verdict as text", _set([*CERT, "continuous_certified"], "true"), "certificates[0].continuous_certified"),
    ("the duration as a boolean", _set(["certificates", 0, "duration"], True), "certificates[0].duration"),
]


@pytest.mark.parametrize("name, content, field", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_a_malformed_or_foreign_certificate_is_refused_naming_the_field(refused_document, tmp_path, name, content, field):
    path = tmp_path / "cert.json"
    if callable(content):
        doc = copy.deepcopy(refused_document)
        content(doc)
        content = json.dumps(doc).encode()
    path.write_bytes(content)
    with pytest.raises(ValidationError) as err:
        record.read_certificate(path)
    assert err.value.field == field, str(err.value)
    assert err.value.source == str(path) and "\n" not in str(err.value)


@pytest.mark.parametrize("kind", ["folder", "missing", "fifo"])
def test_a_path_that_is_no_certificate_file_is_refused_without_blocking(tmp_path, kind):
    path = tmp_path / "cert.json"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    with pytest.raises(ValidationError) as err:
        record.read_certificate(path)
    assert err.value.field == "path" and str(path) in str(err.value)


def test_the_valid_document_reads_back_whole_and_a_later_field_is_ignored(refused_document, tmp_path):
    path = tmp_path / "cert.json"
    later = copy.deepcopy(refused_document)
    later["certificates"][0]["tube"]["pieces"] = [{"t_start": 0.0, "t_stop": 1.0, "radius": [0.1] * 6}]
    path.write_text(json.dumps(later))
    back = record.read_certificate(path)
    assert back.model_dump(mode="json", by_alias=True) == refused_document


@pytest.mark.parametrize(
    "change, field",
    [
        (_set(["certificates", 0, "force", "limit"], float("inf")), "certificates[0].force.limit"),
        (_set_sampled("period", float("nan")), "certificates[0].sampled_data.period"),
        (_set(["certificates", 0, "duration"], float("inf")), "certificates[0].duration"),
    ],
    ids=["force limit", "sampled period", "duration"],
)
def test_a_record_with_a_non_finite_number_is_never_written(refused_document, tmp_path, change, field):
    doc = copy.deepcopy(refused_document)
    change(doc)
    target = tmp_path / "cert.json"
    with pytest.raises(ValidationError) as err:
        record.write_certificate(target, doc)
    assert err.value.field == field
    assert not target.exists() and list(tmp_path.iterdir()) == []


#: The envelope fields the sampled-data link added within stewart.certificate/1.
ADDED = ("duration", "sampled_data", "largest_period", "period_resolution", "continuous_certified", "assumptions")


def test_a_refused_envelope_records_its_interval_and_no_sampled_data_numbers(refused_document):
    (c,) = refused_document["certificates"]
    assert list(c)[list(c).index("control_period") + 1] == "duration"
    assert c["duration"] == 8.0 and c["tube"]["t_stop"] == 8.0  # the certificate asked for is over [0, duration]
    # nothing computed is written as null, and the continuous-time loop is not claimed either
    assert c["sampled_data"] is None and c["largest_period"] is None and c["period_resolution"] is None
    assert c["continuous_certified"] is False


def test_a_certificate_of_the_continuous_time_loop_alone_holds_for_every_t(refused):
    """An envelope certified without the sampled-data link (what DesignRegion.envelope returns, built here from
    the refused one) claims the continuous-time loop (23), for every t >= 0, and records no sampled-data numbers."""
    from stewart.certify.envelope import CONTINUOUS_LOOP

    sc, env = refused
    continuous = replace(env, certified=True, continuous_certified=True, links=())
    (c,) = record.certificate_record(sc, [record.envelope_certificate(continuous, sc)])["certificates"]
    assert c["verdict"]["certified"] is True and c["covers"]["loop"] == CONTINUOUS_LOOP
    assert c["tube"]["t_stop"] is None and c["duration"] == 8.0  # the tube is for every t, the scenario still lasts 8 s
    assert c["sampled_data"] is None and c["continuous_certified"] is True


def test_a_document_without_the_fields_added_within_the_id_reads_with_them_null(refused_document, tmp_path):
    """Additions keep the id: a reader of stewart.certificate/1 reads a document written before them."""
    earlier = copy.deepcopy(refused_document)
    for key in ADDED:
        del earlier["certificates"][0][key]
    path = tmp_path / "cert.json"
    path.write_text(json.dumps(earlier))
    back = record.read_certificate(path)
    assert back.schema_id == "stewart.certificate/1"
    assert {key: getattr(back.certificates[0], key) for key in ADDED} == dict.fromkeys(ADDED)


def test_the_assumptions_are_the_scenario_files_own_numbers(tmp_path):
    """`assumptions` records what the proof is about as numbers, read here from the TOML files themselves: the
    payload range, the uniform noise, the impulse, the reference and the feedforward (a refused certificate, cheap:
    the numbers do not depend on the proof)."""
    import tomllib

    from stewart.certify.envelope import certify_scenario
    from stewart.report.overrides import load_with_overrides

    sets = ["plant.m_top_range=[720.0,880.0]", "sensor.noise_distribution='uniform'", "sensor.noise_q=1e-5",
            "actuator.rate_limit=1e5"]
    sc = load_with_overrides(ROOT / "scenarios" / "simulator.toml", sets)
    doc = record.certificate_record(sc, [record.envelope_certificate(certify_scenario(sc, "AC"), sc)], overrides=sets)
    a = doc["certificates"][0]["assumptions"]
    raw = tomllib.loads((ROOT / "scenarios" / "simulator.toml").read_text())
    assert a["payload"] == [720.0, 880.0] and a["feedforward"] == raw["controller"][1]["feedforward"] == "reference"
    assert a["reference"]["type"] == raw["task"]["reference"]["type"] == "sine"
    assert a["reference"]["amplitude"] == raw["task"]["reference"]["amplitude"]
    assert a["q0"] == raw["task"]["q0"] and a["qdot0"] == [0.0] * 6 and a["disturbances"] == []
    assert a["noise"] == {"distribution": "uniform", "measure": "pose", "q": [1e-5] * 6, "qdot": [0.0] * 6}
    path = tmp_path / "cert.json"
    path.write_text(json.dumps(doc))
    back = record.read_certificate(path).certificates[0].assumptions
    assert back.noise.distribution == "uniform" and back.payload == [720.0, 880.0]
    # a set point: no reference; its impulse, as paper.toml gives it; exact measurements
    paper = load_with_overrides(CERTIFIED, ["actuator.rate_limit=1e5"])
    b = record.envelope_certificate(certify_scenario(paper, "TCAC"), paper)["assumptions"]
    given = tomllib.loads(Path(CERTIFIED).read_text())["disturbance"]
    assert b["reference"] is None and b["noise"] is None and b["payload"] is None
    assert b["disturbances"] == [{"start": d["start"], "stop": d["stop"], "force": d["force"]} for d in given]


# -- the docs --------------------------------------------------------------------------------------


def _models(annotation) -> list[tuple[type[BaseModel], bool]]:
    """The record models an annotation holds, each with whether it sits inside a list."""
    out, origin = [], typing.get_origin(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [(annotation, False)]
    for arg in typing.get_args(annotation):
        out += [(m, listed or origin is list) for m, listed in _models(arg)]
    return out


def _expected_sections(model, path, out):
    kind = model.model_fields.get("kind")
    heading = f"`{path}`" + (f' with `kind = "{typing.get_args(kind.annotation)[0]}"`' if kind else "")
    out.setdefault(heading, [f.alias or name for name, f in model.model_fields.items()])
    for name, f in model.model_fields.items():
        for sub, listed in _models(f.annotation):
            _expected_sections(sub, f"{path}.{f.alias or name}" + ("[]" if listed else ""), out)
    return out


def test_schemas_md_lists_exactly_the_fields_of_the_certificate_models():
    text = (ROOT / "docs" / "schemas.md").read_text(encoding="utf-8")
    part = text.split("\n## Certificate files\n", 1)[1]
    sections = {}
    for block in part.split("\n### ")[1:]:
        heading, body = block.split("\n", 1)
        sections[heading] = [line.split("`")[1] for line in body.splitlines() if line.startswith("| `")]
    top = [line.split("`")[1] for line in part.split("\n### ")[0].splitlines() if line.startswith("| `")]
    assert top == [f.alias or name for name, f in record.CertificateFile.model_fields.items()]
    expected = {}
    for name, f in record.CertificateFile.model_fields.items():
        for model, listed in _models(f.annotation):
            _expected_sections(model, (f.alias or name) + ("[]" if listed else ""), expected)
    assert sections == expected
    assert text == schema_docs.render()  # and the page is the generated one


# -- the certificate of the certified scenario, against its Envelope (slow: one proof, ~10 s) ---------


@pytest.fixture(scope="module")
def tcac_envelope():
    from stewart.certify.envelope import certify_scenario
    from stewart.simulation import load_scenario

    return certify_scenario(load_scenario(CERTIFIED), "TCAC", max_leaves=128, rel_gap=0.2, mass_leaves=20, xi_leaves=20)


def _finite(values):
    return [float(x) if np.isfinite(x) else None for x in np.asarray(values, float)]


def _sampled_numbers(level) -> dict | None:
    """The ``sampled_data`` record a :class:`~stewart.certify.sampled.SampledLevel` should give, read off its
    attributes (a number not finite: None)."""
    if level is None:
        return None

    def number(x):
        return _finite([x])[0]

    return {
        "period": level.period,
        "duration": level.duration,
        "periods": level.periods,
        "acceleration": number(level.acceleration),
        "hold_per_period": number(level.hold),
        "adaptation_per_period": _finite(level.adaptation),
        "adaptation_once": _finite(level.adaptation_once),
        "adaptation_bound": list(level.adaptation_bound),
        "rate": number(level.rate),
        "disturbance": number(level.disturbance),
        "V0": number(level.V0),
        "level": number(level.level),
        "candidate": number(level.candidate),
        "holds": level.holds,
    }


@pytest.mark.slow
def test_the_certificate_of_the_certified_scenario_holds_the_envelopes_numbers(tcac_envelope, tmp_path, monkeypatch):
    e = tcac_envelope
    calls = []

    def reuse(sc, name, **budget):  # the CLI's own call, answered by the proof made once for the module
        calls.append((name, budget))
        return e

    monkeypatch.setattr("stewart.certify.envelope.certify_scenario", reuse)
    target = tmp_path / "certified.json"
    res = runner.invoke(app, ["certify", str(CERTIFIED), "--controller", "TCAC", "--save", str(target)])
    assert res.exit_code == (0 if e.certified else 3), res.output
    assert calls == [("TCAC", {"rel_gap": 0.05, "max_leaves": 512, "mass_leaves": 60, "max_windows": 64,
                                "workers": 1})]  # the defaults
    doc = _strict_json(target.read_text())
    back = record.read_certificate(target)
    assert back.model_dump(mode="json", by_alias=True) == doc
    (c,) = doc["certificates"]
    assert c["verdict"] == {
        "certified": e.certified,
        "text": e.verdict,
        "failed_link": None if e.certified else e.failed_link.name,
    }
    assert c["control_period"] == 0.0005
    assert c["region"]["lower"] == _finite(e.region[0]) and c["region"]["upper"] == _finite(e.region[1])
    assert c["tube"]["center"] == _finite(e.qd) and c["tube"]["radius"] == _finite(e.radius)
    assert c["tube"]["units"] == ["m", "m", "m", "rad", "rad", "rad"] and c["tube"]["t_stop"] == e.duration == 8.0
    assert c["speed"]["bound"] == _finite(e.speed)
    assert c["force"]["per_leg"] == _finite(e.force.upper) and c["force"]["overall"] == e.force_bound
    assert c["force"]["found"] == float(np.max(e.force.lower)) and c["force"]["limit"] == e.force_limit
    assert c["constants"] == {"m_bar": e.m_bar, "m_low": e.m_low, "xi_chi": e.xi_chi}
    assert c["level"] == {"V0": e.V0, "V_bar": e.V_bar}
    assert c["links"] == [link.to_dict() for link in e.links]
    assert c["sampled_data"] == _sampled_numbers(e.sampled) and c["continuous_certified"] is e.continuous_certified
    assert c["largest_period"] == _finite([e.largest_period])[0] and c["duration"] == e.duration
    assert c["period_resolution"] == _finite([e.period_resolution])[0]
    assert [t["status"] for t in c["theorem1"]] == [t["status"] for t in e.theorem1]
    assert c["budget"]["leaves"] == e.force.leaves and c["budget"]["gap"] == e.force.gap
    assert c["budget"]["iterations"] == e.iterations and c["seconds"] == e.seconds
    if e.certified:  # the loop it covers is the envelope's own, and so is what it does not cover
        assert c["covers"]["loop"] == e.to_dict()["covers"]
    assert c["covers"]["not_covered"] == e.to_dict()["not_covered"]
    assert doc["platform"] == {
        "name": "mathworks",
        "plant_masses": [1216.9, 92.11, 51.81],
        "model_masses": [1216.9, 92.11, 51.81],
    }
    assert doc["scenario"]["sha256"] == hashlib.sha256(CERTIFIED.read_bytes()).hexdigest()


# -- certificates of the sampled-data loop, through `stewart certify --set ... --save` (slow: proofs) ---


def _certify_and_save(sets, target, monkeypatch):
    """Run ``stewart certify`` on the certified scenario with ``sets`` for AC, saving to ``target``; returns
    the CLI's result and the Envelope its own call computed. A coarser force budget than the default
    (128 leaves, gap 0.2) and no Theorem 1 (reported beside the chain, never used by it) keep the proof at a
    few seconds."""
    from stewart.certify import envelope

    real, made = envelope.certify_scenario, []

    def certify_and_keep(sc, name, **budget):
        made.append(real(sc, name, theorem=False, **budget))
        return made[-1]

    monkeypatch.setattr("stewart.certify.envelope.certify_scenario", certify_and_keep)
    args = ["certify", str(CERTIFIED), "--controller", "AC", "--max-leaves", "128", "--rel-gap", "0.2"]
    res = runner.invoke(app, [*args, *(x for item in sets for x in ("--set", item)), "--save", str(target)])
    (env,) = made
    doc = _strict_json(target.read_text())
    assert record.read_certificate(target).model_dump(mode="json", by_alias=True) == doc
    assert doc["scenario"]["overrides"] == list(sets)
    (cert,) = doc["certificates"]
    return res, env, cert


#: The certified scenario cut to 10 ms at a 0.2 ms hold, without its impulse: AC's sampled-data chain closes
#: (two iterations, about 4 s of CPU).
SHORT = ["task.duration=0.01", "task.control_period=0.0002", "disturbance=[]"]
#: The same at a 4 ms hold, over 20 ms: the continuous-time chain holds, the sampled-data link fails at once.
COARSE = ["task.duration=0.02", "task.control_period=0.004", "disturbance=[]"]


@pytest.mark.slow
def test_a_certified_sampled_data_tube_is_written_with_the_envelopes_numbers(tmp_path, monkeypatch):
    from stewart.certify.envelope import SAMPLED_LINK, covered_loop

    res, e, c = _certify_and_save(SHORT, tmp_path / "short.json", monkeypatch)
    assert res.exit_code == 0 and e.certified, res.output
    assert c["verdict"] == {"certified": True, "text": e.verdict, "failed_link": None}
    assert c["verdict"]["text"].startswith("certified for the sampled-data loop at T_c = 0.2 ms over t in [0, 0.01] s")
    assert c["covers"]["loop"] == covered_loop(0.0002, 0.01) and "zero-order hold" in c["covers"]["loop"]
    assert c["control_period"] == 0.0002 and c["duration"] == 0.01
    assert c["tube"]["t_start"] == 0.0 and c["tube"]["t_stop"] == 0.01 and c["tube"]["radius"] == _finite(e.radius)
    s = c["sampled_data"]
    assert s == _sampled_numbers(e.sampled)  # every number of the link, as the proof holds it
    assert s["period"] == 0.0002 and s["periods"] == 51 and s["holds"] is True and s["level"] < s["candidate"]
    assert s["candidate"] == c["level"]["V_bar"] and s["V0"] == c["level"]["V0"]  # the link is on the recorded tube
    assert c["links"][-1]["name"] == SAMPLED_LINK and c["links"][-1]["holds"] is True
    # the parts add up to the level, as the file documents (no disturbance: D = 0)
    per_period = s["hold_per_period"] + sum(s["adaptation_per_period"])
    total = s["V0"] + sum(s["adaptation_once"]) + s["periods"] * per_period
    assert s["level"] == pytest.approx(total, rel=1e-12) and s["disturbance"] == pytest.approx(0.0, abs=1e-12 * total)
    assert s["rate"] == pytest.approx(per_period / s["period"], rel=1e-12)
    # the period search: the scenario's period closes, so the largest one found is at least it
    assert c["largest_period"] == e.largest_period and c["period_resolution"] == e.period_resolution
    assert 0.0002 <= c["largest_period"] < 0.0004 and 0 < c["period_resolution"] < 1e-3
    assert c["continuous_certified"] is True and c["theorem1"] is None
    assert c["budget"]["max_leaves"] == 128 and c["budget"]["rel_gap"] == 0.2


@pytest.mark.slow
def test_a_failing_sampled_data_link_is_written_as_the_failing_link_beside_the_continuous_verdict(tmp_path, monkeypatch):
    from stewart.certify.envelope import SAMPLED_LINK

    res, e, c = _certify_and_save(COARSE, tmp_path / "coarse.json", monkeypatch)
    assert res.exit_code == 3 and not e.certified, res.output
    assert c["verdict"] == {"certified": False, "text": e.verdict, "failed_link": SAMPLED_LINK}
    assert c["verdict"]["text"].startswith(f"not certified: {SAMPLED_LINK}: at T_c = 4 ms over 6 periods")
    assert c["covers"]["loop"] is None  # nothing proven about the loop the simulator runs
    # the continuous-time loop (23) holds, and is named as that other loop
    assert c["continuous_certified"] is True and "the continuous-time closed loop (23) alone is certified" in c["verdict"]["text"]
    s = c["sampled_data"]
    assert s == _sampled_numbers(e.sampled) and s["holds"] is False and s["level"] > s["candidate"]
    assert s["period"] == 0.004 and s["periods"] == 6 and c["tube"]["t_stop"] == 0.02
    assert [link["name"] for link in c["links"] if not link["holds"]] == [SAMPLED_LINK]
    assert c["links"][-1]["violation"] == pytest.approx(s["level"] / s["candidate"] - 1.0, rel=1e-9)
    # the search found closing periods far below the scenario's, each proven on the same tube
    assert c["largest_period"] == e.largest_period and 0 < c["largest_period"] < 0.004


@pytest.mark.slow
def test_the_same_certificate_call_gives_the_same_numbers_from_an_empty_leaf_cache():
    """certify_scenario is reproducible: the same scenario, controller and budget give the same envelope,
    every number and the verdict, when every leaf is enclosed again (test_reproduce holds the report's
    column to what the call returned)."""
    from stewart.certify.enclose import _leaf_bounds
    from stewart.certify.envelope import certify_scenario
    from stewart.reproduce.evidence import without_wall_clock
    from stewart.simulation import load_scenario
    sc = load_scenario(CERTIFIED)
    budget = {"max_leaves": 16, "rel_gap": 0.5, "mass_leaves": 8, "xi_leaves": 8}
    dicts = []
    for _ in range(2):
        _leaf_bounds.cache_clear()
        dicts.append(json.dumps(without_wall_clock(certify_scenario(sc, "AC", **budget).to_dict()), sort_keys=True))
    assert dicts[0] == dicts[1]
    assert '"controller": "AC"' in dicts[0] and "force" in dicts[0]
