"""The error ledger: one JSON line per compare or diagnose, so a user sees the error fall
across model versions (config hash, enabled effects, metrics)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any


def append(path: str | Path, kind: str, record: dict[str, Any]) -> dict[str, Any]:
    """Append ``record`` with its kind and time; returns what was written."""
    entry = {"time": time.strftime("%Y-%m-%dT%H:%M:%S"), "kind": kind, **record}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", encoding="utf-8") as fh:
        fh.write(json.dumps(entry, default=float) + "\n")
    return entry


def read(path: str | Path) -> list[dict[str, Any]]:
    """Every entry; a line that is not JSON is skipped and reported by its number."""
    path = Path(path)
    if not path.is_file():
        return []
    out = []
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            out.append({"kind": "unreadable", "line": i})
    return out


def compare_record(metrics: dict[str, Any]) -> dict[str, Any]:
    """The ledger's view of a comparison."""
    return {
        "measured": metrics["measured"],
        "config": metrics["config"],
        "config_hash": metrics["config_hash"],
        "enabled_effects": metrics["enabled_effects"],
        "error": metrics["error"],
        "signals": {n: {k: s[k] for k in ("rmse", "nrmse", "fit_percent", "r2", "max_error",
                                          "unit")}
                    for n, s in metrics["signals"].items()},
    }
