"""The built-in platforms, under the name users import (``from stewart.presets import mathworks``).

Their home is :mod:`stewart.platform.presets`, in the platform layer. Importing this name binds that
very module (one module object, two names), so ``stewart.presets is stewart.platform.presets``.
"""

import sys

from .platform import presets as _home

sys.modules[__name__] = _home
