"""The cueing's parameters (the classical washout's, the governor's, the perception model's and the MPC's): a TOML
file's sections, their defaults and units.

Every key is optional; a file may set only what it changes. Three-vectors are per axis (x, y, z of the
vehicle's body frame; for rates, roll, pitch and yaw). Angles and rates are in rad and rad/s.

.. code-block:: toml

    eye_point = [0.0, 0.0, 0.8] # [m]: the driver's eye in the platform's frame, from its reference point

    [specific_force]            # the driver's specific force, before the filters
    scale = [0.5, 0.5, 0.5]     # k_f: the deviation from rest, f - (0, 0, g), is multiplied by it
    limit = [3.0, 3.0, 3.0]     # [m/s^2]: |k_f (f - (0, 0, g))| is capped here, per axis

    [translation]               # the high-passed part, delivered by moving the eye point
    order = 3                   # 2 or 3: the high-pass on the acceleration
    omega_n = [2.5, 2.5, 3.0]   # [rad/s]: its second-order break
    zeta = [1.0, 1.0, 1.0]      # its damping
    omega_b = [0.5, 0.5, 0.5]   # [rad/s]: the third order's first-order break

    [tilt]                      # the low-passed part of f_x, f_y, delivered by tilting against gravity
    omega_n = 4.0               # [rad/s]: the second-order low-pass
    zeta = 1.0                  # its damping, at least 1 (so the low-pass never overshoots its input)
    rate_limit = 0.0524         # [rad/s]: the tilt's rate, below the rotation a driver perceives (3 deg/s)
    acceleration_limit = 0.1745 # [rad/s^2]: the tilt's angular acceleration (10 deg/s^2)
    smoothing = 0.0             # [rad/s]: a critically damped low-pass after the limits (0: none)

    [rotation]                  # the vehicle's angular rate, high-passed to platform rotation
    scale = [0.5, 0.5, 0.5]
    order = 1                   # 1 or 2
    omega_n = [1.0, 1.0, 1.0]   # [rad/s]
    zeta = [1.0, 1.0, 1.0]      # (order 2)

    [governor]                  # where the motion would leave a limit: the smallest scaling towards home
    width = 0.5                 # [s]: how fast the scale may change (stewart.cueing.governor)
    stroke_margin = 0.005       # [m]: stroke the check and the governor keep free at each end
    max_rounds = 20

    [vestibular]                # the perception model the comparison and the MPC use (stewart.cueing.vestibular)
    otolith_tau = [13.2, 5.33, 0.66] # [s]: tau_a, tau_L, tau_S of (tau_a s + 1) / ((tau_L s + 1) (tau_S s + 1))
    canal_tau = [5.73, 80.0]    # [s]: tau_L, tau_a of tau_L tau_a s^2 / ((tau_L s + 1) (tau_a s + 1))

    [mpc]                       # model-predictive cueing (stewart cue --method mpc; stewart.cueing.mpc)
    update_rate = 10.0          # [Hz]: one optimisation per period, its first input held over it
    horizon = 1.5               # [s]: the prediction horizon
    perceived_force = [1.0, 1.0, 1.0]  # weights on the perceived specific force's error, per axis [(m/s^2)^-2]
    perceived_rate = [10.0, 10.0, 10.0] # on the perceived angular rate's error [(rad/s)^-2]
    position = [20.0, 20.0, 20.0] # on the eye point's displacement from home [m^-2]: the washout
    velocity = [2.0, 2.0, 2.0]  # on its velocity [(m/s)^-2]
    angle = [0.2, 0.2, 5.0]     # on roll, pitch, yaw [rad^-2]: small on roll and pitch, which tilt
    angular_rate = [1.0, 1.0, 1.0] # on the Euler rates [(rad/s)^-2]
    acceleration = [0.001, 0.001, 0.001] # on the eye point's acceleration, the input [(m/s^2)^-2]
    angular_acceleration = [0.01, 0.01, 0.01] # on the angular acceleration, the input [(rad/s^2)^-2]
    acceleration_limit = [5.0, 5.0, 5.0] # [m/s^2]: |input| bounds
    angular_acceleration_limit = [2.0, 2.0, 2.0] # [rad/s^2]
    stroke_margin = 0.01        # [m]: the linearised leg constraints keep this much stroke free at each end
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic import ValidationError as PydanticValidationError

__all__ = ["WashoutParams", "load_washout_params", "washout_params_from_dict"]

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Vector = Annotated[list[float], Field(min_length=3, max_length=3)]
PositiveVector = Annotated[list[Positive], Field(min_length=3, max_length=3)]
NonNegativeVector = Annotated[list[NonNegative], Field(min_length=3, max_length=3)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True, frozen=True)


class SpecificForce(_Strict):
    scale: NonNegativeVector = Field([0.5, 0.5, 0.5], description="k_f per axis: the deviation from rest is scaled by it.")
    limit: PositiveVector = Field([3.0, 3.0, 3.0], description="[m/s^2] cap on the scaled deviation, per axis.")


class Translation(_Strict):
    order: Literal[2, 3] = Field(3, description="The high-pass's order on the acceleration (3: no steady offset).")
    omega_n: PositiveVector = Field([2.5, 2.5, 3.0], description="[rad/s] the second-order break.")
    zeta: PositiveVector = Field([1.0, 1.0, 1.0], description="The second-order damping.")
    omega_b: PositiveVector = Field([0.5, 0.5, 0.5], description="[rad/s] the third order's first-order break.")


class Tilt(_Strict):
    omega_n: Positive = Field(4.0, description="[rad/s] the low-pass's break.")
    zeta: float = Field(1.0, ge=1.0, description="The low-pass's damping (>= 1: its output stays within its input's bounds).")
    rate_limit: Positive = Field(0.0524, description="[rad/s] the tilt's largest rate.")
    acceleration_limit: Positive = Field(0.1745, description="[rad/s^2] the tilt's largest angular acceleration.")
    smoothing: NonNegative = Field(0.0, description="[rad/s] the break of a critically damped second-order low-pass "
                                   "after the limits (0: none): it bounds the tilt's angular jerk.")


class Rotation(_Strict):
    scale: NonNegativeVector = Field([0.5, 0.5, 0.5], description="Per axis (roll, pitch, yaw).")
    order: Literal[1, 2] = Field(1, description="The high-pass's order on the Euler rates.")
    omega_n: PositiveVector = Field([1.0, 1.0, 1.0], description="[rad/s] the break.")
    zeta: PositiveVector = Field([1.0, 1.0, 1.0], description="The damping (order 2).")


class Governor(_Strict):
    width: Positive = Field(0.5, description="[s] how fast the governor's scale may change: its smoothing half-width.")
    stroke_margin: NonNegative = Field(0.005, description="[m] the stroke the check and the governor keep free at "
                                       "each end (room for the tracking error).")
    max_rounds: int = Field(20, ge=0, le=200, description="Rounds of tightening where a limit is still left.")


class Vestibular(_Strict):
    otolith_tau: Annotated[list[Positive], Field(min_length=3, max_length=3)] = Field(
        [13.2, 5.33, 0.66], description="[s] tau_a, tau_L, tau_S of the otolith model (Young and Meiry 1968).")
    canal_tau: Annotated[list[Positive], Field(min_length=2, max_length=2)] = Field(
        [5.73, 80.0], description="[s] tau_L (the cupula) and tau_a (the adaptation) of the canal model.")


class Mpc(_Strict):
    update_rate: Positive = Field(10.0, description="[Hz] optimisations per second.")
    horizon: Positive = Field(1.5, description="[s] the prediction horizon (at least one update period).")
    perceived_force: NonNegativeVector = Field([1.0, 1.0, 1.0], description="Weights on the perceived specific "
                                               "force's error [(m/s^2)^-2].")
    perceived_rate: NonNegativeVector = Field([10.0, 10.0, 10.0], description="Weights on the perceived angular "
                                              "rate's error [(rad/s)^-2].")
    position: NonNegativeVector = Field([20.0, 20.0, 20.0], description="[m^-2] on the eye point's displacement.")
    velocity: NonNegativeVector = Field([2.0, 2.0, 2.0], description="[(m/s)^-2] on its velocity.")
    angle: NonNegativeVector = Field([0.2, 0.2, 5.0], description="[rad^-2] on roll, pitch, yaw.")
    angular_rate: NonNegativeVector = Field([1.0, 1.0, 1.0], description="[(rad/s)^-2] on the Euler rates.")
    acceleration: PositiveVector = Field([0.001, 0.001, 0.001], description="[(m/s^2)^-2] on the input acceleration.")
    angular_acceleration: PositiveVector = Field([0.01, 0.01, 0.01], description="[(rad/s^2)^-2] on the input "
                                                 "angular acceleration.")
    acceleration_limit: PositiveVector = Field([5.0, 5.0, 5.0], description="[m/s^2] bounds of the input acceleration.")
    angular_acceleration_limit: PositiveVector = Field([2.0, 2.0, 2.0], description="[rad/s^2] bounds of the input "
                                                       "angular acceleration.")
    stroke_margin: NonNegative = Field(0.01, description="[m] stroke the linearised leg constraints keep free.")


class WashoutParams(_Strict):
    """The cueing's parameters (the module docstring has the file and the defaults)."""

    specific_force: SpecificForce = SpecificForce()
    translation: Translation = Translation()
    tilt: Tilt = Tilt()
    rotation: Rotation = Rotation()
    governor: Governor = Governor()
    vestibular: Vestibular = Vestibular()
    mpc: Mpc = Mpc()
    eye_point: Vector = Field([0.0, 0.0, 0.8], description="[m] the eye in the platform frame.")


def washout_params_from_dict(data: dict, source: str | None = None) -> WashoutParams:
    """Validate a parsed mapping; errors name the key, the value and the file."""
    from ..platform.toml_file import raise_from_pydantic

    try:
        return WashoutParams.model_validate(data)
    except PydanticValidationError as err:
        raise_from_pydantic(err, WashoutParams, source)


def load_washout_params(path: str | Path | None) -> WashoutParams:
    """The parameters of a TOML file, or the defaults for None."""
    if path is None:
        return WashoutParams()
    from ..platform.toml_file import read_toml

    return washout_params_from_dict(read_toml(path, "washout parameters"), str(path))
