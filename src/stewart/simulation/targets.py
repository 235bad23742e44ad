"""The poses a scenario asks for, checked before anything runs: the start, the set point, or a
reference at every sample of the run (legs within the stroke, away from the Euler-angle singularity
and from singular Jacobians), and the legs' end-stops. Errors name the key and the pose."""

from __future__ import annotations

import numpy as np

from ..errors import ValidationError
from ..platform import Platform

__all__ = ["check_pose", "check_stroke", "stroke_limits", "task_target", "check_reference", "REFERENCE_COND_SAMPLES"]


def check_pose(platform: Platform, q: np.ndarray, key: str, singular_cond: float, source: str | None,
                stroke: tuple[float, float] | None = None) -> None:
    """A start or target pose must be reachable: legs inside the stroke, J far from singular."""
    from ..kinematics import leg_lengths, singularity_measures
    if abs(np.cos(q[3])) < 1e-6:
        raise ValidationError(key, q.tolist(), "beta away from +-pi/2 (the Euler-angle singularity)", source)
    with np.errstate(all="ignore"):  # a wild pose overflows: say so below, not as a warning
        L = leg_lengths(platform, q)
    if not np.all(np.isfinite(L)):
        raise ValidationError(key, q.tolist(), "a pose with finite leg lengths", source)
    stroke = platform.stroke if stroke is None else stroke
    if stroke is not None and (np.any(L < stroke[0]) or np.any(L > stroke[1])):
        raise ValidationError(key, q.tolist(), f"a pose whose leg lengths {np.round(L, 4).tolist()} lie within the "
                              f"stroke {list(stroke)} m", source)
    try:
        with np.errstate(all="ignore"):
            cond = singularity_measures(platform, q).cond_F
    except np.linalg.LinAlgError:
        cond = np.inf
    # the run stops on cond_F(J) (cheap in the loop), so a pose is judged by the same number: one the
    # loader accepts never stops the run as singular at its first sample
    if not cond < singular_cond:
        raise ValidationError(key, q.tolist(), f"a pose away from singularities: cond_F(J) = {cond:.3g} >= "
                              f"simulation.singular_cond = {singular_cond:.3g}", source)


def check_stroke(stroke, source: str | None = None) -> tuple[float, float]:
    """``[actuator] stroke`` as ``(L_min, L_max)`` [m]: two finite real numbers, 0 <= L_min < L_max.

    NaN would turn the end-stops off without a word (every comparison with it is false), and a
    reversed pair would stop every run at its first sample.

    Raises
    ------
    ValidationError
        Field ``actuator.stroke``, naming the value.
    """
    allowed = "[L_min, L_max]: two finite numbers with 0 <= L_min < L_max [m]"
    try:
        lo, hi = stroke
        ok = all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
                 for v in (lo, hi))
    except (TypeError, ValueError):  # not a pair
        ok = False
    if not ok:
        raise ValidationError("actuator.stroke", stroke, allowed, source)
    lo, hi = float(lo), float(hi)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
        raise ValidationError("actuator.stroke", list(stroke), allowed, source)
    return lo, hi


def stroke_limits(a, plant: Platform, source) -> tuple[float, float] | None:
    """The legs' end-stops: ``[actuator] stroke`` (checked), else the plant's own."""
    return plant.stroke if a.stroke is None else check_stroke(a.stroke, source)


#: Reference samples checked against the workspace at load time (the stroke at every sample of
#: the run is checked cheaply; cond_2(J) at this many, evenly spread).
REFERENCE_COND_SAMPLES = 200


