"""Physical effects as plug-ins (DESIGN.md, principle 4). See ``base`` and ``registry``."""

from .base import Effect, overrides

__all__ = ["Effect", "overrides"]
