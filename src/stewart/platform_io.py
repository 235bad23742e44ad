"""Load and save a :class:`~stewart.platform.Platform` as TOML.

The file's schema is checked by pydantic (types, lengths, unknown keys with a "did you mean"
hint); the physics (positive definite inertia, degenerate geometry, singular home) is checked by
the Platform itself. Both raise :class:`~stewart.errors.ValidationError` naming file and key.

Example file::

    name = "mathworks"
    home_height = 2.0
    force_limit = 5e5
    gravity = 9.81
    stroke = [2.5, 4.0]            # optional
    base_points = [[3.0, 0.0, 0.0], ...]   # six rows
    top_points = [[1.0, 0.0, 0.0], ...]    # six rows, platform frame, origin at its centre of mass

    [top]
    mass = 1216.9
    inertia = [[304.48, 0, 0], [0, 304.48, 0], [0, 0, 608.46]]

    [lower_leg]
    mass = 92.11
    inertia_transverse = 43.02
    inertia_axial = 0.156
    com_distance = 1.1827

    [upper_leg]
    ...
"""

from __future__ import annotations

import tomllib
from difflib import get_close_matches
from pathlib import Path
from typing import Annotated, Any

import tomli_w
from pydantic import BaseModel, ConfigDict, Field
from pydantic import ValidationError as PydanticValidationError

from .errors import ValidationError
from .platform import GRAVITY, LegBody, Platform, RigidBody

__all__ = ["load_platform", "save_platform", "platform_from_dict", "platform_to_dict",
           "raise_from_pydantic", "read_toml"]

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Points = Annotated[list[Vec3], Field(min_length=6, max_length=6)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=False)


class _TopSchema(_Strict):
    mass: float
    inertia: Annotated[list[Vec3], Field(min_length=3, max_length=3)]


class _LegSchema(_Strict):
    mass: float
    inertia_transverse: float
    inertia_axial: float = 0.0
    com_distance: float


class PlatformSchema(_Strict):
    """The TOML layout of a platform file."""

    name: str = "custom"
    home_height: float
    force_limit: float
    gravity: float = GRAVITY
    stroke: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None
    base_points: Points
    top_points: Points
    top: _TopSchema
    lower_leg: _LegSchema
    upper_leg: _LegSchema


def raise_from_pydantic(err: PydanticValidationError, model: type[BaseModel], source: str | None,
                        prefix: str = "") -> None:
    """Turn pydantic's first error into one :class:`ValidationError` naming the key."""
    errors = err.errors()
    # An unknown key explains the "missing" error it usually causes: report it first.
    first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = [str(x) for x in first["loc"]]
    # list positions as [i], the way the rest of stewart names them: controller[0].LP1, task.q0[2]
    key = prefix + "".join(f"[{x}]" if isinstance(x, int) else f".{x}" for x in first["loc"]).lstrip(".")
    if first["type"] == "extra_forbidden":
        known = _known_keys(model, first["loc"][:-1])
        hint = get_close_matches(loc[-1], known, n=1)
        allowed = f"not a known key (did you mean {hint[0]!r}?)" if hint else f"not a known key; known: {', '.join(sorted(known))}"
        raise ValidationError(key, first.get("input"), allowed, source) from None
    if first["type"] == "missing":
        raise ValidationError(key, "<missing>", "a required key", source) from None
    raise ValidationError(key, first.get("input"), first["msg"], source) from None


def _known_keys(model: type[BaseModel], loc) -> list[str]:
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(str(part))
        ann = getattr(field, "annotation", None)
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
        else:
            return []
    return list(model.model_fields)


def platform_from_dict(data: dict[str, Any], source: str | None = None) -> Platform:
    """Build a Platform from a parsed TOML mapping; errors name ``source`` and the key."""
    try:
        spec = PlatformSchema.model_validate(data)
    except PydanticValidationError as err:
        raise_from_pydantic(err, PlatformSchema, source)
    try:
        return Platform(
            base_points=spec.base_points, top_points=spec.top_points, home_height=spec.home_height,
            top=RigidBody(spec.top.mass, spec.top.inertia),
            lower_leg=LegBody(**spec.lower_leg.model_dump(), name="lower_leg"),
            upper_leg=LegBody(**spec.upper_leg.model_dump(), name="upper_leg"),
            force_limit=spec.force_limit, stroke=tuple(spec.stroke) if spec.stroke else None,
            gravity=spec.gravity, name=spec.name,
        )
    except ValidationError as err:
        raise ValidationError(err.field, err.value, err.allowed, source) from None


def platform_to_dict(platform: Platform) -> dict[str, Any]:
    """The TOML mapping of a Platform (round-trips exactly through :func:`platform_from_dict`)."""
    leg = lambda b: {"mass": b.mass, "inertia_transverse": b.inertia_transverse,  # noqa: E731
                     "inertia_axial": b.inertia_axial, "com_distance": b.com_distance}
    out: dict[str, Any] = {
        "name": platform.name,
        "home_height": platform.home_height,
        "force_limit": platform.force_limit,
        "gravity": platform.gravity,
        "base_points": platform.base_points.tolist(),
        "top_points": platform.top_points.tolist(),
        "top": {"mass": platform.top.mass, "inertia": platform.top.inertia.tolist()},
        "lower_leg": leg(platform.lower_leg),
        "upper_leg": leg(platform.upper_leg),
    }
    if platform.stroke is not None:
        out["stroke"] = list(platform.stroke)
    return out


def load_platform(path: str | Path) -> Platform:
    """Read a platform TOML file. Raises :class:`ValidationError` naming the file and key."""
    path = Path(path)
    return platform_from_dict(read_toml(path, "platform"), source=str(path))


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """Parse a TOML file; a missing file or bad syntax is a :class:`ValidationError`."""
    try:
        return tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ValidationError("path", str(path), f"an existing {what} file") from None
    except tomllib.TOMLDecodeError as err:
        raise ValidationError("toml", str(err), "valid TOML", str(path)) from None


def save_platform(platform: Platform, path: str | Path) -> None:
    """Write a platform TOML file (atomically: a temporary file renamed into place)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(tomli_w.dumps(platform_to_dict(platform)).encode())
    tmp.replace(path)
