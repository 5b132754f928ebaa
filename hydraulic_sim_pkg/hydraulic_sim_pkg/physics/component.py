"""The component contract: ports coupled by transmission lines, stepped in lockstep.

A component is a plain Python object with named *ports*, scalar *inputs* and *outputs*, and
a :meth:`Component.step` over one exchange interval ``[t, t + h]``. The same object is stepped
by the in-process runner (``sim.runner``) and by its ROS node (``nodes``), so both produce the
same numbers.

Ports (TLM, after Hopsan; Krus and Braun). Each port has an effort ``e`` (pressure [Pa] or
force [N]) and a flow ``f`` (volume flow [m^3/s] or velocity [m/s]), with ``f`` positive *into
the component*. A line delivers, for the whole interval, the wave ``c`` and the characteristic
impedance ``zc`` at this end; the port then obeys the line's boundary law

    e = c - zc * f                                            (TLM boundary, lossless line)

and the wave for the other end, one line delay later, is ``c_other = e - zc * f`` evaluated
here (see ``physics.line``). Because ``c`` is known for the whole interval, each component
steps on its own: the order in which components are stepped does not matter, which is what
makes the ROS graph deterministic and equal to the in-process run.

Inputs and outputs are scalar signals (valve command, positions, pressures) read and written
once per exchange step; ``samples`` holds high-rate signals produced inside the step (the
chamber pressure at 10 kHz for the transducer), as numpy arrays with a stated rate.

Compiled kernels. A component's equations live once, in a compiled function of its module
(``physics.jit.kernel``) over a *port table* (one row per port in the layout :data:`PORT`)
and float rows in named layouts (``physics.layout``). ``step`` is a thin wrapper: it copies
its ports into its own table (:meth:`Component.ports_in`), calls the kernel, and copies the
efforts, flows and cavities back (:meth:`Component.ports_out`); the in-process compiled loop
(``sim.compiled``) calls the same kernel on the whole network's port table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from .jit import JIT, kernel
from .layout import layout

Domain = Literal["hydraulic", "mechanical"]

#: a row of a port table: wave, impedance, effort, flow, cavity volume, connected (1.0/0.0)
PORT = layout("PortRow", ("c", "zc", "e", "f", "void", "connected"))


def port_floor(pt: np.ndarray, i: int, p_min: float, h: float) -> None:
    """Cavitation at a line end, mass-conserving, on row ``i`` of the port table ``pt``.

    Call after setting ``e = c - zc*f`` for the flow ``f`` the component takes. If that
    pressure is below ``p_min`` (or a cavity is still open), the line end holds ``p_min``
    and delivers ``f_line = (c - p_min)/zc``; the difference ``(f - f_line)*h`` opens or
    refills the cavity ``void``. Once the cavity is refilled the normal boundary law holds.
    """
    zc = pt[i, PORT.zc]
    if zc <= 0.0 or (pt[i, PORT.e] >= p_min and pt[i, PORT.void] <= 0.0):
        return
    f_line = (pt[i, PORT.c] - p_min) / zc
    void = pt[i, PORT.void] + (pt[i, PORT.f] - f_line) * h
    if void <= 0.0:  # refilled within this step: back to the line law
        pt[i, PORT.void] = 0.0
        return
    pt[i, PORT.void] = void
    pt[i, PORT.e] = p_min
    pt[i, PORT.f] = f_line


if JIT:
    port_floor = kernel(port_floor)


@dataclass
class Port:
    """One TLM port. ``c``/``zc`` are set by the line; ``e``/``f`` are written by the component."""

    name: str
    domain: Domain
    description: str = ""
    c: float = 0.0  # incoming wave [Pa] or [N]
    zc: float = 0.0  # characteristic impedance at this end [Pa s/m^3] or [N s/m]
    e: float = 0.0  # effort at the end of the step [Pa] or [N]
    f: float = 0.0  # flow into the component at the end of the step [m^3/s] or [m/s]
    connected: bool = False
    void: float = 0.0  # vapour cavity at this line end [m^3]
    line_volume: float = 0.0  # oil in the hose attached here [m^3] (set by ``Line.attach``)

    def floor(self, p_min: float, h: float) -> None:
        """Cavitation at this line end (:func:`port_floor`, the one implementation)."""
        pt = np.array([[self.c, self.zc, self.e, self.f, self.void, float(self.connected)]])
        port_floor(pt, 0, p_min, h)
        self.e, self.f, self.void = float(pt[0, PORT.e]), float(pt[0, PORT.f]), \
            float(pt[0, PORT.void])

    def wave_out(self) -> float:
        """The wave this end sends into the line: ``e - zc * f``."""
        return self.e - self.zc * self.f


class Component:
    """Base class. Subclasses declare ``kind``, build their ports, and implement ``step``."""

    kind: ClassVar[str] = "component"
    #: a pure sink of high-rate samples whose processing is chunk-invariant (the same numbers
    #: whether fed step by step or in one block); the in-process runner then feeds it once,
    #: after the run (the transducer). Its per-step outputs are then not recorded.
    deferrable: ClassVar[bool] = False

    def __init__(self, name: str) -> None:
        self.name = name
        self.ports: dict[str, Port] = {}
        self.inputs: dict[str, float] = {}
        self.outputs: dict[str, float] = {}
        self.samples: dict[str, np.ndarray] = {}
        self.input_samples: dict[str, np.ndarray] = {}
        self.sample_rate: dict[str, float] = {}
        self.effects: list = []
        #: absolute pressure floor at the ports [Pa]: the rig builder sets the fluid's
        self.vapour_pressure = 2.0e3

    # -- construction helpers -------------------------------------------------------------
    def add_port(self, name: str, domain: Domain, description: str = "") -> Port:
        port = Port(name, domain, description)
        self.ports[name] = port
        self._pt = np.zeros((len(self.ports), len(PORT)))
        self._port_list = list(self.ports.values())
        return port

    # -- the port table a kernel steps (rows in the order the ports were added) -------------
    def ports_in(self) -> np.ndarray:
        """This component's port table, filled from its ports (wave, impedance, state)."""
        pt = self._pt
        pt[:] = [(p.c, p.zc, p.e, p.f, p.void, 1.0 if p.connected else 0.0)  # PORT's order
                 for p in self._port_list]
        return pt

    def ports_out(self) -> None:
        """Efforts, flows and cavities from the port table back into the ports."""
        e, f, void = PORT.e, PORT.f, PORT.void
        for p, row in zip(self._port_list, self._pt.tolist(), strict=True):
            p.e, p.f, p.void = row[e], row[f], row[void]

    def attach_effect(self, effect) -> None:
        """Called by the rig builder for each enabled effect that targets this component."""
        self.effects.append(effect)

    # -- the contract -----------------------------------------------------------------
    def initialize(self, t0: float) -> None:
        """Set initial port efforts/flows and outputs; called once, after the lines are set."""

    def step(self, t: float, h: float) -> None:
        """Advance over ``[t, t + h]`` using ``port.c``/``port.zc`` and ``inputs``.

        On return the ports' ``e``/``f``, ``outputs`` and ``samples`` hold end-of-step values.
        """
        raise NotImplementedError

    def state(self) -> dict[str, float]:
        """Named internal state, for logging and checks."""
        return dict(self.outputs)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
