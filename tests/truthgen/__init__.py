"""An independent truth generator for the thesis_ident rig (see README.md beside this file).

It shares no code with ``hydraulic_sim_pkg``'s model: it reads the same rig YAML with
``yaml`` and its own unit parser (:mod:`.rigspec`), implements every component and effect
itself (:mod:`.parts`, :mod:`.hidden`), in two model forms (:mod:`.lumped`: hoses lumped
into the volumes, RK4; :mod:`.moc`: hoses as distributed lines with wall friction, method of
characteristics), and records like a logger (:mod:`.logger`).

    from tests.truthgen import make
    ds = make("lumped", {"internal_leakage": {"coefficient": 3e-12}}, seed=3)
    ds.write("out/leak")          # export.txt, map.yaml, truth.json
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

if __name__ != "tests.truthgen":  # numba's disk caches record the module by this name
    raise ImportError(f"import the truth generator as tests.truthgen (from the repository "
                      f"root), not as {__name__}")

from . import parts as P
from .hidden import NOT_IN_LIBRARY, draw, effect_names, parameter_vector
from .logger import Recording, record, write_export, write_map
from .rigspec import RigSpec, load_rig

__all__ = ["NOT_IN_LIBRARY", "TRUTHS", "Dataset", "Trace", "default_config", "draw",
           "effect_names", "load_rig", "make", "simulate"]

TRUTHS = ("lumped", "moc", "moc-nofriction", "pi")
#: each form's default step [s] (the pi form's is its implicit integrator's)
DEFAULT_STEP = {"lumped": 2.0e-5, "moc": 2.0e-5, "moc-nofriction": 2.0e-5, "pi": 5.0e-5}
REPO = Path(__file__).resolve().parents[2]


def default_config() -> Path:
    return REPO / "hydraulic_sim_pkg" / "config" / "thesis_ident.yaml"


@dataclass
class Trace:
    """The truth's states on its own time grid (``y[:, parts.Y_*]``)."""

    truth: str
    spec: RigSpec
    hidden: dict[str, dict[str, Any]]
    k: np.ndarray
    dt: float
    t: np.ndarray
    y: np.ndarray
    seconds: float
    extra: dict[str, Any]

    @property
    def command_times(self) -> np.ndarray:
        return np.asarray(self.spec.command_times, float)

    @property
    def command_values(self) -> np.ndarray:
        return np.asarray(self.spec.command_values, float)

    def column(self, slot: int) -> np.ndarray:
        return self.y[:, slot]


def initial_state(spec: RigSpec, k: np.ndarray) -> np.ndarray:
    y = np.zeros(P.N_Y)
    y[P.Y_X] = spec.initial_position
    y[P.Y_PA] = y[P.Y_PB] = y[P.Y_PP] = spec.initial_pressure
    y[P.Y_PT] = P.P_ATM + k[P.K_TC_PB]
    y[P.Y_S1] = y[P.Y_S2] = y[P.Y_S3] = spec.initial_pressure - P.P_ATM
    return y


def simulate(truth: str, hidden: dict[str, dict[str, Any]] | None = None, *,
             config: str | Path | None = None, spec: RigSpec | None = None,
             dt: float | None = None, duration: float | None = None,
             base_air: float = 2e-4, record_every: int = 1) -> Trace:
    """Run the ``truth`` form (``lumped``, ``moc``, ``moc-nofriction``, ``pi``) with
    ``hidden``; ``dt`` the step (default: the form's, ``DEFAULT_STEP``)."""
    if truth not in TRUTHS:
        raise ValueError(f"unknown truth {truth!r}; one of {', '.join(TRUTHS)}")
    dt = DEFAULT_STEP[truth] if dt is None else dt
    hidden = {n: dict(p) for n, p in (hidden or {}).items()}
    spec = spec or load_rig(config or default_config())
    k = parameter_vector(spec, hidden, base_air=base_air)
    t_end = spec.duration if duration is None else duration
    n_steps = round(t_end / dt)
    ct = np.asarray(spec.command_times, float)
    cu = np.asarray(spec.command_values, float)
    y0 = initial_state(spec, k)
    t0 = time.perf_counter()
    extra: dict[str, Any] = {}
    if truth == "lumped":
        from .lumped import integrate

        out = np.empty((n_steps + 1, P.N_Y))
        integrate(y0, k, ct, cu, dt, n_steps, out)
    elif truth in ("moc", "moc-nofriction"):
        from .moc import run_moc

        out, extra = run_moc(spec, y0, k, ct, cu, dt, n_steps,
                             friction=truth == "moc")
    elif truth == "pi":
        from .pinet import run_pi

        out, extra = run_pi(spec, y0, k, ct, cu, dt, n_steps)
    else:
        raise ValueError(f"unknown truth {truth!r}; one of {', '.join(TRUTHS)}")
    t = np.arange(n_steps + 1) * dt
    if record_every > 1:
        t, out = t[::record_every], out[::record_every]
    if not np.all(np.isfinite(out)):
        bad = int(np.argmax(~np.all(np.isfinite(out), axis=1)))
        raise FloatingPointError(f"truth {truth} left the finite range at t = {t[bad]:.6g} s "
                                 f"(hidden {hidden})")
    return Trace(truth, spec, hidden, k, dt * record_every, t, out,
                 time.perf_counter() - t0, extra)


@dataclass
class Dataset:
    trace: Trace
    recording: Recording

    @property
    def hidden(self) -> dict[str, dict[str, Any]]:
        return self.trace.hidden

    def write(self, out_dir: str | Path, name: str = "export") -> dict[str, Path]:
        """``<name>.txt`` (the logger export), ``<name>_map.yaml``, ``<name>_truth.json``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"export": write_export(self.recording, out / f"{name}.txt", name),
                 "map": write_map(out / f"{name}_map.yaml"),
                 "truth": out / f"{name}_truth.json"}
        info = {**self.recording.meta, "config": self.trace.spec.source,
                "truth_seconds": round(self.trace.seconds, 3),
                "not_in_library": [n for n in self.hidden if n in NOT_IN_LIBRARY]}
        paths["truth"].write_text(json.dumps(info, indent=1, default=_jsonable))
        return paths


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | np.ndarray):
        return list(value)
    raise TypeError(type(value))


def make(truth: str = "lumped", hidden: dict[str, dict[str, Any]] | None = None, *,
         seed: int = 0, effects: tuple[str, ...] | list[str] = (), offset: float | None = None,
         analog_command: bool = False, config: str | Path | None = None,
         dt: float | None = None, rate: float = 1.0e4) -> Dataset:
    """A dataset: ``hidden`` values as given, plus random draws (``seed``) for each name in
    ``effects``; a logger start ``offset`` (default: drawn in 0.05-0.25 s, off the 1 ms
    grid)."""
    rng = np.random.default_rng([seed, 31337])
    hid = {n: dict(p) for n, p in (hidden or {}).items()}
    for name in effects:
        hid[name] = {**draw(name, rng), **hid.get(name, {})}
    if offset is None:
        offset = float(rng.uniform(0.05, 0.25))
        if abs(offset * 1e3 - round(offset * 1e3)) < 0.05:  # keep it off the 1 ms grid
            offset += 3.7e-4
    trace = simulate(truth, hid, config=config, dt=dt)
    return Dataset(trace, record(trace, seed=seed, offset=offset, rate=rate,
                                 analog_command=analog_command))
