"""Ready-made platforms: the paper's plant, the appendix's 6-3 geometry, and a builder of
circular hexapods (:func:`circular`) with bodies given or computed from their dimensions."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import ValidationError
from .bodies import _COINCIDENT_RTOL, GRAVITY, MIN_MAGNITUDE, LegBody, Platform, RigidBody, _finite_scalar

__all__ = ["mathworks", "liu_6_3", "circular", "circular_points", "circular_singular_error", "cylinder_inertia",
           "DEMO_DENSITY", "PRESETS", "by_name"]

# -- the MathWorks SimMechanics demo `mech_stewart_control` (its setup file mech_stewart_control_setup.m) --
_MW_BASE_RADIUS = 3.0
_MW_BASE_ANGLES_DEG = (-2.5, 2.5, 117.5, 122.5, -122.5, -117.5)
_MW_TOP_RADIUS = 1.0
_MW_TOP_ANGLES_DEG = (-50.0, 50.0, 70.0, 170.0, -170.0, -70.0)
_MW_HOME_HEIGHT = 2.0
_MW_TOP_MASS = 1216.9
_MW_TOP_INERTIA = (304.48, 304.48, 608.46)
_MW_LEG_COM = 1.1827  # 3/8 of the home leg length L0 = 3.1538 m, as the demo places it
_MW_LOWER = dict(mass=92.11, inertia_transverse=43.02, inertia_axial=0.156)
_MW_UPPER = dict(mass=51.81, inertia_transverse=24.17, inertia_axial=0.023)
_FORCE_LIMIT = 5e5


def _circle(radius: float, angles_deg, z: float = 0.0) -> np.ndarray:
    a = np.deg2rad(np.asarray(angles_deg, dtype=float))
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(a.shape, z)])


def _mw_bodies(leg_com: float):
    top = RigidBody(_MW_TOP_MASS, np.diag(_MW_TOP_INERTIA))
    lower = LegBody(**_MW_LOWER, com_distance=leg_com, name="lower_leg")
    upper = LegBody(**_MW_UPPER, com_distance=leg_com, name="upper_leg")
    return top, lower, upper


def mathworks(force_limit: float = _FORCE_LIMIT, stroke: tuple[float, float] | None = None) -> Platform:
    """The paper's plant: the MathWorks Stewart platform demo, with the demo's numbers exactly.

    Base joints on a 3.0 m circle, top joints on a 1.0 m circle, home height 2.0 m
    (home leg length 3.1538 m), a 1216.9 kg steel-disc platform, and legs of a 92.11 kg lower tube
    and a 51.81 kg upper rod, each with its centre of mass 1.1827 m from its own joint.

    Parameters
    ----------
    force_limit : float [N]
        Actuator limit, 5e5 N in the paper.
    stroke : tuple of float, optional [m]
        Leg-length limits; the demo defines none.
    """
    top, lower, upper = _mw_bodies(_MW_LEG_COM)
    return Platform(
        base_points=_circle(_MW_BASE_RADIUS, _MW_BASE_ANGLES_DEG),
        top_points=_circle(_MW_TOP_RADIUS, _MW_TOP_ANGLES_DEG),
        home_height=_MW_HOME_HEIGHT, top=top, lower_leg=lower, upper_leg=upper,
        force_limit=force_limit, stroke=stroke, gravity=GRAVITY, name="mathworks",
    )


def liu_6_3_points(a: float, b: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Base and top points of the appendix's 6-3 platform, (A1)-(A15).

    Parameters
    ----------
    a : float [m]
        Side of the top triangle; its vertices sit on a circle of radius ``a / sqrt(3)`` at
        60 deg (legs 1, 2), 180 deg (legs 3, 4) and 300 deg (legs 5, 6).
    b, d : float [m]
        Alternating sides of the base hexagon: b between the base points of legs (1, 2), (3, 4),
        (5, 6), and d between those of legs (2, 3), (4, 5), (6, 1).

    Returns
    -------
    base : ndarray, shape (6, 3) [m]
    top : ndarray, shape (6, 3) [m]
    """
    s3 = np.sqrt(3.0)
    # Read off (A1)-(A6): L_i = |T - B_i| with these B_i.
    base = np.array([
        [d / (2 * s3) + b / s3, d / 2, 0.0],
        [d / (2 * s3) - b / (2 * s3), d / 2 + b / 2, 0.0],
        [-d / s3 - b / (2 * s3), b / 2, 0.0],
        [-d / s3 - b / (2 * s3), -b / 2, 0.0],
        [d / (2 * s3) - b / (2 * s3), -b / 2 - d / 2, 0.0],
        [d / (2 * s3) + b / s3, -d / 2, 0.0],
    ])
    vertices = _circle(a / s3, (60.0, 180.0, 300.0))
    top = vertices[[0, 0, 1, 1, 2, 2]]
    return base, top


