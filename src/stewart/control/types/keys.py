"""The building blocks of the controller types' params models: the value types of a scenario key
(a gain is a number, that value times the identity, or a list of 6, or of 3, a diagonal) and the
strict model every type's keys are read with."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Params", "Vec3", "Vec6", "Gain3", "Gain6", "Feedforward", "FEEDFORWARD_DOC"]

Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Gain6 = float | Vec6
Gain3 = float | Vec3
Feedforward = Literal["none", "reference"]
FEEDFORWARD_DOC = "reference: add M(q_d) q_d'' + C(q_d, q_d') q_d'."


class Params(BaseModel):
    """The keys of one ``[[controller]]`` type. Strict, as every scenario table: ``true``, ``"0.2"``
    or ``[5]`` is not a number (an integer for a float is fine); any other key is refused."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)
