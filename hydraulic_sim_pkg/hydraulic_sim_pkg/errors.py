"""Exception types, one per failure domain. Each message says what, where and what was expected."""

from __future__ import annotations


class HydrigError(Exception):
    """Base of every error this package raises on purpose."""


class ConfigError(HydrigError):
    """A rig config or parameter is invalid: names the file, the key, the value and the range."""

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        key: str | None = None,
    ) -> None:
        self.source = source
        self.key = key
        self.message = message
        where = ", ".join(part for part in (source, key and f"key '{key}'") if part)
        super().__init__(f"{where}: {message}" if where else message)


class SimulationError(HydrigError):
    """The simulation left its valid domain (non-finite state, step too large)."""


class LoggerFileError(HydrigError):
    """A data-logger export cannot be read: names the file, the line and what was expected."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None) -> None:
        self.path = path
        self.line = line
        self.message = message
        where = str(path) if path else ""
        if line is not None:
            where = f"{where}:{line}" if where else f"line {line}"
        super().__init__(f"{where}: {message}" if where else message)


class BagError(HydrigError):
    """A rosbag2 cannot be read or written as needed (missing topic, wrong type, bad stamps)."""


class GraphError(HydrigError):
    """The ROS graph failed: names the node and what it was waiting for."""
