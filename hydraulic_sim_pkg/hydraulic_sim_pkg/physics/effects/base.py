"""The effect contract: a named, parameterised, switchable piece of physics.

An effect declares its ``name``, the component ``target`` it acts on, a one-line physical
``explanation``, the ``signature`` it leaves in a residual (what the diagnosis looks for), and
its ``Params`` (a :class:`~hydraulic_sim_pkg.physics.params.ParamSet`, so every parameter has
a unit, a default and physical bounds). It acts through the hooks below; a component calls
only the hooks an effect overrides (see :func:`overrides`), so an effect costs nothing where it
does not act.

Targets and hooks:

- ``fluid``: ``apply_fluid(FluidParams) -> FluidParams`` before the rig is built;
- ``hose``: ``apply_hose_bulk_modulus(be, bore) -> be`` for each hose's wave speed;
- ``pump``: ``configure_pump(pump)`` (set attributes such as the leakage conductance);
- ``variable_pump``: ``configure_pump(pump)`` (the seed 004 pump's dead time and lag);
- ``valve``: ``configure_valve(valve)`` (time constant, dead time, overlap);
- ``cylinder`` (the rig YAML types ``cylinder``, ``telescopic_cylinder``, ``ram_cylinder``,
  ``emulated_cylinder``; ``hosts`` narrows them): built-in effects fill the compiled
  kernel's terms vector in ``kernel_terms`` (``physics.kernels`` holds their one
  implementation). A plug-in effect implements instead ``force(x, v, pa, pb)``
  [N, +x = extending] for loads and kinetic friction, ``static_limit(pa, pb)`` [N] for
  stiction (Karnopp), ``leakage(x, pa, pb)`` -> ``(q_out_a, q_out_b)`` [m^3/s] leaving
  each chamber, and ``advance(dt, x, v)`` for its own state; the cylinder calls them
  every sub-step (in the Python loop). To run in the compiled loop it gives the same
  physics as compiled laws instead (``force_law``, ``static_law``, ``leak_a_law``,
  ``leak_b_law``, ``advance_law``: ``effects.compiled_law``);
- ``sensor``: ``transform(samples, dt) -> samples`` on the transducer's 10 kHz samples [Pa].

Any effect may also act beyond its host through ``configure_rig(components)``, called once
by the rig builder before the components start (``entrained_air``: the air in the oil the
fixed pumps draw).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..params import ParamSet

if TYPE_CHECKING:
    from ..fluid import FluidParams


#: component types of a rig YAML that carry the effects of each target (the rig builder
#: attaches an effect with no ``component`` to the first of them; the diagnosis tries an
#: effect only on a rig that has one)
TARGET_TYPES: dict[str, tuple[str, ...]] = {
    "cylinder": ("cylinder", "telescopic_cylinder", "ram_cylinder", "emulated_cylinder"),
    "valve": ("valve_4_3",), "pump": ("fixed_pump",), "variable_pump": ("variable_pump",),
    "sensor": ("pressure_transducer",),
}
#: the cylinders with chambers (for the effects that need one)
CHAMBERED = ("cylinder", "telescopic_cylinder", "ram_cylinder")


class Effect:
    name: ClassVar[str] = ""
    target: ClassVar[str] = ""
    explanation: ClassVar[str] = ""
    signature: ClassVar[str] = ""
    Params: ClassVar[type[ParamSet]] = ParamSet
    #: parameters the diagnosis fits (the rest keep their defaults); empty: all numeric ones
    fit_params: ClassVar[tuple[str, ...]] = ()
    #: parameters the model counts in whole exchange steps (a delay): their error is stepped,
    #: and the diagnosis tries the whole steps around its best point as well
    stepped_params: ClassVar[tuple[str, ...]] = ()
    #: fractions bounded above (an efficiency) that the diagnosis searches as their distance
    #: below the bound in log space: the physics scales with ``1 - eta``, across decades
    complement_params: ClassVar[tuple[str, ...]] = ()
    #: the component types (as a rig YAML names them) the effect acts on, where that is
    #: narrower than every type of its target (a leak needs a chamber: not the emulated
    #: cylinder); empty: all of them
    hosts: ClassVar[tuple[str, ...]] = ()
    #: for a component type of the target the effect refuses: what the user should set
    #: instead, ``{component}`` standing for the component's name (in the refusal's text)
    instead: ClassVar[dict[str, str]] = {}
    #: simpler effects this one contains as a limit of its own parameters (``{name: the
    #: limit}``: Stribeck with ``static_force = coulomb_force`` is Coulomb). The diagnosis
    #: ranks the simpler one first when this one is not significantly better on held-out
    #: data (``analysis.nesting.prefer_nested``); transitive (:func:`nested_effects`)
    nests: ClassVar[dict[str, str]] = {}
    #: the nested law's parameters in this one's, where the names differ (``{nested: {own
    #: parameter: the nested law's parameter it takes, or the value at the limit}}``; the
    #: parameters of the same name are the same): the diagnosis starts either fit at the
    #: other's fitted point (``analysis.nesting.nest_point``)
    nest_values: ClassVar[dict[str, dict[str, str | float]]] = {}
    #: parameters a run shows only through the ringing that a breakaway excites when the
    #: rod starts to move (the static friction level): the diagnosis takes them from the
    #: ringing's energy, where the pointwise fit leaves them free
    #: (``analysis.breakaway.fit_breakaway``)
    breakaway_params: ClassVar[tuple[str, ...]] = ()
    #: parameters the diagnosis fits as an excess over another one (``{param: over}``):
    #: ``param = over + param_excess`` with the excess >= 0 searched in log space, so that
    #: a fit cannot land where the law is unphysical (a Stribeck curve with ``static_force
    #: < coulomb_force`` rises with speed; Armstrong-Helouvry 1994: F_s >= F_c), and the
    #: nested limit (no breakaway hump) is the excess' lower end, not a whole half-space
    excess_params: ClassVar[dict[str, str]] = {}
    #: parameters that *place* the effect's signature in the run (where on the stroke it
    #: starts), with the span above the larger of the fitted and the hinted value and the
    #: spacing at which the values applied scan them on the whole run: the fit sees the
    #: even blocks only, and a place that falls in a held-out block (a telescopic contact
    #: near the stroke's start, reached before the first block boundary) is invisible to it
    #: (``analysis.fitting._Fit.place_scan``)
    placed_params: ClassVar[dict[str, tuple[float, float]]] = {}
    #: model form rather than a fault: physics that every rig of the kind has and a model
    #: may leave out (the hoses' wall friction), so that a diagnosis selects it beside a
    #: missing effect, never in its place: what remains once only such effects are in is
    #: judged against what they cannot explain (``analysis.force_balance.structural_remainder``)
    structural: ClassVar[bool] = False

    @classmethod
    def placed(cls, params: dict[str, Any], name: str, value: float,
               free: frozenset[str]) -> dict[str, float]:
        """The knob values (``param`` or ``param[i]``) that move the placed parameter
        ``name`` to ``value`` from the effect's resolved ``params`` (tuples whole), where
        ``free`` are the knobs being fitted: default ``{name: value}``; an effect whose
        other places are set relative to it keeps those where they were when they are free
        (:meth:`TelescopicCoupling.placed`: the stage ends)."""
        return {name: value}

    @classmethod
    def fit_params_given(cls, unknown: tuple[str, ...]) -> tuple[str, ...]:
        """The ``fit_params`` when the user marks ``unknown`` parameters of the effect's
        entry as unknown too (they are fitted besides these): an effect drops a parameter
        the unknown ones make unidentifiable (one the data see only in a product with
        them). Default: ``fit_params`` unchanged."""
        return cls.fit_params

    def __init__(self, params: ParamSet, *, fluid=None) -> None:
        self.params = params
        self.fluid = fluid  # physics.fluid.Fluid of the run, set by the rig builder

    # -- configuration hooks (once) -----------------------------------------------------
    def apply_fluid(self, fluid: FluidParams) -> FluidParams:
        return fluid

    def apply_hose_bulk_modulus(self, bulk_modulus: float, bore: float) -> float:
        return bulk_modulus

    def configure_pump(self, pump) -> None:
        pass

    def configure_valve(self, valve) -> None:
        pass

    def configure_rig(self, components: dict) -> None:
        """Act on other components of the rig than the host as well (called once, by the
        rig builder, after every effect is attached and before the components start)."""

    def configure_cylinder(self, cylinder) -> None:
        pass

    def kernel_terms(self, terms: np.ndarray, component) -> bool:
        """Built-in cylinder effects add their coefficients to the compiled kernel's terms
        vector (``physics.kernels``, ``T_*``) and return True. Plug-ins leave this alone
        and implement the Python hooks below instead."""
        return False

    # -- run-time hooks for plug-in cylinder effects (Python, every sub-step) -------------
    def force(self, x: float, v: float, pa: float, pb: float) -> float:
        return 0.0

    def static_limit(self, pa: float, pb: float) -> float:
        return 0.0

    def leakage(self, x: float, pa: float, pb: float) -> tuple[float, float]:
        return 0.0, 0.0

    def bulk_modulus(self, p: float, be: float) -> float:
        return be

    def advance(self, dt: float, x: float, v: float) -> None:
        pass

    # -- run-time hooks (sensor) ----------------------------------------------------------
    def transform(self, samples: np.ndarray, dt: float) -> np.ndarray:
        return samples

    def __repr__(self) -> str:
        return f"<effect {self.name} {self.params}>"


def overrides(effect: Effect, hook: str) -> bool:
    """True when ``effect``'s class overrides ``hook`` of :class:`Effect`."""
    return getattr(type(effect), hook) is not getattr(Effect, hook)


def nested_effects(name: str) -> set[str]:
    """Every effect that ``name`` nests (:attr:`Effect.nests`, followed transitively: LuGre
    nests Stribeck, which nests Coulomb); empty for an unknown name."""
    from .registry import available

    known = available()
    out: set[str] = set()
    todo = list(getattr(known.get(name), "nests", {}))
    while todo:
        n = todo.pop()
        if n not in out:
            out.add(n)
            todo += list(getattr(known.get(n), "nests", {}))
    return out
