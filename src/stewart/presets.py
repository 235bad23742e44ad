"""Ready-made platforms: the paper's plant and the appendix's 6-3 geometry."""

from __future__ import annotations

import numpy as np

from .platform import GRAVITY, LegBody, Platform, RigidBody

__all__ = ["mathworks", "liu_6_3", "PRESETS", "by_name"]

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


PRESETS = {"mathworks": mathworks, "liu-6-3": liu_6_3, "liu_6_3": liu_6_3}


def by_name(name: str) -> Platform:
    """A preset by name (``"mathworks"`` or ``"liu-6-3"``)."""
    from difflib import get_close_matches

    from .errors import ValidationError
    if isinstance(name, str) and name in PRESETS:
        return PRESETS[name]()
    # difflib is quadratic in the length: no did-you-mean for a string far longer than any preset
    hint = get_close_matches(name, PRESETS, n=1) if isinstance(name, str) and len(name) <= 64 else []
    extra = f" (did you mean {hint[0]!r}?)" if hint else ""
    raise ValidationError("preset", name, f"one of 'mathworks', 'liu-6-3'{extra}")
