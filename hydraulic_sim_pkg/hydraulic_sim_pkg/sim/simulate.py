"""One entry point for every config: component networks and the seed 002 servo model."""

from __future__ import annotations

from typing import Any

from ..errors import ConfigError
from .config import RigConfig


def simulate_config(cfg: RigConfig, duration: float | None = None, *, progress=None
                    ) -> tuple[Any, dict[str, Any]]:
    """Run ``cfg``; returns (result object, metrics dict)."""
    if cfg.model == "network":
        from .metrics import summarize
        from .runner import run

        res = run(cfg, duration, progress=progress)
        return res, summarize(res)
    if cfg.model == "servo_lever":
        from ..physics import servo

        params = servo.params_from_config(cfg.raw, cfg.source)
        return params, servo.report(params)
    raise ConfigError(f"unknown model {cfg.model!r}; network or servo_lever", source=cfg.source,
                      key="model")