def liu_6_3(a: float = 2.0, b: float = 0.5, d: float = 4.0, home_height: float = 2.0,
            force_limit: float = _FORCE_LIMIT, stroke: tuple[float, float] | None = None,
            top: RigidBody | None = None, lower_leg: LegBody | None = None,
            upper_leg: LegBody | None = None) -> Platform:
    """The appendix's 6-3 platform (Liu, Lewis, Lebret and Taylor 1993).

    The paper gives no dimensions; the defaults (a = 2 m, b = 0.5 m, d = 4 m, home height 2 m)
    give legs comparable to the MathWorks plant. Bodies default to the MathWorks ones, with each
    leg body's centre of mass at 3/8 of this geometry's home leg length from its own joint.

    Parameters
    ----------
    a, b, d : float [m]
        See :func:`liu_6_3_points`.
    home_height : float [m]
        Height of the top triangle (and the platform's centre of mass) at home.
    force_limit : float [N]
    stroke : tuple of float, optional [m]
    top, lower_leg, upper_leg : optional
        Bodies to use instead of the MathWorks ones.
    """
    base, top_pts = liu_6_3_points(a, b, d)
    leg_length = float(np.linalg.norm(top_pts[0] + [0, 0, home_height] - base[0]))
    mw_top, mw_lower, mw_upper = _mw_bodies(0.375 * leg_length)
    return Platform(
        base_points=base, top_points=top_pts, home_height=home_height,
        top=top or mw_top, lower_leg=lower_leg or mw_lower, upper_leg=upper_leg or mw_upper,
        force_limit=force_limit, stroke=stroke, gravity=GRAVITY, name="liu-6-3",
    )


# -- the circular builder ---------------------------------------------------------------------------
#: The demo's steel: a specific weight of 76 kN/m^3 divided by g = 9.81 m/s^2 (its setup file
#: writes ``density = 76e3/9.81``), 7747.2 kg/m^3.
DEMO_DENSITY = 76e3 / 9.81
#: The demo's body dimensions [m]: top plate 0.05 thick (its radius is the top joint circle's),
#: lower tube outer and inner radii, upper rod radius; both leg bodies span 3/4 of the home leg
#: length from their own joint.
_DEMO_DIMENSIONS = dict(plate_thickness=0.05, tube_outer_radius=0.05, tube_inner_radius=0.03, rod_radius=0.03,
                        leg_fraction=0.75)
# Which keywords describe which body: giving a body and its dimensions is refused (which would win?).
_BODY_DIMENSIONS = {"top": ("plate_thickness", "plate_radius"),
                    "lower_leg": ("tube_outer_radius", "tube_inner_radius"),
                    "upper_leg": ("rod_radius",)}
#: Half angles at or beyond this [deg] make a pair's points cross into the neighbouring pair's.
MAX_HALF_ANGLE_DEG = 60.0
# Half angles whose sum is this close to 60 deg put the legs' joints (nearly) together in pairs:
# a platform refused as singular at home is blamed on its angles, otherwise on its height.
_MEET_TOLERANCE_DEG = 1e-3


