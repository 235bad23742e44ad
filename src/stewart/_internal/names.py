"""Names that become file names: scenario, controller, platform and campaign names.

A name is written into paths (``DIR/<controller>.csv``), so it must not be able to leave the
output folder or break a file system: one to 64 characters, starting with a letter or digit,
then letters, digits, ``_``, ``.``, ``+`` or ``-``. No slash, no ``..`` at the start, no spaces,
no markup.
"""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import AfterValidator

from ..errors import ValidationError

__all__ = ["SAFE_NAME", "NAME_RULE", "check_name", "SafeName"]

#: The pattern every name must match in full.
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")
#: The rule in words, for error messages.
NAME_RULE = ("a name of 1-64 characters: a letter or digit, then letters, digits, '_', '.', '+' or '-' "
             "(it becomes a file name)")


def check_name(value: object, field: str, source: str | None = None) -> str:
    """Return ``value`` if it is a safe name; raise :class:`ValidationError` naming ``field`` otherwise."""
    if not isinstance(value, str) or SAFE_NAME.fullmatch(value) is None:
        raise ValidationError(field, value, NAME_RULE, source)
    return value


def _pydantic_check(value: str) -> str:
    if SAFE_NAME.fullmatch(value) is None:
        raise ValueError(NAME_RULE)  # pydantic reports it with the key and the value
    return value


#: A pydantic field type for a safe name (use ``Annotated[str, ...]`` semantics, strict str).
SafeName = Annotated[str, AfterValidator(_pydantic_check)]
