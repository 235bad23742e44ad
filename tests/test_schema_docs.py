"""docs/schemas.md is what stewart.report.schema_docs renders from the pydantic models (so it cannot drift)."""

import runpy
from pathlib import Path

import pytest

from stewart.control import CONTROLLER_TYPES
from stewart.control.types import BUILT_IN
from stewart.platform.toml_file import PlatformSchema
from stewart.report import schema_docs
from stewart.simulation.scenario import _ScenarioFile
from stewart.trajectory import REFERENCE_TYPES

DOCS = Path(__file__).resolve().parents[1] / "docs" / "schemas.md"


def test_committed_schemas_md_is_current():
    rendered = schema_docs.render()
    assert DOCS.read_text(encoding="utf-8") == rendered, (
        "docs/schemas.md is stale: regenerate it with `python -m stewart.report.schema_docs > docs/schemas.md`")


@pytest.mark.filterwarnings("ignore:'stewart.report.schema_docs' found in sys.modules:RuntimeWarning")  # re-run in place
def test_python_m_prints_the_same_markdown(capsys):
    runpy.run_module("stewart.report.schema_docs", run_name="__main__")  # what `python -m stewart.report.schema_docs` runs
    assert capsys.readouterr().out == schema_docs.render()


def _section(text: str, heading: str) -> str:
    """The body of the section under ``heading`` (up to the next heading)."""
    start = text.index(heading + "\n")
    rest = text[start + len(heading) + 1:]
    return rest.split("\n#", 1)[0]


def test_every_key_of_every_model_and_type_is_documented():
    text = schema_docs.render()
    platform = _section(text, "## Platform files")
    for key in PlatformSchema.model_fields:
        assert f"| `{key}` |" in platform
    sensor = _section(text, "### `[sensor]`")
    for key in _ScenarioFile.model_fields["sensor"].annotation.model_fields:
        assert f"| `{key}` |" in sensor
    for kind in BUILT_IN:  # not CONTROLLER_TYPES: a plug-in another test registered documents itself
        assert CONTROLLER_TYPES[kind.name] is kind
        body = _section(text, f'#### `type = "{kind.name}"`')
        rows = [line.split("`")[1] for line in body.splitlines() if line.startswith("| `")]
        assert rows == list(kind.required + kind.optional) == list(kind.params.model_fields)
        for key in kind.required:
            assert f"| `{key}` |" in body and "| required |" in body.split(f"| `{key}` |")[1].split("\n")[0]
    for name, cls in REFERENCE_TYPES.items():
        if cls.__module__.startswith("stewart."):
            body = _section(text, f'##### `type = "{name}"`')
            assert [line.split("`")[1] for line in body.splitlines() if line.startswith("| `")] == list(cls.Params.model_fields)


def test_types_defaults_and_bounds_come_from_the_models():
    text = schema_docs.render()
    simulation = _section(text, "### `[simulation]`")
    assert '| `substeps` | integer | `1` | >= 1, <= 1000 |' in simulation
    assert '| `integrator` | one of `"rk4"`, `"dop853"` | `"rk4"` |' in simulation
    # the one machine-dependent bound is written as its rule, so the file is the same on every machine
    assert "<= physical memory / 1280 B" in simulation
    assert '| `base_points` | 6 × 3 numbers | required |' in _section(text, "## Platform files")
    assert '| `Kp` | number | `4e6` |' in _section(text, '#### `type = "pid"`')
    assert "a safe name" in _section(text, "## Campaign files").split("| `controllers` |")[1].split("\n")[0]


def test_a_field_description_and_a_model_docstring_are_rendered():
    from typing import Literal

    from pydantic import BaseModel, Field

    class _Probe(BaseModel):
        """``[probe]``: a table to render."""

        gain: float = Field(2.0, gt=0, le=1e12, description="A gain |g| [N], see :func:`stewart.presets.circular`.")
        mode: Literal["a", "b"] | None = Field(None, description="The mode.")

    schema = _Probe.model_json_schema()
    text = schema_docs._section("`[probe]`", schema, {}, "probe", 3, {})
    assert text.startswith("### `[probe]`\n\n`[probe]`: a table to render.\n")
    assert "| `gain` | number | `2.0` | > 0, <= 1e12 | A gain \\|g\\| [N], see `circular`. |" in text
    assert '| `mode` | one of `"a"`, `"b"` | unset |  | The mode. |' in text