def circular_points(base_radius: float, top_radius: float, base_half_angle_deg: float,
                    top_half_angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Base and top joints of a circular hexapod, in the MathWorks demo's construction.

    Base joints lie in pairs at ``120 k -+ base_half_angle_deg`` on a circle of ``base_radius``,
    top joints at ``120 k -+ top_half_angle_deg + 60`` on a circle of ``top_radius`` (k = 0, 1, 2,
    angles in degrees from the x axis). Leg i joins base point i to the top point before it (leg 1
    to the last top point), so each leg leans towards the neighbouring base pair.

    Parameters
    ----------
    base_radius, top_radius : float [m]
    base_half_angle_deg, top_half_angle_deg : float [deg]

    Returns
    -------
    base : ndarray, shape (6, 3) [m]
        In the world frame, z = 0.
    top : ndarray, shape (6, 3) [m]
        In the platform frame (origin at the plate's centre of mass), z = 0; row i is leg i's.
    """
    k = 120.0 * np.arange(3)
    base_deg = np.column_stack([k - base_half_angle_deg, k + base_half_angle_deg]).ravel()
    top_deg = np.column_stack([k - top_half_angle_deg, k + top_half_angle_deg]).ravel() + 60.0
    return _circle(base_radius, base_deg), _circle(top_radius, np.roll(top_deg, 1))


def cylinder_inertia(density: float, length: float, outer_radius: float,
                     inner_radius: float = 0.0) -> tuple[float, float, float]:
    """Mass and inertias of a uniform hollow cylinder (solid when ``inner_radius`` is 0).

    ``m = density pi (ro^2 - ri^2) length``, about its centre of mass: transverse
    ``m (3 (ro^2 + ri^2) + length^2) / 12``, axial ``m (ro^2 + ri^2) / 2`` (the demo's
    ``inertiaCylinder``; a disc is a short solid cylinder).

    Parameters
    ----------
    density : float [kg/m^3]
    length : float [m]
        Along the axis (a disc's thickness).
    outer_radius, inner_radius : float [m]

    Returns
    -------
    mass : float [kg]
    transverse : float [kg m^2]
        About an axis through the centre of mass, perpendicular to the cylinder's.
    axial : float [kg m^2]
    """
    r2 = outer_radius**2 + inner_radius**2
    mass = density * np.pi * (outer_radius**2 - inner_radius**2) * length
    return float(mass), float(mass * (3 * r2 + length**2) / 12), float(mass * r2 / 2)


def circular(base_radius: float, top_radius: float, base_half_angle_deg: float, top_half_angle_deg: float,
             home_height: float, *, force_limit: float = _FORCE_LIMIT, stroke: tuple[float, float] | None = None,
             gravity: float = GRAVITY, name: str = "circular",
             top: RigidBody | None = None, lower_leg: LegBody | None = None, upper_leg: LegBody | None = None,
             density: float | None = None, plate_thickness: float | None = None, plate_radius: float | None = None,
             tube_outer_radius: float | None = None, tube_inner_radius: float | None = None,
             rod_radius: float | None = None, leg_fraction: float | None = None) -> Platform:
    """A circular hexapod built the MathWorks demo's way (see :func:`circular_points`).

    ``circular(3.0, 1.0, 2.5, 10.0, 2.0)`` is the demo's geometry: the points of
    :func:`mathworks` to 1e-12, and its bodies computed from the demo's dimensions (which round to
    :func:`mathworks`'s numbers). Each body is either given or computed:

    * the top plate: a solid disc of ``plate_radius`` and ``plate_thickness``;
    * the lower leg body: a hollow tube of radii ``tube_outer_radius`` and ``tube_inner_radius``;
    * the upper leg body: a solid rod of ``rod_radius``;

    all of ``density``. Each leg body spans ``leg_fraction`` of the home leg length L0 from its own
    joint (the lower from the base joint, the upper from the top joint), so its centre of mass is
    ``leg_fraction / 2 * L0`` from that joint. A dimension not given is the demo's (below), so
    with no keyword the bodies are the demo's. docs/platforms.md has the whole story.

    Parameters
    ----------
    base_radius, top_radius : float [m]
        Radii of the base and top joint circles, > 0.
    base_half_angle_deg, top_half_angle_deg : float [deg]
        Half the angle between the two joints of a pair, in [0, 60). At a sum of exactly 60 deg
        the legs meet in pairs and the platform is singular at home (refused).
    home_height : float [m]
        Height of the plate's centre (its centre of mass) above the base at home, > 0.
    force_limit : float [N], default 5e5
    stroke : (float, float), optional [m]
        Leg-length limits ``(L_min, L_max)`` around the home leg length.
    gravity : float [m/s^2], default 9.81
    name : str, default ``"circular"``
        A safe name (:mod:`stewart._internal.names`).
    top : RigidBody, optional
        The plate, as :class:`~stewart.platform.Platform` takes it; default the disc.
    lower_leg, upper_leg : LegBody, optional
        The leg bodies, as Platform takes them; default the tube and the rod.
    density : float [kg/m^3], default :data:`DEMO_DENSITY` (7747.2, the demo's steel)
    plate_thickness : float [m], default 0.05
    plate_radius : float [m], default ``top_radius``
    tube_outer_radius : float [m], default 0.05
    tube_inner_radius : float [m], default 0.03
        In [0, tube_outer_radius).
    rod_radius : float [m], default 0.03
    leg_fraction : float, default 0.75
        In (0, 1].

    Returns
    -------
    Platform

    Raises
    ------
    ValidationError
        Naming the argument: a value out of range, a body given together with its dimensions
        (``top`` with ``plate_thickness``...), ``density`` or ``leg_fraction`` given with every
        body they would build given, or a geometry singular at home.
    """
    rb = _finite_scalar("base_radius", base_radius, positive=True)
    rt = _finite_scalar("top_radius", top_radius, positive=True)
    ab = _half_angle("base_half_angle_deg", base_half_angle_deg)
    at = _half_angle("top_half_angle_deg", top_half_angle_deg)
    h = _finite_scalar("home_height", home_height, positive=True)
    given = {"top": top, "lower_leg": lower_leg, "upper_leg": upper_leg}
    dims = {"plate_thickness": plate_thickness, "plate_radius": plate_radius, "tube_outer_radius": tube_outer_radius,
            "tube_inner_radius": tube_inner_radius, "rod_radius": rod_radius}
    for body, keys in _BODY_DIMENSIONS.items():
        for key in keys:
            if given[body] is not None and dims[key] is not None:
                raise ValidationError(key, dims[key], f"not given with {body}: give the body or its dimensions, "
                                                      "not both")
    for key, value, users in (("density", density, given), ("leg_fraction", leg_fraction,
                                                              ("lower_leg", "upper_leg"))):
        if value is not None and all(given[b] is not None for b in users):
            raise ValidationError(key, value, f"not given with {', '.join(users)} all given: it would build no body")
    base, top_pts = circular_points(rb, rt, ab, at)
    leg_length = float(np.linalg.norm(top_pts[0] + [0.0, 0.0, h] - base[0]))  # all six are equal
    bodies = _circular_bodies(given, dims, density, leg_fraction, rt, leg_length)
    try:
        return Platform(base_points=base, top_points=top_pts, home_height=h, **bodies,
                        force_limit=force_limit, stroke=stroke, gravity=gravity, name=name)
    except ValidationError as err:
        # Platform names its points; the caller gave radii, angles and a height: name the one to change
        if err.field in ("base_points", "top_points") and "distinct" in err.allowed:
            key, value = ("base_radius", rb) if err.field == "base_points" else ("top_radius", rt)
            raise ValidationError(key, value, f"a radius at which the six joints are distinct points ({err.allowed}; "
                                  f"joints closer than {_COINCIDENT_RTOL:g} m count as one)") from None
        if err.field == "top_points" and "singular" in err.allowed:
            raise circular_singular_error(rb, rt, ab, at, h, err.allowed) from None
        raise


def circular_singular_error(base_radius: float, top_radius: float, base_half_angle_deg: float,
                            top_half_angle_deg: float, home_height: float, reason: str) -> ValidationError:
    """The error for a circular hexapod (nearly) singular at home, naming the argument to change.

    Its two singular homes: half angles summing to 60 deg (the legs' joints meet in pairs; cond(J)
    grows as 2 / |60 - sum|, in degrees) and a nearly flat home (cond(J) grows as 1 / home_height).

    Parameters
    ----------
    base_radius, top_radius : float [m]
    base_half_angle_deg, top_half_angle_deg : float [deg]
    home_height : float [m]
    reason : str
        What was found, e.g. ``"cond_2(J) = 4.5e16, limit 1e8"``.
    """
    if abs(base_half_angle_deg + top_half_angle_deg - 60.0) < _MEET_TOLERANCE_DEG:
        return ValidationError("top_half_angle_deg", top_half_angle_deg,
                               f"an angle whose sum with base_half_angle_deg ({base_half_angle_deg:g}) is not 60 deg, "
                               f"where the legs meet in pairs ({reason})")
    return ValidationError("home_height", home_height, f"a height at which the platform is not singular at home, for "
                           f"radii {base_radius:g} and {top_radius:g} m (a nearly flat home is: {reason})")


def _half_angle(key: str, value) -> float:
    x = _finite_scalar(key, value)
    if not 0.0 <= x < MAX_HALF_ANGLE_DEG:
        raise ValidationError(key, value, f"an angle in [0, {MAX_HALF_ANGLE_DEG:g}) deg")
    return x


def _circular_bodies(given: dict, dims: dict, density, leg_fraction, top_radius: float,
                     leg_length: float) -> dict:
    """The bodies :func:`circular` was given, and the others computed from their dimensions."""
    value = lambda key, v: _DEMO_DIMENSIONS[key] if v is None else v  # noqa: E731
    rho = _finite_scalar("density", DEMO_DENSITY if density is None else density, positive=True)
    fraction = _finite_scalar("leg_fraction", value("leg_fraction", leg_fraction), positive=True)
    if fraction > 1.0:
        raise ValidationError("leg_fraction", leg_fraction, "a fraction of the home leg length in (0, 1]")
    size = {k: _finite_scalar(k, value(k, v) if k != "plate_radius" else (top_radius if v is None else v),
                              positive=k != "tube_inner_radius", nonnegative=k == "tube_inner_radius")
            for k, v in dims.items()}
    if not size["tube_inner_radius"] < size["tube_outer_radius"]:
        raise ValidationError("tube_inner_radius", size["tube_inner_radius"],
                              f"a radius in [0, tube_outer_radius = {size['tube_outer_radius']:g}) m")
    span = fraction * leg_length  # each leg body's length, from its own joint
    out = dict(given)
    if out["top"] is None:
        mass, transverse, axial = cylinder_inertia(rho, size["plate_thickness"], size["plate_radius"])
        _check_body_mass("top", mass, transverse, axial, density, dims, leg_fraction, top_radius)
        out["top"] = RigidBody(mass, np.diag([transverse, transverse, axial]))
    for body, outer, inner in (("lower_leg", size["tube_outer_radius"], size["tube_inner_radius"]),
                               ("upper_leg", size["rod_radius"], 0.0)):
        if out[body] is None:
            mass, transverse, axial = cylinder_inertia(rho, span, outer, inner)
            _check_body_mass(body, mass, transverse, axial, density, dims, leg_fraction, top_radius)
            out[body] = LegBody(mass, transverse, axial, com_distance=span / 2, name=body)
    return out


def _check_body_mass(body: str, mass: float, transverse: float, axial: float, density, dims: dict,
                     leg_fraction, top_radius: float) -> None:
    """Refuse a computed body whose mass or inertias underflow (0 or sub-normal), naming what the
    caller gave that built it: the density, else the body's dimensions (the plate's radius is the
    top radius unless given), else the leg fraction."""
    if all(v == 0 or v >= MIN_MAGNITUDE for v in (transverse, axial)) and mass >= MIN_MAGNITUDE:
        return
    given = [(k, v) for k, v in (("density", density), *((k, dims[k]) for k in _BODY_DIMENSIONS[body]),
                                 ("leg_fraction", leg_fraction if body != "top" else None),
                                 ("top_radius", top_radius if body == "top" and dims["plate_radius"] is None else None))
             if v is not None]
    key, value = given[0] if given else ("density", DEMO_DENSITY)
    raise ValidationError(key, value, f"dimensions and a density whose {body.replace('_', ' ')} body has a mass of at "
                          f"least {MIN_MAGNITUDE:.4g} kg: it comes out {mass:.4g} kg, inertias {transverse:.4g} and "
                          f"{axial:.4g} kg m^2")


PRESETS: dict[str, Callable[..., Platform]] = {"mathworks": mathworks, "liu-6-3": liu_6_3, "liu_6_3": liu_6_3}


def by_name(name: str) -> Platform:
    """A preset by name (``"mathworks"`` or ``"liu-6-3"``)."""
    from difflib import get_close_matches

    from ..errors import ValidationError
    if isinstance(name, str) and name in PRESETS:
        return PRESETS[name]()
    # difflib is quadratic in the length: no did-you-mean for a string far longer than any preset
    hint = get_close_matches(name, PRESETS, n=1) if isinstance(name, str) and len(name) <= 64 else []
    extra = f" (did you mean {hint[0]!r}?)" if hint else ""
    raise ValidationError("preset", name, f"one of 'mathworks', 'liu-6-3'{extra}")