def task_target(task, plant: Platform, stroke, singular_cond: float, source, base_dir):
    """(reference or None, q_d(0), q0, q'(0)) of the task, the reference checked along the run. With a
    ``task.tool_point`` the task's poses are the point's: they come back as the top's
    (:mod:`stewart.trajectory.tool`)."""
    from ..trajectory.tool import frame_pose
    point = getattr(task, "tool_point", None)
    top = (lambda pose: np.array(pose, dtype=float)) if point is None else (lambda pose: frame_pose(pose, point))
    if task.reference is None:
        return None, top(task.qd), top(task.q0), np.zeros(6)
    from ..trajectory import reference_from_dict
    reference = reference_from_dict(task.reference, source=source, base_dir=base_dir, duration=task.duration)
    if point is not None:
        from ..trajectory.tool import ToolPoint
        reference = ToolPoint(reference, point)
    n = int(round(task.duration / task.control_period))
    t = np.arange(n + 1) * task.control_period
    qd, qd_dot, _ = reference.evaluate(t)
    check_reference(plant, t, qd, stroke, singular_cond, source)
    if task.q0 is None:
        return reference, qd[0].copy(), qd[0].copy(), qd_dot[0].copy()
    return reference, qd[0].copy(), top(task.q0), np.zeros(6)


def check_reference(plant: Platform, t, qd, stroke, singular_cond: float, source) -> None:
    """The reference stays where the platform can go: legs within the stroke at every sample, and
    J away from singular at :data:`REFERENCE_COND_SAMPLES` of them."""
    from .. import fast
    from .._jit.kernels import pack
    from .._jit.sampling import legs_along
    from ..kinematics.arguments import POSITION_LIMIT
    if not np.all(np.isfinite(qd)):
        k = int(np.flatnonzero(~np.all(np.isfinite(qd), axis=1))[0])
        raise ValidationError("task.reference", f"q_d({t[k]:g} s) = {qd[k].tolist()}", "a finite reference", source)
    far = np.flatnonzero(np.abs(qd[:, :3]).max(axis=1) > POSITION_LIMIT)
    if far.size:  # the model's own bound (the squared leg lengths overflow beyond), named as the scenario's
        k = int(far[0])
        raise ValidationError("task.reference", f"q_d({t[k]:g} s) = {qd[k].tolist()}", f"a reference whose X, Y, Z "
                              f"stay within {POSITION_LIMIT:g} m", source)
    if stroke is not None:
        L, _ = np.empty_like(qd), np.empty_like(qd)
        legs_along(pack(plant), np.ascontiguousarray(qd), np.zeros_like(qd), L, _)
        bad = np.flatnonzero(np.any((L < stroke[0]) | (L > stroke[1]), axis=1))
        if bad.size:
            k = int(bad[0])
            raise ValidationError("task.reference", f"q_d({t[k]:g} s) = {np.round(qd[k], 6).tolist()}",
                                  f"a reference whose leg lengths stay within the stroke {list(stroke)} m "
                                  f"(there: {np.round(L[k], 4).tolist()})", source)
    c = np.cos(qd[:, 3])
    bad = np.flatnonzero((np.abs(c) < 1e-6) | (np.r_[c[1:] * c[:-1], 1.0] <= 0))  # at or across +-pi/2
    if bad.size:
        k = int(bad[0])
        raise ValidationError("task.reference", f"q_d({t[k]:g} s) = {np.round(qd[k], 6).tolist()}",
                              "a reference whose beta stays away from +-pi/2 (the Euler-angle singularity)", source)
    idx = np.unique(np.linspace(0, len(t) - 1, REFERENCE_COND_SAMPLES).astype(int))
    with np.errstate(all="ignore"):
        sv = np.linalg.svd(fast.jacobian(plant, np.ascontiguousarray(qd[idx])), compute_uv=False)  # (n, 6)
        cond = np.sqrt(np.sum(sv**2, axis=1) * np.sum(sv**-2.0, axis=1))  # cond_F(J), the run's stop test
    bad = np.flatnonzero(~(cond < singular_cond))
    if bad.size:
        k = int(idx[bad[0]])
        raise ValidationError("task.reference", f"q_d({t[k]:g} s) = {np.round(qd[k], 6).tolist()}",
                              f"a reference away from singularities: cond_F(J) = {cond[bad[0]]:.3g} >= "
                              f"simulation.singular_cond = {singular_cond:.3g}", source)
