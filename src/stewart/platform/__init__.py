"""The platform layer: the fixed description of a Stewart platform (`bodies`: `Platform`, its
rigid bodies and limits), the built-in platforms (`presets`) and the platform file format (`toml_file`).
"""

from .bodies import GRAVITY, LegBody, Platform, RigidBody

__all__ = ["Platform", "RigidBody", "LegBody", "GRAVITY"]
