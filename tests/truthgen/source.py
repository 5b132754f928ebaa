"""The truth generator as a measurement source for ``analysis.identify`` (its ``Generator``).

The bridge only: the generator makes and writes the files; they are read back the way a
user's files are, through the project's logger reader and a channel map
(``analysis.measurement.from_hydac``). Nothing of the model's physics or simulation is used.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from . import TRUTHS, make
from .hidden import draw

IMPLICIT = ("pi",)  # forms with a stiff implicit integrator (no finer step for the contact)


#: library effects for what a form always has (not hidden; see TruthGenerator.structural)
STRUCTURAL = {"moc": ("line_friction",), "pi": ("line_friction", "hose_compliance")}


class TruthGenerator:
    """``identify.Generator`` over a truth form (``lumped``, ``moc``, ``moc-nofriction``,
    ``pi``).

    ``analog_command``: the command channel through a noisy analogue input; ``keep``: a
    directory to keep each case's files in (default: a temporary one, removed);
    ``contact_dt``: the step for runs with the telescopic coupling hidden (default: ``dt``;
    the 2e-5 s step is not converged when a large stage nearly stalls the rod: README,
    "Known limit of the 2e-5 s step"; the ``pi`` form's implicit integrator needs no finer
    step there and ignores it); ``dt`` default: the form's (``truthgen.DEFAULT_STEP``)."""

    def __init__(self, truth: str = "lumped", *, analog_command: bool = False,
                 keep: str | Path | None = None, config: str | Path | None = None,
                 dt: float | None = None, contact_dt: float | None = None) -> None:
        if truth not in TRUTHS:
            raise ValueError(f"unknown truth {truth!r}; one of {', '.join(TRUTHS)}")
        self.truth = truth
        self.name = truth + (" (analogue command)" if analog_command else "")
        self.analog_command = analog_command
        self.keep = Path(keep) if keep else None
        self.config = config
        self.dt = dt
        self.contact_dt = None if truth in IMPLICIT else contact_dt
        self.last: Any = None  # the last Dataset made

    #: the generator's hidden air sits in the cylinder chambers only, in both forms; the
    #: lumped form converts a hose's flow into a chamber at the upstream specific volume (a
    #: steady slow-down, as the library's dispersed ``entrained_air`` gives), the MOC form at
    #: the chamber's (compliance only, the library's ``chamber_air``): either names it
    FOUND_AS: ClassVar[dict[str, tuple[str, ...]]] = {
        "entrained_air": ("entrained_air", "chamber_air")}

    @property
    def structural(self) -> tuple[str, ...]:
        """Library effects for what this form always has (not hidden): the MOC's and the pi
        form's hose wall friction is ``line_friction``, the pi form's hose walls
        ``hose_compliance``; a model without them may select them, and the bench reports
        the hidden effect's rank beside them as well."""
        return STRUCTURAL.get(self.truth, ())

    def found_as(self, effect: str) -> tuple[str, ...]:
        """The library effects that name the hidden ``effect`` (``identify.Generator``)."""
        return self.FOUND_AS.get(effect, (effect,))

    def draw(self, effect: str, rng: np.random.Generator) -> dict[str, Any]:
        return draw(effect, rng)

    def draw_and_measure(self, effects: Sequence[str], seed: int, own_streams: bool = False):
        """(drawn, measured): ``effects`` hidden with values drawn as
        ``analysis.identify.run_case`` draws them (from ``seed``'s one stream, each effect's
        draw and then the logger's start offset; with ``own_streams`` each effect from its own
        stream of ``seed``) and the run measured with them."""
        from hydraulic_sim_pkg.analysis.identify import effect_rng

        rng = np.random.default_rng(seed)
        drawn = {n: self.draw(n, effect_rng(seed, n) if own_streams else rng) for n in effects}
        return drawn, self.measure(drawn, seed, float(rng.uniform(0.05, 0.25)))

    def measure(self, hidden: dict[str, dict[str, Any]], seed: int, offset: float):
        from hydraulic_sim_pkg.analysis.measurement import from_hydac

        ds = make(self.truth, hidden, seed=seed, offset=offset,
                  analog_command=self.analog_command, config=self.config,
                  dt=self.contact_dt if self.contact_dt and "telescopic_coupling" in hidden
                  else self.dt)
        self.last = ds
        stem = f"{self.truth}_{'+'.join(hidden) or 'none'}_{seed}"
        if self.keep is not None:
            paths = ds.write(self.keep, stem)
            return from_hydac(paths["export"], paths["map"])
        with tempfile.TemporaryDirectory(prefix="truthgen_") as tmp:
            paths = ds.write(tmp, stem)
            return from_hydac(paths["export"], paths["map"])
