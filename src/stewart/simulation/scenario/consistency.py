"""The checks that span several parts of a scenario, or a part and the platform or the run.

Two kinds, by who runs them:

* on every :class:`~stewart.simulation.Scenario` built (``dataclasses.replace`` included), cheap
  and structural: the run's length against the row budget (:func:`check_timing`) and the
  controllers (:func:`check_controllers`);
* once, by the loader, on what a file gives (:func:`check_in_run`): the poses against the platform
  and its stroke, the reference against the controllers' types, every time window inside the run,
  and the plant against its engine (:func:`check_engine`). Code that derives a scenario (a shorter
  run of a loaded one, a fault added) may leave a window past the end: it then never opens.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...control.registry import lookup as lookup_type
from ...errors import ValidationError
from ...platform import Platform
from ..targets import check_pose
from .controllers import ControllerSpec
from .values import ROW_BYTES, default_max_rows

if TYPE_CHECKING:
    from .whole import Scenario

__all__ = ["check_timing", "check_controllers", "check_in_run", "check_engine"]


def check_timing(T: float, control_period: float, max_rows: int | None, source: str | None = None) -> None:
    """The run's length: at least one period, a whole number of them, and rows within the budget.

    Floating-point division never raises, so ``T / control_period`` is safe even for 1e308 / 1e-300 (inf); the
    budget is checked before anything rounds it to an integer or allocates.

    Parameters
    ----------
    T, control_period : float [s]
        ``task.duration`` and ``task.control_period``, each already a finite number > 0.
    max_rows : int or None
        ``simulation.max_rows``; None: :func:`~stewart.simulation.scenario.default_max_rows`.
    """
    budget = default_max_rows() if max_rows is None else max_rows
    rows = T / control_period + 2  # simulate keeps n + 2 rows
    if not rows <= budget:
        where = (
            "simulation.max_rows"
            if max_rows is not None
            else (f"the default: 1/4 of physical memory at {ROW_BYTES} B a row; raise it with [simulation] max_rows")
        )
        raise ValidationError(
            "task.duration",
            T,
            f"a run within the row budget: task.duration / task.control_period = "
            f"{T:g} / {control_period:g} s gives {rows:.4g} rows, more than {budget} ({where})",
            source,
        )
    if control_period > T:
        raise ValidationError("task.control_period", control_period, f"at most task.duration = {T}", source)
    n = T / control_period
    if abs(n - round(n)) > 1e-9 * n:
        raise ValidationError(
            "task.control_period", control_period, f"a divisor of task.duration = {T} (got {n:.6g} periods)", source
        )


def check_controllers(controllers, source: str | None = None) -> None:
    """A non-empty tuple of :class:`ControllerSpec` with unique names."""
    if not (isinstance(controllers, tuple) and controllers and all(isinstance(c, ControllerSpec) for c in controllers)):
        raise ValidationError("controller", controllers, "a non-empty tuple of ControllerSpec", source)
    names = [c.name for c in controllers]
    if len(set(names)) != len(names):
        raise ValidationError("controller.name", names, "unique controller names", source)


def check_in_run(sc: "Scenario") -> None:
    """What a file's scenario must satisfy against its platform and its run (a reference's own
    samples are checked as it is read, :func:`stewart.simulation.targets.task_target`)."""
    T, source = sc.duration, sc.source
    for i, d in enumerate(sc.disturbances):
        if d.start >= T:
            raise ValidationError(f"disturbance[{i}].start", d.start, f"before the end of the run ({T} s)", source)
    for i, spec in enumerate(sc.controllers):
        if sc.reference is not None and not lookup_type(spec.type).tracking:
            raise ValidationError(
                f"controller[{i}].type",
                spec.type,
                "a type that tracks a reference, as [task.reference] asks (this type declares set points only)",
                source,
            )
    check_pose(sc.plant, sc.q0, "task.q0", sc.singular_cond, source, sc.stroke)
    if sc.reference is None:
        check_pose(sc.plant, sc.qd, "task.qd", sc.singular_cond, source, sc.stroke)
    if sc.transient >= T:
        raise ValidationError("task.transient", sc.transient, f"a time within the run (< {T} s)", source)
    if sc.stale_start is not None and sc.stale_start >= T:
        raise ValidationError("sensor.stale_start", sc.stale_start, f"a time within the run (< {T} s)", source)
    for i, f in enumerate(sc.actuator_faults):
        if f.start >= T:
            raise ValidationError(
                f"actuator_fault[{i}].start", f.start, f"a window start < stop = {f.stop} inside the run (< {T} s)", source
            )
    if sc.engine == "mujoco":  # what validates for the analytic model may not compile in MuJoCo
        check_engine(sc.plant, "mujoco", sc.force_limit, source)


def check_engine(plant: Platform, engine: str, force_limit: float, source: str | None = None) -> None:
    """Refuse a plant that ``engine`` cannot simulate (``"analytic"`` takes every valid Platform)."""
    if engine == "mujoco":
        from ...mujoco_plant.requirements import check_platform_for_mujoco

        check_platform_for_mujoco(plant, force_limit=force_limit, source=source)
