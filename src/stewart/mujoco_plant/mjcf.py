"""MJCF generation: the same Stewart platform as a closed-chain MuJoCo model, from a Platform.

Nothing is written by hand per preset: every number comes from the :class:`~stewart.Platform`.

Model layout (``nq = 25``, ``nv = 24``, 18 equality rows, 6 actuators)
----------------------------------------------------------------------
* ``platform``: a free body whose frame is the platform's centre of mass, axes the platform
  frame. Its qpos is ``[p (3), quaternion (4, w first)]``; its qvel ``[p' (3, world frame),
  omega (3, body frame)]``. Sites ``top<i>`` at ``r_i``.
* ``leg<i>_lower``: a body at the base point ``b_i`` whose frame has x = ``a1_i`` (the first
  hinge axis, :func:`stewart.dynamics.spin.universal_joint_axes`: horizontal and perpendicular to
  the leg at home), z = ``u_i(home)`` and y = z x x. Two hinges, ``leg<i>_u1`` about its x axis
  and ``leg<i>_u2`` about its y axis, form the base universal joint: the first axis is fixed in the
  base, the second turns with the first, so it stays perpendicular to both ``a1_i`` and the leg.
  Centre of mass ``lower_leg.com_distance`` along z.
* ``leg<i>_upper``: a child body at ``L0_i`` along the lower body's z axis, on a slide joint
  ``leg<i>_slide`` along that axis (qpos = ``L_i - L0_i``). Centre of mass
  ``upper_leg.com_distance`` below its frame origin; site ``tip<i>`` at the origin (the top joint).
* equality: ``connect`` between the sites ``tip<i>`` and ``top<i>`` (a spherical joint). Site-based,
  so the anchor is the site itself: a body-based connect would store the anchor offset computed from
  the model's reference pose and lock in any error of it silently.
* actuators: one ``motor`` per slide, in leg order, gear 1 (ctrl = leg force [N], positive
  extends), no control or force range: the actuator limit is applied by our simulator.
* contacts off, MuJoCo's automatic reset on instability off (a blown-up state must show, not
  silently restart from home); masses and inertias only from ``<inertial>``
  (``inertiafromgeom="false"``, and no geoms at all).

Constraint softness
-------------------
MuJoCo's constraints are soft. ``solref = (2 dt, 1)``: the time constant is tied to the timestep
(2 dt is the smallest MuJoCo accepts without its "refsafe" clamp), critically damped.
``solimp = (d, d, width, 0.5, 2)`` with d = 0.9999, the largest impedance MuJoCo allows. It leaves
a relative acceleration error of order ``1 - d`` and a joint gap that scales as dt^2 (about 1e-7 m
in the `paper` runs at dt = 0.5 ms; docs/mujoco.md has the measurements and the error bound).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from ..dynamics.spin import universal_joint_axes
from ..platform import Platform

__all__ = ["build_mjcf", "leg_frames", "SOLIMP_D", "DEFAULT_INTEGRATOR"]

#: Impedance of the connect constraints (MuJoCo caps it at 0.9999).
SOLIMP_D = 0.9999
#: MuJoCo integrator used by default ("RK4", "Euler", "implicitfast", "implicit").
DEFAULT_INTEGRATOR = "RK4"


def _f(x: float) -> str:
    """A float as MJCF text, exactly (17 significant digits round-trip an IEEE double)."""
    return f"{float(x):.17g}"


def _v(x) -> str:
    return " ".join(_f(c) for c in np.ravel(x))


def leg_frames(platform: Platform) -> np.ndarray:
    """Orientation of each leg's lower-body frame in the world, shape (6, 3, 3).

    Columns: ``x = a1_i`` (first universal-joint axis), ``y = u_i(home) x a1_i`` (second axis at
    home), ``z = u_i(home)`` (the leg axis at home). Orthonormal, right-handed.
    """
    a1 = universal_joint_axes(platform)
    u0 = platform.home_leg_vectors / platform.home_leg_lengths[:, None]
    y = np.cross(u0, a1)
    y /= np.sqrt(np.sum(y * y, axis=1))[:, None]
    return np.stack([a1, y, u0], axis=2)


def build_mjcf(platform: Platform, timestep: float, *, integrator: str = DEFAULT_INTEGRATOR,
               solimp_d: float = SOLIMP_D, solimp_width: float = 1e-3,
               solref_timeconst: float | None = None, solver_tolerance: float = 1e-12) -> str:
    """The MJCF text of ``platform`` as a closed-chain multibody model.

    Parameters
    ----------
    platform : Platform
    timestep : float [s]
        MuJoCo's integration step (the control period divided by the substeps).
    integrator : str
        MuJoCo integrator: "RK4" (default), "Euler" (semi-implicit), "implicitfast" or "implicit".
    solimp_d : float
        Impedance d of the connect constraints, ``solimp = (d, d, width, 0.5, 2)``; at most 0.9999.
    solimp_width : float [m]
        Transition width of the impedance (irrelevant while d0 = d_width).
    solref_timeconst : float, optional [s]
        Constraint time constant; ``2 * timestep`` by default (damping ratio 1).
    solver_tolerance : float
        Tolerance of MuJoCo's Newton solver.

    Returns
    -------
    str
        The MJCF document.
    """
    if not timestep > 0:
        raise ValueError(f"timestep must be > 0, got {timestep!r}")
    tc = 2.0 * timestep if solref_timeconst is None else float(solref_timeconst)
    solref = f"{_f(tc)} 1"
    solimp = f"{_f(solimp_d)} {_f(solimp_d)} {_f(solimp_width)} 0.5 2"
    lo, up, top = platform.lower_leg, platform.upper_leg, platform.top
    I = top.inertia
    fullinertia = _v([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    frames = leg_frames(platform)
    L0 = platform.home_leg_lengths

    # Built as a tree and serialised by ElementTree, which escapes every attribute value: the
    # platform's name (and the integrator) are user text and must not be able to break the XML.
    root = ET.Element("mujoco", model=f"stewart-{platform.name}")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    option = ET.SubElement(root, "option", timestep=_f(timestep), integrator=str(integrator),
                           gravity=f"0 0 {_f(-platform.gravity)}", solver="Newton", jacobian="dense",
                           tolerance=_f(solver_tolerance), iterations="50")
    ET.SubElement(option, "flag", contact="disable", autoreset="disable")
    world = ET.SubElement(root, "worldbody")
    for i in range(6):
        ET.SubElement(world, "site", name=f"base{i + 1}", pos=_v(platform.base_points[i]))
    body = ET.SubElement(world, "body", name="platform", pos=_v(platform.home_position))
    ET.SubElement(body, "freejoint", name="platform_free")
    ET.SubElement(body, "inertial", pos="0 0 0", mass=_f(top.mass), fullinertia=fullinertia)
    for i in range(6):
        ET.SubElement(body, "site", name=f"top{i + 1}", pos=_v(platform.top_points[i]))
    for i in range(6):
        F = frames[i]
        n = i + 1
        lower = ET.SubElement(world, "body", name=f"leg{n}_lower", pos=_v(platform.base_points[i]),
                              xyaxes=f"{_v(F[:, 0])} {_v(F[:, 1])}")
        ET.SubElement(lower, "joint", name=f"leg{n}_u1", type="hinge", axis="1 0 0")
        ET.SubElement(lower, "joint", name=f"leg{n}_u2", type="hinge", axis="0 1 0")
        ET.SubElement(lower, "inertial", pos=f"0 0 {_f(lo.com_distance)}", mass=_f(lo.mass),
                      diaginertia=f"{_f(lo.inertia_transverse)} {_f(lo.inertia_transverse)} {_f(lo.inertia_axial)}")
        upper = ET.SubElement(lower, "body", name=f"leg{n}_upper", pos=f"0 0 {_f(L0[i])}")
        ET.SubElement(upper, "joint", name=f"leg{n}_slide", type="slide", axis="0 0 1")
        ET.SubElement(upper, "inertial", pos=f"0 0 {_f(-up.com_distance)}", mass=_f(up.mass),
                      diaginertia=f"{_f(up.inertia_transverse)} {_f(up.inertia_transverse)} {_f(up.inertia_axial)}")
        ET.SubElement(upper, "site", name=f"tip{n}", pos="0 0 0")
    equality = ET.SubElement(root, "equality")
    for n in range(1, 7):
        ET.SubElement(equality, "connect", name=f"top_joint{n}", site1=f"tip{n}", site2=f"top{n}",
                      solref=solref, solimp=solimp)
    actuator = ET.SubElement(root, "actuator")
    for n in range(1, 7):
        ET.SubElement(actuator, "motor", name=f"leg{n}", joint=f"leg{n}_slide", gear="1",
                      ctrllimited="false", forcelimited="false")
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"
