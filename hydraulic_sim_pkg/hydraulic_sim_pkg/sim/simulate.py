"""One entry point for every config: component networks and the seed 002 servo model."""

from __future__ import annotations

from typing import Any

from ..errors import ConfigError
from .config import RigConfig


def simulate_config(cfg: RigConfig, duration: float | None = None, *, progress=None,
                    record_every: int = 1) -> tuple[Any, dict[str, Any]]:
    """Run ``cfg``; returns (result object, metrics dict).

    The metrics say which engine ran it: ``engine`` is ``"compiled"`` (the network in one
    compiled loop, ``sim.compiled``) or ``"python"``, and then ``python_because`` says why.
    ``record_every`` = N records a network's signals at every N-th exchange step only
    (``sim.runner.run``); the metrics are then those of the coarser record.
    """
    if cfg.model == "network":
        from .metrics import summarize
        from .runner import run

        res = run(cfg, duration, progress=progress, record_every=record_every)
        metrics = summarize(res)
        metrics["engine"] = res.info["engine"]
        if res.info["engine"] == "python":
            metrics["python_because"] = res.info.get("python_because")
        return res, metrics
    if cfg.model == "servo_lever":
        from ..physics import servo

        params = servo.params_from_config(cfg.raw, cfg.source)
        metrics = servo.report(params)
        metrics["engine"] = "python"
        metrics["python_because"] = ("the servo_lever model is a linear ODE solved with scipy, "
                                     "not a component network")
        return params, metrics
    raise ConfigError(f"unknown model {cfg.model!r}; network or servo_lever", source=cfg.source,
                      key="model")
